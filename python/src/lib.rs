//! `transfer_bench._native`: the Rust envs, plan compiler and report behind the Python
//! package. Thin: every check and message is the Rust crates' own, raised as `ValueError`
//! (bad input) or `RuntimeError` (anything else). The Python side (`transfer_bench/`) adds the
//! Gymnasium classes, the recorder and pandas.

use numpy::{PyArray1, PyReadonlyArray1, ToPyArray};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use tb_envs::{env_ids, make_with, parameters, Change, Env, EnvConfig};

mod agents;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// Parses change strings (`"foot.length*=0.75"`), with the CLI's messages.
fn parse_changes(changes: &[String]) -> PyResult<Vec<Change>> {
    changes
        .iter()
        .map(|c| c.parse::<Change>().map_err(|e| value_error(format!("change `{c}`: {e}"))))
        .collect()
}

/// The env's options from Gymnasium's keyword arguments (a JSON object), checked by the same
/// registry as the Rust side: an unknown keyword names the valid ones.
fn env_config(id: &str, kwargs_json: &str) -> PyResult<EnvConfig> {
    let v: serde_json::Value = serde_json::from_str(kwargs_json).map_err(value_error)?;
    let obj = v.as_object().ok_or_else(|| value_error("keyword arguments must be a mapping"))?;
    EnvConfig::parse(id, obj).map_err(value_error)
}

/// One env: a Gymnasium v5 env on MuJoCo 3.17 with dynamics changes applied.
#[pyclass(module = "transfer_bench._native", unsendable)]
pub(crate) struct NativeEnv {
    pub(crate) env: Box<dyn Env>,
    config: EnvConfig,
    changes: Vec<Change>,
}

impl NativeEnv {
    fn joints(&mut self) -> PyResult<&mut dyn tb_envs::Joints> {
        let id = self.env.id().to_string();
        self.env.joints().ok_or_else(|| value_error(format!("{id} has no MuJoCo joint state")))
    }
}

#[pymethods]
impl NativeEnv {
    /// `NativeEnv(id, changes, kwargs_json)`.
    #[new]
    fn new(id: &str, changes: Vec<String>, kwargs_json: &str) -> PyResult<Self> {
        let config = env_config(id, kwargs_json)?;
        let changes = parse_changes(&changes)?;
        tb_envs::validate(id, &changes).map_err(value_error)?;
        let env = make_with(&config, &changes).map_err(value_error)?;
        Ok(Self { env, config, changes })
    }

    /// Starts an episode: `seed` reseeds the reset noise, `None` continues its stream.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.env.reset(seed).map_err(runtime_error)?.to_pyarray(py))
    }

    /// One step: `(obs, reward, terminated, truncated)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let a = action.as_slice().map_err(value_error)?;
        let n = self.env.action_space().dim();
        if a.len() != n {
            return Err(value_error(format!(
                "{}: the action has {} elements, the action space {n}",
                self.env.id(),
                a.len()
            )));
        }
        let s = self.env.step(a).map_err(runtime_error)?;
        Ok((s.obs.to_pyarray(py), s.reward, s.terminated, s.truncated))
    }

    /// Sets joint positions and velocities (Gymnasium's `MujocoEnv.set_state`) and returns the
    /// observation of that state.
    fn set_state<'py>(
        &mut self,
        py: Python<'py>,
        qpos: PyReadonlyArray1<'py, f64>,
        qvel: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let obs = self
            .joints()?
            .set_qpos_qvel(
                qpos.as_slice().map_err(value_error)?,
                qvel.as_slice().map_err(value_error)?,
            )
            .map_err(value_error)?;
        Ok(obs.to_pyarray(py))
    }

    /// Joint positions now.
    fn qpos<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.joints()?.qpos_qvel().0.to_pyarray(py))
    }

    /// Joint velocities now.
    fn qvel<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.joints()?.qpos_qvel().1.to_pyarray(py))
    }

    /// `(low, high)` of the observation space.
    fn observation_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let s = self.env.observation_space();
        (s.low.to_pyarray(py), s.high.to_pyarray(py))
    }

    /// `(low, high)` of the action space (the actuators' control range).
    fn action_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let s = self.env.action_space();
        (s.low.to_pyarray(py), s.high.to_pyarray(py))
    }

    /// Episode step limit.
    #[getter]
    fn max_episode_steps(&self) -> u32 {
        self.env.max_episode_steps()
    }

    /// Seconds of simulated time per step.
    #[getter]
    fn dt(&self) -> f64 {
        self.env.dt()
    }

    /// MuJoCo substeps per env step.
    #[getter]
    fn frame_skip(&self) -> u32 {
        self.config.frame_skip() as u32
    }

    /// The changes, in canonical form.
    #[getter]
    fn changes(&self) -> Vec<String> {
        self.changes.iter().map(ToString::to_string).collect()
    }

    /// The changed model as MuJoCo XML (for rendering with the `mujoco` package).
    fn model_xml(&self) -> PyResult<String> {
        tb_envs::changed_xml(&self.config, &self.changes).map_err(runtime_error)
    }
}

