//! The MLP engine against PyTorch: `tests/data/torch_golden.json`, written by
//! `tools/torch_golden.py` with torch (version recorded in the file). Outputs, MSE gradients
//! for every parameter, three Adam steps, the TD3 actor-loss gradient through a critic, and
//! two whole TD3 and DDPG iterations (every network, targets included, after each).

use serde_json::Value;
use tb_agents::nn::{mse_loss, Activation, Adam, Mlp};

fn golden() -> Value {
    serde_json::from_str(include_str!("data/torch_golden.json")).unwrap()
}

fn flat(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap() as f32],
        _ => panic!("not numeric: {v}"),
    }
}

fn close(got: &[f32], want: &[f32], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = want.iter().fold(0f32, |m, w| m.max(w.abs())).max(1e-6);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        // 1e-5 relative to the value, with a floor relative to the tensor's scale for values near 0.
        let tol = 1e-5 * w.abs().max(1e-2 * scale);
        assert!((g - w).abs() <= tol, "{what}[{i}]: got {g}, torch {w}");
    }
}

fn net_from(case: &Value, output: Activation) -> Mlp {
    let sizes: Vec<usize> =
        case["sizes"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
    let mut mlp = Mlp::zeros(&sizes, Activation::Relu, output, 4);
    set(&mut mlp, &case["weights"]);
    mlp
}

fn set(mlp: &mut Mlp, weights: &Value) {
    for (name, shape, r) in mlp.tensors() {
        let w = flat(&weights[&name]);
        assert_eq!(w.len(), shape.iter().product::<usize>(), "{name}");
        mlp.params_mut()[r].copy_from_slice(&w);
    }
}

fn check_params(mlp: &Mlp, weights: &Value, what: &str) {
    for (name, _, r) in mlp.tensors() {
        close(&mlp.params()[r], &flat(&weights[&name]), &format!("{what} {name}"));
    }
}

fn check_grads(mlp: &Mlp, grads: &Value, what: &str) {
    for (name, _, r) in mlp.tensors() {
        close(&mlp.grads()[r], &flat(&grads[&name]), &format!("{what} grad {name}"));
    }
}

/// Actor forward with max_action scaling, as `max_action * tanh(l3(...))`.
fn actor_forward(mlp: &mut Mlp, x: &[f32], max: &[f32]) -> Vec<f32> {
    let t = mlp.forward(x, x.len() / mlp.input_dim()).to_vec();
    t.iter().zip(max.iter().cycle()).map(|(t, m)| m * t).collect()
}

fn actor_mse_backward(mlp: &mut Mlp, x: &[f32], max: &[f32], target: &[f32]) -> f64 {
    let a = actor_forward(mlp, x, max);
    let mut g = vec![0.0; a.len()];
    let loss = mse_loss(&a, target, &mut g);
    let dt = mlp.output_grad_mut();
    for (i, d) in dt.iter_mut().enumerate() {
        *d = g[i] * max[i % max.len()];
    }
    mlp.backward(true, None);
    loss
}

#[test]
fn actor_matches_torch() {
    let doc = golden();
    let case = &doc["actor"];
    let mut mlp = net_from(case, Activation::Tanh);
    let max = flat(&case["max_action"]);
    let x = flat(&case["input"]);
    let target = flat(&case["target"]);
    let out = actor_forward(&mut mlp, &x, &max);
    close(&out, &flat(&case["output"]), "actor output");
    let loss = actor_mse_backward(&mut mlp, &x, &max, &target);
    assert!((loss - case["loss"].as_f64().unwrap()).abs() < 1e-5 * loss.abs().max(1e-3));
    check_grads(&mlp, &case["grads"], "actor");

    let mut adam = Adam::new(case["lr"].as_f64().unwrap(), mlp.tensor_ranges());
    for (k, after) in case["adam"].as_array().unwrap().iter().enumerate() {
        actor_mse_backward(&mut mlp, &x, &max, &target);
        let (p, g) = mlp.params_and_grads();
        adam.step(p, g);
        check_params(&mlp, after, &format!("actor after Adam step {}", k + 1));
    }
}

#[test]
fn critic_matches_torch() {
    let doc = golden();
    let case = &doc["critic"];
    let mut critic = tb_agents::nets::Critic::new(3, 2, &[6, 4], 4, &mut tb_agents::rng::seeded(0));
    set(&mut critic.net, &case["weights"]);
    let (s, a, y) = (flat(&case["obs"]), flat(&case["act"]), flat(&case["target"]));
    let q = critic.forward(&s, &a, 4).to_vec();
    close(&q, &flat(&case["output"]), "critic output");
    let loss = critic.mse_backward(&s, &a, &y).loss;
    assert!((loss - case["loss"].as_f64().unwrap()).abs() < 1e-5 * loss.abs().max(1e-3));
    check_grads(&critic.net, &case["grads"], "critic");

    let mut adam = Adam::new(case["lr"].as_f64().unwrap(), critic.net.tensor_ranges());
    for (k, after) in case["adam"].as_array().unwrap().iter().enumerate() {
        critic.mse_backward(&s, &a, &y);
        let (p, g) = critic.net.params_and_grads();
        adam.step(p, g);
        check_params(&critic.net, after, &format!("critic after Adam step {}", k + 1));
    }
}

#[test]
fn policy_gradient_through_critic_matches_torch() {
    let doc = golden();
    let (ac, cc, pg) = (&doc["actor"], &doc["critic"], &doc["policy_gradient"]);
    let max: Vec<f64> = flat(&ac["max_action"]).iter().map(|&m| m as f64).collect();
    let mut rng = tb_agents::rng::seeded(0);
    let mut actor = tb_agents::nets::Actor::new(3, &[5, 4], &max, 4, &mut rng);
    set(&mut actor.net, &ac["weights"]);
    let mut critic = tb_agents::nets::Critic::new(3, 2, &[6, 4], 4, &mut rng);
    set(&mut critic.net, &cc["weights"]);
    let s = flat(&ac["input"]);
    let pi = actor.forward(&s, 4).to_vec();
    let (loss, dq_da) = critic.neg_mean_action_grad(&s, &pi);
    let dq_da = dq_da.to_vec();
    assert!((loss - pg["actor_loss"].as_f64().unwrap()).abs() < 1e-5 * loss.abs().max(1e-3));
    actor.backward(&dq_da);
    check_grads(&actor.net, &pg["actor_grads"], "policy gradient");
}

/// Load every network of `agent` from `params` (a map net -> tensor name -> nested list).
fn load_nets(agent: &mut dyn tb_agents::Agent, params: &Value) {
    for p in agent.params_mut() {
        let (net, tensor) = p.name.split_once('.').unwrap();
        let w = flat(&params[net][tensor]);
        assert_eq!(w.len(), p.data.len(), "{}", p.name);
        p.data.copy_from_slice(&w);
    }
}

fn batch_from(case: &Value) -> tb_agents::Batch {
    let (obs, act) = (flat(&case["obs"]), flat(&case["action"]));
    let n = case["batch"].as_u64().unwrap() as usize;
    tb_agents::Batch {
        size: n,
        obs,
        action: act,
        reward: flat(&case["reward"]),
        next_obs: flat(&case["next_obs"]),
        not_done: flat(&case["not_done"]),
    }
}

/// Two whole iterations on a fixed batch against sfujim-style PyTorch code.
fn check_iterations(agent: &mut dyn tb_agents::Agent, case: &Value, what: &str) {
    load_nets(agent, &case["start"]);
    let batch = batch_from(case);
    for (k, after) in case["after"].as_array().unwrap().iter().enumerate() {
        let stats = agent.train_batch(&batch).unwrap();
        let cl = after["critic_loss"].as_f64().unwrap();
        assert!(
            (stats.critic_loss - cl).abs() <= 1e-5 * cl.abs(),
            "{what} iteration {}: critic loss {} vs {cl}",
            k + 1,
            stats.critic_loss
        );
        match (stats.actor_loss, after["actor_loss"].as_f64()) {
            (Some(a), Some(b)) => {
                assert!((a - b).abs() <= 1e-5 * b.abs().max(1e-3), "{what}: actor loss {a} vs {b}")
            }
            (None, None) => {}
            (a, b) => panic!("{what} iteration {}: actor update {a:?} vs torch {b:?}", k + 1),
        }
        for p in agent.params() {
            let (net, tensor) = p.name.split_once('.').unwrap();
            let want = flat(&after["params"][net][tensor]);
            let label = format!("{what} iteration {} {}", k + 1, p.name);
            close_abs(p.data, &want, &label);
        }
    }
}

/// Parameters after Adam steps: 2e-5 relative, with a floor of 1e-6 absolute.
fn close_abs(got: &[f32], want: &[f32], what: &str) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 2e-5 * w.abs() + 1e-6, "{what}[{i}]: got {g}, torch {w}");
    }
}

/// The golden's shared settings: tiny nets, large steps.
fn golden_common() -> tb_agents::CommonConfig {
    tb_agents::CommonConfig {
        hidden: vec![6, 5],
        batch_size: 4,
        actor_lr: 0.05,
        critic_lr: 0.05,
        tau: 0.1,
        ..Default::default()
    }
}

#[test]
fn td3_iterations_match_torch() {
    let doc = golden();
    let case = &doc["td3_iterations"];
    let cfg = tb_agents::Td3Config {
        common: golden_common(),
        noise_clip: 0.0, // zero target noise, as in the golden
        ..tb_agents::Td3Config::default()
    };
    let mut agent = tb_agents::Td3::new(3, &[2.0, 0.5], cfg, 0).unwrap();
    check_iterations(&mut agent, case, "TD3");
}

#[test]
fn ddpg_iterations_match_torch() {
    let doc = golden();
    let case = &doc["ddpg_iterations"];
    let cfg = tb_agents::DdpgConfig { common: golden_common() };
    let mut agent = tb_agents::Ddpg::new(3, &[2.0, 0.5], cfg, 0).unwrap();
    check_iterations(&mut agent, case, "DDPG");
}
