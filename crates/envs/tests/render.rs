//! MuJoCo's renderer in an OSMesa context draws the envs (needs Debian's libosmesa6; with
//! `CI` set its absence is a failure, else these tests skip).

use tb_envs::render::{Frame, RenderError, Renderer};
use tb_envs::{make, Env};

/// A renderer, or `None` (test skipped) when OSMesa is missing outside CI.
fn renderer(env: &mut dyn Env, w: u32, h: u32) -> Option<Renderer> {
    match Renderer::new(env, w, h) {
        Err(RenderError::NoOsMesa) if std::env::var_os("CI").is_none() => {
            eprintln!("skipped: {}", RenderError::NoOsMesa);
            None
        }
        r => Some(r.unwrap()),
    }
}

/// Distinct colours in a frame: a blank (one-colour) frame has 1.
fn colours(f: &Frame) -> usize {
    let mut c: Vec<&[u8]> = f.rgb.chunks_exact(3).collect();
    c.sort_unstable();
    c.dedup();
    c.len()
}

fn differing_pixels(a: &Frame, b: &Frame) -> usize {
    a.rgb.chunks_exact(3).zip(b.rgb.chunks_exact(3)).filter(|(x, y)| x != y).count()
}

#[test]
fn every_mujoco_env_draws_a_picture_that_moves() {
    for id in tb_envs::env_ids().into_iter().filter(|id| !id.starts_with("gym:")) {
        let mut env = make(id, &[]).unwrap();
        env.reset(Some(0)).unwrap();
        let Some(mut r) = renderer(env.as_mut(), 96, 64) else { return };
        let first = r.render(env.as_mut()).unwrap();
        assert_eq!((first.width, first.height, first.rgb.len()), (96, 64, 96 * 64 * 3));
        assert!(colours(&first) > 50, "{id}: {} colours: blank?", colours(&first));
        let act = env.action_space().high.clone();
        for _ in 0..10 {
            if env.step(&act).unwrap().terminated {
                break;
            }
        }
        let later = r.render(env.as_mut()).unwrap();
        let moved = differing_pixels(&first, &later);
        assert!(moved > 20, "{id}: only {moved} pixels changed after 10 steps");
        // The same state draws the same picture.
        assert_eq!(r.render(env.as_mut()).unwrap(), later, "{id}");
    }
}

#[test]
fn a_frame_larger_than_the_offscreen_buffer_is_refused() {
    let mut env = make("Hopper-v5", &[]).unwrap();
    env.reset(Some(0)).unwrap();
    let err = Renderer::new(env.as_mut(), 4000, 100).err().unwrap();
    assert!(err.to_string().contains("640x480"), "{err}");
}
