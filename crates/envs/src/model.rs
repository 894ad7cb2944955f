//! Finding a model file and compiling it with dynamics changes applied to its spec.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Once;

use log::{Level, Metadata, Record};
use mujoco_rs::prelude::{
    set_log_handler, MjLogMessage, MjModel, MjSpec, MjtLogLevel, MjtLogTopic,
};

use crate::changes::{apply_changes, validate_changes, Change, Param};
use crate::EnvError;

/// The folder holding Gymnasium's model files: `$TRANSFER_BENCH_ASSETS` at run time, else the
/// `vendor/gymnasium/assets` folder that `scripts/setup.sh` fills (fixed at build time).
pub fn assets_dir() -> PathBuf {
    std::env::var_os("TRANSFER_BENCH_ASSETS")
        .map(PathBuf::from)
        .or_else(|| option_env!("TRANSFER_BENCH_ASSETS").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("vendor/gymnasium/assets"))
}

/// Reads the model file `path` of env `id` (named parameters `params`) and checks `changes`
/// against it (no MuJoCo call).
pub fn read_and_validate(
    id: &str,
    path: &Path,
    params: &[Param],
    changes: &[Change],
) -> Result<String, EnvError> {
    let xml = std::fs::read_to_string(path)
        .map_err(|_| EnvError::MissingAsset { path: path.display().to_string() })?;
    validate_changes(id, params, &xml, changes)?;
    Ok(xml)
}

/// The spec of `path` with `changes` applied in order.
fn changed_spec(
    id: &str,
    path: &Path,
    params: &[Param],
    changes: &[Change],
) -> Result<MjSpec, EnvError> {
    route_mujoco_log();
    read_and_validate(id, path, params, changes)?;
    let mut spec = MjSpec::from_xml(path).map_err(|e| EnvError::Mujoco {
        action: "parse",
        what: format!("{} ({id})", path.display()),
        message: e.to_string(),
    })?;
    apply_changes(&mut spec, id, params, changes)?;
    Ok(spec)
}

/// The model of `path` with `changes` applied, as MuJoCo XML (to render it elsewhere, e.g.
/// with the `mujoco` Python package).
pub fn changed_xml(
    id: &str,
    path: &Path,
    params: &[Param],
    changes: &[Change],
) -> Result<String, EnvError> {
    let mut spec = changed_spec(id, path, params, changes)?;
    // Saving needs a compiled spec.
    compile_spec(id, path, changes, &mut spec)?;
    let save = |size| spec.save_xml_string(size);
    let xml = match save(1 << 16) {
        Err(mujoco_rs::error::MjEditError::XmlBufferTooSmall { required_size }) => {
            save(required_size + 1)
        }
        other => other,
    };
    xml.map_err(|e| EnvError::Mujoco {
        action: "save",
        what: format!("{} ({id})", path.display()),
        message: e.to_string(),
    })
}

/// Parses `path`, applies `changes` in order to the spec and compiles it.
pub fn compile(
    id: &str,
    path: &Path,
    params: &[Param],
    changes: &[Change],
) -> Result<MjModel, EnvError> {
    let mut spec = changed_spec(id, path, params, changes)?;
    compile_spec(id, path, changes, &mut spec)
}

fn compile_spec(
    id: &str,
    path: &Path,
    changes: &[Change],
    spec: &mut MjSpec,
) -> Result<MjModel, EnvError> {
    let what = || format!("{} ({id})", path.display());
    spec.compile().map_err(|e| {
        let list: Vec<String> = changes.iter().map(ToString::to_string).collect();
        let what = if list.is_empty() {
            what()
        } else {
            format!("{} with changes [{}]", what(), list.join(", "))
        };
        EnvError::Mujoco { action: "compile", what, message: e.to_string() }
    })
}

/// Installs this crate's MuJoCo log handler, once per process; [`compile`] and
/// [`Sim::new`](crate::sim::Sim::new) call it before touching MuJoCo.
///
/// MuJoCo's default handler appends every warning to `MUJOCO_LOG.TXT` in the working directory
/// (and prints it to stderr as `WARNING: ...`). This one sends each message to the
/// application's [`log`] logger when one is installed and takes the record (target `mujoco`),
/// else prints warnings and errors to stderr as `mujoco: ...`; info and debug messages no logger
/// takes are dropped. It never writes a file and never sets the global logger, so the
/// application may install its own before or after. On an error, mujoco-rs's hook exits the
/// process with code 1 once the handler has printed the message, as MuJoCo must not continue.
///
/// A handler set later with `mujoco_rs::prelude::set_log_handler` replaces this one.
pub(crate) fn route_mujoco_log() {
    static INSTALLED: Once = Once::new();
    INSTALLED.call_once(|| {
        // SAFETY: no other thread may use MuJoCo during the call (it writes MuJoCo globals).
        // Models and envs of this crate all pass through here first, and a second thread
        // arriving meanwhile waits in `call_once`, so none of theirs is inside MuJoCo yet. A
        // program that runs MuJoCo on its own threads before its first env or `compile` must
        // not do so concurrently with that first call.
        unsafe { set_log_handler(on_mujoco_message) };
    });
}

/// MuJoCo 3.17's deprecation of `settotalmass`, which Gymnasium's own hopper.xml and
/// walker2d_v5.xml use: the model files must stay as Gymnasium ships them, so the warning says
/// nothing a user can act on and is not printed (a logger installed by the program still gets
/// it).
fn is_model_file_deprecation(subject: &str) -> bool {
    subject.contains("'settotalmass' is deprecated")
}

/// The MuJoCo log handler of [`route_mujoco_log`]. It must not unwind into MuJoCo's C frames
/// (the process would abort), hence `catch_unwind` and no `eprintln!`.
fn on_mujoco_message(message: &MjLogMessage) {
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let level = match message.level() {
            MjtLogLevel::mjLOG_DEBUG => Level::Debug,
            MjtLogLevel::mjLOG_INFO => Level::Info,
            MjtLogLevel::mjLOG_WARNING => Level::Warn,
            MjtLogLevel::mjLOG_ERROR => Level::Error,
        };
        // The targets of mujoco-rs's own `install_logging_hook`.
        let target = match message.topic() {
            MjtLogTopic::mjTOPIC_TIME_STP => "mujoco::time_stp",
            MjtLogTopic::mjTOPIC_TIME_CMP => "mujoco::time_cmp",
            MjtLogTopic::mjTOPIC_SLEEP => "mujoco::sleep",
            _ => "mujoco",
        };
        // `func: subject\nbody`, leaving out the empty parts.
        let func = message.func().unwrap_or_default();
        let body = message.body().unwrap_or_default();
        let func_sep = if func.is_empty() { "" } else { ": " };
        let body_sep = if body.is_empty() { "" } else { "\n" };
        let subject = message.subject();
        let text = format_args!("{func}{func_sep}{subject}{body_sep}{body}");
        let metadata = Metadata::builder().level(level).target(target).build();
        let logger = log::logger();
        if level <= log::max_level() && logger.enabled(&metadata) {
            logger.log(&Record::builder().metadata(metadata).args(text).build());
        } else if level <= Level::Warn && !is_model_file_deprecation(subject) {
            let error = if level == Level::Error { "error: " } else { "" };
            // Not `eprintln!`, which panics when stderr fails.
            let _ = writeln!(std::io::stderr().lock(), "mujoco: {error}{text}");
        }
    }));
}
