//! Seeding and checkpointed state: same seed, same numbers; a restored state continues
//! bitwise identically, through resets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tb_envs::{env_ids, make, Env};

/// Runs `steps` random steps (resetting at episode end) and returns every observation's bits.
fn run(env: &mut dyn Env, rng: &mut ChaCha8Rng, steps: usize) -> Vec<u64> {
    let dim = env.action_space().dim();
    let mut out = Vec::new();
    for _ in 0..steps {
        let a: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s = env.step(&a).unwrap();
        out.extend(s.obs.iter().map(|x| x.to_bits()));
        out.push(s.reward.to_bits());
        if s.terminated || s.truncated {
            out.extend(env.reset(None).unwrap().iter().map(|x| x.to_bits()));
        }
    }
    out
}

#[test]
fn same_seed_same_numbers() {
    for id in env_ids() {
        let mut a = make(id, &[]).unwrap();
        let mut b = make(id, &[]).unwrap();
        assert_eq!(a.reset(Some(7)).unwrap(), b.reset(Some(7)).unwrap(), "{id}");
        let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(1), ChaCha8Rng::seed_from_u64(1));
        assert_eq!(run(a.as_mut(), &mut ra, 300), run(b.as_mut(), &mut rb, 300), "{id}");
        assert_ne!(
            a.reset(Some(7)).unwrap(),
            a.reset(Some(8)).unwrap(),
            "{id}: different seeds, different starts"
        );
    }
}

#[test]
fn reset_noise_has_gymnasiums_scale() {
    let mut env = make("Hopper-v5", &[]).unwrap();
    let init = [0.0, 1.25, 0.0, 0.0, 0.0, 0.0];
    for seed in 0..20 {
        env.reset(Some(seed)).unwrap();
        let s = env.state().mujoco().unwrap().clone();
        for (q, q0) in s.qpos.iter().zip(init) {
            assert!((q - q0).abs() <= 5e-3, "qpos {q} vs {q0}");
        }
        assert!(s.qvel.iter().all(|v| v.abs() <= 5e-3));
        assert_eq!(s.elapsed_steps, 0);
    }
}

#[test]
fn restored_state_continues_bitwise() {
    for id in env_ids() {
        let changes =
            if id == "Hopper-v5" { vec!["foot.length*=0.75".parse().unwrap()] } else { vec![] };
        let mut a = make(id, &changes).unwrap();
        a.reset(Some(3)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        run(a.as_mut(), &mut rng, 137);
        let saved = a.state();
        let rng_saved = rng.clone();
        let expected = run(a.as_mut(), &mut rng, 400);

        let mut b = make(id, &changes).unwrap();
        b.reset(Some(12345)).unwrap();
        b.set_state(&saved).unwrap();
        let mut rng = rng_saved;
        assert_eq!(run(b.as_mut(), &mut rng, 400), expected, "{id}");
    }
}

#[test]
fn time_limit_truncates_at_1000_steps() {
    let mut env = make("InvertedPendulum-v5", &[]).unwrap();
    env.reset(Some(0)).unwrap();
    env.joints().unwrap().set_qpos_qvel(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    // A PD controller keeps the pole up; the episode must end by truncation at step 1000.
    for t in 1..=1000 {
        let (qpos, qvel) = env.joints().unwrap().qpos_qvel();
        let a = (20.0 * qpos[1] + 3.0 * qvel[1] + 0.5 * qpos[0] + 0.5 * qvel[0]).clamp(-3.0, 3.0);
        let step = env.step(&[a]).unwrap();
        assert!(!step.terminated, "fell at step {t}");
        assert_eq!(step.truncated, t == 1000, "step {t}");
    }
}

#[test]
fn state_of_the_wrong_shape_is_an_error() {
    let mut hopper = make("Hopper-v5", &[]).unwrap();
    let walker = make("Walker2d-v5", &[]).unwrap();
    assert!(hopper.set_state(&walker.state()).is_err());
    assert!(hopper.joints().unwrap().set_qpos_qvel(&[0.0; 3], &[0.0; 6]).is_err());
}

#[test]
fn a_saved_state_reads_back_through_json_as_the_checkpoint_does() {
    let mut env = make("Hopper-v5", &[]).unwrap();
    env.reset(Some(3)).unwrap();
    for _ in 0..20 {
        env.step(&[0.1, -0.2, 0.3]).unwrap();
    }
    let saved = env.state();
    let text = serde_json::to_string_pretty(&saved).unwrap();
    let back: tb_envs::EnvState = serde_json::from_str(&text).unwrap();
    assert_eq!(back, saved);
    assert!(back.mujoco().is_some());
}
