//! Validation of changes against an env (no MuJoCo call), and their application to an
//! `MjSpec` before compiling.

use mujoco_rs::prelude::{MjSpec, SpecElement};
use mujoco_rs::wrappers::mj_editing::MjsActuator;

use super::generic::{self, Bound};
use super::names::ElementNames;
use super::params::{Param, ParamKind, Segment};
use super::{Change, ElementKind, Op, Target};
use crate::EnvError;

fn valid_params(params: &[Param]) -> String {
    params.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
}

/// Static problems of one change: names, indices, and signs that are wrong whatever the model.
fn check(change: &Change, params: &[Param], names: &ElementNames) -> Option<String> {
    let c = change;
    let sign_problem = |bound: Bound, what: &str| -> Option<String> {
        let bad = match (bound, c.op) {
            (Bound::Positive, Op::Set) | (Bound::Positive, Op::Mul) => c.value <= 0.0,
            (Bound::NonNegative, Op::Set) => c.value < 0.0,
            (Bound::NonNegative, Op::Mul) => c.value < 0.0,
            _ => false,
        };
        let need = if bound == Bound::Positive { "positive" } else { "zero or more" };
        bad.then(|| {
            format!("`{c}`: {what} must stay {need}; {} {} is not allowed", c.op.symbol(), c.value)
        })
    };
    match &c.target {
        Target::Param(name) => match params.iter().find(|p| &p.name == name) {
            None => Some(format!("`{c}`: unknown parameter `{name}`")),
            Some(p) if p.positive() => sign_problem(Bound::Positive, name),
            Some(p) if p.non_negative() => sign_problem(Bound::NonNegative, name),
            Some(_) => None,
        },
        Target::Element { kind, name, attr, index } => {
            if !names.contains(*kind, name) {
                let list = names.of(*kind).join(", ");
                return Some(format!("`{c}`: no {} named `{name}`; valid: {list}", kind.as_str()));
            }
            check_attr(c, Some(*kind), attr, *index).or_else(|| {
                let a = generic::find(Some(*kind), attr)?;
                sign_problem(a.bound, &format!("{}:{name}.{attr}", kind.as_str()))
            })
        }
        Target::Option { attr, index } => check_attr(c, None, attr, *index).or_else(|| {
            let a = generic::find(None, attr)?;
            sign_problem(a.bound, &format!("option.{attr}"))
        }),
    }
}

fn check_attr(
    c: &Change,
    kind: Option<ElementKind>,
    attr: &str,
    index: Option<usize>,
) -> Option<String> {
    let what = kind.map_or("option", ElementKind::as_str);
    let Some(a) = generic::find(kind, attr) else {
        return Some(format!(
            "`{c}`: unknown {what} attribute `{attr}`; valid: {}",
            generic::names_of(kind)
        ));
    };
    match index {
        None if a.len > 1 => Some(format!(
            "`{c}`: `{attr}` has {} values; write `{attr}[I]` with I in 0..{}",
            a.len, a.len
        )),
        Some(i) if i >= a.len => Some(format!(
            "`{c}`: index {i} out of range; `{attr}` has {} value(s), valid indices 0..{}",
            a.len, a.len
        )),
        _ => None,
    }
}

/// Checks `changes` for env `id` (named parameters `params`) whose model is the MJCF text
/// `xml`, without calling MuJoCo. Every problem is reported, each naming its change.
pub fn validate_changes(
    id: &str,
    params: &[Param],
    xml: &str,
    changes: &[Change],
) -> Result<(), EnvError> {
    let names = ElementNames::from_xml(xml).map_err(|message| EnvError::Mujoco {
        action: "parse",
        what: format!("the model of {id}"),
        message,
    })?;
    let problems: Vec<String> = changes.iter().filter_map(|c| check(c, params, &names)).collect();
    if problems.is_empty() {
        Ok(())
    } else {
        Err(EnvError::InvalidChanges { env: id.to_string(), problems, valid: valid_params(params) })
    }
}

/// A change the model's current values refuse; [`apply_changes`] fills in the valid names.
fn invalid(id: &str, change: &Change, msg: String) -> EnvError {
    EnvError::InvalidChanges {
        env: id.to_string(),
        problems: vec![format!("`{change}`: {msg}")],
        valid: String::new(),
    }
}

/// Applies `changes` in order to `spec` (the model of env `id`, named parameters `params`).
/// Call [`validate_changes`] first; this re-checks what depends on the model's current values
/// (a `+=` that would make a mass negative) before writing anything MuJoCo could refuse.
pub fn apply_changes(
    spec: &mut MjSpec,
    id: &str,
    params: &[Param],
    changes: &[Change],
) -> Result<(), EnvError> {
    apply_each(spec, id, params, changes).map_err(|e| match e {
        EnvError::InvalidChanges { env, problems, .. } => {
            EnvError::InvalidChanges { env, problems, valid: valid_params(params) }
        }
        e => e,
    })
}

