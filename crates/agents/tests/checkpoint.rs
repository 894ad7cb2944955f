//! Checkpoints: bitwise-identical resume, PyTorch-layout exports, loading errors.

mod common;
use common::{all_params, synthetic_buffer};
use tb_agents::checkpoint::{
    export_actor, load_agent, load_training, save_agent, save_training, ACTOR_FILE, AGENT_FILE,
};
use tb_agents::io::read_safetensors;
use tb_agents::CommonConfig;
use tb_agents::{Agent, Ddpg, DdpgConfig, ReplayBuffer, Sac, SacConfig, Td3, Td3Config};

fn cfg() -> Td3Config {
    Td3Config {
        common: CommonConfig { hidden: vec![64, 48], batch_size: 32, ..CommonConfig::default() },
        ..Td3Config::default()
    }
}

fn add_some(buf: &mut ReplayBuffer, k: usize) {
    let other = synthetic_buffer(buf.obs_dim(), buf.act_dim(), 1, k as u64);
    // Re-add the single synthetic transition (values are f32-exact as they come from f32 storage).
    let mut batch = tb_agents::Batch::new(1, buf.obs_dim(), buf.act_dim());
    other.sample(&mut tb_agents::rng::seeded(0), &mut batch).unwrap();
    let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<_>>();
    buf.add(
        &f(&batch.obs),
        &f(&batch.action),
        batch.reward[0] as f64,
        &f(&batch.next_obs),
        batch.not_done[0] == 0.0,
    );
}

/// 300 iterations straight vs 150 + save + load into a fresh agent + 150: every parameter,
/// target, Adam moment and the buffer must be bitwise equal. The buffer grows during training.
fn resume_is_bitwise<A: Agent>(make: impl Fn() -> A) {
    let dir = tempfile::tempdir().unwrap();
    let mut straight = make();
    let mut buf = synthetic_buffer(7, 2, 400, 5);
    for i in 0..300 {
        add_some(&mut buf, i);
        straight.train(&buf).unwrap();
    }

    let mut first = make();
    let mut buf2 = synthetic_buffer(7, 2, 400, 5);
    for i in 0..150 {
        add_some(&mut buf2, i);
        first.train(&buf2).unwrap();
    }
    save_training(dir.path(), &first, &buf2).unwrap();
    drop((first, buf2));
    let mut resumed = make();
    let mut buf3 = load_training(dir.path(), &mut resumed).unwrap();
    for i in 150..300 {
        add_some(&mut buf3, i);
        resumed.train(&buf3).unwrap();
    }
    assert_eq!(buf3, buf);
    assert_eq!(resumed.iterations(), 300);
    assert_eq!(all_params(&resumed), all_params(&straight));
    let moments = |a: &A| {
        a.params()
            .iter()
            .filter_map(|p| p.optim.as_ref())
            .map(|o| (o.exp_avg.to_vec(), o.exp_avg_sq.to_vec(), o.step))
            .collect::<Vec<_>>()
    };
    assert_eq!(moments(&resumed), moments(&straight));
    assert_eq!(resumed.train_state(), straight.train_state());
}

#[test]
fn td3_resume_is_bitwise_identical() {
    resume_is_bitwise(|| Td3::new(7, &[1.0, 2.0], cfg(), 11).unwrap());
}

#[test]
fn sac_resume_is_bitwise_identical() {
    let c = SacConfig {
        common: CommonConfig {
            hidden: vec![32, 24],
            batch_size: 16,
            ..SacConfig::default().common
        },
        ..SacConfig::default()
    };
    resume_is_bitwise(|| Sac::new(7, &[1.0, 2.0], c.clone(), 11).unwrap());
}

#[test]
fn ddpg_resume_is_bitwise_identical() {
    let c = DdpgConfig {
        common: CommonConfig { hidden: vec![64, 48], batch_size: 32, ..CommonConfig::default() },
    };
    resume_is_bitwise(|| Ddpg::new(7, &[1.0, 2.0], c.clone(), 11).unwrap());
}

#[test]
fn ring_buffer_state_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let mut buf = ReplayBuffer::new(7, 2, Some(50));
    for i in 0..73 {
        add_some(&mut buf, i);
    }
    let agent = Td3::new(7, &[1.0, 1.0], cfg(), 0).unwrap();
    save_training(dir.path(), &agent, &buf).unwrap();
    let mut again = Td3::new(7, &[1.0, 1.0], cfg(), 0).unwrap();
    let back = load_training(dir.path(), &mut again).unwrap();
    assert_eq!(back, buf);
    assert_eq!(back.write_position(), 23);
    // An empty buffer too.
    save_training(dir.path(), &agent, &ReplayBuffer::new(7, 2, None)).unwrap();
    assert!(load_training(dir.path(), &mut again).unwrap().is_empty());
}

#[test]
fn actor_file_has_pytorch_names_and_layout() {
    let dir = tempfile::tempdir().unwrap();
    let agent = Td3::new(11, &[1.0; 3], Td3Config::default(), 0).unwrap();
    let path = dir.path().join(ACTOR_FILE);
    export_actor(&agent, &path).unwrap();
    let (t, meta) = read_safetensors(&path).unwrap();
    let names: Vec<&str> = t.keys().map(String::as_str).collect();
    assert_eq!(names, ["l1.bias", "l1.weight", "l2.bias", "l2.weight", "l3.bias", "l3.weight"]);
    assert_eq!(t["l1.weight"].shape, vec![400, 11]);
    assert_eq!(t["l3.weight"].shape, vec![3, 300]);
    assert_eq!(meta.get("format").map(String::as_str), Some("pt"));
    let w = agent.params().into_iter().find(|x| x.name == "actor.l2.weight").unwrap();
    assert_eq!(t["l2.weight"].data, w.data);
    // No temporary files are left behind.
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn loading_into_a_different_agent_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let agent = Td3::new(7, &[1.0, 1.0], cfg(), 0).unwrap();
    save_agent(&agent, dir.path()).unwrap();
    let mut other = Td3::new(
        7,
        &[1.0, 1.0],
        Td3Config { common: CommonConfig { tau: 0.01, ..cfg().common }, ..cfg() },
        0,
    )
    .unwrap();
    let msg = load_agent(&mut other, dir.path()).unwrap_err().to_string();
    assert!(msg.contains("config") && msg.contains("saved settings"), "{msg}");
    let c = DdpgConfig {
        common: CommonConfig { hidden: vec![64, 48], batch_size: 32, ..CommonConfig::default() },
    };
    let mut ddpg = Ddpg::new(5, &[1.0, 1.0], c, 0).unwrap();
    let msg = load_agent(&mut ddpg, dir.path()).unwrap_err().to_string();
    assert!(msg.contains("algorithm td3") && msg.contains("sizes"), "{msg}");
    std::fs::write(dir.path().join(AGENT_FILE), b"{").unwrap();
    assert!(load_agent(&mut other, dir.path()).is_err());
}
