//! An algorithm from outside the agents crate, registered by a test, goes through spec, plan,
//! run and report like TD3 does; its layer names are what transfer patterns are checked
//! against, before any training.

mod common;

use std::path::Path;
use std::sync::Once;

use tb_agents::params::{OptimStateMut, Param, ParamMut};
use tb_agents::rng::{standard_normal, uniform};
use tb_agents::{Agent, Algorithm, Batch, CommonConfig, Core, OffPolicy, Result, TrainStats};
use tb_bench::plan;
use tb_bench::spec::Spec;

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
    core: Core,
    w: Vec<f32>,
    b: Vec<f32>,
    target: Vec<f32>,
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
        let mut core = Core::new(obs_dim, max, c.common.batch_size, seed)?;
        let n = obs_dim * max.len();
        let w: Vec<f32> = (0..n).map(|_| uniform(&mut core.rng, -0.1, 0.1) as f32).collect();
        Ok(Box::new(RandomWalk {
            config: c.clone(),
            core,
            target: w.clone(),
            b: vec![0.0; max.len()],
            m: vec![0.0; n],
            v: vec![0.0; n],
            w,
            step: 0,
        }))
    }
}

impl OffPolicy for RandomWalk {
    fn config(&self) -> &WalkConfig {
        &self.config
    }
    fn core(&self) -> &Core {
        &self.core
    }
    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }
    fn policy_action(&mut self, obs: &[f64]) -> Vec<f64> {
        let o = self.core.obs_dim();
        let a: Vec<f32> = (0..self.core.act_dim())
            .map(|i| {
                let z: f32 = (0..o).map(|j| self.w[i * o + j] * obs[j] as f32).sum();
                self.core.scale()[i] * (z + self.b[i]).tanh()
            })
            .collect();
        self.core.clamp(&a)
    }
    fn exploring_action(
        &mut self,
        obs: &[f64],
        _rng: &mut dyn tb_agents::rand_core::RngCore,
    ) -> Vec<f64> {
        self.policy_action(obs)
    }
    fn tensors(&self) -> Vec<Param<'_>> {
        let (o, a) = (self.core.obs_dim(), self.core.act_dim());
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
    fn tensors_mut(&mut self) -> Vec<ParamMut<'_>> {
        let (o, a) = (self.core.obs_dim(), self.core.act_dim());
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
    fn update(&mut self, _batch: &Batch, it: u64) -> Result<TrainStats> {
        self.step += 1;
        for w in &mut self.w {
            *w += (standard_normal(&mut self.core.rng) * self.config.step_size) as f32;
        }
        Ok(TrainStats { iteration: it, q_mean: it as f64, ..Default::default() })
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
    let (dir, store, files) = common::run_and_report(&compiled, &text);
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
