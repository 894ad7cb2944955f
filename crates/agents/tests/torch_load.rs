//! PyTorch loads our safetensors as sfujim's `Actor`/`Critic` and computes the same outputs.
//! Runs `tools/check_torch_load.py` with `tools/.venv-torch` when that venv exists; otherwise
//! it prints that it skipped the Python half (the files are still written and checked here).

mod common;
use std::path::Path;
use std::process::Command;
use tb_agents::checkpoint::{export_actor, export_critic};
use tb_agents::rng::{seeded, standard_normal};
use tb_agents::CommonConfig;
use tb_agents::{Agent, Ddpg, DdpgConfig, Td3, Td3Config};

fn write_case(agent: &mut dyn Agent, hidden: &[usize], twin: bool, dir: &Path) {
    let (o, a) = (agent.obs_dim(), agent.act_dim());
    let buf = common::synthetic_buffer(o, a, 300, 3);
    for _ in 0..20 {
        agent.train(&buf).unwrap(); // weights away from their initial values
    }
    export_actor(agent, &dir.join("actor.safetensors")).unwrap();
    export_critic(agent, &dir.join("critic.safetensors")).unwrap();
    let mut rng = seeded(8);
    let obs: Vec<Vec<f32>> =
        (0..16).map(|_| (0..o).map(|_| standard_normal(&mut rng) as f32).collect()).collect();
    let actions: Vec<Vec<f64>> = obs
        .iter()
        .map(|x| agent.select_action(&x.iter().map(|&v| v as f64).collect::<Vec<_>>()))
        .collect();
    // Q values through the crate's own Critic code path on the exported weights.
    let max = agent.max_action();
    let mut q = vec![Vec::new(); 2];
    for (k, net) in ["critic1", "critic2"].iter().enumerate().take(if twin { 2 } else { 1 }) {
        let mut critic = tb_agents::nets::Critic::new(o, a, hidden, 16, &mut seeded(0));
        // The critic's tensors are back to back in `l1.weight, l1.bias, ...` order.
        let flat: Vec<f32> = agent
            .params()
            .iter()
            .filter(|p| tb_agents::params::net_of(&p.name) == *net)
            .flat_map(|p| p.data.iter().copied())
            .collect();
        critic.net.params_mut().copy_from_slice(&flat);
        let flat_o: Vec<f32> = obs.concat();
        let flat_a: Vec<f32> = actions.concat().iter().map(|&v| v as f32).collect();
        q[k] = critic.forward(&flat_o, &flat_a, 16).to_vec();
    }
    let doc = serde_json::json!({
        "obs_dim": o, "act_dim": a, "hidden": hidden, "max_action": max, "twin": twin,
        "obs": obs, "act": actions, "actions": actions, "q1": q[0], "q2": q[1],
    });
    std::fs::write(dir.join("torch_check.json"), serde_json::to_vec(&doc).unwrap()).unwrap();
}

fn run_python(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let py = root.join("tools/.venv-torch/bin/python");
    if !py.exists() {
        eprintln!("skipped the PyTorch half: {} not found", py.display());
        return;
    }
    let out =
        Command::new(py).arg(root.join("tools/check_torch_load.py")).arg(dir).output().unwrap();
    let text =
        format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success() && text.contains("OK"), "check_torch_load.py failed:\n{text}");
}

#[test]
fn pytorch_loads_td3_actor_and_twin_critic() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Td3Config {
        common: CommonConfig { batch_size: 32, ..CommonConfig::default() },
        ..Td3Config::default()
    };
    let mut agent = Td3::new(11, &[1.0, 2.0, 0.5], cfg, 0).unwrap();
    write_case(&mut agent, &[400, 300], true, dir.path());
    run_python(dir.path());
}

#[test]
fn pytorch_loads_ddpg_actor_and_critic() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = DdpgConfig {
        common: CommonConfig { hidden: vec![256, 256], batch_size: 32, ..CommonConfig::default() },
    };
    let mut agent = Ddpg::new(17, &[1.0; 6], cfg, 0).unwrap();
    write_case(&mut agent, &[256, 256], false, dir.path());
    run_python(dir.path());
}
