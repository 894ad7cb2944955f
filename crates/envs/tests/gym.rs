//! The gym: backend on PyBullet's envs (the paper's simulator): the worker's trajectories equal
//! `gymnasium.make(id)` stepped in plain Python bit for bit; changes reach the physics and
//! survive resets; bad changes and ids fail with clear errors; a restored state restarts the
//! episode from the saved RNG. Needs `make pybullet` (skips without it, except under CI).

use std::io::Write;
use std::process::{Command, Stdio};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tb_envs::gym::GymEnv;
use tb_envs::{make, Change, Env, EnvState, Restored};

/// The interpreter, or `None` (with a note) when `make pybullet` has not run outside CI.
fn python() -> Option<std::path::PathBuf> {
    let p = tb_envs::gym::python();
    if p.exists() {
        return Some(p);
    }
    assert!(std::env::var_os("CI").is_none(), "CI must run the gym: tests: run `make pybullet`");
    eprintln!("skipped: {} missing (run `make pybullet`)", p.display());
    None
}

const PAPER_ENVS: [&str; 4] = [
    "InvertedPendulumBulletEnv-v0",
    "InvertedDoublePendulumBulletEnv-v0",
    "HopperBulletEnv-v0",
    "Walker2DBulletEnv-v0",
];

fn changes(text: &[&str]) -> Vec<Change> {
    text.iter().map(|c| c.parse().unwrap()).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn worker_trajectories_equal_plain_gymnasium_bit_for_bit() {
    let Some(py) = python() else { return };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tools/gym_step_reference.py");
    for id in PAPER_ENVS {
        let mut env = make(&format!("gym:{id}"), &[]).unwrap();
        let dim = env.action_space().dim();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        // Actions beyond the bounds too: both sides clip them the same way (or not at all).
        let actions: Vec<Vec<f64>> =
            (0..400).map(|_| (0..dim).map(|_| rng.random_range(-1.3..1.3)).collect()).collect();
        let request = serde_json::json!({ "id": id, "seed": 11, "actions": actions });
        let mut child = Command::new(&py)
            .arg(script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(request.to_string().as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{id}: the reference failed");
        let want: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
        let u64s = |v: &serde_json::Value| -> Vec<u64> {
            v.as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect()
        };

        assert_eq!(bits(&env.reset(Some(11)).unwrap()), u64s(&want[0]["reset"]), "{id}: reset");
        let mut episodes = 0;
        for (t, (a, w)) in actions.iter().zip(&want[1..]).enumerate() {
            let s = env.step(a).unwrap();
            assert_eq!(bits(&s.obs), u64s(&w["obs"]), "{id}: obs at step {t}");
            assert_eq!(s.reward.to_bits(), w["reward"].as_u64().unwrap(), "{id}: reward at {t}");
            assert_eq!(s.terminated, w["terminated"].as_bool().unwrap(), "{id}: step {t}");
            assert_eq!(s.truncated, w["truncated"].as_bool().unwrap(), "{id}: step {t}");
            if s.terminated || s.truncated {
                episodes += 1;
                let obs = env.reset(None).unwrap();
                assert_eq!(bits(&obs), u64s(&w["reset"]), "{id}: reset after step {t}");
            }
        }
        assert!(episodes >= 1, "{id}: no episode ended, so no reset was compared");
    }
}

/// The value of `name` in a list of parameters.
fn value(values: &[(tb_envs::gym::GymParam, f64)], name: &str) -> f64 {
    values.iter().find(|(p, _)| p.name == name).unwrap_or_else(|| panic!("{name} missing")).1
}

#[test]
fn changes_reach_the_physics_and_survive_resets() {
    if python().is_none() {
        return;
    }
    let id = "gym:InvertedPendulumBulletEnv-v0";
    let mut base = GymEnv::new(id, &[]).unwrap();
    let mut heavy = GymEnv::new(id, &changes(&["pole.mass*=3", "gravity=-12"])).unwrap();
    let run = |env: &mut GymEnv| {
        let mut obs = Vec::new();
        env.reset(Some(1)).unwrap();
        for _ in 0..30 {
            obs.extend(bits(&env.step(&[0.3]).unwrap().obs));
        }
        for _ in 0..3 {
            env.reset(None).unwrap();
        }
        obs
    };
    assert_ne!(run(&mut base), run(&mut heavy), "the change must change the trajectory");
    let (b, h) = (base.values().unwrap(), heavy.values().unwrap());
    // After four resets (PyBullet restores a saved state at each one).
    assert!((value(&h, "pole.mass") / value(&b, "pole.mass") - 3.0).abs() < 1e-9);
    assert_eq!(value(&b, "gravity"), -9.8);
    assert_eq!(value(&h, "gravity"), -12.0);
    assert_eq!(value(&h, "cart.mass"), value(&b, "cart.mass"));

    let hopper = tb_envs::parameters("gym:HopperBulletEnv-v0", &changes(&["foot.length*=0.75"]));
    let foot = hopper.unwrap().into_iter().find(|(p, _)| p.name == "foot.length").unwrap().1;
    assert!((foot - 0.75 * 0.39).abs() < 1e-12, "foot length {foot}");
    let mut short = make("gym:HopperBulletEnv-v0", &changes(&["foot.length*=0.5"])).unwrap();
    let mut long = make("gym:HopperBulletEnv-v0", &[]).unwrap();
    short.reset(Some(0)).unwrap();
    long.reset(Some(0)).unwrap();
    let a = [0.5, -0.5, 0.5];
    let differ = (0..50).any(|_| short.step(&a).unwrap().obs != long.step(&a).unwrap().obs);
    assert!(differ, "a shorter foot must change Hopper's motion");
}

#[test]
fn bad_changes_and_ids_are_clear_errors() {
    if python().is_none() {
        return;
    }
    let id = "gym:InvertedPendulumBulletEnv-v0";
    let e = tb_envs::validate(id, &changes(&["pole.weight*=3"])).unwrap_err().to_string();
    assert!(
        e.contains("`pole.weight`") && e.contains("pole.mass") && e.contains("cart.mass"),
        "{e}"
    );
    let e = tb_envs::validate(id, &changes(&["geom:cpole.size[0]*=2"])).unwrap_err().to_string();
    assert!(e.contains("named parameters") && e.contains("transfer-bench envs"), "{e}");
    let r = make(id, &changes(&["pole.mass*=-1"])).and_then(|mut env| env.reset(Some(0)));
    let Err(e) = r else { panic!("a negative mass is refused") };
    let e = e.to_string();
    assert!(e.contains("positive"), "{e}");
    let e = tb_envs::validate("gym:NoSuchEnv-v0", &[]).unwrap_err().to_string();
    assert!(e.contains("NoSuchEnv") && e.contains("doesn't exist"), "{e}");
    let e = tb_envs::validate("gym:no_such_module:X-v0", &[]).unwrap_err().to_string();
    assert!(e.contains("No module named 'no_such_module'"), "{e}");
}

#[test]
fn a_restored_state_restarts_the_episode_from_the_saved_rng() {
    if python().is_none() {
        return;
    }
    let id = "gym:HopperBulletEnv-v0";
    let mut a = make(id, &[]).unwrap();
    a.reset(Some(4)).unwrap();
    for _ in 0..20 {
        a.step(&[0.1, 0.2, -0.1]).unwrap();
    }
    let saved = a.state();
    assert!(matches!(saved, EnvState::Gym(_)), "{saved:?}");
    assert!(!a.restores_exactly());
    let json = serde_json::to_string(&saved).unwrap();
    let back: EnvState = serde_json::from_str(&json).unwrap();
    assert_eq!(back, saved, "the state goes through a checkpoint file unchanged");
    let next = a.reset(None).unwrap();

    let mut b = make(id, &[]).unwrap();
    b.reset(Some(99)).unwrap();
    match b.set_state(&back).unwrap() {
        Restored::Restarted(obs) => assert_eq!(bits(&obs), bits(&next), "the same next episode"),
        Restored::Exactly => panic!("a Gymnasium env cannot restore mid-episode"),
    }
    let mujoco = make("Hopper-v5", &[]).unwrap();
    assert!(b.set_state(&mujoco.state()).is_err(), "a MuJoCo state is refused");
}

/// What docs/reproduction.md says of the two simulators' pendulums, measured: both start
/// upright (PyBullet's hinge at U(-0.1, 0.1), MuJoCo v5's qpos at U(-0.01, 0.01)), and PyBullet's
/// cart gets a third of the force MuJoCo v5's gets at full action (100·clip(a, ±1) newtons
/// against gear 100 with control ±3), for the same masses.
#[test]
fn the_pendulums_start_upright_and_pybullet_pushes_with_a_third_of_the_force() {
    if python().is_none() {
        return;
    }
    for id in ["gym:InvertedPendulumBulletEnv-v0", "gym:InvertedDoublePendulumBulletEnv-v0"] {
        let mut env = make(id, &[]).unwrap();
        let (cos, sin) = if id.contains("Double") { (3, 4) } else { (2, 3) };
        let mut widest: f64 = 0.0;
        for seed in 0..40 {
            let obs = env.reset(Some(seed)).unwrap();
            let angle = obs[sin].atan2(obs[cos]);
            assert!(angle.abs() <= 0.1 + 1e-6, "{id} seed {seed}: starts at {angle} rad");
            widest = widest.max(angle.abs());
        }
        assert!(widest > 0.05, "{id}: the start is drawn from U(-0.1, 0.1), widest {widest}");
    }
    let mut mujoco = make("InvertedPendulum-v5", &[]).unwrap();
    for seed in 0..40 {
        mujoco.reset(Some(seed)).unwrap();
        let (qpos, _) = mujoco.joints().unwrap().qpos_qvel();
        assert!(qpos[1].abs() <= 0.01, "MuJoCo v5 seed {seed}: hinge at {}", qpos[1]);
    }

    // The cart's acceleration over the first step from rest at full action.
    let mut pb = make("gym:InvertedPendulumBulletEnv-v0", &[]).unwrap();
    pb.reset(Some(0)).unwrap();
    let v_full = pb.step(&[1.0]).unwrap().obs[1];
    pb.reset(Some(0)).unwrap();
    let v_over = pb.step(&[2.0]).unwrap().obs[1];
    assert_eq!(v_full, v_over, "PyBullet clips the action at 1");
    let a_pb = v_full / 0.0165;
    mujoco.reset(Some(0)).unwrap();
    mujoco.joints().unwrap().set_qpos_qvel(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    let a_mj = mujoco.step(&[3.0]).unwrap().obs[2] / mujoco.dt();
    let ratio = a_mj / a_pb;
    eprintln!("cart acceleration at full action: MuJoCo v5 {a_mj:.2}, PyBullet {a_pb:.2} m/s² ({ratio:.2}x)");
    assert!((2.5..3.5).contains(&ratio), "MuJoCo/PyBullet cart acceleration {a_mj}/{a_pb}");
}

#[test]
fn a_dead_worker_is_an_error_not_a_signal() {
    if python().is_none() {
        return;
    }
    // The binary runs with SIGPIPE's default action (for `plan | head`): writing to a dead
    // worker must still come back as an error.
    // SAFETY: sets a signal disposition; no handler runs.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let mut env = GymEnv::new("gym:InvertedPendulumBulletEnv-v0", &[]).unwrap();
    env.reset(Some(0)).unwrap();
    env.step(&[0.1]).unwrap();
    let pid = env.worker_pid().to_string();
    assert!(Command::new("kill").args(["-9", &pid]).status().unwrap().success());
    std::thread::sleep(std::time::Duration::from_millis(300));
    let e = env.step(&[0.1]).unwrap_err().to_string();
    assert!(e.contains("InvertedPendulumBulletEnv-v0") && e.contains("exited"), "{e}");
    assert!(env.reset(None).is_err());
}
