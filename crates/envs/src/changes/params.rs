//! The named, documented parameters of each env: what `pole.mass` or `foot.length` means.

use mujoco_rs::prelude::{MjModel, MjtObjBase};

/// How a capsule's length is changed while the link stays connected.
#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// Capsule given by `fromto`: the `from` end stays, the `to` end moves.
    FromTo,
    /// Capsule given by `pos` and half-length `size[1]` along coordinate `axis`; the end at
    /// `pos[axis] - sign * h` stays and the other end moves (`sign`: from the fixed end to the
    /// centre).
    FixedEnd {
        /// Coordinate along which the capsule lies.
        axis: usize,
        /// Direction from the fixed end to the centre, +1 or -1.
        sign: f64,
    },
    /// Capsule given by `pos` and `size[1]`, centre fixed; the children sit at the end in
    /// direction `sign` along `axis`.
    Centred {
        /// Coordinate along which the capsule lies.
        axis: usize,
        /// Direction from the centre to the end where the children hang.
        sign: f64,
    },
}

/// What a parameter changes in the spec.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamKind {
    /// Mass of a body: its geoms' densities are scaled (mass and inertia follow).
    Mass {
        /// The body.
        body: String,
        /// Its geoms.
        geoms: Vec<String>,
    },
    /// Length of a capsule link; child bodies and sites at the moving end move with it.
    Length {
        /// The capsule geom.
        geom: String,
        /// How it is described and what stays fixed.
        segment: Segment,
        /// Child bodies that move with the moving end.
        bodies: Vec<String>,
        /// Sites that move with the moving end.
        sites: Vec<String>,
    },
    /// Damping of a joint.
    Damping {
        /// The joint.
        joint: String,
    },
    /// Gear of the actuator driving a joint.
    Gear {
        /// The joint.
        joint: String,
    },
    /// The z component of gravity.
    Gravity,
    /// The sliding friction of every geom (contacts use the larger value of the pair).
    Friction,
}

/// A named parameter of an env.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The name used in changes, e.g. `pole.mass`.
    pub name: String,
    /// One-line doc.
    pub doc: String,
    /// What it changes.
    pub kind: ParamKind,
}

impl Param {
    /// Whether the value must stay strictly positive.
    pub fn positive(&self) -> bool {
        matches!(self.kind, ParamKind::Mass { .. } | ParamKind::Length { .. })
    }

    /// Whether the value must stay zero or more.
    pub fn non_negative(&self) -> bool {
        matches!(self.kind, ParamKind::Damping { .. } | ParamKind::Friction)
    }

    /// Unit of the value, for listings.
    pub fn unit(&self) -> &'static str {
        match self.kind {
            ParamKind::Mass { .. } => "kg",
            ParamKind::Length { .. } => "m",
            ParamKind::Damping { .. } => "N·m·s/rad",
            ParamKind::Gear { .. } => "",
            ParamKind::Gravity => "m/s²",
            ParamKind::Friction => "",
        }
    }

    /// The value in a compiled model.
    pub fn current(&self, model: &MjModel) -> f64 {
        let id = |obj, name: &str| {
            model.name_to_id(obj, name).unwrap_or_else(|| panic!("{name} missing from the model"))
        };
        match &self.kind {
            ParamKind::Mass { body, .. } => model.body_mass()[id(MjtObjBase::mjOBJ_BODY, body)],
            ParamKind::Length { geom, .. } => {
                2.0 * model.geom_size()[id(MjtObjBase::mjOBJ_GEOM, geom)][1]
            }
            ParamKind::Damping { joint } => {
                model.dof_damping()[model.jnt_dofadr()[id(MjtObjBase::mjOBJ_JOINT, joint)] as usize]
            }
            ParamKind::Gear { joint } => {
                let j = id(MjtObjBase::mjOBJ_JOINT, joint) as i32;
                let a = model
                    .actuator_trnid()
                    .iter()
                    .position(|t| t[0] == j)
                    .expect("actuator for joint");
                model.actuator_gear()[a][0]
            }
            ParamKind::Gravity => model.opt().gravity[2],
            ParamKind::Friction => model.geom_friction()[0][0],
        }
    }
}

fn p(name: &str, doc: &str, kind: ParamKind) -> Param {
    Param { name: name.to_string(), doc: doc.to_string(), kind }
}