/// The episode step limit of env `id` (Gymnasium's registration: 1000, Reacher 50).
#[pyfunction]
fn max_episode_steps(id: &str) -> PyResult<u32> {
    Ok(EnvConfig::default_for(id).map_err(value_error)?.max_episode_steps())
}

/// Every env with its sizes and changeable parameters, as JSON (`transfer-bench envs`).
#[pyfunction]
fn envs_json() -> PyResult<String> {
    let mut out = Vec::new();
    for id in env_ids() {
        let env = tb_envs::make(id, &[]).map_err(runtime_error)?;
        let params: Vec<serde_json::Value> = parameters(id, &[])
            .map_err(runtime_error)?
            .iter()
            .map(|(p, value)| {
                serde_json::json!({
                    "name": p.name, "default": value, "unit": p.unit(), "doc": p.doc,
                })
            })
            .collect();
        out.push(serde_json::json!({
            "id": id,
            "observation_dim": env.observation_space().dim(),
            "action_dim": env.action_space().dim(),
            "max_episode_steps": env.max_episode_steps(),
            "parameters": params,
        }));
    }
    serde_json::to_string(&out).map_err(runtime_error)
}

/// The plan of spec file `path` at `scale`, as the plan.json the Rust runner writes, and the
/// spec text it comes from: with `external` algorithms (yours, recorded from Python) added as
/// `external_algorithms` when given.
#[pyfunction]
#[pyo3(signature = (path, scale=1.0, external=Vec::new()))]
fn plan_json(path: &str, scale: f64, external: Vec<String>) -> PyResult<(String, String)> {
    let file = std::path::Path::new(path);
    let (spec, mut text) = tb_bench::presets::read_spec(file).map_err(value_error)?;
    let spec = if external.is_empty() || external.iter().all(|e| spec.external.contains(e)) {
        spec
    } else {
        let declared =
            text.parse::<toml::Table>().is_ok_and(|t| t.contains_key("external_algorithms"));
        if declared {
            return Err(value_error(format!(
                "{path} declares external_algorithms = {:?}; add {:?} there",
                spec.external, external
            )));
        }
        let list: Vec<String> = external.iter().map(|e| format!("{e:?}")).collect();
        text = format!(
            "# external_algorithms added by transfer_bench.load_plan\nexternal_algorithms = [{}]\n{text}",
            list.join(", ")
        );
        tb_bench::spec::Spec::parse(&text).map_err(|problems| {
            value_error(format!(
                "{path} with external_algorithms {external:?}:\n  {}",
                problems.join("\n  ")
            ))
        })?
    };
    let compiled = tb_bench::plan::compile(&spec, scale).map_err(value_error)?;
    Ok((serde_json::to_string(&compiled.plan).map_err(runtime_error)?, text))
}

/// A results folder being filled by a researcher's own algorithm: holds the folder's lock
/// (shared with shards and other recorders, exclusive for this algorithm) and the lock of each
/// node being recorded. Every write is the Rust store's (atomic).
#[pyclass(module = "transfer_bench._native", unsendable)]
struct NativeFolder {
    store: tb_results::Store,
    plan: tb_results::Plan,
    lock: Option<tb_bench::runner::FolderLock>,
    nodes: std::collections::BTreeMap<String, std::fs::File>,
}

