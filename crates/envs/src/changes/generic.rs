//! The generic form: any listed attribute of a spec element, written exactly and alone.

/// The kinds of spec element a generic change can reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// `<body>`
    Body,
    /// `<geom>`
    Geom,
    /// `<joint>`
    Joint,
    /// An actuator (`<motor>`, ...); unnamed ones are named by their joint.
    Actuator,
    /// `<site>`
    Site,
}

impl ElementKind {
    /// All kinds, in the order they are listed.
    pub const ALL: [ElementKind; 5] = [
        ElementKind::Body,
        ElementKind::Geom,
        ElementKind::Joint,
        ElementKind::Actuator,
        ElementKind::Site,
    ];

    /// The kind as written before the colon.
    pub fn as_str(self) -> &'static str {
        match self {
            ElementKind::Body => "body",
            ElementKind::Geom => "geom",
            ElementKind::Joint => "joint",
            ElementKind::Actuator => "actuator",
            ElementKind::Site => "site",
        }
    }

    /// Parses the written form.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }

    /// The valid kinds, for error messages.
    pub fn names() -> String {
        let mut v: Vec<_> = Self::ALL.iter().map(|k| k.as_str()).collect();
        v.push("option");
        v.join(", ")
    }
}

/// What values an attribute accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// Any finite value.
    Any,
    /// Strictly positive (sizes, masses, timestep).
    Positive,
    /// Zero or more (damping, armature).
    NonNegative,
}

/// One attribute that the generic form can write.
#[derive(Debug, Clone, Copy)]
pub struct Attribute {
    /// Element kind, or `None` for `option`.
    pub kind: Option<ElementKind>,
    /// Attribute name as in MJCF.
    pub name: &'static str,
    /// Array length; 1 means a scalar (written without index, or with `[0]`).
    pub len: usize,
    /// Accepted values.
    pub bound: Bound,
    /// One-line doc.
    pub doc: &'static str,
}

const fn attr(
    kind: Option<ElementKind>,
    name: &'static str,
    len: usize,
    bound: Bound,
    doc: &'static str,
) -> Attribute {
    Attribute { kind, name, len, bound, doc }
}

use Bound::*;
use ElementKind::*;

/// Every attribute the generic form supports.
pub const ATTRIBUTES: &[Attribute] = &[
    attr(Some(Body), "pos", 3, Any, "position in the parent frame"),
    attr(Some(Body), "quat", 4, Any, "orientation (normalised by the compiler)"),
    attr(Some(Body), "gravcomp", 1, NonNegative, "gravity compensation"),
    attr(Some(Geom), "size", 3, Positive, "type-specific size (capsule: radius, half-length)"),
    attr(Some(Geom), "pos", 3, Any, "position in the body frame"),
    attr(Some(Geom), "quat", 4, Any, "orientation"),
    attr(Some(Geom), "fromto", 6, Any, "segment end points (capsules given by fromto)"),
    attr(Some(Geom), "friction", 3, NonNegative, "slide, spin, roll friction"),
    attr(Some(Geom), "density", 1, Positive, "density (mass and inertia follow)"),
    attr(Some(Geom), "mass", 1, Positive, "explicit mass (overrides density)"),
    attr(Some(Geom), "margin", 1, NonNegative, "contact margin"),
    attr(Some(Geom), "solref", 2, Any, "contact solver reference"),
    attr(Some(Geom), "solimp", 5, Any, "contact solver impedance"),
    attr(Some(Joint), "damping", 1, NonNegative, "damping"),
    attr(Some(Joint), "stiffness", 1, NonNegative, "spring stiffness"),
    attr(Some(Joint), "armature", 1, NonNegative, "armature inertia"),
    attr(Some(Joint), "frictionloss", 1, NonNegative, "dry friction"),
    attr(Some(Joint), "range", 2, Any, "limits (degrees where the model says angle=\"degree\")"),
    attr(Some(Joint), "pos", 3, Any, "anchor position"),
    attr(Some(Joint), "axis", 3, Any, "axis"),
    attr(Some(Joint), "springref", 1, Any, "spring reference"),
    attr(Some(Actuator), "gear", 6, Any, "transmission gear"),
    attr(Some(Actuator), "ctrlrange", 2, Any, "control range"),
    attr(Some(Actuator), "forcerange", 2, Any, "force range"),
    attr(Some(Site), "pos", 3, Any, "position in the body frame"),
    attr(Some(Site), "size", 3, Positive, "size"),
    attr(None, "timestep", 1, Positive, "simulation time step"),
    attr(None, "gravity", 3, Any, "gravity vector"),
    attr(None, "wind", 3, Any, "wind velocity"),
    attr(None, "density", 1, NonNegative, "medium density"),
    attr(None, "viscosity", 1, NonNegative, "medium viscosity"),
    attr(None, "impratio", 1, Positive, "friction-to-normal impedance ratio"),
];

/// The attribute of `kind` (`None`: option) called `name`.
pub fn find(kind: Option<ElementKind>, name: &str) -> Option<&'static Attribute> {
    ATTRIBUTES.iter().find(|a| a.kind == kind && a.name == name)
}

/// Attribute names of `kind`, for error messages.
pub fn names_of(kind: Option<ElementKind>) -> String {
    ATTRIBUTES
        .iter()
        .filter(|a| a.kind == kind)
        .map(|a| if a.len > 1 { format!("{}[0..{}]", a.name, a.len) } else { a.name.to_string() })
        .collect::<Vec<_>>()
        .join(", ")
}
