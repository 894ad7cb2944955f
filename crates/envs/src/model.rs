//! Finding a model file and compiling it with dynamics changes applied to its spec.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::{MjModel, MjSpec};

use crate::changes::{apply_changes, validate_changes, Change};
use crate::EnvError;

/// The folder holding Gymnasium's model files: `$TRANSFER_BENCH_ASSETS` at run time, else the
/// `vendor/gymnasium/assets` folder that `scripts/setup.sh` fills (fixed at build time).
pub fn assets_dir() -> PathBuf {
    std::env::var_os("TRANSFER_BENCH_ASSETS")
        .map(PathBuf::from)
        .or_else(|| option_env!("TRANSFER_BENCH_ASSETS").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("vendor/gymnasium/assets"))
}

/// Reads the model file `path` and checks `changes` against it (no MuJoCo call).
pub fn read_and_validate(id: &str, path: &Path, changes: &[Change]) -> Result<String, EnvError> {
    let xml = std::fs::read_to_string(path).map_err(|_| EnvError::MissingAsset {
        path: path.display().to_string(),
    })?;
    validate_changes(id, &xml, changes)?;
    Ok(xml)
}

/// Parses `path`, applies `changes` in order to the spec and compiles it.
pub fn compile(id: &str, path: &Path, changes: &[Change]) -> Result<MjModel, EnvError> {
    read_and_validate(id, path, changes)?;
    let what = || format!("{} ({id})", path.display());
    let mut spec = MjSpec::from_xml(path).map_err(|e| EnvError::Mujoco {
        action: "parse",
        what: what(),
        message: e.to_string(),
    })?;
    apply_changes(&mut spec, id, changes)?;
    spec.compile().map_err(|e| {
        let list: Vec<String> = changes.iter().map(ToString::to_string).collect();
        let what = if list.is_empty() {
            what()
        } else {
            format!("{} with changes [{}]", what(), list.join(", "))
        };
        EnvError::Mujoco {
            action: "compile",
            what,
            message: e.to_string(),
        }
    })
}