impl NativeFolder {
    fn node(&self, id: &str) -> PyResult<&tb_results::Node> {
        self.plan.node(id).ok_or_else(|| value_error(format!("the plan has no node `{id}`")))
    }

    /// Rewrites the logs and manifests of every run that includes node `id`.
    fn sync(&self, id: &str) -> PyResult<()> {
        let node = self.node(id)?;
        for r in self.plan.runs.iter().filter(|r| node.runs.contains(&r.id)) {
            self.store
                .write_run_logs(r, self.plan.loop_config.tensorboard)
                .map_err(runtime_error)?;
            self.store.write_manifest(&self.plan, r).map_err(runtime_error)?;
        }
        Ok(())
    }

    fn recording(&self, id: &str) -> PyResult<()> {
        if self.lock.is_none() {
            return Err(value_error("the recorder is closed"));
        }
        if self.nodes.contains_key(id) {
            Ok(())
        } else {
            Err(value_error(format!("node `{id}` is not being recorded: start it first")))
        }
    }
}

#[pymethods]
impl NativeFolder {
    /// Opens (or creates) results folder `dir` for `algorithm` of the plan `plan_json` compiled
    /// from `spec_text`; a folder of another plan is refused with the CLI's message.
    #[new]
    fn new(dir: &str, plan_json: &str, spec_text: &str, algorithm: &str) -> PyResult<Self> {
        let plan: tb_results::Plan = serde_json::from_str(plan_json).map_err(value_error)?;
        if !plan.is_external(algorithm) {
            return Err(value_error(format!(
                "`{algorithm}` is not an external algorithm of plan {}; external: [{}] (load_plan(..., external=[\"{algorithm}\"]))",
                plan.name,
                plan.external.join(", ")
            )));
        }
        let store = tb_results::Store::new(dir);
        let lock = tb_bench::runner::lock_part(
            &store.dir,
            &format!("external-{algorithm}"),
            &format!("the recorder of {algorithm}"),
        )
        .map_err(value_error)?;
        let only =
            plan.nodes.iter().filter(|n| n.algo == algorithm).map(|n| n.id.clone()).collect();
        tb_bench::runner::prepare(&store, &plan, spec_text, false, Some(&only))
            .map_err(value_error)?;
        for r in plan.runs.iter().filter(|r| r.algo == algorithm) {
            store.write_manifest(&plan, r).map_err(runtime_error)?;
        }
        Ok(Self { store, plan, lock: Some(lock), nodes: Default::default() })
    }

    /// `status.json` of node `id`, as JSON.
    fn status(&self, id: &str) -> PyResult<String> {
        self.node(id)?;
        let s = self.store.node_status(id).map_err(runtime_error)?;
        serde_json::to_string(&s).map_err(runtime_error)
    }

    /// The evaluations recorded for node `id`, as JSON.
    fn evals(&self, id: &str) -> PyResult<String> {
        self.node(id)?;
        let e = self.store.node_evals(id).map_err(runtime_error)?;
        serde_json::to_string(&e).map_err(runtime_error)
    }

    /// Starts (or resumes) recording node `id`: takes its lock, keeps only the evaluations
    /// before `resume_step` (the step of the agent's own checkpoint, which is authoritative as
    /// in the Rust runner; 0 starts over) and marks it running. Returns them as JSON.
    fn start(&mut self, id: &str, resume_step: u64) -> PyResult<String> {
        if self.lock.is_none() {
            return Err(value_error("the recorder is closed"));
        }
        let node = self.node(id)?.clone();
        if !self.plan.is_external(&node.algo) {
            return Err(value_error(format!(
                "node `{id}` is {}'s, trained by `transfer-bench run`",
                node.algo
            )));
        }
        if let Some(p) = &node.parent {
            let s = self.store.node_status(p).map_err(runtime_error)?;
            if s.status != tb_results::Status::Done {
                return Err(value_error(format!(
                    "node `{id}` starts from node `{p}`, which is not done"
                )));
            }
        }
        if !self.nodes.contains_key(id) {
            let f =
                tb_bench::runner::lock_node(&self.store, id).map_err(runtime_error)?.ok_or_else(
                    || value_error(format!("node `{id}` is being recorded by another process")),
                )?;
            self.nodes.insert(id.to_string(), f);
        }
        let mut evals = self.store.node_evals(id).map_err(runtime_error)?;
        evals.retain(|e| e.phase_step < resume_step);
        self.store.set_node_evals(id, &evals).map_err(runtime_error)?;
        let mut s = self.store.node_status(id).map_err(runtime_error)?;
        s.status = tb_results::Status::Running;
        s.phase_step = resume_step.min(node.steps);
        s.error = None;
        self.store.set_node_status(id, &s).map_err(runtime_error)?;
        self.sync(id)?;
        serde_json::to_string(&evals).map_err(runtime_error)
    }

