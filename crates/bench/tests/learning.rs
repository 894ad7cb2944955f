//! Learning on real MuJoCo physics (release mode; `make test` runs these): TD3 and DDPG with
//! the TD3 paper's settings, and SAC with CleanRL's, balance InvertedPendulum-v5 (a random policy
//! cannot); TD3 and DDPG with
//! the TD3 paper's settings balance InvertedPendulum-v5, which a random policy cannot, and the
//! same seed gives bitwise the same evaluation curve.

use tb_agents::AgentConfig;
use tb_bench::train::{Eval, LoopConfig, Observer, Trainer};
use tb_bench::BenchError;
use tb_envs::make;

/// Stops once an evaluation reaches `target`.
struct UntilReturn {
    target: f64,
    evals: Vec<(u64, f64)>,
}

impl Observer for UntilReturn {
    fn on_eval(&mut self, e: &Eval) -> Result<(), BenchError> {
        self.evals.push((e.phase_step, e.mean_return()));
        Ok(())
    }
    fn should_stop(&self) -> bool {
        self.evals.last().is_some_and(|(_, r)| *r >= self.target)
    }
}

fn trainer(algo: &str, env: &str, seed: u64, config: serde_json::Value, lc: LoopConfig) -> Trainer {
    let e = make(env, &[]).unwrap();
    let max = tb_bench::train::max_action(e.as_ref()).unwrap();
    let agent = AgentConfig::parse(algo, config.as_object().unwrap())
        .unwrap()
        .build(e.observation_space().dim(), &max, seed)
        .unwrap();
    Trainer::new(e, make(env, &[]).unwrap(), agent, seed, lc).unwrap()
}

fn learns_inverted_pendulum(algo: &str) {
    let lc = LoopConfig { eval_every: 2500, ..LoopConfig::default() };
    let mut t = trainer(algo, "InvertedPendulum-v5", 0, serde_json::json!({}), lc);
    let mut obs = UntilReturn { target: 900.0, evals: Vec::new() };
    t.run(30_000, &mut obs).unwrap();
    let best = obs.evals.iter().map(|e| e.1).fold(f64::MIN, f64::max);
    // A random policy keeps the pole up for a handful of steps (return < 10).
    assert!(
        best >= 900.0,
        "{}: best mean eval return {best} within 30k steps: {:?}",
        algo,
        obs.evals
    );
    assert!(obs.evals[0].1 < 100.0, "the untrained policy does not balance: {:?}", obs.evals[0]);
}

#[test]
fn td3_learns_inverted_pendulum_within_30k_steps() {
    learns_inverted_pendulum("td3");
}

#[test]
fn ddpg_learns_inverted_pendulum_within_30k_steps() {
    learns_inverted_pendulum("ddpg");
}

#[test]
fn sac_learns_inverted_pendulum_for_two_of_three_seeds() {
    // CleanRL's defaults (256-256, batch 256, 5000 random steps); seeds in parallel.
    let best: Vec<f64> = std::thread::scope(|scope| {
        let jobs: Vec<_> = (0..3u64)
            .map(|seed| {
                scope.spawn(move || {
                    let lc = LoopConfig { eval_every: 2500, ..LoopConfig::default() };
                    let mut t =
                        trainer("sac", "InvertedPendulum-v5", seed, serde_json::json!({}), lc);
                    let mut obs = UntilReturn { target: 900.0, evals: Vec::new() };
                    t.run(30_000, &mut obs).unwrap();
                    obs.evals.iter().map(|e| e.1).fold(f64::MIN, f64::max)
                })
            })
            .collect();
        jobs.into_iter().map(|j| j.join().unwrap()).collect()
    });
    // A random policy keeps the pole up for a handful of steps (return < 10).
    assert!(best.iter().filter(|b| **b >= 900.0).count() >= 2, "best returns per seed: {best:?}");
}

#[test]
fn same_seed_same_evaluation_curve() {
    let lc = LoopConfig { eval_every: 500, eval_episodes: 3, ..LoopConfig::default() };
    let cfg = serde_json::json!({"start_steps": 300});
    let curve = |algo| {
        let mut t = trainer(algo, "InvertedDoublePendulum-v5", 7, cfg.clone(), lc.clone());
        t.run(2000, &mut tb_bench::train::Silent).unwrap();
        t.state.evals.iter().flat_map(|e| e.returns.iter().map(|r| r.to_bits())).collect::<Vec<_>>()
    };
    for algo in ["td3", "ddpg", "sac"] {
        assert_eq!(curve(algo), curve(algo), "{algo}");
    }
}

#[test]
fn hopper_training_stays_finite_and_beats_random() {
    let lc = LoopConfig { eval_every: 4000, eval_episodes: 5, ..LoopConfig::default() };
    let mut t = trainer("td3", "Hopper-v5", 0, serde_json::json!({}), lc);
    let outcome = t.run(4000, &mut tb_bench::train::Silent).unwrap();
    assert_eq!(outcome, tb_bench::Outcome::Done);
    let (first, last) =
        (t.state.evals[0].mean_return(), t.state.evals.last().unwrap().mean_return());
    assert!(last.is_finite());
    // Random actions fall within ~20 steps for a return of ~15-20 (docs/benchmarks.md).
    let mut env = make("Hopper-v5", &[]).unwrap();
    let mut rng = tb_agents::rng::seeded(1);
    let mut random_total = 0.0;
    for ep in 0..10 {
        env.reset(Some(ep)).unwrap();
        loop {
            let a: Vec<f64> =
                (0..3).map(|_| tb_agents::rng::uniform(&mut rng, -1.0, 1.0)).collect();
            let s = env.step(&a).unwrap();
            random_total += s.reward;
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    let random = random_total / 10.0;
    assert!(
        last > 2.0 * random,
        "after 4000 steps: {last} (untrained {first}), random policy {random}"
    );
}
