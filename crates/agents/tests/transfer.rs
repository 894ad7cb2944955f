//! Layer transfer by name: patterns, targets, optimizer state, shape and name errors.

mod common;
use common::synthetic_buffer;
use tb_agents::CommonConfig;
use tb_agents::{
    transfer_layers, Agent, AgentError, Ddpg, DdpgConfig, Td3, Td3Config, TransferOptions,
};

fn cfg() -> Td3Config {
    Td3Config {
        common: CommonConfig { hidden: vec![24, 20], batch_size: 8, ..CommonConfig::default() },
        ..Td3Config::default()
    }
}

fn tensor(a: &dyn Agent, name: &str) -> Vec<f32> {
    a.params()
        .into_iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("{name}"))
        .data
        .to_vec()
}

fn trained(obs: usize, act: usize, seed: u64) -> Td3 {
    let mut a = Td3::new(obs, &vec![1.0; act], cfg(), seed).unwrap();
    let buf = synthetic_buffer(obs, act, 100, seed);
    for _ in 0..6 {
        a.train(&buf).unwrap();
    }
    a
}

#[test]
fn l2_between_hopper_and_walker_sizes() {
    let src = trained(11, 3, 1);
    let mut dst = Td3::new(17, &[1.0; 6], cfg(), 2).unwrap();
    let fresh = Td3::new(17, &[1.0; 6], cfg(), 2).unwrap();
    let copies = transfer_layers(&src, &mut dst, &TransferOptions::parse("l2")).unwrap();
    assert_eq!(copies.len(), 6); // actor, critic1, critic2 and their targets
    for net in ["actor", "critic1", "critic2"] {
        for kind in ["weight", "bias"] {
            let name = format!("{net}.l2.{kind}");
            assert_eq!(tensor(&dst, &name), tensor(&src, &name));
            // targets=true: the target receives the online values copied, not the source's target.
            assert_eq!(tensor(&dst, &format!("{net}_target.l2.{kind}")), tensor(&src, &name));
            // Other layers keep their fresh initialisation.
            for l in ["l1", "l3"] {
                let other = format!("{net}.{l}.{kind}");
                assert_eq!(tensor(&dst, &other), tensor(&fresh, &other));
            }
        }
    }
}

#[test]
fn single_net_pattern_and_no_targets() {
    let src = trained(5, 2, 1);
    let mut dst = Td3::new(5, &[1.0; 2], cfg(), 3).unwrap();
    let before = tensor(&dst, "actor_target.l3.weight");
    let opts = TransferOptions { targets: false, ..TransferOptions::parse("actor.l3, critic1.l1") };
    let copies = transfer_layers(&src, &mut dst, &opts).unwrap();
    assert_eq!(copies.len(), 2);
    assert_eq!(tensor(&dst, "actor.l3.weight"), tensor(&src, "actor.l3.weight"));
    assert_eq!(tensor(&dst, "critic1.l1.bias"), tensor(&src, "critic1.l1.bias"));
    assert_ne!(tensor(&dst, "critic2.l1.bias"), tensor(&src, "critic2.l1.bias"));
    assert_eq!(tensor(&dst, "actor_target.l3.weight"), before);
}

#[test]
fn optimizer_reset_or_kept() {
    let src = trained(5, 2, 1);
    // (exp_avg, exp_avg_sq) of `net.l2.weight`, and the step counts of every tensor of `net`.
    let adam = |a: &Td3, net: &str| {
        let params = a.params();
        let w = params.iter().find(|p| p.name == format!("{net}.l2.weight")).unwrap();
        let o = w.optim.as_ref().unwrap();
        let steps: Vec<u64> = params
            .iter()
            .filter(|p| tb_agents::params::net_of(&p.name) == net)
            .map(|p| p.optim.as_ref().unwrap().step)
            .collect();
        (o.exp_avg.to_vec(), o.exp_avg_sq.to_vec(), steps)
    };
    // reset (default): every moment and step count of the destination is zero.
    let mut dst = trained(5, 2, 7);
    transfer_layers(&src, &mut dst, &TransferOptions::parse("l2")).unwrap();
    let (m, v, steps) = adam(&dst, "actor");
    assert!(m.iter().chain(&v).all(|&x| x == 0.0) && steps.iter().all(|&s| s == 0));
    // keep: copied tensors take the source's moments and steps; the others keep the destination's.
    let mut dst = trained(5, 2, 7);
    let own = adam(&dst, "critic1");
    let opts = TransferOptions { reset_optimizer: false, ..TransferOptions::parse("actor.l2") };
    transfer_layers(&src, &mut dst, &opts).unwrap();
    let (m, v, steps) = adam(&dst, "actor");
    let (sm, sv, ssteps) = adam(&src, "actor");
    assert_eq!((m, v, steps[2..4].to_vec()), (sm, sv, ssteps[2..4].to_vec()));
    assert_eq!(adam(&dst, "critic1"), own);
    // And training goes on.
    dst.train(&synthetic_buffer(5, 2, 50, 0)).unwrap();
}

#[test]
fn errors_name_shapes_and_valid_layers() {
    let src = trained(11, 3, 1);
    let mut dst = Td3::new(17, &[1.0; 6], cfg(), 2).unwrap();
    let before = dst.params().into_iter().map(|t| t.data.to_vec()).collect::<Vec<_>>();
    let err = transfer_layers(&src, &mut dst, &TransferOptions::parse("l1")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("actor.l1.weight") && msg.contains("[24, 11]") && msg.contains("[24, 17]"),
        "{msg}"
    );
    assert!(msg.contains("critic2.l1.weight"), "every problem is listed: {msg}");
    // Nothing changed.
    let after = dst.params().into_iter().map(|t| t.data.to_vec()).collect::<Vec<_>>();
    assert_eq!(before, after);

    let err = transfer_layers(&src, &mut dst, &TransferOptions::parse("l9,actor.l2")).unwrap_err();
    match err {
        AgentError::UnknownLayer { pattern, valid } => {
            assert_eq!(pattern, "l9");
            assert!(valid.contains(&"critic2_target.l3".to_string()));
        }
        e => panic!("{e}"),
    }
    let msg = transfer_layers(&src, &mut dst, &TransferOptions::parse("policy.l1"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("valid layers are: actor.l1, actor.l2"), "{msg}");
}

#[test]
fn ddpg_to_td3_and_back() {
    let dcfg = DdpgConfig {
        common: CommonConfig { hidden: vec![24, 20], batch_size: 8, ..CommonConfig::default() },
    };
    let ddpg = Ddpg::new(5, &[1.0; 2], dcfg.clone(), 0).unwrap();
    let mut td3 = Td3::new(5, &[1.0; 2], cfg(), 1).unwrap();
    // `critic1.l2` exists in both.
    transfer_layers(&ddpg, &mut td3, &TransferOptions::parse("critic1.l2")).unwrap();
    assert_eq!(tensor(&td3, "critic1.l2.weight"), tensor(&ddpg, "critic1.l2.weight"));
    // A bare `l2` on a TD3 destination also wants critic2, which DDPG lacks.
    let msg =
        transfer_layers(&ddpg, &mut td3, &TransferOptions::parse("l2")).unwrap_err().to_string();
    assert!(msg.contains("has no layer `critic2.l2`"), "{msg}");
    let mut ddpg2 = Ddpg::new(5, &[1.0; 2], dcfg, 3).unwrap();
    transfer_layers(&td3, &mut ddpg2, &TransferOptions::parse("l1,l2,l3")).unwrap();
    assert_eq!(tensor(&ddpg2, "actor_target.l1.weight"), tensor(&td3, "actor.l1.weight"));
}
