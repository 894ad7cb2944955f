//! The `detect_change` experiment's keys: when the physics change, which detectors watch,
//! and what an alarm does.

use serde::{Deserialize, Serialize};
use tb_agents::dynamics::{DynamicsConfig, Outputs};
use tb_detect::RuleConfig;
use tb_results::plan::{ScoreSource, Track, TransferSpec, Watch};
use tb_util::settings::Settings;

use tb_results::Comparison;

use super::ExperimentKind;
use crate::plan::Builder;
use tb_envs::Change;
use tb_results::plan::EnvRef;

use crate::spec_check::{join, Check, Table};
use crate::BenchError;

mod compile;
pub use compile::change_step;

/// The detectors, in report order.
pub const DETECTORS: &[&str] = &["oracle", "cusum", "mbcd", "bocpd", "page_hinkley"];

/// A `detect_change` experiment, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectChange {
    /// The env (with base changes) before the change.
    pub env: EnvRef,
    /// Alternative change lists, one run each per detector.
    pub alternatives: Vec<Vec<Change>>,
    /// The range the change step is drawn from per seed (`lo == hi`: a fixed step). The
    /// watch starts at `lo`.
    pub pre_steps: (u64, u64),
    /// Env steps after the change.
    pub post_steps: u64,
    /// One watch template per detector (its `run_step` and `change_here` are the plan's).
    pub detectors: Vec<Watch>,
    /// Also run each detector with no change (false alarms).
    pub controls: bool,
    /// Threshold = mean of the last k evaluations before the change.
    pub threshold_k: usize,
}

impl ExperimentKind for DetectChange {
    const NAME: &'static str = "detect_change";
    const KEYS: &'static [&'static str] = KEYS;
    const COMPARISON: Comparison = Comparison::Change;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        parse(c, t, path)
    }

    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        compile::compile(self, plan)
    }
}

const KEYS: &[&str] = &[
    "name",
    "kind",
    "env",
    "base_changes",
    "changes",
    "pre_steps",
    "post_steps",
    "detectors",
    "on_alarm",
    "training",
    "controls",
    "transfer",
    "targets",
    "buffer",
    "optimizer",
    "threshold_k",
    "model",
    "cusum",
    "mbcd",
    "bocpd",
    "page_hinkley",
];

/// Default rules: CUSUM on per-transition scores, CUSUM on the log-likelihood ratio of a
/// fresh model to the current one (MBCD's), BOCPD on per-episode means, and Page-Hinkley on
/// standardised returns.
fn default_rule(detector: &str) -> Option<RuleConfig> {
    match detector {
        "cusum" => Some(RuleConfig::Cusum { k: 1.0, h: 100.0 }),
        "mbcd" => Some(RuleConfig::Cusum { k: MBCD_K, h: MBCD_H }),
        "bocpd" => Some(RuleConfig::Bocpd { lambda: 100.0, p: 0.5, window: 10 }),
        "page_hinkley" => Some(RuleConfig::PageHinkley { delta: 0.5, lambda: 20.0 }),
        _ => None,
    }
}

/// MBCD's CUSUM on the log-likelihood ratio (nats per transition, summed over outputs): the
/// drift every transition must beat, and the evidence that alarms.
const MBCD_K: f64 = 1.0;
const MBCD_H: f64 = 50.0;
/// MBCD's scores are clipped tighter: when both models are wrong (the first steps after a
/// change, or states neither has seen) their NLLs are large and their difference is noise of
/// either sign, so no single transition may count for much.
const MBCD_CLIP: f64 = 3.0;
/// Env steps after an alarm before `mbcd` may alarm again: its models learn the new agent's
/// data for three rounds first (at the default window).
const MBCD_REFRACTORY: u64 = 3000;

/// The clip of a detector's model scores when the spec sets none.
fn default_clip(detector: &str) -> f64 {
    if detector == "mbcd" {
        MBCD_CLIP
    } else {
        10.0
    }
}

