//! TD3 and DDPG: names, determinism, delayed updates, divergence, configs.

mod common;
use common::{all_params, synthetic_buffer};
use tb_agents::rng::seeded;
use tb_agents::CommonConfig;
use tb_agents::{
    Agent, AgentError, Ddpg, DdpgConfig, ReplayBuffer, Sac, SacConfig, Td3, Td3Config,
};

fn small_td3() -> Td3Config {
    Td3Config {
        common: CommonConfig { hidden: vec![32, 24], batch_size: 16, ..CommonConfig::default() },
        ..Td3Config::default()
    }
}

#[test]
fn td3_names_and_pytorch_shapes() {
    let agent = Td3::new(11, &[1.0; 3], Td3Config::default(), 0).unwrap();
    let names: Vec<(String, Vec<usize>)> =
        agent.params().into_iter().map(|t| (t.name, t.shape)).collect();
    assert_eq!(names.len(), 36);
    assert_eq!(names[0], ("actor.l1.weight".into(), vec![400, 11]));
    assert_eq!(names[3], ("actor.l2.bias".into(), vec![300]));
    assert_eq!(names[4], ("actor.l3.weight".into(), vec![3, 300]));
    assert_eq!(names[6], ("critic1.l1.weight".into(), vec![400, 14]));
    assert_eq!(names[11], ("critic1.l3.bias".into(), vec![1]));
    assert_eq!(names[12].0, "critic2.l1.weight");
    assert_eq!(names[18].0, "actor_target.l1.weight");
    assert_eq!(names[35].0, "critic2_target.l3.bias");
    // Targets start as copies; the two critics differ.
    let p = agent.params();
    assert_eq!(p[0].data, p[18].data);
    assert_ne!(p[6].data, p[12].data);
}

#[test]
fn ddpg_names_use_critic1() {
    let agent = Ddpg::new(17, &[1.0; 6], DdpgConfig::default(), 0).unwrap();
    let names: Vec<String> = agent.params().into_iter().map(|t| t.name).collect();
    assert_eq!(names.len(), 24);
    assert_eq!(names[6], "critic1.l1.weight");
    assert_eq!(names[23], "critic1_target.l3.bias");
    assert!(!names.iter().any(|n| n.contains("critic2")));
}

