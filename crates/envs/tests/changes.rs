//! Dynamics changes: the bad-input corpus, the semantics of the named parameters, the
//! generic form, canonical forms.

use mujoco_rs::prelude::{MjModel, MjtObjBase};
use tb_envs::{compile_model, make, Change};

fn changes(texts: &[&str]) -> Vec<Change> {
    texts.iter().map(|t| t.parse().unwrap()).collect()
}

fn model_with(id: &str, texts: &[&str]) -> MjModel {
    compile_model(id, &changes(texts)).unwrap()
}

fn gid(m: &MjModel, name: &str) -> usize {
    m.name_to_id(MjtObjBase::mjOBJ_GEOM, name).unwrap()
}

fn bid(m: &MjModel, name: &str) -> usize {
    m.name_to_id(MjtObjBase::mjOBJ_BODY, name).unwrap()
}

#[test]
fn every_bad_change_in_the_corpus_gets_a_clear_error() {
    let corpus = include_str!("data/bad_changes.tsv");
    let mut n = 0;
    for line in corpus.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split('\t').collect();
        let (id, text, expected) = (fields[0], fields[1], fields[2]);
        let result = std::panic::catch_unwind(|| match text.parse::<Change>() {
            Err(e) => Err(e.to_string()),
            Ok(c) => make(id, &[c]).map(|_| ()).map_err(|e| e.to_string()),
        });
        let message = match result {
            Ok(Err(m)) => m,
            Ok(Ok(())) => panic!("`{text}` on {id} was accepted"),
            Err(_) => panic!("`{text}` on {id} panicked"),
        };
        assert!(
            message.contains(expected),
            "`{text}` on {id}: expected `{expected}` in:\n{message}"
        );
        let canonical =
            text.parse::<Change>().map(|c| c.to_string()).unwrap_or_else(|_| text.to_string());
        let names_it = message.contains(text)
            || message.contains(&canonical)
            || message.contains("unknown env");
        assert!(names_it, "the error names the change `{text}`: {message}");
        n += 1;
    }
    assert!(n >= 50, "corpus has {n} lines");
}

#[test]
fn errors_list_every_problem_and_the_valid_parameters() {
    let Err(e) =
        make("Hopper-v5", &changes(&["foot.lenth*=2", "geom:nope.size[0]=1", "foot.mass*=-1"]))
    else {
        panic!("accepted")
    };
    let msg = e.to_string();
    for needle in [
        "foot.lenth",
        "nope",
        "foot.mass*=-1",
        "valid parameters of Hopper-v5",
        "foot.length",
        "friction",
    ] {
        assert!(msg.contains(needle), "{needle} missing from:\n{msg}");
    }
}

#[test]
fn a_change_the_model_refuses_lists_the_valid_parameters_too() {
    // Refused while applying (it depends on the model's value), not while validating.
    let e = make("InvertedPendulum-v5", &changes(&["hinge.damping+=-2"])).err().expect("accepted");
    let msg = e.to_string();
    for needle in ["would make `damping` -1", "valid parameters of InvertedPendulum-v5: pole.mass"]
    {
        assert!(msg.contains(needle), "{needle} missing from:\n{msg}");
    }
}

#[test]
fn pole_mass_scales_mass_and_inertia_of_that_body_only() {
    let (a, b) = (
        model_with("InvertedPendulum-v5", &[]),
        model_with("InvertedPendulum-v5", &["pole.mass*=3"]),
    );
    let (m0, m1) = (&a, &b);
    let pole = bid(m0, "pole");
    for i in 0..m0.body_mass().len() {
        let k = if i == pole { 3.0 } else { 1.0 };
        assert!(
            (m1.body_mass()[i] - k * m0.body_mass()[i]).abs() <= 1e-12 * m1.body_mass()[i].max(1.0)
        );
        for j in 0..3 {
            let (x0, x1) = (m0.body_inertia()[i][j], m1.body_inertia()[i][j]);
            assert!(
                (x1 - k * x0).abs() <= 1e-12 * x1.abs().max(1e-12),
                "inertia {i},{j}: {x0} -> {x1}"
            );
        }
    }
}

#[test]
fn mass_set_and_add_reach_the_target() {
    let b = model_with("Hopper-v5", &["torso.mass=5", "foot.mass+=1"]);
    let a = model_with("Hopper-v5", &[]);
    let m = &b;
    assert!((m.body_mass()[bid(m, "torso")] - 5.0).abs() < 1e-12);
    let foot0 = a.body_mass()[bid(m, "foot")];
    assert!((m.body_mass()[bid(m, "foot")] - (foot0 + 1.0)).abs() < 1e-12);
}