tb_util::settings! {
    /// The `[experiment.model]` table: the dynamics models, their refits and how they follow the
    /// agent (docs/detection.md).
    pub struct ModelKeys {
        #[flatten]
        pub model: DynamicsConfig = DynamicsConfig::default(),
        /// Transitions collected after an alarm before the models are refit (0: keep the old models).
        pub refit_after: u64 = 5000,
        /// Scores are clipped to ±clip (default: 10, mbcd's 3).
        pub clip: Option<f64> = None,
        /// The models of cusum and bocpd keep learning in rounds, as mbcd's always do.
        pub track: bool = false,
        /// Env steps of a round of the models that follow the agent.
        pub window: u64 = 1000,
        /// Adam mini-batches the current models train at the end of each round.
        pub track_iterations: usize = 100,
        /// Adam mini-batches mbcd's fresh models train on each round's window.
        pub fresh_iterations: usize = 50,
        /// Env steps after an alarm in which the rule judges nothing (default: 0, mbcd's 3000).
        pub refractory: Option<u64> = None,
        /// Weigh down scores of transitions the members disagree on (epistemic gating).
        pub gate: bool = false,
        /// Which outputs make a score: `mean`, `max` or `reward`.
        pub outputs: String = "mean".into(),
    }
}

impl Check<'_> {
    fn pre_range(&mut self, t: &Table, path: &str) -> Option<(u64, u64)> {
        let p = join(path, "pre_steps");
        let bad = "expected a positive integer or a range [lo, hi] of them with lo <= hi, e.g. [50_000, 100_000]";
        match t.get("pre_steps") {
            None => {
                self.problem(&p, "missing (required): the env steps before the change");
                None
            }
            Some(toml::Value::Integer(n)) if *n >= 1 => Some((*n as u64, *n as u64)),
            Some(toml::Value::Array(a)) => match a.as_slice() {
                [toml::Value::Integer(lo), toml::Value::Integer(hi)] if *lo >= 1 && hi >= lo => {
                    Some((*lo as u64, *hi as u64))
                }
                _ => {
                    self.problem(&p, bad);
                    None
                }
            },
            Some(_) => {
                self.problem(&p, bad);
                None
            }
        }
    }

    /// `[experiment.NAME]` settings table deserialised over `default`, with unknown fields
    /// named. `optional` fields have no default of their own (`None`: each detector's).
    fn settings<T: Serialize + for<'de> Deserialize<'de>>(
        &mut self,
        t: &Table,
        path: &str,
        key: &str,
        (default, optional): (T, &[&str]),
        fields: &str,
    ) -> T {
        let Some(v) = t.get(key) else { return default };
        let p = join(path, key);
        let Some(table) = v.as_table() else {
            self.problem(&p, format!("expected a table of settings ({fields})"));
            return default;
        };
        let mut merged = toml::Value::try_from(&default).expect("settings serialise");
        for (k, v) in table {
            let known = optional.contains(&k.as_str())
                || merged.as_table().is_some_and(|m| m.contains_key(k));
            if !known {
                self.problem(&join(&p, k), format!("unknown setting; valid: {fields}"));
                continue;
            }
            merged.as_table_mut().unwrap().insert(k.clone(), v.clone());
        }
        match merged.try_into() {
            Ok(s) => s,
            Err(e) => {
                self.problem(&p, format!("{}; settings: {fields}", e.message()));
                default
            }
        }
    }

    /// The rule of `detector` (none for the oracle): its defaults with the settings of the
    /// `[experiment.DETECTOR]` table over them.
    fn rule(&mut self, t: &Table, path: &str, detector: &str) -> Option<RuleConfig> {
        let default = default_rule(detector)?;
        let fields = match default {
            RuleConfig::Cusum { .. } => "k, h",
            RuleConfig::Bocpd { .. } => "lambda, p, window",
            RuleConfig::PageHinkley { .. } => "delta, lambda, warmup_episodes",
        };
        let p = join(path, detector);
        let given = match t.get(detector) {
            None => return Some(default),
            Some(toml::Value::Table(g)) => g,
            Some(_) => {
                self.problem(&p, format!("expected a table of settings ({fields})"));
                return Some(default);
            }
        };
        let toml::Value::Table(mut merged) = toml::Value::try_from(&default).expect("serialises")
        else {
            unreachable!("a rule serialises to a table")
        };
        for (k, v) in given {
            if k != "rule" && merged.contains_key(k) {
                merged.insert(k.clone(), v.clone());
            } else if !(detector == "page_hinkley" && k == "warmup_episodes") {
                self.problem(&join(&p, k), format!("unknown setting; valid: {fields}"));
            }
        }
        let rule = match toml::Value::Table(merged).try_into::<RuleConfig>() {
            Ok(r) => r,
            Err(e) => {
                self.problem(&p, format!("{}; settings: {fields}", e.message()));
                return Some(default);
            }
        };
        for problem in rule.problems() {
            self.problem(&p, problem);
        }
        Some(rule)
    }
}

