//! The spec presets of experiments/ (the paper's figures, their 10-seed versions, the PyBullet
//! ones, the detection and suite specs), compiled in: `transfer-bench run paper/fig4a` and
//! Python's `tb.load_plan("paper/fig4a")` find them without the repository. A path that exists
//! is always read as a file first.

use std::path::Path;

use crate::spec::Spec;
use crate::BenchError;

macro_rules! preset {
    ($name:literal) => {
        ($name, include_str!(concat!("../../../experiments/", $name, ".toml")))
    };
}

/// Every preset: its name (its path under experiments/ without `.toml`) and its text.
pub const PRESETS: &[(&str, &str)] = &[
    preset!("detect/dev/foot_length"),
    preset!("detect/dev/foot_length_full"),
    preset!("detect/dev/pole_mass"),
    preset!("detect/foot_length"),
    preset!("detect/pole_mass"),
    preset!("paper/fig2a-10seeds"),
    preset!("paper/fig2a"),
    preset!("paper/fig2b-10seeds"),
    preset!("paper/fig2b"),
    preset!("paper/fig3"),
    preset!("paper/fig4a-10seeds"),
    preset!("paper/fig4a-5seeds"),
    preset!("paper/fig4a"),
    preset!("paper/fig4b-10seeds"),
    preset!("paper/fig4b-5seeds"),
    preset!("paper/fig4b"),
    preset!("pybullet/fig2a"),
    preset!("pybullet/fig2b"),
    preset!("pybullet/fig3"),
    preset!("pybullet/fig4a"),
    preset!("pybullet/fig4b"),
    preset!("suite/dynamics"),
    preset!("suite/multitask"),
];

/// The preset names.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|(n, _)| *n).collect()
}

/// The text of preset `name` (`paper/fig4a`; `.toml` and a leading `experiments/` are allowed).
pub fn text(name: &str) -> Option<&'static str> {
    let n = name.strip_prefix("experiments/").unwrap_or(name);
    let n = n.strip_suffix(".toml").unwrap_or(n);
    PRESETS.iter().find(|(p, _)| *p == n).map(|(_, t)| *t)
}

/// The spec at `path` and its text: the file when it exists, else the preset it names; an
/// error naming the file, or the presets when it is neither.
pub fn read_spec(path: &Path) -> Result<(Spec, String), BenchError> {
    if path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| BenchError::io(path, e))?;
        return Ok((Spec::parse_named(&text, &path.display().to_string())?, text));
    }
    let name = path.to_string_lossy();
    match text(&name) {
        Some(t) => Ok((Spec::parse_named(t, &format!("preset {name}"))?, t.to_string())),
        None => Err(BenchError::invalid(format!(
            "{name}: no such spec file, nor a preset; presets: {}",
            names().join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spec_of_experiments_is_a_preset_with_its_text_and_parses() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        let mut found = Vec::new();
        let mut dirs = vec![root.clone()];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.extension().is_some_and(|x| x == "toml") {
                    let rel = p.strip_prefix(&root).unwrap().with_extension("");
                    found.push(rel.to_string_lossy().into_owned());
                }
            }
        }
        found.sort();
        let mut listed = names();
        listed.sort();
        assert_eq!(found, listed, "experiments/ and PRESETS differ: add the new spec to PRESETS");
        for (name, t) in PRESETS {
            let file = std::fs::read_to_string(root.join(format!("{name}.toml"))).unwrap();
            assert_eq!(*t, file);
            // PyBullet's envs are checked in their worker (crates/cli/tests/gym.rs).
            if !name.starts_with("pybullet/") {
                Spec::parse(t).unwrap_or_else(|p| panic!("{name}: {p:?}"));
            }
        }
        assert_eq!(text("experiments/paper/fig4a.toml"), text("paper/fig4a"));
    }

    #[test]
    fn a_name_that_is_neither_file_nor_preset_lists_the_presets() {
        let err = read_spec(Path::new("paper/fig9")).unwrap_err().to_string();
        assert!(
            err.contains(
                "paper/fig9: no such spec file, nor a preset; presets: detect/dev/foot_length"
            ),
            "{err}"
        );
    }
}