fn mass(name: &str, body: &str, geom: &str) -> Param {
    p(
        &format!("{name}.mass"),
        &format!("mass of the {name} (density of `{geom}` scaled; inertia follows)"),
        ParamKind::Mass { body: body.into(), geoms: vec![geom.into()] },
    )
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn length(
    name: &str,
    geom: &str,
    segment: Segment,
    bodies: &[&str],
    sites: &[&str],
    fixed: &str,
) -> Param {
    p(
        &format!("{name}.length"),
        &format!("length of the {name} (`{geom}`): {fixed} stays, what hangs on the other end moves; mass follows the volume"),
        ParamKind::Length { geom: geom.into(), segment, bodies: strings(bodies), sites: strings(sites) },
    )
}

fn damping(name: &str, joint: &str) -> Param {
    p(
        &format!("{name}.damping"),
        &format!("damping of joint `{joint}`"),
        ParamKind::Damping { joint: joint.into() },
    )
}

fn gear(name: &str, joint: &str) -> Param {
    p(
        &format!("{name}.gear"),
        &format!("gear of the motor on `{joint}` (torque per unit action)"),
        ParamKind::Gear { joint: joint.into() },
    )
}

fn gravity() -> Param {
    p("gravity", "z component of gravity (x and y stay)", ParamKind::Gravity)
}

fn pendulum(double: bool) -> Vec<Param> {
    let mut v = vec![
        mass("pole", "pole", "cpole"),
        length(
            "pole",
            "cpole",
            Segment::FromTo,
            if double { &["pole2"] } else { &[] },
            &[],
            "the hinge end",
        ),
        mass("cart", "cart", "cart"),
        damping("hinge", "hinge"),
    ];
    if double {
        v.push(mass("pole2", "pole2", "cpole2"));
        v.push(length("pole2", "cpole2", Segment::FromTo, &[], &["tip"], "the hinge end"));
        v.push(damping("hinge2", "hinge2"));
    }
    v.push(gravity());
    v
}

fn walker(left: bool) -> Vec<Param> {
    let top = Segment::FixedEnd { axis: 2, sign: -1.0 };
    let mut v = vec![
        mass("torso", "torso", "torso_geom"),
        length(
            "torso",
            "torso_geom",
            Segment::Centred { axis: 2, sign: -1.0 },
            if left { &["thigh", "thigh_left"] } else { &["thigh"] },
            &[],
            "the centre",
        ),
    ];
    let sides: &[&str] = if left { &["", "_left"] } else { &[""] };
    for s in sides {
        let (thigh, leg, foot) = (format!("thigh{s}"), format!("leg{s}"), format!("foot{s}"));
        let geom = |l: &str| format!("{l}_geom");
        v.push(mass(&thigh, &thigh, &geom(&thigh)));
        v.push(length(&thigh, &geom(&thigh), top.clone(), &[&leg], &[], "the hip end"));
        v.push(mass(&leg, &leg, &geom(&leg)));
        v.push(length(&leg, &geom(&leg), top.clone(), &[&foot], &[], "the knee end"));
        v.push(mass(&foot, &foot, &geom(&foot)));
        v.push(length(
            &foot,
            &geom(&foot),
            Segment::FixedEnd { axis: 0, sign: 1.0 },
            &[],
            &[],
            "the heel",
        ));
    }
    for s in sides {
        for l in ["thigh", "leg", "foot"] {
            let link = format!("{l}{s}");
            v.push(damping(&link, &format!("{l}{s}_joint")));
            v.push(gear(&link, &format!("{l}{s}_joint")));
        }
    }
    v.push(p(
        "friction",
        "sliding friction of every geom, floor included (contacts use the larger of the pair)",
        ParamKind::Friction,
    ));
    v.push(gravity());
    v
}

fn friction() -> Param {
    p(
        "friction",
        "sliding friction of every geom, floor included (contacts use the larger of the pair)",
        ParamKind::Friction,
    )
}

/// Damping and gear of each joint, named after the joint.
fn joints(v: &mut Vec<Param>, names: &[&str]) {
    for j in names {
        v.push(damping(j, j));
        v.push(gear(j, j));
    }
}

fn half_cheetah() -> Vec<Param> {
    // No masses: half_cheetah.xml sets `<compiler settotalmass="14">`, so MuJoCo rescales every
    // body after a density change and a "torso x1.5" would really be x1.23 with the rest x0.82.
    let mut v = Vec::new();
    joints(&mut v, &["bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"]);
    v.push(friction());
    v.push(gravity());
    v
}

fn ant() -> Vec<Param> {
    let mut v = vec![mass("torso", "torso", "torso_geom")];
    let ankles = ["left_ankle_geom", "right_ankle_geom", "third_ankle_geom", "fourth_ankle_geom"];
    for (i, geom) in ankles.iter().enumerate() {
        v.push(length(
            &format!("ankle_{}", i + 1),
            geom,
            Segment::FromTo,
            &[],
            &[],
            "the ankle joint",
        ));
    }
    joints(
        &mut v,
        &["hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3", "hip_4", "ankle_4"],
    );
    v.push(friction());
    v.push(gravity());
    v
}

fn swimmer() -> Vec<Param> {
    // The links' geoms have no names; their masses are reachable as `geom:...` only by name,
    // so Swimmer lists its motors (and `option.viscosity`, the fluid, is a generic change).
    let mut v = Vec::new();
    joints(&mut v, &["motor1_rot", "motor2_rot"]);
    v
}

fn reacher() -> Vec<Param> {
    let mut v = vec![
        mass("link0", "body0", "link0"),
        length("link0", "link0", Segment::FromTo, &["body1"], &[], "the shoulder end"),
        mass("link1", "body1", "link1"),
        length("link1", "link1", Segment::FromTo, &["fingertip"], &[], "the elbow end"),
    ];
    joints(&mut v, &["joint0", "joint1"]);
    v
}

/// The parameters of env `id`, or `None` for an unknown env.
pub fn params_for(id: &str) -> Option<Vec<Param>> {
    match id {
        "InvertedPendulum-v5" => Some(pendulum(false)),
        "InvertedDoublePendulum-v5" => Some(pendulum(true)),
        "Hopper-v5" => Some(walker(false)),
        "Walker2d-v5" => Some(walker(true)),
        "HalfCheetah-v5" => Some(half_cheetah()),
        "Ant-v5" => Some(ant()),
        "Swimmer-v5" => Some(swimmer()),
        "Reacher-v5" => Some(reacher()),
        _ => None,
    }
}