    /// Records one evaluation of node `id` after `phase_step` steps.
    fn record(
        &mut self,
        id: &str,
        phase_step: u64,
        returns: Vec<f64>,
        lengths: Vec<u32>,
    ) -> PyResult<()> {
        self.recording(id)?;
        let node = self.node(id)?;
        if returns.is_empty() || returns.len() != lengths.len() {
            return Err(value_error(format!(
                "record: {} returns and {} lengths; give one of each per episode",
                returns.len(),
                lengths.len()
            )));
        }
        if returns.iter().any(|r| !r.is_finite()) {
            return Err(value_error("record: a return is not finite"));
        }
        if phase_step > node.steps {
            return Err(value_error(format!(
                "record: step {phase_step} is past the phase's {} steps",
                node.steps
            )));
        }
        let mut evals = self.store.node_evals(id).map_err(runtime_error)?;
        if evals.last().is_some_and(|e| e.phase_step >= phase_step) {
            return Err(value_error(format!(
                "record: step {phase_step} is not after the last recorded evaluation (step {})",
                evals.last().map_or(0, |e| e.phase_step)
            )));
        }
        evals.push(tb_results::Eval { phase_step, returns, lengths });
        self.store.set_node_evals(id, &evals).map_err(runtime_error)?;
        let mut s = self.store.node_status(id).map_err(runtime_error)?;
        s.phase_step = phase_step;
        self.store.set_node_status(id, &s).map_err(runtime_error)?;
        self.sync(id)
    }

    /// Ends node `id`: `done` (it trained all its steps), `diverged` or `failed` with
    /// `error`, or `interrupted` (left to resume); adds `wall_s` to its training time and releases its lock.
    #[pyo3(signature = (id, status, wall_s, error=None))]
    fn finish(
        &mut self,
        id: &str,
        status: &str,
        wall_s: f64,
        error: Option<String>,
    ) -> PyResult<()> {
        self.recording(id)?;
        let steps = self.node(id)?.steps;
        let st = match status {
            "done" => tb_results::Status::Done,
            "diverged" => tb_results::Status::Diverged,
            "failed" => tb_results::Status::Failed,
            // Stopped (Ctrl-C): left running, so that the next recorder resumes it.
            "interrupted" => tb_results::Status::Running,
            other => {
                return Err(value_error(format!(
                    "status `{other}`: valid are done, diverged, failed, interrupted"
                )))
            }
        };
        let mut s = self.store.node_status(id).map_err(runtime_error)?;
        if st == tb_results::Status::Done {
            let last =
                self.store.node_evals(id).map_err(runtime_error)?.last().map(|e| e.phase_step);
            if last != Some(steps) {
                return Err(value_error(format!(
                    "node `{id}` is not done: its last evaluation is at step {}, the phase has {steps} (evaluate at the end, as the runner does)",
                    last.map_or("none".into(), |l| l.to_string())
                )));
            }
            s.phase_step = steps;
        }
        s.status = st;
        s.error = error;
        s.wall_s += wall_s.max(0.0);
        if matches!(st, tb_results::Status::Done | tb_results::Status::Diverged) {
            let dir = self.store.node_dir(id);
            s.files = Some(tb_results::complete::checksums(&dir).map_err(runtime_error)?);
        }
        self.store.set_node_status(id, &s).map_err(runtime_error)?;
        self.sync(id)?;
        self.nodes.remove(id);
        Ok(())
    }

    /// Releases the folder and every node lock; the recorder cannot record after this.
    fn close(&mut self) {
        self.nodes.clear();
        self.lock = None;
    }