#[test]
fn same_seed_same_numbers_other_seed_other_numbers() {
    let buf = synthetic_buffer(5, 2, 500, 1);
    let run = |seed| {
        let mut a = Td3::new(5, &[2.0, 0.5], small_td3(), seed).unwrap();
        for _ in 0..20 {
            a.train(&buf).unwrap();
        }
        all_params(&a)
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
}

#[test]
fn td3_delays_actor_and_target_updates() {
    let buf = synthetic_buffer(4, 1, 200, 2);
    let mut a = Td3::new(4, &[1.0], small_td3(), 0).unwrap();
    let get = |a: &Td3, name: &str| {
        a.params().into_iter().find(|t| t.name == name).unwrap().data.to_vec()
    };
    let (actor0, target0, critic0) = (
        get(&a, "actor.l1.weight"),
        get(&a, "critic1_target.l2.weight"),
        get(&a, "critic1.l1.weight"),
    );
    let s1 = a.train(&buf).unwrap();
    assert_eq!(s1.iteration, 1);
    assert!(s1.actor_loss.is_none());
    assert_eq!(get(&a, "actor.l1.weight"), actor0);
    assert_eq!(get(&a, "critic1_target.l2.weight"), target0);
    assert_ne!(get(&a, "critic1.l1.weight"), critic0);
    let s2 = a.train(&buf).unwrap();
    assert!(s2.actor_loss.is_some());
    assert_ne!(get(&a, "actor.l1.weight"), actor0);
    assert_ne!(get(&a, "critic1_target.l2.weight"), target0);
}

#[test]
fn ddpg_trains_every_iteration() {
    let buf = synthetic_buffer(4, 2, 200, 2);
    let cfg = DdpgConfig {
        common: CommonConfig { hidden: vec![16, 16], batch_size: 8, ..CommonConfig::default() },
    };
    let mut a = Ddpg::new(4, &[1.0, 1.0], cfg, 0).unwrap();
    for i in 1..=5 {
        let s = a.train(&buf).unwrap();
        assert_eq!(s.iteration, i);
        assert!(s.actor_loss.unwrap().is_finite() && s.critic_loss.is_finite());
    }
}

#[test]
fn non_finite_data_is_a_divergence_error_not_a_panic() {
    let mut buf = ReplayBuffer::new(3, 1, None);
    buf.add(&[0.1, 0.2, 0.3], &[0.5], f64::NAN, &[0.0; 3], false);
    let mut td3 = Td3::new(3, &[1.0], small_td3(), 0).unwrap();
    match td3.train(&buf) {
        Err(AgentError::Diverged { iteration: 1, what, .. }) => assert_eq!(what, "critic_loss"),
        other => panic!("expected divergence, got {other:?}"),
    }
    let mut buf = ReplayBuffer::new(3, 1, None);
    buf.add(&[f64::INFINITY, 0.2, 0.3], &[0.5], 1.0, &[0.0; 3], false);
    let cfg = DdpgConfig {
        common: CommonConfig { batch_size: 4, hidden: vec![8, 8], ..CommonConfig::default() },
    };
    let mut ddpg = Ddpg::new(3, &[1.0], cfg, 0).unwrap();
    let err = ddpg.train(&buf).unwrap_err();
    assert!(matches!(err, AgentError::Diverged { .. }), "{err}");
    assert!(err.to_string().contains("lower the learning rates"));
}

#[test]
fn weight_check_catches_poisoned_weights() {
    let buf = synthetic_buffer(3, 1, 50, 0);
    let cfg = Td3Config {
        common: CommonConfig { check_weights_every: 1, ..small_td3().common },
        ..small_td3()
    };
    let mut a = Td3::new(3, &[1.0], cfg, 0).unwrap();
    a.params_mut().into_iter().find(|p| p.name == "critic2_target.l1.weight").unwrap().data[5] =
        f32::NAN;
    // The poisoned target feeds min(Q1', Q2') so the loss may catch it first; either way it is reported.
    assert!(matches!(a.train(&buf), Err(AgentError::Diverged { .. })));
}

#[test]
fn actions_respect_bounds() {
    let mut a = Td3::new(2, &[3.0, 0.5], small_td3(), 0).unwrap();
    let mut rng = seeded(9);
    for step in 0..2000u64 {
        let obs = [step as f64 * 0.01, -1.0];
        let act = a.act(&obs, step, &mut rng);
        assert!(act[0].abs() <= 3.0 && act[1].abs() <= 0.5, "{act:?}");
    }
    let det = a.select_action(&[0.3, 0.4]);
    assert_eq!(det, a.select_action(&[0.3, 0.4]));
}

#[test]
fn config_serde_defaults_presets_and_validation() {
    let c: Td3Config = serde_json::from_str(r#"{"batch_size": 64}"#).unwrap();
    assert_eq!(
        c,
        Td3Config {
            common: CommonConfig { batch_size: 64, ..CommonConfig::default() },
            ..Td3Config::default()
        }
    );
    // Unknown fields are caught by the registry (serde cannot with a flattened struct).
    let overrides = serde_json::json!({"batch": 64});
    let e = tb_agents::AgentConfig::parse("td3", overrides.as_object().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("td3 config: unknown field(s) `batch`") && e.contains("batch_size"), "{e}");
    let d = Td3Config::default();
    assert_eq!(
        (
            d.common.hidden.clone(),
            d.common.actor_lr,
            d.common.batch_size,
            d.common.start_steps,
            d.common.buffer_capacity
        ),
        (vec![400, 300], 1e-3, 100, 1000, None)
    );
    let h = Td3Config::sfujim_head();
    assert_eq!(
        (
            h.common.hidden,
            h.common.critic_lr,
            h.common.batch_size,
            h.common.start_steps,
            h.common.buffer_capacity
        ),
        (vec![256, 256], 3e-4, 256, 25_000, Some(1_000_000))
    );
    let back: DdpgConfig =
        serde_json::from_value(serde_json::to_value(DdpgConfig::sfujim_head()).unwrap()).unwrap();
    assert_eq!(back, DdpgConfig::sfujim_head());
    let bad = Td3Config {
        common: CommonConfig { tau: 2.0, batch_size: 0, ..CommonConfig::default() },
        policy_freq: 0,
        ..Td3Config::default()
    };
    let msg = Td3::new(3, &[1.0], bad, 0).err().unwrap().to_string();
    assert!(
        msg.contains("3 problems")
            && msg.contains("tau")
            && msg.contains("batch_size")
            && msg.contains("policy_freq"),
        "{msg}"
    );
    assert!(Td3::new(3, &[-1.0], Td3Config::default(), 0).is_err());
}

#[test]
fn bounds_not_exact_in_f32_act_as_before_the_refactor() {
    // 0.3 is not an f32: exploration, random actions and checkpoints use the f32-rounded
    // bound, as the actor computes with it; the evaluation action is clamped to 0.3 itself.
    let mut a = Td3::new(3, &[0.3], small_td3(), 0).unwrap();
    let rounded = 0.3f32 as f64;
    assert_ne!(rounded, 0.3);
    assert_eq!(a.max_action(), [rounded]);
    let mut rng = seeded(5);
    for step in [0, 10_000] {
        for _ in 0..200 {
            let x = a.act(&[100.0, -100.0, 100.0], step, &mut rng)[0];
            assert!(x.abs() <= rounded, "{x}");
        }
    }
    let e = a.select_action(&[100.0, -100.0, 100.0])[0];
    assert!(e.abs() <= 0.3, "{e}");
}

/// Sets the actor's output bias (TD3/DDPG `actor.l3.bias`, SAC `actor.mean.bias`) to `v`.
fn set_output_bias(agent: &mut dyn Agent, v: f32) {
    for p in agent.params_mut() {
        if p.name == "actor.l3.bias" || p.name == "actor.mean.bias" {
            p.data.fill(v);
        }
    }
}

#[test]
fn every_actor_update_reports_how_saturated_its_actions_are() {
    let buf = synthetic_buffer(4, 2, 200, 2);
    let small = CommonConfig { hidden: vec![16, 16], batch_size: 8, ..CommonConfig::default() };
    let agents: Vec<Box<dyn Agent>> = vec![
        Box::new(Td3::new(4, &[1.0, 2.0], small_td3(), 0).unwrap()),
        Box::new(Ddpg::new(4, &[1.0, 2.0], DdpgConfig { common: small.clone() }, 0).unwrap()),
        Box::new(
            Sac::new(4, &[1.0, 2.0], SacConfig { common: small, ..SacConfig::default() }, 0)
                .unwrap(),
        ),
    ];
    for mut agent in agents {
        let name = agent.algorithm();
        let stats: Vec<_> = (0..4).map(|_| agent.train(&buf).unwrap()).collect();
        for s in &stats {
            // Measured exactly when the actor is updated.
            assert_eq!(
                s.action.is_some(),
                s.actor_loss.is_some(),
                "{name} iteration {}",
                s.iteration
            );
        }
        let a = stats.iter().find_map(|s| s.action).unwrap();
        assert!((0.0..=1.0).contains(&a.saturated) && a.saturated < 0.5, "{name} fresh: {a:?}");
        assert!(a.action_abs > 0.0 && a.action_abs < 0.9, "{name} fresh: {a:?}");
        assert!(a.dq_da_norm > 0.0 && a.dq_da_norm.is_finite(), "{name}: {a:?}");
        // An output bias of 20 puts every action in tanh's flat region.
        set_output_bias(agent.as_mut(), 20.0);
        let a = (0..4).find_map(|_| agent.train(&buf).unwrap().action).unwrap();
        assert_eq!(a.saturated, 1.0, "{name} saturated: {a:?}");
        assert!(a.action_abs > 0.999, "{name} saturated: {a:?}");
    }
}