/// The watch of `detector` with `rule` and the model settings `model`: detection only
/// (`on_alarm` none), online training.
fn watch(d: &str, rule: Option<RuleConfig>, model: &ModelKeys, warmup_episodes: u64) -> Watch {
    let score = match d {
        "oracle" => ScoreSource::None,
        "cusum" | "mbcd" => ScoreSource::Transitions,
        "bocpd" => ScoreSource::Episodes,
        _ => ScoreSource::Returns,
    };
    let uses_model = matches!(score, ScoreSource::Transitions | ScoreSource::Episodes);
    Watch {
        detector: d.to_string(),
        score,
        rule,
        model: uses_model.then(|| serde_json::to_value(&model.model).expect("serialises")),
        warmup_episodes: if score == ScoreSource::Returns { warmup_episodes } else { 0 },
        refit_after: if uses_model { model.refit_after } else { 0 },
        clip: uses_model.then(|| model.clip.unwrap_or(default_clip(d))),
        track: (uses_model && (d == "mbcd" || model.track)).then(|| Track {
            window: model.window,
            iterations: model.track_iterations,
            fresh_iterations: if d == "mbcd" { model.fresh_iterations } else { 0 },
        }),
        refractory: if uses_model {
            model.refractory.unwrap_or(if d == "mbcd" { MBCD_REFRACTORY } else { 0 })
        } else {
            0
        },
        gate: uses_model && model.gate,
        outputs: (uses_model && model.outputs != "mean").then(|| model.outputs.clone()),
        on_alarm: None,
        frozen: false,
        change_here: false,
        run_step: 0,
    }
}

/// The watch of `detector` (one of [`DETECTORS`]) at its default settings, detection only;
/// with `track`, a `cusum` or `bocpd` whose models follow the agent. For benchmarks.
pub fn default_watch(detector: &str, track: bool) -> Watch {
    let model = ModelKeys { track, ..ModelKeys::default() };
    watch(detector, default_rule(detector), &model, 10)
}

