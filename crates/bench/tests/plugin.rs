//! An algorithm from outside the agents crate, registered by a test, goes through spec, plan,
//! run and report like TD3 does; its layer names are what transfer patterns are checked
//! against, before any training.

use std::path::Path;
use std::sync::Once;

use tb_agents::params::{OptimStateMut, Param, ParamMut};
use tb_agents::rng::{seeded, standard_normal, uniform, Rng};
use tb_agents::{
    Agent, Algorithm, Batch, CommonConfig, ReplayBuffer, Result, TrainState, TrainStats,
};
use tb_bench::plan;
use tb_bench::runner::{self, RunOptions};
use tb_bench::spec::Spec;
use tb_results::Store;

tb_agents::hyperparameters! {
    /// A linear policy that random-walks its weights: not a learner, a plug-in to test with.
    pub struct WalkConfig {
        #[flatten]
        pub common: CommonConfig = CommonConfig { start_steps: 50, ..CommonConfig::default() },
        /// Std of the weight perturbation per training iteration.
        pub step_size: f64 = 0.01,
    }
}

/// `a = max * tanh(W s + b)`, its weights named `policy.l1.weight` / `policy.l1.bias`, and a
/// target copy `policy_target.l1.*` that never moves.
struct RandomWalk {
    config: WalkConfig,
    obs_dim: usize,
    max_action: Vec<f64>,
    w: Vec<f32>,
    b: Vec<f32>,
    target: Vec<f32>,
    rng: Rng,
    iterations: u64,
    // An optimizer-like state, so that checkpoints carry one.
    m: Vec<f32>,
    v: Vec<f32>,
    step: u64,
}

impl Algorithm for RandomWalk {
    type Config = WalkConfig;
    const NAME: &'static str = "random_walk";
    const ABOUT: &'static str = "a test plug-in: linear policy, random weight steps";
    fn validate(c: &WalkConfig) -> Result<()> {
        let p = c.common.problems();
        tb_agents::AgentError::from_list(p.into_iter().map(tb_agents::AgentError::Config).collect())
    }
    fn build(c: &WalkConfig, obs_dim: usize, max: &[f64], seed: u64) -> Result<Box<dyn Agent>> {
        let mut rng = seeded(seed);
        let n = obs_dim * max.len();
        let w: Vec<f32> = (0..n).map(|_| uniform(&mut rng, -0.1, 0.1) as f32).collect();
        Ok(Box::new(RandomWalk {
            config: c.clone(),
            obs_dim,
            max_action: max.to_vec(),
            target: w.clone(),
            b: vec![0.0; max.len()],
            m: vec![0.0; n],
            v: vec![0.0; n],
            w,
            rng,
            iterations: 0,
            step: 0,
        }))
    }
}

impl Agent for RandomWalk {
    fn algorithm(&self) -> &'static str {
        Self::NAME
    }
    fn config_json(&self) -> serde_json::Value {
        serde_json::to_value(&self.config).unwrap()
    }
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn max_action(&self) -> &[f64] {
        &self.max_action
    }
    fn start_steps(&self) -> u64 {
        self.config.common.start_steps
    }
    fn buffer_capacity(&self) -> Option<usize> {
        self.config.common.buffer_capacity
    }
    fn select_action(&mut self, obs: &[f64]) -> Vec<f64> {
        (0..self.max_action.len())
            .map(|i| {
                let z: f64 = (0..self.obs_dim)
                    .map(|j| self.w[i * self.obs_dim + j] as f64 * obs[j])
                    .sum::<f64>()
                    + self.b[i] as f64;
                self.max_action[i] * z.tanh()
            })
            .collect()
    }
    fn explore_action(
        &mut self,
        obs: &[f64],
        _rng: &mut dyn tb_agents::rand_core::RngCore,
    ) -> Vec<f64> {
        self.select_action(obs)
    }
    fn params(&self) -> Vec<Param<'_>> {
        let (o, a) = (self.obs_dim, self.max_action.len());
        vec![
            Param {
                name: "policy.l1.weight".into(),
                shape: vec![a, o],
                data: &self.w,
                optim: Some(tb_agents::params::OptimState {
                    exp_avg: &self.m,
                    exp_avg_sq: &self.v,
                    step: self.step,
                }),
            },
            Param { name: "policy.l1.bias".into(), shape: vec![a], data: &self.b, optim: None },
            Param {
                name: "policy_target.l1.weight".into(),
                shape: vec![a, o],
                data: &self.target,
                optim: None,
            },
        ]
    }
    fn params_mut(&mut self) -> Vec<ParamMut<'_>> {
        let (o, a) = (self.obs_dim, self.max_action.len());
        vec![
            ParamMut {
                name: "policy.l1.weight".into(),
                shape: vec![a, o],
                data: &mut self.w,
                optim: Some(OptimStateMut {
                    exp_avg: &mut self.m,
                    exp_avg_sq: &mut self.v,
                    step: &mut self.step,
                }),
            },
            ParamMut {
                name: "policy.l1.bias".into(),
                shape: vec![a],
                data: &mut self.b,
                optim: None,
            },
            ParamMut {
                name: "policy_target.l1.weight".into(),
                shape: vec![a, o],
                data: &mut self.target,
                optim: None,
            },
        ]
    }
    fn train_state(&self) -> TrainState {
        TrainState { iterations: self.iterations, rng: self.rng.clone() }
    }
    fn set_train_state(&mut self, s: TrainState) {
        self.iterations = s.iterations;
        self.rng = s.rng;
    }
    fn train(&mut self, _buffer: &ReplayBuffer) -> Result<TrainStats> {
        self.iterations += 1;
        self.step += 1;
        for w in &mut self.w {
            *w += (standard_normal(&mut self.rng) * self.config.step_size) as f32;
        }
        Ok(TrainStats {
            iteration: self.iterations,
            q_mean: self.iterations as f64,
            ..Default::default()
        })
    }
    fn train_batch(&mut self, _batch: &Batch) -> Result<TrainStats> {
        self.train(&ReplayBuffer::new(1, 1, None))
    }
}

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| tb_agents::registry::register::<RandomWalk>().unwrap());
}