fn apply_each(
    spec: &mut MjSpec,
    id: &str,
    params: &[Param],
    changes: &[Change],
) -> Result<(), EnvError> {
    for change in changes {
        match &change.target {
            Target::Param(name) => {
                let param = params.iter().find(|p| &p.name == name).expect("validated");
                apply_param(spec, id, param, change)?;
            }
            Target::Element { kind, name, attr, index } => {
                edit(spec, *kind, name, attr, |v| {
                    write_slot(v, index.unwrap_or(0), id, change, Some(*kind), attr)
                })
                .expect("validated")?;
            }
            Target::Option { attr, index } => {
                edit_option(spec, attr, |v| {
                    write_slot(v, index.unwrap_or(0), id, change, None, attr)
                })
                .expect("validated")?;
            }
        }
    }
    Ok(())
}

fn write_slot(
    slot: &mut [f64],
    i: usize,
    id: &str,
    c: &Change,
    kind: Option<ElementKind>,
    attr: &str,
) -> Result<(), EnvError> {
    let current = slot[i];
    if current.is_nan() {
        return Err(invalid(
            id,
            c,
            format!("`{attr}` is not set in this model (it is described another way)"),
        ));
    }
    let new = c.op.apply(current, c.value);
    let bound = generic::find(kind, attr).expect("validated").bound;
    let ok = new.is_finite()
        && match bound {
            Bound::Any => true,
            Bound::Positive => new > 0.0,
            Bound::NonNegative => new >= 0.0,
        };
    if !ok {
        return Err(invalid(id, c, format!("would make `{attr}` {new} (from {current})")));
    }
    slot[i] = new;
    Ok(())
}

/// Runs `f` on the f64 values of a generic attribute (scalars as a one-element slice) and
/// writes them back; `None` if the element or attribute does not exist.
fn edit<R>(
    spec: &mut MjSpec,
    kind: ElementKind,
    name: &str,
    attr: &str,
    f: impl FnOnce(&mut [f64]) -> R,
) -> Option<R> {
    macro_rules! scalar {
        ($el:expr, $get:ident, $set:ident) => {{
            let mut v = [$el.$get()];
            let r = f(&mut v);
            $el.$set(v[0]);
            r
        }};
    }
    Some(match kind {
        ElementKind::Body => {
            let b = spec.body_mut(name)?;
            match attr {
                "pos" => f(b.pos_mut()),
                "quat" => f(b.quat_mut()),
                "gravcomp" => scalar!(b, gravcomp, set_gravcomp),
                _ => return None,
            }
        }
        ElementKind::Geom => {
            let g = spec.geom_mut(name)?;
            match attr {
                "size" => f(g.size_mut()),
                "pos" => f(g.pos_mut()),
                "quat" => f(g.quat_mut()),
                "fromto" => f(g.fromto_mut()),
                "friction" => f(g.friction_mut()),
                "density" => scalar!(g, density, set_density),
                "mass" => scalar!(g, mass, set_mass),
                "margin" => scalar!(g, margin, set_margin),
                "solref" => f(g.solref_mut()),
                "solimp" => f(g.solimp_mut()),
                _ => return None,
            }
        }
        ElementKind::Joint => {
            let j = spec.joint_mut(name)?;
            match attr {
                "damping" => f(&mut j.damping_mut()[..1]),
                "stiffness" => f(&mut j.stiffness_mut()[..1]),
                "armature" => scalar!(j, armature, set_armature),
                "frictionloss" => scalar!(j, frictionloss, set_frictionloss),
                "range" => f(j.range_mut()),
                "pos" => f(j.pos_mut()),
                "axis" => f(j.axis_mut()),
                "springref" => scalar!(j, springref, set_springref),
                _ => return None,
            }
        }
        ElementKind::Actuator => {
            let a = actuator_mut(spec, name)?;
            match attr {
                "gear" => f(a.gear_mut()),
                "ctrlrange" => f(a.ctrlrange_mut()),
                "forcerange" => f(a.forcerange_mut()),
                _ => return None,
            }
        }
        ElementKind::Site => {
            let s = spec.site_mut(name)?;
            match attr {
                "pos" => f(s.pos_mut()),
                "size" => f(s.size_mut()),
                _ => return None,
            }
        }
    })
}

fn edit_option<R>(spec: &mut MjSpec, attr: &str, f: impl FnOnce(&mut [f64]) -> R) -> Option<R> {
    use std::slice::from_mut;
    let o = spec.option_mut();
    Some(f(match attr {
        "timestep" => from_mut(&mut o.timestep),
        "gravity" => &mut o.gravity[..],
        "wind" => &mut o.wind[..],
        "density" => from_mut(&mut o.density),
        "viscosity" => from_mut(&mut o.viscosity),
        "impratio" => from_mut(&mut o.impratio),
        _ => return None,
    }))
}

/// The actuator called `name`, or else the (unnamed) one whose target is joint `name`.
fn actuator_mut<'a>(spec: &'a mut MjSpec, name: &str) -> Option<&'a mut MjsActuator> {
    if spec.actuator(name).is_some() {
        return spec.actuator_mut(name);
    }
    spec.actuator_iter_mut().find(|a| a.name().is_empty() && a.target() == name)
}