impl Check<'_> {
    /// The `detectors` list: known names, each once (default: all of them).
    fn detector_names(&mut self, t: &Table, path: &str) -> Vec<String> {
        match t.get("detectors") {
            None => DETECTORS.iter().map(|s| s.to_string()).collect(),
            Some(toml::Value::Array(items)) if !items.is_empty() => {
                let mut out = Vec::new();
                for (i, item) in items.iter().enumerate() {
                    let p = format!("{path}.detectors[{i}]");
                    match item.as_str() {
                        Some(d) if DETECTORS.contains(&d) && !out.iter().any(|o| o == d) => {
                            out.push(d.to_string())
                        }
                        Some(d) if DETECTORS.contains(&d) => {
                            self.problem(&p, format!("`{d}` is listed twice"))
                        }
                        _ => self.problem(&p, format!("`{item}`; valid: {}", DETECTORS.join(", "))),
                    }
                }
                out
            }
            Some(_) => {
                self.problem(
                    &join(path, "detectors"),
                    format!("expected a list of detectors from: {}", DETECTORS.join(", ")),
                );
                Vec::new()
            }
        }
    }

    /// The `[experiment.model]` table, checked (`names`: the detectors listed).
    fn model_keys(&mut self, t: &Table, path: &str, names: &[String]) -> ModelKeys {
        let model = self.settings(
            t,
            path,
            "model",
            (ModelKeys::default(), &["clip", "refractory"]),
            &ModelKeys::field_list(),
        );
        let mp = join(path, "model");
        if Outputs::parse(&model.outputs).is_none() {
            self.problem(
                &join(&mp, "outputs"),
                format!("`{}`; valid: {}", model.outputs, Outputs::NAMES),
            );
        }
        if names.iter().any(|n| n == "mbcd") && model.fresh_iterations == 0 {
            self.problem(
                &join(&mp, "fresh_iterations"),
                "must be at least 1: mbcd compares models fitted to the last window with the current ones",
            );
        }
        if model.window < 10 {
            self.problem(
                &join(&mp, "window"),
                format!("must be at least 10 env steps, not {}", model.window),
            );
        }
        if let Some(clip) = model.clip.filter(|c| !(c.is_finite() && *c > 0.0)) {
            self.problem(&join(&mp, "clip"), format!("must be a positive number, not {clip}"));
        }
        for p in model.model.problems() {
            self.problem(&mp, p);
        }
        model
    }
}

/// Parses the keys of a `detect_change` experiment.
fn parse(c: &mut Check, t: &Table, path: &str) -> Option<DetectChange> {
    let env = c.env(t, path, "env", "base_changes");
    let alternatives = c.alternatives(t, path, env.as_ref());
    let pre_steps = c.pre_range(t, path);
    let post_steps = c.steps(t, path, "post_steps", None, None);
    let transfer: TransferSpec = c.transfer(t, path, "transfer", "l1,l2");
    let threshold_k = c.steps(t, path, "threshold_k", Some(3), None).unwrap_or(3) as usize;
    let controls = c.boolean(t, path, "controls", true);
    let on_alarm = match c.string(t, path, "on_alarm", Some("transfer")).as_deref() {
        Some("none") => None,
        Some("transfer") | None => Some(transfer),
        Some(other) => {
            c.problem(&join(path, "on_alarm"), format!("`{other}`; valid: transfer, none"));
            None
        }
    };
    let frozen = match c.string(t, path, "training", Some("online")).as_deref() {
        Some("frozen") => true,
        Some("online") | None => false,
        Some(other) => {
            c.problem(&join(path, "training"), format!("`{other}`; valid: online, frozen"));
            false
        }
    };
    let names = c.detector_names(t, path);
    let model = c.model_keys(t, path, &names);
    let warmup_episodes = t
        .get("page_hinkley")
        .and_then(|v| v.get("warmup_episodes"))
        .map(|v| match v.as_integer() {
            Some(n) if n >= 2 => n as u64,
            _ => {
                c.problem(
                    &join(&join(path, "page_hinkley"), "warmup_episodes"),
                    format!("expected an integer >= 2, found {v}"),
                );
                10
            }
        })
        .unwrap_or(10);
    // Settings of a detector that is not listed are still checked: a typo there is a typo.
    for d in DETECTORS.iter().filter(|d| !names.iter().any(|n| n == *d)) {
        c.rule(t, path, d);
    }
    let detectors = names
        .iter()
        .map(|d| {
            let mut w = watch(d, c.rule(t, path, d), &model, warmup_episodes);
            w.on_alarm = on_alarm.clone();
            w.frozen = frozen;
            w
        })
        .collect();
    Some(DetectChange {
        env: env?,
        alternatives,
        pre_steps: pre_steps?,
        post_steps: post_steps?,
        detectors,
        controls,
        threshold_k,
    })
}
