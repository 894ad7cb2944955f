//! An env from outside the envs crate, registered by a test, goes through spec, plan, run and
//! report like the v5 envs do: one file (its model, its task, its parameters) and one
//! `register` line. docs/architecture.md ("Adding an env") shows the same env.

mod common;

use std::path::Path;
use std::sync::Once;

use tb_bench::plan;
use tb_bench::spec::Spec;
use tb_envs::sim::Sim;
use tb_envs::{noise, ChaCha8Rng, MjModel, Param, Task};

// Slider-v0: a block on a rail, pushed by a motor, rewarded for standing at x = 1.
tb_envs::settings! {
    /// Its constructor options, each with its default and doc (`transfer-bench envs Slider-v0`).
    #[serde(deny_unknown_fields)]
    pub struct SliderConfig {
        /// Where the block should stand.
        pub target: f64 = 1.0,
        /// Scale of the uniform reset noise on qpos and qvel.
        pub reset_noise_scale: f64 = 0.01,
    }
}

impl Task for SliderConfig {
    const ID: &'static str = "Slider-v0";
    const MODEL_FILE: &'static str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/slider.xml");
    const MAX_EPISODE_STEPS: u32 = 100;

    fn params() -> Vec<Param> {
        vec![Param::mass("block", "block", "block_geom"), Param::damping("slide", "slide")]
    }

    fn frame_skip(&self) -> usize {
        2
    }

    fn obs_dim(&self, model: &MjModel) -> usize {
        (model.ffi().nq + model.ffi().nv) as usize
    }

    fn observe(&self, sim: &Sim, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(sim.data().qpos());
        out.extend_from_slice(sim.data().qvel());
    }

    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
        noise::uniform_state(rng, sim, self.reset_noise_scale)
    }

    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool) {
        sim.do_simulation(action);
        let x = sim.data().qpos()[0];
        (-(x - self.target).abs(), false)
    }
}

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| tb_envs::register::<SliderConfig>().unwrap());
}

const SPEC: &str = r#"
name = "slider"
algorithms = ["td3"]
seeds = [0]

[agent]
hidden = [16, 16]
batch_size = 8
start_steps = 50

[loop]
eval_every = 100
eval_episodes = 2
log_every = 50

[[experiment]]
name = "heavier"
kind = "dynamics_change"
env = "Slider-v0"
changes = ["CHANGE"]
pre_steps = 200
post_steps = 200
transfer = "l1,l2"
"#;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn a_registered_env_is_made_changed_and_listed_like_the_builtins() {
    register();
    assert!(tb_envs::env_ids().contains(&"Slider-v0"));
    let mut env = tb_envs::make("Slider-v0", &[]).unwrap();
    assert_eq!((env.observation_space().dim(), env.action_space().dim()), (2, 1));
    assert_eq!(env.max_episode_steps(), 100);
    assert!((env.dt() - 0.02).abs() < 1e-15);
    env.reset(Some(0)).unwrap();
    let mut x = 0.0;
    for _ in 0..50 {
        x = env.step(&[1.0]).unwrap().obs[0];
    }
    assert!(x > 0.5, "the motor pushes the block along the rail: x = {x}");
    let heavier = ["block.mass*=4".parse().unwrap()];
    let (before, after) = (
        tb_envs::parameters("Slider-v0", &[]).unwrap(),
        tb_envs::parameters("Slider-v0", &heavier).unwrap(),
    );
    assert_eq!(before[0].0.name, "block.mass");
    assert!((before[0].1 - 8.0).abs() < 1e-9, "1000 kg/m³ × 0.2³ m³: {}", before[0].1);
    assert!((after[0].1 - 32.0).abs() < 1e-9, "{}", after[0].1);
    let args = serde_json::json!({"target": 2.0}).as_object().unwrap().clone();
    let config = tb_envs::EnvConfig::parse("Slider-v0", &args).unwrap();
    assert_eq!(config.get::<SliderConfig>().unwrap().target, 2.0);
    let bad = serde_json::json!({"targt": 2.0}).as_object().unwrap().clone();
    let e = tb_envs::EnvConfig::parse("Slider-v0", &bad).unwrap_err().to_string();
    assert!(e.contains("`targt`") && e.contains("valid: target, reset_noise_scale"), "{e}");
    let e = tb_envs::register::<SliderConfig>().unwrap_err().to_string();
    assert!(e.contains("already registered"), "{e}");
}

#[test]
fn a_registered_env_runs_a_dynamics_change_end_to_end() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let text = SPEC.replace("CHANGE", "block.mass*=4");
    let spec = Spec::parse(&text).unwrap();
    let compiled = plan::compile(&spec, 1.0).unwrap();
    let (dir, _, _) = common::run_and_report(&compiled, &text);
    let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert!(metrics.contains("heavier,block.mass*=4,td3,0,weak,jumpstart"), "{metrics}");
}

#[test]
fn a_bad_change_on_a_registered_env_names_its_parameters_before_training() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let e = Spec::parse(&SPEC.replace("CHANGE", "pole.mass*=4")).unwrap_err().join("\n");
    assert!(e.contains("unknown parameter `pole.mass`"), "{e}");
    assert!(e.contains("valid parameters of Slider-v0: block.mass, slide.damping"), "{e}");
}
