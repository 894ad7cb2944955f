//! [`MujocoEnv`]: one generic env built from a [`Task`] (observation, reward, termination,
//! reset noise, and its registration: id, model file, time limit, parameters) and a compiled
//! model. Each Gymnasium env is a `Task` in its own file, listed once in [`crate::registry`].

use std::fmt::Debug;

use mujoco_rs::prelude::MjModel;
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use tb_util::settings::Settings;

use crate::changes::Param;
use crate::env::{BoxSpace, Env, EnvState, Joints, MujocoState, Restored, Step};
use crate::sim::Sim;
use crate::{rng, EnvError};

/// Gymnasium's `max_episode_steps` for every v5 env here but Reacher (50).
pub const MAX_EPISODE_STEPS: u32 = 1000;

/// What distinguishes one Gymnasium MuJoCo env from another. The implementing type is the
/// env's constructor options (Gymnasium's keyword arguments), declared with
/// [`tb_util::settings!`] so that arguments left out keep their defaults and each has a doc.
pub trait Task:
    Settings + Clone + Debug + PartialEq + DeserializeOwned + Send + Sync + 'static
{
    /// Gymnasium id, e.g. `Hopper-v5`.
    const ID: &'static str;
    /// The MJCF model file: relative to [`crate::model::assets_dir`] (Gymnasium's assets), or
    /// an absolute path.
    const MODEL_FILE: &'static str;
    /// The time limit `gym.make` wraps the env in (`max_episode_steps` of its registration).
    const MAX_EPISODE_STEPS: u32 = MAX_EPISODE_STEPS;
    /// The named parameters that changes may target (`pole.mass`), with what each edits.
    fn params() -> Vec<Param>;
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

    /// The compiled physics model (after dynamics changes).
    pub fn model(&self) -> &MjModel {
        self.sim.model()
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn id(&self) -> &str {
        T::ID
    }

    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        if let Some(seed) = seed {
            self.rng = rng::seeded(seed);
        }
        self.sim.reset_data();
        let (qpos, qvel) = self.task.reset_state(&self.sim, &mut self.rng);
        self.sim.set_state(&qpos, &qvel);
        self.elapsed_steps = 0;
        self.task.observe(&self.sim, &mut self.obs);
        Ok(self.obs.clone())
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, EnvError> {
        assert_eq!(
            action.len(),
            self.action_space.dim(),
            "{}: action has {} values, the action space {}",
            T::ID,
            action.len(),
            self.action_space.dim()
        );
        let (reward, terminated) = self.task.step(&mut self.sim, action);
        self.elapsed_steps += 1;
        self.task.observe(&self.sim, &mut self.obs);
        Ok(Step {
            obs: self.obs.clone(),
            reward,
            terminated,
            truncated: self.elapsed_steps >= T::MAX_EPISODE_STEPS,
        })
    }

    fn state(&self) -> EnvState {
        let d = self.sim.data();
        EnvState::Mujoco(MujocoState {
            qpos: d.qpos().to_vec(),
            qvel: d.qvel().to_vec(),
            qacc_warmstart: d.qacc_warmstart().to_vec(),
            act: d.act().to_vec(),
            time: d.time(),
            elapsed_steps: self.elapsed_steps,
            obs: self.obs.clone(),
            rng: rng::save(&self.rng),
            xpos: d.xpos().iter().flatten().copied().collect(),
        })
    }

    fn set_state(&mut self, state: &EnvState) -> Result<Restored, EnvError> {
        let EnvState::Mujoco(state) = state else {
            return Err(EnvError::StateShape {
                env: T::ID.to_string(),
                expected: "a MuJoCo state".into(),
                got: "a Gymnasium env's state".into(),
            });
        };
        let d = self.sim.data();
        let shapes = (d.qpos().len(), d.qvel().len(), d.act().len(), self.obs.len());
        let got = (state.qpos.len(), state.qvel.len(), state.act.len(), state.obs.len());
        let xpos_ok = state.xpos.is_empty() || state.xpos.len() == 3 * d.xpos().len();
        if shapes != got || state.qacc_warmstart.len() != shapes.1 || !xpos_ok {
            return Err(EnvError::StateShape {
                env: T::ID.to_string(),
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
        Ok(Restored::Exactly)
    }

    fn dt(&self) -> f64 {
        self.sim.dt()
    }

    fn max_episode_steps(&self) -> u32 {
        T::MAX_EPISODE_STEPS
    }

    fn joints(&mut self) -> Option<&mut dyn Joints> {
        Some(self)
    }
}

impl<T: Task> Joints for MujocoEnv<T> {
    fn sim(&mut self) -> &mut Sim {
        &mut self.sim
    }

    fn qpos_qvel(&self) -> (Vec<f64>, Vec<f64>) {
        let d = self.sim.data();
        (d.qpos().to_vec(), d.qvel().to_vec())
    }

    fn set_qpos_qvel(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<Vec<f64>, EnvError> {
        let (nq, nv) = (self.sim.init_qpos.len(), self.sim.init_qvel.len());
        if qpos.len() != nq || qvel.len() != nv {
            return Err(EnvError::StateShape {
                env: T::ID.to_string(),
                expected: format!("qpos {nq}, qvel {nv}"),
                got: format!("qpos {}, qvel {}", qpos.len(), qvel.len()),
            });
        }
        self.sim.set_state(qpos, qvel);
        self.task.observe(&self.sim, &mut self.obs);
        Ok(self.obs.clone())
    }
}
