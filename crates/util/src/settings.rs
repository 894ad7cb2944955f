//! Settings declared once: the [`settings!`](crate::settings) macro writes a config struct, its
//! defaults, its field docs and the check of unknown keys from one declaration, for the
//! agents' hyperparameters, the training loop, the report, the envs' constructor arguments and
//! the dynamics models alike.

use serde::Serialize;

/// What [`settings!`](crate::settings) implements for a config.
pub trait Settings: Default + Serialize {
    /// Name and one-line doc of every field, in order (a flattened shared config's first).
    fn fields() -> Vec<(&'static str, &'static str)>;

    /// The default of every field as Rust writes it (`Debug`), in [`Settings::fields`] order.
    fn debug_defaults() -> Vec<String>;

    /// The default of every field as a spec writes it, in [`Settings::fields`] order: JSON
    /// (`5000`, `"per_step"`, `[400,300]`), `none` for an unset option, and Rust's form where
    /// JSON has none (an infinite bound: `(0.7, inf)`).
    fn default_values() -> Vec<String> {
        let json = serde_json::to_value(Self::default()).expect("settings serialise");
        Self::fields()
            .iter()
            .zip(Self::debug_defaults())
            .map(|((name, _), debug)| match json.get(name) {
                Some(serde_json::Value::Null) | None if debug == "None" => "none".to_string(),
                Some(v) if !v.to_string().contains("null") => v.to_string(),
                _ => debug,
            })
            .collect()
    }

    /// The field names, comma-separated, for error messages.
    fn field_list() -> String {
        Self::fields().iter().map(|f| f.0).collect::<Vec<_>>().join(", ")
    }

    /// The keys of `given` that are no field, as one message naming them and the valid fields
    /// (`unknown field(s) `x`; valid: a, b`); `what` names the keys (`field`, `argument`).
    fn check_keys<'a>(given: impl IntoIterator<Item = &'a str>, what: &str) -> Result<(), String> {
        let fields = Self::fields();
        let unknown: Vec<String> = given
            .into_iter()
            .filter(|k| !fields.iter().any(|f| f.0 == *k))
            .map(|k| format!("`{k}`"))
            .collect();
        if unknown.is_empty() {
            Ok(())
        } else {
            Err(format!("unknown {what}(s) {}; valid: {}", unknown.join(", "), Self::field_list()))
        }
    }

    /// A Markdown table of the fields: name, default and doc.
    fn doc_table() -> String {
        let mut t = String::from("| field | default | meaning |\n|---|---|---|\n");
        for ((name, doc), default) in Self::fields().into_iter().zip(Self::default_values()) {
            t.push_str(&format!("| `{name}` | `{default}` | {doc} |\n"));
        }
        t
    }
}

/// Declares a config struct: each field with a doc and a default, and optionally its own serde
/// attributes. A field's first doc line is its doc in `fields()` (more lines go to rustdoc only). Generates the struct (serde with `default`, `Clone`, `Debug`,
/// `PartialEq`), its `Default`, and [`Settings`] (`fields()` also as an inherent function). An
/// optional first `#[flatten]` field embeds a shared config whose fields appear at the top
/// level in TOML and JSON, and first in `fields()`. Attributes before `struct` go on the struct
/// (`#[serde(deny_unknown_fields)]`, which serde allows only without a flattened field).
///
/// ```
/// tb_util::settings! {
///     /// Settings of a loop.
///     #[serde(deny_unknown_fields)]
///     pub struct Loop {
///         /// Steps between evaluations.
///         pub eval_every: u64 = 5000,
///         /// A project to log to.
///         #[serde(skip_serializing_if = "Option::is_none")]
///         pub project: Option<String> = None,
///     }
/// }
/// use tb_util::settings::Settings;
/// assert_eq!(Loop::default().eval_every, 5000);
/// assert_eq!(Loop::fields()[0], ("eval_every", "Steps between evaluations."));
/// let e = Loop::check_keys(["eval_every", "evl"], "field").unwrap_err();
/// assert_eq!(e, "unknown field(s) `evl`; valid: eval_every, project");
/// assert!(Loop::doc_table().contains("| `eval_every` | `5000` | Steps between evaluations. |"));
/// assert_eq!(Loop::default_values(), ["5000", "none"]);
/// ```
#[macro_export]
macro_rules! settings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( #[flatten] pub $shared:ident : $shared_ty:ty = $shared_default:expr, )?
            $(
                #[doc = $doc:literal]
                $( #[$field_meta:meta] )*
                pub $field:ident : $ty:ty = $default:expr,
            )*
        }
    ) => {
        #[derive(Clone, Debug, PartialEq, $crate::__serde::Serialize, $crate::__serde::Deserialize)]
        #[serde(default)]
        $(#[$meta])*
        pub struct $name {
            $(
                #[doc = concat!("The settings of `", stringify!($shared_ty), "`, at this level in TOML and JSON (flattened).")]
                #[serde(flatten)]
                pub $shared: $shared_ty,
            )?
            $( #[doc = $doc] $( #[$field_meta] )* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    $( $shared: $shared_default, )?
                    $( $field: $default, )*
                }
            }
        }

        impl $name {
            /// Name and one-line doc of every field, in order.
            pub fn fields() -> Vec<(&'static str, &'static str)> {
                <Self as $crate::settings::Settings>::fields()
            }
        }

        impl $crate::settings::Settings for $name {
            fn fields() -> Vec<(&'static str, &'static str)> {
                let shared: Vec<Vec<(&'static str, &'static str)>> =
                    vec![$( <$shared_ty as $crate::settings::Settings>::fields(), )?];
                let own = [$( (stringify!($field), $doc.trim_ascii()), )*];
                shared.into_iter().flatten().chain(own).collect()
            }
            fn debug_defaults() -> Vec<String> {
                let _d = <Self as Default>::default();
                let shared: Vec<Vec<String>> =
                    vec![$( <$shared_ty as $crate::settings::Settings>::debug_defaults(), )?];
                let own = [$( format!("{:?}", _d.$field), )*];
                shared.into_iter().flatten().chain(own).collect()
            }
        }
    };
}
