//! [`MujocoEnv`]: one generic env built from a [`Task`] (observation, reward, termination,
//! reset noise) and a compiled model. Each Gymnasium env is a `Task` in its own file.

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;

use crate::env::{BoxSpace, Env, EnvState, Step};
use crate::sim::Sim;
use crate::{rng, EnvError};

/// Gymnasium's `max_episode_steps` for every v5 env here but Reacher (50).
pub const MAX_EPISODE_STEPS: u32 = 1000;

/// What distinguishes one Gymnasium MuJoCo env from another.
pub trait Task: Send + 'static {
    /// Gymnasium id, e.g. `Hopper-v5`.
    fn id(&self) -> &'static str;
    /// MuJoCo steps per env step.
    fn frame_skip(&self) -> usize;
    /// Observation size for `model`.
    fn obs_dim(&self, model: &MjModel) -> usize;
    /// Writes the observation of the current state into `out` (cleared first).
    fn observe(&self, sim: &Sim, out: &mut Vec<f64>);
    /// Gymnasium's `reset_model` noise: the start qpos and qvel.
    fn reset_state(&self, sim: &Sim, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>);
    /// Applies `action` (calls [`Sim::do_simulation`]) and returns reward and `terminated`.
    fn step(&self, sim: &mut Sim, action: &[f64]) -> (f64, bool);
    /// The time limit `gym.make` wraps the env in (`max_episode_steps` of its registration).
    fn max_episode_steps(&self) -> u32 {
        MAX_EPISODE_STEPS
    }
}

/// A Gymnasium-v5 MuJoCo env with the 1000-step time limit of `gym.make`.
pub struct MujocoEnv<T: Task> {
    task: T,
    sim: Sim,
    rng: ChaCha8Rng,
    elapsed_steps: u32,
    obs: Vec<f64>,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl<T: Task> MujocoEnv<T> {
    /// Builds the env on a compiled model. The RNG is seeded with 0 until `reset(Some(seed))`.
    pub fn new(task: T, model: MjModel) -> Self {
        let obs_dim = task.obs_dim(&model);
        // Gymnasium casts the control range to float32 for the action space.
        let ranges = model.actuator_ctrlrange();
        let action_space = BoxSpace {
            low: ranges.iter().map(|r| r[0] as f32 as f64).collect(),
            high: ranges.iter().map(|r| r[1] as f32 as f64).collect(),
        };
        let sim = Sim::new(model, task.frame_skip());
        let mut env = Self {
            task,
            sim,
            rng: rng::seeded(0),
            elapsed_steps: 0,
            obs: Vec::with_capacity(obs_dim),
            observation_space: BoxSpace::unbounded(obs_dim),
            action_space,
        };
        env.task.observe(&env.sim, &mut env.obs);
        env
    }

    /// The task (its config).
    pub fn task(&self) -> &T {
        &self.task
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn id(&self) -> &str {
        self.task.id()
    }

    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f64> {
        if let Some(seed) = seed {
            self.rng = rng::seeded(seed);
        }
        self.sim.reset_data();
        let (qpos, qvel) = self.task.reset_state(&self.sim, &mut self.rng);
        self.sim.set_state(&qpos, &qvel);
        self.elapsed_steps = 0;
        self.task.observe(&self.sim, &mut self.obs);
        self.obs.clone()
    }

    fn step(&mut self, action: &[f64]) -> Step {
        assert_eq!(
            action.len(),
            self.action_space.dim(),
            "{}: action has {} values, the action space {}",
            self.task.id(),
            action.len(),
            self.action_space.dim()
        );
        let (reward, terminated) = self.task.step(&mut self.sim, action);
        self.elapsed_steps += 1;
        self.task.observe(&self.sim, &mut self.obs);
        Step {
            obs: self.obs.clone(),
            reward,
            terminated,
            truncated: self.elapsed_steps >= self.task.max_episode_steps(),
        }
    }

    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f64>, EnvError> {
        let (nq, nv) = (self.sim.init_qpos.len(), self.sim.init_qvel.len());
        if qpos.len() != nq || qvel.len() != nv {
            return Err(EnvError::StateShape {
                env: self.task.id().to_string(),
                expected: format!("qpos {nq}, qvel {nv}"),
                got: format!("qpos {}, qvel {}", qpos.len(), qvel.len()),
            });
        }
        self.sim.set_state(qpos, qvel);
        self.task.observe(&self.sim, &mut self.obs);
        Ok(self.obs.clone())
    }

    fn state(&self) -> EnvState {
        let d = self.sim.data();
        EnvState {
            qpos: d.qpos().to_vec(),
            qvel: d.qvel().to_vec(),
            qacc_warmstart: d.qacc_warmstart().to_vec(),
            act: d.act().to_vec(),
            time: d.time(),
            elapsed_steps: self.elapsed_steps,
            obs: self.obs.clone(),
            rng: rng::save(&self.rng),
            xpos: d.xpos().iter().flatten().copied().collect(),
        }
    }

    fn set_state(&mut self, state: &EnvState) -> Result<(), EnvError> {
        let d = self.sim.data();
        let shapes = (d.qpos().len(), d.qvel().len(), d.act().len(), self.obs.len());
        let got = (state.qpos.len(), state.qvel.len(), state.act.len(), state.obs.len());
        let xpos_ok = state.xpos.is_empty() || state.xpos.len() == 3 * d.xpos().len();
        if shapes != got || state.qacc_warmstart.len() != shapes.1 || !xpos_ok {
            return Err(EnvError::StateShape {
                env: self.task.id().to_string(),
                expected: format!("qpos/qvel/act/obs {shapes:?}"),
                got: format!("{got:?}"),
            });
        }
        let d = self.sim.data_mut();
        d.qpos_mut().copy_from_slice(&state.qpos);
        d.qvel_mut().copy_from_slice(&state.qvel);
        d.act_mut().copy_from_slice(&state.act);
        d.set_time(state.time);
        d.forward();
        // mj_forward may touch the warm start; the saved one is what the next step must see.
        d.qacc_warmstart_mut().copy_from_slice(&state.qacc_warmstart);
        // mj_forward made xpos current; the env had it one substep behind (see EnvState::xpos).
        if !state.xpos.is_empty() {
            for (x, v) in d.xpos_mut().iter_mut().flatten().zip(&state.xpos) {
                *x = *v;
            }
        }
        self.elapsed_steps = state.elapsed_steps;
        self.obs.clone_from(&state.obs);
        self.rng = rng::restore(&state.rng);
        Ok(())
    }

    fn model(&self) -> &MjModel {
        self.sim.model()
    }

    fn max_episode_steps(&self) -> u32 {
        self.task.max_episode_steps()
    }
}
