//! The MuJoCo runtime shared by all envs: model, data, frame skip, and Gymnasium's
//! `MujocoEnv` call sequence (`do_simulation`, `set_state`, `reset`).

use mujoco_rs::prelude::{MjData, MjModel};

/// A compiled model with its data, stepped like Gymnasium's `MujocoEnv`.
pub struct Sim {
    data: MjData<Box<MjModel>>,
    frame_skip: usize,
    /// `qpos` right after the model was made (MuJoCo's `qpos0`), Gymnasium's `init_qpos`.
    pub init_qpos: Vec<f64>,
    /// Gymnasium's `init_qvel` (zeros).
    pub init_qvel: Vec<f64>,
}

// SAFETY-free: MjData<Box<MjModel>> is Send because Box<MjModel> is.
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<Sim>();
};

impl Sim {
    /// Wraps a compiled model.
    pub fn new(model: MjModel, frame_skip: usize) -> Self {
        // For a model compiled outside this crate; a no-op after `model::compile`.
        crate::model::route_mujoco_log();
        let data = MjData::new(Box::new(model));
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        Self { data, frame_skip, init_qpos, init_qvel }
    }

    /// The compiled model.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// The simulation data.
    pub fn data(&self) -> &MjData<Box<MjModel>> {
        &self.data
    }

    /// Mutable simulation data.
    pub fn data_mut(&mut self) -> &mut MjData<Box<MjModel>> {
        &mut self.data
    }

    /// Time of one env step: `timestep * frame_skip`, computed as Gymnasium's `dt` property.
    pub fn dt(&self) -> f64 {
        self.model().opt().timestep * self.frame_skip as f64
    }

    /// Number of MuJoCo steps per env step.
    pub fn frame_skip(&self) -> usize {
        self.frame_skip
    }

    /// Gymnasium's `do_simulation`: write ctrl, `mj_step` frame_skip times, then
    /// `mj_rnePostConstraint`.
    pub fn do_simulation(&mut self, ctrl: &[f64]) {
        self.data.ctrl_mut().copy_from_slice(ctrl);
        for _ in 0..self.frame_skip {
            self.data.step();
        }
        self.data.rne_post_constraint();
    }

    /// Gymnasium's `set_state`: qpos, qvel, then `mj_forward`.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
    }

    /// `mj_resetData`.
    pub fn reset_data(&mut self) {
        self.data.reset();
    }
}