const SPEC: &str = r#"
name = "plugin"
algorithms = ["random_walk", "td3"]
seeds = [0]

[agent]
hidden = [16, 16]
batch_size = 8
start_steps = 50

[agent.random_walk]
step_size = 0.02

[loop]
eval_every = 200
eval_episodes = 2
log_every = 100

[[experiment]]
name = "heavier"
kind = "dynamics_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=3"]
pre_steps = 400
post_steps = 400
transfer = "TRANSFER"
baseline = true
"#;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn a_registered_algorithm_runs_end_to_end_beside_td3() {
    register();
    std::env::set_current_dir(root()).unwrap();
    // `policy.l1` for the plug-in; `actor.l1` would not exist there.
    let text = SPEC.replace("TRANSFER", "l1");
    let spec = Spec::parse(&text).unwrap();
    assert_eq!(spec.agents[0].algorithm(), "random_walk");
    assert_eq!(spec.agents[0].get::<WalkConfig>().unwrap().step_size, 0.02);
    let compiled = plan::compile(&spec, 1.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let _lock = runner::lock(&store.dir, None).unwrap();
    runner::prepare(&store, &compiled.plan, &text, false, None).unwrap();
    let opts = RunOptions { jobs: 2, progress: false, stop: Default::default(), only: None };
    let summary = runner::run(&compiled, &store, &opts).unwrap();
    assert_eq!((summary.done, summary.failed.len()), (compiled.plan.nodes.len(), 0), "{summary:?}");
    let files = tb_report::write_report(dir.path()).unwrap();
    assert_eq!(files.unfinished, 0);
    let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    for algo in ["random_walk", "td3"] {
        assert!(
            metrics.contains(&format!("heavier,pole.mass*=3,{algo},0,weak,jumpstart")),
            "{algo} has transfer metrics:\n{metrics}"
        );
    }
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(
        html.contains("random_walk") && html.contains("P(RANDOM_WALK &gt; TD3)"),
        "the report compares them"
    );
    // The plug-in's diagnostics: its q_mean counts iterations (mean over the row's window).
    let run = compiled
        .plan
        .runs
        .iter()
        .find(|r| r.algo == "random_walk" && r.condition == "pole.mass*=3")
        .unwrap();
    let rows = store.run_train_rows(run).unwrap();
    assert!(rows.iter().any(|r| r.row.q_mean.is_some_and(|q| q > 100.0)), "{rows:?}");
    // The manifest records the role with its reference, the scratch run of the same algorithm.
    let scratch = compiled
        .plan
        .runs
        .iter()
        .find(|r| r.algo == "random_walk" && r.condition == "scratch:pole.mass*=3")
        .unwrap();
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(store.run_dir(&run.id).join("manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(manifest["role"]["role"], "change");
    assert_eq!(manifest["role"]["reference"], scratch.id.as_str());
}

#[test]
fn patterns_are_checked_against_the_plugins_own_layer_names() {
    register();
    std::env::set_current_dir(root()).unwrap();
    let e = Spec::parse(&SPEC.replace("TRANSFER", "actor.l1")).unwrap_err().join("\n");
    assert!(
        e.contains("random_walk: layer pattern `actor.l1` matches no layer; valid layers are: policy.l1, policy_target.l1"),
        "{e}"
    );
    // td3 has actor.l1, so only the plug-in complains.
    assert!(!e.contains("td3:"), "{e}");
}
