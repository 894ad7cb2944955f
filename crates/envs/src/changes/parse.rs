//! Parsing of change strings: `TARGET OP VALUE`, with `OP` one of `=`, `*=`, `+=`.

use std::str::FromStr;

use super::{Change, ElementKind, Op, Target};

/// Why a change string does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad change `{text}`: {reason}")]
pub struct ParseChangeError {
    /// The text as given.
    pub text: String,
    /// What is wrong, with the valid choices.
    pub reason: String,
}

const FORMS: &str = "write PARAM OP VALUE (e.g. `pole.mass*=3`), KIND:NAME.ATTR[I] OP VALUE \
(e.g. `geom:foot_geom.size[1]*=0.5`) or option.ATTR[I] OP VALUE (e.g. `option.gravity[2]=-4.9`), \
with OP one of `=`, `*=`, `+=`";

fn err(text: &str, reason: impl Into<String>) -> ParseChangeError {
    ParseChangeError { text: text.to_string(), reason: reason.into() }
}

/// Splits `name[3]` into `("name", Some(3))`.
fn split_index<'a>(text: &str, s: &'a str) -> Result<(&'a str, Option<usize>), ParseChangeError> {
    let Some(open) = s.find('[') else {
        return Ok((s, None));
    };
    let inner = s[open + 1..]
        .strip_suffix(']')
        .ok_or_else(|| err(text, format!("`{s}`: an index is written `[N]` at the end")))?;
    let index = inner
        .parse::<usize>()
        .map_err(|_| err(text, format!("`{s}`: index `{inner}` is not a non-negative integer")))?;
    Ok((&s[..open], Some(index)))
}

fn is_ident(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn parse_target(text: &str, lhs: &str) -> Result<Target, ParseChangeError> {
    if let Some((kind, rest)) = lhs.split_once(':') {
        let kind = ElementKind::parse(kind).ok_or_else(|| {
            err(
                text,
                format!("unknown element kind `{kind}`; valid kinds: {}", ElementKind::names()),
            )
        })?;
        let (name, attr) = rest.rsplit_once('.').ok_or_else(|| {
            err(text, format!("`{rest}`: expected NAME.ATTR after `{}:`", kind.as_str()))
        })?;
        let (attr, index) = split_index(text, attr)?;
        if name.is_empty() || !is_ident(attr) {
            return Err(err(
                text,
                format!("`{rest}`: expected NAME.ATTR after `{}:`", kind.as_str()),
            ));
        }
        return Ok(Target::Element { kind, name: name.to_string(), attr: attr.to_string(), index });
    }
    if let Some(rest) = lhs.strip_prefix("option.") {
        let (attr, index) = split_index(text, rest)?;
        if !is_ident(attr) {
            return Err(err(text, format!("`{rest}` is not an option attribute")));
        }
        return Ok(Target::Option { attr: attr.to_string(), index });
    }
    if lhs.split('.').all(is_ident) {
        return Ok(Target::Param(lhs.to_string()));
    }
    Err(err(text, format!("`{lhs}` is not a parameter name; {FORMS}")))
}

impl FromStr for Change {
    type Err = ParseChangeError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        let eq = compact.find('=').ok_or_else(|| err(text, format!("no operator; {FORMS}")))?;
        let (lhs, op) = match compact[..eq].chars().last() {
            Some('*') => (&compact[..eq - 1], Op::Mul),
            Some('+') => (&compact[..eq - 1], Op::Add),
            Some(c) if c.is_ascii_punctuation() && c != ']' && c != '_' => {
                return Err(err(text, format!("unknown operator `{c}=`; valid: `=`, `*=`, `+=`")))
            }
            _ => (&compact[..eq], Op::Set),
        };
        let rhs = &compact[eq + 1..];
        if lhs.is_empty() {
            return Err(err(text, format!("nothing before the operator; {FORMS}")));
        }
        if rhs.starts_with('=') {
            return Err(err(text, "unknown operator `==`; valid: `=`, `*=`, `+=`"));
        }
        let value: f64 =
            rhs.parse().map_err(|_| err(text, format!("value `{rhs}` is not a number")))?;
        if !value.is_finite() {
            return Err(err(text, format!("value `{rhs}` is not finite")));
        }
        Ok(Change { target: parse_target(text, lhs)?, op, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_forms_round_trip() {
        for (given, canonical) in [
            ("pole.mass *= 3", "pole.mass*=3"),
            ("foot.length*=0.750", "foot.length*=0.75"),
            ("gravity = -4.9", "gravity=-4.9"),
            ("geom:foot_geom.size[1]*=0.5", "geom:foot_geom.size[1]*=0.5"),
            ("body:torso.pos[2]+=0.1", "body:torso.pos[2]+=0.1"),
            ("option.timestep*=5e-1", "option.timestep*=0.5"),
            ("geom:floor.size[0]=1e300", "geom:floor.size[0]=1e300"),
            ("option.timestep=0.0000001", "option.timestep=1e-7"),
            ("gravity=-0", "gravity=-0"),
            ("actuator:thigh_joint.gear[0]*=2", "actuator:thigh_joint.gear[0]*=2"),
        ] {
            let c: Change = given.parse().unwrap();
            assert_eq!(c.to_string(), canonical);
            assert_eq!(c, canonical.parse().unwrap());
        }
    }

    #[test]
    fn bad_strings_name_the_problem() {
        for (text, needle) in [
            ("pole.mass-=3", "unknown operator `-=`"),
            ("pole.mass/=3", "unknown operator `/=`"),
            ("pole.mass==3", "`==`"),
            ("pole.mass 3", "no operator"),
            ("pole.mass*=abc", "not a number"),
            ("pole.mass*=nan", "not finite"),
            ("pole.mass*=inf", "not finite"),
            ("*=3", "nothing before"),
            ("thing:x.y=1", "unknown element kind `thing`"),
            ("geom:foot_geom.size[x]=1", "not a non-negative integer"),
            ("geom:foot_geom.size[1=1", "index is written"),
            ("geom:size=1", "expected NAME.ATTR"),
        ] {
            let e = text.parse::<Change>().unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}