#[test]
fn foot_length_keeps_the_heel_fixed() {
    for k in [0.875, 0.75, 0.5] {
        let e = model_with("Hopper-v5", &[&format!("foot.length*={k}")]);
        let m = &e;
        let g = gid(m, "foot_geom");
        let (h, x) = (m.geom_size()[g][1], m.geom_pos()[g][0]);
        assert!((h - 0.195 * k).abs() < 1e-15);
        // The capsule lies along x in the foot frame: heel at x - h, toe at x + h.
        assert!((x - h - (-0.26)).abs() < 1e-12, "heel moved: {}", x - h);
    }
}

#[test]
fn thigh_length_moves_what_hangs_below() {
    let (a, b) = (model_with("Hopper-v5", &[]), model_with("Hopper-v5", &["thigh.length*=1.2"]));
    let (m0, m1) = (&a, &b);
    let leg = bid(m0, "leg");
    let dz = m1.body_pos()[leg][2] - m0.body_pos()[leg][2];
    assert!((dz - (-2.0 * 0.225 * 0.2)).abs() < 1e-12, "leg moved by {dz}");
    let foot = bid(m0, "foot");
    assert_eq!(m1.body_pos()[foot], m0.body_pos()[foot], "the foot stays put relative to the leg");
    // The hip end stays at the thigh body's origin.
    let g = gid(m1, "thigh_geom");
    assert!((m1.geom_pos()[g][2] + m1.geom_size()[g][1]).abs() < 1e-12);
}

#[test]
fn pole_length_moves_the_second_pole_and_tip() {
    let (a, b) = (
        model_with("InvertedDoublePendulum-v5", &[]),
        model_with("InvertedDoublePendulum-v5", &["pole2.length*=2"]),
    );
    let (m0, m1) = (&a, &b);
    assert!((m1.site_pos()[0][2] - 2.0 * m0.site_pos()[0][2]).abs() < 1e-12);
}

#[test]
fn generic_form_writes_exactly_one_attribute() {
    let (a, b) =
        (model_with("Hopper-v5", &[]), model_with("Hopper-v5", &["geom:foot_geom.size[1]*=0.5"]));
    let (m0, m1) = (&a, &b);
    let g = gid(m0, "foot_geom");
    assert_eq!(m1.geom_size()[g][1], m0.geom_size()[g][1] * 0.5);
    assert_eq!(m1.geom_pos()[g], m0.geom_pos()[g], "the generic form does not move the geom");
    let c = model_with(
        "Walker2d-v5",
        &["actuator:thigh_joint.gear[0]*=2", "joint:leg_joint.damping=3", "option.gravity[2]=-4.9"],
    );
    let m = &c;
    assert_eq!(m.actuator_gear()[0][0], 200.0);
    assert_eq!(m.actuator_gear()[1][0], 100.0);
    assert_eq!(m.opt().gravity, [0.0, 0.0, -4.9]);
    let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, "leg_joint").unwrap();
    assert_eq!(m.dof_damping()[m.jnt_dofadr()[j] as usize], 3.0);
}

#[test]
fn changes_apply_in_order() {
    let ab = model_with("Hopper-v5", &["gravity=-4.9", "gravity*=2"]);
    let ba = model_with("Hopper-v5", &["gravity*=2", "gravity=-4.9"]);
    assert_eq!(ab.opt().gravity[2], -9.8);
    assert_eq!(ba.opt().gravity[2], -4.9);
}

#[test]
fn friction_scales_every_geom() {
    let (a, b) = (model_with("Walker2d-v5", &[]), model_with("Walker2d-v5", &["friction*=0.5"]));
    for (f0, f1) in a.geom_friction().iter().zip(b.geom_friction()) {
        assert_eq!(f1[0], f0[0] * 0.5);
        assert_eq!(f1[1..], f0[1..]);
    }
}

#[test]
fn equal_changes_compare_and_hash_equal() {
    use std::collections::HashSet;
    let set: HashSet<Change> =
        changes(&["pole.mass*=3", " pole.mass *= 3.0 ", "pole.mass*=3e0"]).into_iter().collect();
    assert_eq!(set.len(), 1);
    assert_ne!("pole.mass*=3".parse::<Change>().unwrap(), "pole.mass=3".parse::<Change>().unwrap());
}
