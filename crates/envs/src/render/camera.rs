//! The camera Gymnasium 1.2.2's `MujocoRenderer` renders `rgb_array` frames from: the model's
//! camera named `track` when it has one (Hopper, Walker2d, HalfCheetah, Ant, Swimmer: it
//! follows the body's centre of mass), else a free camera looking at the median of the geoms'
//! positions from `stat.extent` away, with the env's `DEFAULT_CAMERA_CONFIG` over it
//! (`trackbodyid` there has no effect on a free camera, as in Gymnasium).

use mujoco_rs::prelude::{MjtObjBase, MjvCamera};

use crate::sim::Sim;

/// Gymnasium's `DEFAULT_CAMERA_CONFIG` of a v5 env without a `track` camera:
/// (distance, lookat) where set.
fn default_config(id: &str) -> (Option<f64>, Option<[f64; 3]>) {
    match id {
        "InvertedPendulum-v5" => (Some(2.04), None),
        "InvertedDoublePendulum-v5" => (Some(4.1225), Some([0.0, 0.0, 0.12250000000000005])),
        _ => (None, None),
    }
}

/// The camera Gymnasium would render env `id` from, placed from `sim`'s current state (as
/// Gymnasium places it at the first `render()`).
pub fn gymnasium(id: &str, sim: &Sim) -> MjvCamera {
    let model = sim.model();
    if let Some(track) = model.name_to_id(MjtObjBase::mjOBJ_CAMERA, "track") {
        return MjvCamera::new_fixed(track);
    }
    let mut camera = MjvCamera::default();
    let xpos = sim.data().geom_xpos();
    for (axis, lookat) in camera.lookat.iter_mut().enumerate() {
        let mut v: Vec<f64> = xpos.iter().map(|p| p[axis]).collect();
        *lookat = median(&mut v);
    }
    camera.distance = model.ffi().stat.extent;
    let (distance, lookat) = default_config(id);
    if let Some(d) = distance {
        camera.distance = d;
    }
    if let Some(l) = lookat {
        camera.lookat = l;
    }
    camera
}

/// numpy's median: the middle value, or the mean of the two middle ones.
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_is_numpys() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&mut []), 0.0);
    }
}