/// Turns an op on a positive quantity into a factor `new / current`.
fn factor(id: &str, c: &Change, current: f64) -> Result<f64, EnvError> {
    let new = c.op.apply(current, c.value);
    if !(new > 0.0 && new.is_finite()) {
        return Err(invalid(
            id,
            c,
            format!("would make it {new} (from {current}); it must stay positive"),
        ));
    }
    Ok(match c.op {
        Op::Mul => c.value,
        _ => new / current,
    })
}

fn compiled_value(spec: &mut MjSpec, id: &str, param: &Param) -> Result<f64, EnvError> {
    let model = spec.compile().map_err(|e| EnvError::Mujoco {
        action: "compile",
        what: format!("the model of {id}"),
        message: e.to_string(),
    })?;
    Ok(param.current(&model))
}

fn apply_param(spec: &mut MjSpec, id: &str, param: &Param, c: &Change) -> Result<(), EnvError> {
    match &param.kind {
        ParamKind::Mass { geoms, .. } => {
            let k = match c.op {
                Op::Mul => factor(id, c, 1.0)?,
                _ => factor(id, c, compiled_value(spec, id, param)?)?,
            };
            for g in geoms {
                let g = spec.geom_mut(g).expect("geom of param");
                g.set_density(g.density() * k);
                if g.mass().is_finite() && g.mass() > 0.0 {
                    g.set_mass(g.mass() * k);
                }
            }
        }
        ParamKind::Length { geom, segment, bodies, sites } => {
            scale_length(spec, id, c, geom, segment, bodies, sites)?
        }
        ParamKind::Damping { joint } => {
            edit(spec, ElementKind::Joint, joint, "damping", |v| {
                write_slot(v, 0, id, c, Some(ElementKind::Joint), "damping")
            })
            .expect("joint of param")?;
        }
        ParamKind::Gear { joint } => {
            edit(spec, ElementKind::Actuator, joint, "gear", |v| {
                write_slot(v, 0, id, c, Some(ElementKind::Actuator), "gear")
            })
            .expect("actuator of param")?;
        }
        ParamKind::Gravity => {
            edit_option(spec, "gravity", |v| write_slot(v, 2, id, c, None, "gravity"))
                .expect("gravity")?;
        }
        ParamKind::External => {
            return Err(invalid(
                id,
                c,
                "a Gymnasium env's parameter: its adapter applies it".into(),
            ))
        }
        ParamKind::Friction => {
            let mut values: Vec<f64> = Vec::new();
            for g in spec.geom_iter() {
                values.push(c.op.apply(g.friction()[0], c.value));
            }
            if let Some(bad) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(invalid(
                    id,
                    c,
                    format!("would make a geom's friction {bad}; it must stay zero or more"),
                ));
            }
            for (g, v) in spec.geom_iter_mut().zip(values) {
                g.friction_mut()[0] = v;
            }
        }
    }
    Ok(())
}

fn scale_length(
    spec: &mut MjSpec,
    id: &str,
    c: &Change,
    geom: &str,
    segment: &Segment,
    bodies: &[String],
    sites: &[String],
) -> Result<(), EnvError> {
    let g = spec.geom_mut(geom).expect("geom of param");
    // Displacement of the moving end, applied to what hangs there.
    let shift: [f64; 3];
    match *segment {
        Segment::FromTo => {
            let ft = g.fromto_mut();
            let v = [ft[3] - ft[0], ft[4] - ft[1], ft[5] - ft[2]];
            let current = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let k = factor(id, c, current)?;
            let mut s = [0.0; 3];
            for i in 0..3 {
                let old = ft[3 + i];
                ft[3 + i] = ft[i] + v[i] * k;
                s[i] = ft[3 + i] - old;
            }
            shift = s;
        }
        Segment::FixedEnd { axis, sign } => {
            let h = g.size()[1];
            let k = factor(id, c, 2.0 * h)?;
            let fixed = g.pos()[axis] - sign * h;
            g.pos_mut()[axis] = fixed + sign * h * k;
            g.size_mut()[1] = h * k;
            let mut s = [0.0; 3];
            s[axis] = 2.0 * sign * h * (k - 1.0);
            shift = s;
        }
        Segment::Centred { axis, sign } => {
            let h = g.size()[1];
            let k = factor(id, c, 2.0 * h)?;
            g.size_mut()[1] = h * k;
            let mut s = [0.0; 3];
            s[axis] = sign * h * (k - 1.0);
            shift = s;
        }
    }
    for b in bodies {
        let pos = spec.body_mut(b).expect("child body of param").pos_mut();
        for i in 0..3 {
            pos[i] += shift[i];
        }
    }
    for s in sites {
        let pos = spec.site_mut(s).expect("site of param").pos_mut();
        for i in 0..3 {
            pos[i] += shift[i];
        }
    }
    Ok(())
}
