//! Serde for floats that may be NaN or infinite (a diverging run's losses and Q values): JSON
//! has no such numbers, and serde_json would write them as `null`, losing what happened. These
//! write them as the strings `"NaN"`, `"inf"` and `"-inf"` (what CSV writes too) and read them
//! back, so a checkpoint or a row keeps them exactly.

use serde::{Deserialize, Deserializer, Serializer};

fn to_text(v: f64) -> &'static str {
    if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Num {
    F(f64),
    S(String),
}

fn from_num<E: serde::de::Error>(n: Num) -> Result<f64, E> {
    match n {
        Num::F(v) => Ok(v),
        Num::S(s) => match s.trim() {
            "NaN" | "nan" => Ok(f64::NAN),
            "inf" | "+inf" | "Infinity" => Ok(f64::INFINITY),
            "-inf" | "-Infinity" => Ok(f64::NEG_INFINITY),
            other => other.parse().map_err(|_| E::custom(format!("not a number: `{other}`"))),
        },
    }
}

/// For `f64` fields.
pub mod float {
    use super::*;

    /// Finite as a number, otherwise as `"NaN"`, `"inf"` or `"-inf"`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_str(to_text(*v))
        }
    }

    /// A number, or one of the strings above.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        from_num(Num::deserialize(d)?)
    }
}

/// For `Option<f64>` fields (`None`: null in JSON, an empty CSV cell).
pub mod option {
    use super::*;

    /// `None` as null, finite as a number, otherwise as `"NaN"`, `"inf"` or `"-inf"`.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            None => s.serialize_none(),
            Some(v) if v.is_finite() => s.serialize_some(v),
            Some(v) => s.serialize_some(to_text(*v)),
        }
    }

    /// null or empty, a number, or one of the strings above.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<Num>::deserialize(d)?.map(from_num).transpose()
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug)]
    struct Row {
        #[serde(with = "super::float")]
        a: f64,
        #[serde(with = "super::option", default)]
        b: Option<f64>,
    }

    #[test]
    fn non_finite_values_survive_json() {
        for (a, b) in
            [(f64::NAN, Some(f64::INFINITY)), (1.5, None), (f64::NEG_INFINITY, Some(-2.0))]
        {
            let text = serde_json::to_string(&Row { a, b }).unwrap();
            let back: Row = serde_json::from_str(&text).unwrap();
            assert!(back.a.to_bits() == a.to_bits() || (a.is_nan() && back.a.is_nan()), "{text}");
            assert_eq!(back.b, b, "{text}");
        }
        assert_eq!(
            serde_json::to_string(&Row { a: f64::NAN, b: None }).unwrap(),
            r#"{"a":"NaN","b":null}"#
        );
    }
}
