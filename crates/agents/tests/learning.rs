//! TD3 and DDPG learn a trivial continuous task that a random policy cannot solve.
//!
//! Point mass on a line: obs `[x, target]`, action `a` in [-1, 1], `x' = clip(x + 0.2 a, -1.5, 1.5)`,
//! reward `-|x' - target|`, 25-step episodes (time limit only: stored as not terminated).
//! A random policy scores about -9 per episode; moving straight to the target about -0.5.

use tb_agents::rng::{seeded, uniform, Rng};
use tb_agents::CommonConfig;
use tb_agents::{Agent, Ddpg, DdpgConfig, Td3, Td3Config};

const EPISODE: usize = 25;

struct PointMass {
    x: f64,
    target: f64,
}

impl PointMass {
    fn reset(rng: &mut Rng) -> Self {
        PointMass { x: uniform(rng, -1.0, 1.0), target: uniform(rng, -0.5, 0.5) }
    }
    fn obs(&self) -> Vec<f64> {
        vec![self.x, self.target]
    }
    fn step(&mut self, a: f64) -> f64 {
        self.x = (self.x + 0.2 * a.clamp(-1.0, 1.0)).clamp(-1.5, 1.5);
        -(self.x - self.target).abs()
    }
}

fn evaluate(policy: &mut dyn FnMut(&[f64]) -> f64, seed: u64) -> f64 {
    let mut rng = seeded(seed);
    let mut total = 0.0;
    for _ in 0..20 {
        let mut env = PointMass::reset(&mut rng);
        for _ in 0..EPISODE {
            let a = policy(&env.obs());
            total += env.step(a);
        }
    }
    total / 20.0
}

fn train(agent: &mut dyn Agent, steps: u64) -> f64 {
    let mut rng = seeded(1);
    let mut buffer = agent.new_replay_buffer();
    let mut env = PointMass::reset(&mut rng);
    let mut t = 0;
    for step in 0..steps {
        let obs = env.obs();
        let action = agent.act(&obs, step, &mut rng);
        let reward = env.step(action[0]);
        t += 1;
        buffer.add(&obs, &action, reward, &env.obs(), false);
        if t == EPISODE {
            env = PointMass::reset(&mut rng);
            t = 0;
        }
        if step >= agent.start_steps() {
            agent.train(&buffer).expect("training stays finite");
        }
    }
    evaluate(&mut |o| agent.select_action(o)[0], 99)
}

fn random_return() -> f64 {
    let mut rng = seeded(5);
    evaluate(&mut |_| uniform(&mut rng, -1.0, 1.0), 99)
}

#[test]
fn td3_learns_point_mass() {
    let started = std::time::Instant::now();
    let cfg = Td3Config {
        common: CommonConfig {
            hidden: vec![64, 64],
            batch_size: 64,
            start_steps: 500,
            ..CommonConfig::default()
        },
        ..Td3Config::default()
    };
    let mut agent = Td3::new(2, &[1.0], cfg, 0).unwrap();
    let learned = train(&mut agent, 3000);
    let random = random_return();
    eprintln!(
        "TD3 point mass: learned {learned:.2}, random {random:.2}, {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(random < -8.0, "the task is not trivial for a random policy: {random}");
    assert!(learned > -4.0, "TD3 should move to the target: {learned} (random {random})");
}

#[test]
fn ddpg_learns_point_mass() {
    let started = std::time::Instant::now();
    let cfg = DdpgConfig {
        common: CommonConfig {
            hidden: vec![64, 64],
            batch_size: 64,
            start_steps: 500,
            ..CommonConfig::default()
        },
    };
    let mut agent = Ddpg::new(2, &[1.0], cfg, 0).unwrap();
    let learned = train(&mut agent, 3000);
    let random = random_return();
    eprintln!(
        "DDPG point mass: learned {learned:.2}, random {random:.2}, {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(learned > -4.0, "DDPG should move to the target: {learned} (random {random})");
}
