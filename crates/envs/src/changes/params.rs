//! Named, documented parameters: what `pole.mass` or `foot.length` means. Each env's list
//! sits in its own file ([`crate::Task::params`]), built from the constructors here.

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
    /// A parameter of a Gymnasium env, which its adapter applies (see [`crate::gym`]).
    External,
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
            ParamKind::Friction | ParamKind::External => "",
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
            ParamKind::External => f64::NAN,
        }
    }
}

impl Param {
    fn new(name: &str, doc: &str, kind: ParamKind) -> Self {
        Param { name: name.to_string(), doc: doc.to_string(), kind }
    }

    /// `NAME.mass`: the mass of `body`, whose geom `geom` has its density scaled.
    pub fn mass(name: &str, body: &str, geom: &str) -> Self {
        Self::new(
            &format!("{name}.mass"),
            &format!("mass of the {name} (density of `{geom}` scaled; inertia follows)"),
            ParamKind::Mass { body: body.into(), geoms: vec![geom.into()] },
        )
    }

    /// `NAME.length`: the length of capsule `geom`; `bodies` and `sites` sit at its moving end,
    /// and `fixed` says in words which end stays.
    pub fn length(
        name: &str,
        geom: &str,
        segment: Segment,
        bodies: &[&str],
        sites: &[&str],
        fixed: &str,
    ) -> Self {
        Self::new(
            &format!("{name}.length"),
            &format!("length of the {name} (`{geom}`): {fixed} stays, what hangs on the other end moves; mass follows the volume"),
            ParamKind::Length { geom: geom.into(), segment, bodies: strings(bodies), sites: strings(sites) },
        )
    }

    /// `NAME.damping`: the damping of `joint`.
    pub fn damping(name: &str, joint: &str) -> Self {
        Self::new(
            &format!("{name}.damping"),
            &format!("damping of joint `{joint}`"),
            ParamKind::Damping { joint: joint.into() },
        )
    }

    /// `NAME.gear`: the gear of the motor on `joint`.
    pub fn gear(name: &str, joint: &str) -> Self {
        Self::new(
            &format!("{name}.gear"),
            &format!("gear of the motor on `{joint}` (torque per unit action)"),
            ParamKind::Gear { joint: joint.into() },
        )
    }

    /// `JOINT.damping` and `JOINT.gear` of each joint, named after it.
    pub fn joints(names: &[&str]) -> Vec<Self> {
        names.iter().flat_map(|j| [Self::damping(j, j), Self::gear(j, j)]).collect()
    }

    /// `gravity`: its z component.
    pub fn gravity() -> Self {
        Self::new("gravity", "z component of gravity (x and y stay)", ParamKind::Gravity)
    }

    /// A Gymnasium env's parameter, as its adapter names and documents it.
    pub fn external(name: &str, doc: &str) -> Self {
        Self::new(name, doc, ParamKind::External)
    }

    /// `friction`: the sliding friction of every geom.
    pub fn friction() -> Self {
        Self::new(
            "friction",
            "sliding friction of every geom, floor included (contacts use the larger of the pair)",
            ParamKind::Friction,
        )
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}