    /// The node's folder, for the agent's own files (weights a child phase transfers from).
    fn node_dir(&self, id: &str) -> PyResult<String> {
        self.node(id)?;
        Ok(self.store.node_dir(id).display().to_string())
    }
}

/// Every evaluation episode of every run in results folder `dir`, as JSON rows (the columns
/// of `transfer-bench export`, `node` and `duplicate` included).
#[pyfunction]
fn evals_json(dir: &str) -> PyResult<String> {
    let store = tb_results::Store::new(dir);
    let plan = store.plan().map_err(value_error)?;
    let mut rows = Vec::new();
    for (row, node, duplicate) in store.export_rows(&plan, &[]).map_err(runtime_error)? {
        let mut v = serde_json::to_value(row).map_err(runtime_error)?;
        v["node"] = node.into();
        v["duplicate"] = duplicate.into();
        rows.push(v);
    }
    serde_json::to_string(&rows).map_err(runtime_error)
}

/// Writes report.html, report.md, metrics.csv and plots/ for results folder `dir`; returns the
/// path of report.html.
#[pyfunction]
fn write_report(dir: &str) -> PyResult<String> {
    let dir = std::path::Path::new(dir);
    // The clips (`[report] videos = true`) are an extra: the report says why one is missing.
    let _ = tb_bench::clips::write_clips(dir);
    let r = tb_report::write_report(dir).map_err(runtime_error)?;
    Ok(r.html.display().to_string())
}

/// The presets compiled in (the repository's experiments/, without `.toml`).
#[pyfunction]
fn presets() -> Vec<&'static str> {
    tb_bench::presets::names()
}

/// The text of preset `name`, or `None`.
#[pyfunction]
fn preset_text(name: &str) -> Option<&'static str> {
    tb_bench::presets::text(name)
}

/// Trains the built-in algorithms' phases of `spec` (a file or a preset) into `out` at
/// `scale`, as `transfer-bench run` does (resuming what is unfinished), then writes the report;
/// returns the counts as JSON. The GIL is released while it trains.
#[pyfunction]
#[pyo3(signature = (spec, out, scale=1.0, jobs=1, force=false))]
fn run_spec(
    py: Python<'_>,
    spec: &str,
    out: &str,
    scale: f64,
    jobs: usize,
    force: bool,
) -> PyResult<String> {
    use tb_bench::runner;
    let (parsed, text) =
        tb_bench::presets::read_spec(std::path::Path::new(spec)).map_err(value_error)?;
    let compiled = tb_bench::plan::compile(&parsed, scale).map_err(value_error)?;
    let out_dir = std::path::PathBuf::from(out);
    let s = py
        .detach(|| -> Result<runner::RunSummary, tb_bench::BenchError> {
            let store = tb_results::Store::new(&out_dir);
            let _lock = runner::lock(&out_dir, None)?;
            runner::prepare(&store, &compiled.plan, &text, force, None)?;
            let phases = compiled.plan.nodes.len().max(1);
            let opts = runner::RunOptions {
                jobs: jobs.clamp(1, phases),
                progress: false,
                stop: Default::default(),
                only: None,
            };
            runner::run(&compiled, &store, &opts)
        })
        .map_err(runtime_error)?;
    let failed: Vec<String> = s.failed.iter().map(|(n, e)| format!("{n}: {e}")).collect();
    let v = serde_json::json!({
        "done": s.done, "diverged": s.diverged, "blocked": s.blocked, "failed": failed,
        "unfinished": s.unfinished, "external": s.external, "wall_s": s.wall_s,
    });
    Ok(v.to_string())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<agents::NativeAgent>()?;
    m.add_class::<NativeFolder>()?;
    m.add_function(wrap_pyfunction!(envs_json, m)?)?;
    m.add_function(wrap_pyfunction!(plan_json, m)?)?;
    m.add_function(wrap_pyfunction!(write_report, m)?)?;
    m.add_function(wrap_pyfunction!(evals_json, m)?)?;
    m.add_function(wrap_pyfunction!(max_episode_steps, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(preset_text, m)?)?;
    m.add_function(wrap_pyfunction!(run_spec, m)?)?;
    m.add("ENV_IDS", env_ids())?;
    Ok(())
}
