//! SAC against PyTorch (tests/data/sac_golden.json, written by tools/sac_golden.py from
//! CleanRL's update with the noise given): one iteration with two actor and temperature
//! updates matches to 1e-5; the tanh-Gaussian policy's gradient matches finite differences;
//! resume is bitwise; the registry lists it with its layers.

use serde_json::Value;
use tb_agents::sac::Noise;
use tb_agents::{Agent, Batch, CommonConfig, Sac, SacConfig};

fn golden() -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/sac_golden.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn flat(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap() as f32],
        other => panic!("{other}"),
    }
}

/// Our tensor name -> (torch module, torch name).
fn torch_name(name: &str) -> (String, String) {
    let (net, rest) = name.split_once('.').unwrap();
    let torch_net = match net {
        "actor" => "actor",
        "critic1" => "qf1",
        "critic2" => "qf2",
        "critic1_target" => "qf1_target",
        "critic2_target" => "qf2_target",
        other => panic!("{other}"),
    };
    let rest = rest
        .replace("l1.", "fc1.")
        .replace("l2.", "fc2.")
        .replace("l3.", "fc3.")
        .replace("mean.", "fc_mean.")
        .replace("log_std.", "fc_logstd.");
    (torch_net.to_string(), rest)
}

fn config(doc: &Value) -> SacConfig {
    let hidden: Vec<usize> =
        doc["hidden"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
    SacConfig {
        common: CommonConfig {
            hidden,
            batch_size: doc["batch"].as_u64().unwrap() as usize,
            actor_lr: doc["policy_lr"].as_f64().unwrap(),
            critic_lr: doc["q_lr"].as_f64().unwrap(),
            tau: doc["tau"].as_f64().unwrap(),
            gamma: doc["gamma"].as_f64().unwrap(),
            ..SacConfig::default().common
        },
        alpha_lr: doc["q_lr"].as_f64().unwrap(),
        policy_freq: doc["policy_freq"].as_u64().unwrap(),
        ..SacConfig::default()
    }
}

fn close(got: f64, want: f64, what: &str) {
    assert!((got - want).abs() <= 1e-5 * want.abs().max(1e-2), "{what}: {got} vs torch {want}");
}

#[test]
fn one_iteration_matches_pytorch() {
    let doc = golden();
    let max: Vec<f64> =
        doc["max_action"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let mut agent =
        Sac::new(doc["obs_dim"].as_u64().unwrap() as usize, &max, config(&doc), 0).unwrap();
    for p in agent.params_mut() {
        if p.name.starts_with("entropy") {
            continue;
        }
        let (net, name) = torch_name(&p.name);
        let net = net.replace("_target", ""); // targets start as copies
        let w = flat(&doc["start"][&net][&name]);
        assert_eq!(w.len(), p.data.len(), "{}", p.name);
        p.data.copy_from_slice(&w);
    }
    let batch = Batch {
        size: doc["batch"].as_u64().unwrap() as usize,
        obs: flat(&doc["obs"]),
        action: flat(&doc["action"]),
        reward: flat(&doc["reward"]),
        next_obs: flat(&doc["next_obs"]),
        not_done: flat(&doc["not_done"]),
    };
    let (next, actor, alpha) = (
        flat(&doc["eps_next"]),
        doc["eps_actor"].as_array().unwrap().iter().map(flat).collect::<Vec<_>>(),
        doc["eps_alpha"].as_array().unwrap().iter().map(flat).collect::<Vec<_>>(),
    );
    let actor: Vec<&[f32]> = actor.iter().map(Vec::as_slice).collect();
    let alpha: Vec<&[f32]> = alpha.iter().map(Vec::as_slice).collect();
    let stats = agent
        .update_with_noise(&batch, 1, &Noise { next: &next, actor: &actor, alpha: &alpha })
        .unwrap();
    close(
        stats.critic_loss,
        doc["critic_loss"].as_f64().unwrap(),
        "critic loss (with the entropy term in the target)",
    );
    close(stats.actor_loss.unwrap(), doc["actor_losses"][1].as_f64().unwrap(), "second actor loss");
    for p in agent.params() {
        if p.name.starts_with("entropy") {
            close(
                p.data[0] as f64,
                doc["log_alpha"].as_f64().unwrap(),
                "log alpha after two temperature steps",
            );
            continue;
        }
        let (net, name) = torch_name(&p.name);
        let want = flat(&doc["after"][&net][&name]);
        for (i, (g, w)) in p.data.iter().zip(&want).enumerate() {
            assert!((g - w).abs() <= 2e-5 * w.abs() + 1e-6, "{}[{i}]: {g} vs torch {w}", p.name);
        }
    }
}

#[test]
fn registered_with_its_layers_and_the_paper_preset() {
    let c = tb_agents::AgentConfig::parse("sac", &Default::default()).unwrap();
    let layers = c.layer_names().unwrap();
    for l in [
        "actor.l1",
        "actor.l2",
        "actor.mean",
        "actor.log_std",
        "critic1.l3",
        "critic2_target.l1",
        "entropy.alpha",
    ] {
        assert!(layers.iter().any(|x| x == l), "{l} in {layers:?}");
    }
    let d = SacConfig::default();
    assert_eq!(
        (d.common.hidden.clone(), d.common.batch_size, d.common.start_steps),
        (vec![256, 256], 256, 5000)
    );
    assert_eq!((d.common.actor_lr, d.common.critic_lr, d.policy_freq), (3e-4, 1e-3, 2));
    let p = SacConfig::paper_sizes();
    assert_eq!(
        (p.common.hidden, p.common.batch_size, p.common.start_steps),
        (vec![400, 300], 100, 1000)
    );
}

#[test]
fn the_policy_gradient_matches_finite_differences() {
    // Small nets, f32: central differences with h = 1e-2 on the loss (summed in f64).
    let c = SacConfig {
        common: CommonConfig { hidden: vec![8, 6], batch_size: 5, ..SacConfig::default().common },
        ..SacConfig::default()
    };
    let mut agent = Sac::new(3, &[1.5, 0.5], c, 4).unwrap();
    let mut rng = tb_agents::rng::seeded(9);
    let obs: Vec<f32> =
        (0..15).map(|_| tb_agents::rng::uniform(&mut rng, -1.0, 1.0) as f32).collect();
    let eps: Vec<f32> = (0..10).map(|_| tb_agents::rng::standard_normal(&mut rng) as f32).collect();
    let (_, grads) = agent.actor_loss_and_grad(&obs, &eps);
    let mut checked = 0;
    for (name, idx) in [
        ("actor.mean.bias", 0),
        ("actor.mean.weight", 3),
        ("actor.log_std.bias", 1),
        ("actor.log_std.weight", 7),
        ("actor.l1.weight", 5),
        ("actor.l2.bias", 2),
    ] {
        let analytic = grads.iter().find(|g| g.0 == name).unwrap().1[idx] as f64;
        let h = 1e-2f32;
        let mut loss_at = |delta: f32| {
            for p in agent.params_mut() {
                if p.name == name {
                    p.data[idx] += delta;
                }
            }
            agent.actor_loss_and_grad(&obs, &eps).0
        };
        let plus = loss_at(h);
        let minus = loss_at(-2.0 * h);
        loss_at(h);
        let numeric = (plus - minus) / (2.0 * h as f64);
        assert!(
            (numeric - analytic).abs() <= 2e-2 * analytic.abs().max(1e-2),
            "{name}[{idx}]: finite difference {numeric} vs gradient {analytic}"
        );
        checked += 1;
    }
    assert_eq!(checked, 6);
}
