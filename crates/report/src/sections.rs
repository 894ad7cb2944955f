//! Parts of the report besides the metric tables: the runs one by one, the settings as tables
//! (with what differs from the defaults), and the threshold-sensitivity sentences.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde_json::Value;
use tb_results::{Convention, LoopConfig, MetricsConfig, Role, Status};

use crate::data::{MetricRow, ReportData, RunData, Summary};
use crate::escape::escape as esc;
use crate::format::number as num;

/// A run's status in words: `done`, `done; pre stuck from step 5000 (evaluations
/// identical)`, `diverged in target at step N`, `pending`, ...
pub fn status_words(run: &RunData) -> String {
    let status = match run.status {
        Status::Diverged => run
            .diverged_at
            .as_ref()
            .map_or("diverged".into(), |(p, s)| format!("diverged in {p} at step {s}")),
        Status::Done => "done".into(),
        Status::Running => "unfinished".into(),
        other => format!("{other:?}").to_lowercase(),
    };
    let stuck: Vec<String> = run
        .stuck
        .iter()
        .map(|(p, s)| format!("{p} stuck from step {} ({})", s.since, s.rule.words()))
        .collect();
    if stuck.is_empty() {
        status
    } else {
        format!("{status}; {}", stuck.join("; "))
    }
}

/// The per-run table (HTML): id, condition, algorithm, seed, status, final return, files.
pub fn runs_html(data: &ReportData) -> String {
    let k = data.metrics_config.asymptote_k;
    let mut h = format!(
        "<table class=\"runs\"><tr><th>run</th><th>condition</th><th>algorithm</th><th>seed</th><th>status</th><th>final return (last {k} evals)</th><th>files</th></tr>"
    );
    for r in &data.runs {
        let fin = r.curve(r.evaluated_phase()).last_mean(k).map_or("–".into(), num);
        let id = esc(&r.plan.id);
        let files = if r.rows.is_empty() {
            "–".to_string()
        } else {
            format!("<a href=\"runs/{id}/evals.csv\">evals.csv</a> <a href=\"runs/{id}/train.csv\">train.csv</a>")
        };
        let _ = write!(
            h,
            "<tr><td><code>{id}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{fin}</td><td>{files}</td></tr>",
            esc(&r.plan.condition),
            esc(&r.plan.algo),
            r.plan.seed,
            esc(&status_words(r)),
        );
    }
    h.push_str("</table>");
    h
}

/// The per-run table (Markdown).
pub fn runs_markdown(data: &ReportData) -> String {
    let k = data.metrics_config.asymptote_k;
    let mut m = format!("| run | condition | algorithm | seed | status | final return (last {k} evals) | files |\n|---|---|---|---|---|---|---|\n");
    for r in &data.runs {
        let fin = r.curve(r.evaluated_phase()).last_mean(k).map_or("–".into(), num);
        let id = &r.plan.id;
        // A run with no evaluation has no files to link (a pending run of a committed folder).
        let files = if r.rows.is_empty() {
            "–".to_string()
        } else {
            format!("[evals.csv](runs/{id}/evals.csv) [train.csv](runs/{id}/train.csv)")
        };
        let _ = writeln!(
            m,
            "| `{id}` | {} | {} | {} | {} | {fin} | {files} |",
            r.plan.condition,
            r.plan.algo,
            r.plan.seed,
            status_words(r)
        );
    }
    m
}

/// `value` as a table cell.
fn show(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "none".into(),
        other => other.to_string(),
    }
}

/// A settings table: title, rows of (field, value, the default if the value differs).
pub type SettingsTable = (String, Vec<(String, String, Option<String>)>);

/// Every settings table: each algorithm's config, the loop's, the report's.
pub fn settings(data: &ReportData) -> Vec<SettingsTable> {
    let table = |value: &Value, defaults: Option<&Value>| {
        let mut rows = Vec::new();
        for (k, v) in value.as_object().into_iter().flatten() {
            let d = defaults.and_then(|d| d.get(k));
            let differs = d.filter(|d| *d != v).map(show);
            rows.push((k.clone(), show(v), differs));
        }
        rows
    };
    let mut out = Vec::new();
    let mut seen: BTreeMap<&str, ()> = BTreeMap::new();
    for r in &data.runs {
        if seen.insert(&r.plan.algo, ()).is_none() {
            let defaults = data.plan.agent_defaults.get(&r.plan.algo);
            out.push((format!("agent: {}", r.plan.algo), table(&r.plan.agent, defaults)));
        }
    }
    let lc = serde_json::to_value(&data.plan.loop_config).unwrap_or_default();
    let ld = serde_json::to_value(LoopConfig::default()).unwrap_or_default();
    out.push(("training loop (after --scale)".into(), table(&lc, Some(&ld))));
    let rc = serde_json::to_value(&data.plan.report).unwrap_or_default();
    let rd = serde_json::to_value(MetricsConfig::default()).unwrap_or_default();
    out.push(("report".into(), table(&rc, Some(&rd))));
    out
}

/// The settings tables (HTML); a value that differs from its default is highlighted.
pub fn settings_html(data: &ReportData) -> String {
    let mut h = String::from("<div class=\"settings\">");
    for (title, rows) in settings(data) {
        let _ = write!(
            h,
            "<table><caption>{}</caption><tr><th>field</th><th>value</th><th>default</th></tr>",
            esc(&title)
        );
        for (k, v, d) in rows {
            let (class, d) = match d {
                Some(d) => (" class=\"changed\"", esc(&d)),
                None => ("", String::new()),
            };
            let _ =
                write!(h, "<tr{class}><td>{}</td><td>{}</td><td>{d}</td></tr>", esc(&k), esc(&v));
        }
        h.push_str("</table>");
    }
    h.push_str("</div>");
    h
}

/// The settings tables (Markdown); a changed value is in bold with its default.
pub fn settings_markdown(data: &ReportData) -> String {
    let mut m = String::new();
    for (title, rows) in settings(data) {
        let _ = writeln!(m, "**{title}**\n\n| field | value | default |\n|---|---|---|");
        for (k, v, d) in rows {
            match d {
                Some(d) => {
                    let _ = writeln!(m, "| {k} | **{v}** | {d} |");
                }
                None => {
                    let _ = writeln!(m, "| {k} | {v} | |");
                }
            }
        }
        m.push('\n');
    }
    m
}

/// Sentences on the two threshold definitions of a dynamics-change experiment: how many runs
/// recover under each, and every run where they disagree on whether it recovered.
pub fn threshold_sensitivity(data: &ReportData, rows: &[MetricRow], exp: &str) -> Vec<String> {
    let value = |r: &RunData, metric: &str| {
        rows.iter()
            .find(|m| {
                m.experiment == exp
                    && m.condition == r.plan.condition
                    && m.algorithm == r.plan.algo
                    && m.seed == r.plan.seed
                    && m.convention == Convention::Weak
                    && m.metric == metric
            })
            .and_then(|m| m.value)
    };
    // algo: (runs, spec, paper, not counted)
    let mut counts: BTreeMap<String, (usize, usize, usize, usize)> = BTreeMap::new();
    let mut disagree = Vec::new();
    let mut k = 0;
    for r in data.experiment_runs(exp) {
        let Role::Change { threshold_k, .. } = r.plan.role else { continue };
        k = threshold_k;
        let (Some(th), Some(thp)) = (value(r, "threshold"), value(r, "threshold_paper")) else {
            continue;
        };
        let c = counts.entry(r.plan.algo.clone()).or_default();
        if data.exclusion(r).is_some() {
            c.3 += 1;
            continue;
        }
        let (t, tp) = (value(r, "time_to_threshold"), value(r, "time_to_threshold_paper"));
        c.0 += 1;
        c.1 += t.is_some() as usize;
        c.2 += tp.is_some() as usize;
        let reach = |t: Option<f64>, what: String| match t {
            Some(t) => format!("reaches {what} after {} steps", crate::format::steps(t)),
            None => format!("never reaches {what}"),
        };
        if t.is_some() != tp.is_some() {
            disagree.push(format!(
                "{} {} (seed {}) {} but {}.",
                r.plan.algo.to_uppercase(),
                r.plan.condition,
                r.plan.seed,
                reach(
                    t,
                    format!("the spec's threshold {} (mean of the last {threshold_k} pre-change evaluations)", num(th))
                ),
                reach(tp, format!("the paper's threshold {} (the last pre-change evaluation)", num(thp))),
            ));
        }
    }
    if counts.is_empty() {
        return Vec::new();
    }
    let mut out: Vec<String> = counts
        .iter()
        .map(|(algo, (n, spec, paper, out))| {
            let apart = if *out > 0 {
                format!(" ({out} more not counted: stuck before the change, so without a threshold)")
            } else {
                String::new()
            };
            format!(
                "Recovery of {}: {spec} of {n} run(s) reach the spec's threshold (mean of the last {k} pre-change evaluations), {paper} of {n} reach the paper's (the last pre-change evaluation){apart}.",
                algo.to_uppercase()
            )
        })
        .collect();
    if disagree.is_empty() {
        out.push("The two threshold definitions agree on whether every run recovered.".into());
    } else {
        out.push(format!("The two definitions disagree on {} run(s):", disagree.len()));
        out.extend(disagree);
    }
    out
}

/// One cell of the leaderboard: its lines and the final return (to find the best).
type BoardCell = (Vec<String>, f64);

/// The dynamics-change leaderboard: a row per (experiment, change), a column per algorithm.
pub struct Leaderboard {
    algorithms: Vec<String>,
    /// (experiment, condition, a cell per algorithm).
    rows: Vec<(String, String, Vec<BoardCell>)>,
}

/// The leaderboard of every dynamics-change experiment, when there is something to compare
/// (two algorithms, or two experiments).
pub fn leaderboard(data: &ReportData, sums: &[Summary]) -> Option<Leaderboard> {
    let mut algorithms: Vec<String> = Vec::new();
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in data.runs.iter().filter(|r| matches!(r.plan.role, Role::Change { .. })) {
        if !algorithms.contains(&r.plan.algo) {
            algorithms.push(r.plan.algo.clone());
        }
        let k = (r.plan.experiment.clone(), r.plan.condition.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let experiments: std::collections::BTreeSet<&String> = keys.iter().map(|k| &k.0).collect();
    if algorithms.len() < 2 && experiments.len() < 2 {
        return None;
    }
    let find = |e: &str, c: &str, a: &str, m: &str| {
        sums.iter().find(|s| {
            s.experiment == e
                && s.condition == c
                && s.algorithm == a
                && s.convention == Convention::Weak
                && s.metric == m
        })
    };
    let rows = keys
        .into_iter()
        .map(|(e, c)| {
            let cells = algorithms
                .iter()
                .map(|a| {
                    let asym = find(&e, &c, a, "asymptotic");
                    let threshold = find(&e, &c, a, "threshold");
                    let lines = vec![
                        format!("jumpstart {}", crate::data::cell(find(&e, &c, a, "jumpstart"))),
                        format!(
                            "to threshold {}",
                            crate::data::cell(find(&e, &c, a, "time_to_threshold"))
                        ),
                        format!("asymptote {}", crate::data::cell(asym)),
                    ];
                    // Ranked by the final return itself (asymptote + own threshold): an
                    // algorithm that learned little before the change must not win by
                    // recovering to its own low level.
                    let final_return = match (asym, threshold) {
                        (Some(a), Some(t)) => a.mean + t.mean,
                        _ => f64::NAN,
                    };
                    (lines, final_return)
                })
                .collect();
            (e, c, cells)
        })
        .collect();
    Some(Leaderboard { algorithms, rows })
}

impl Leaderboard {
    /// The index of the highest final return of a row, if any is defined.
    fn best(cells: &[BoardCell]) -> Option<usize> {
        cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.1.is_finite())
            .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
            .map(|(i, _)| i)
    }

    /// As an HTML table.
    pub fn html(&self) -> String {
        let mut h = String::from("<table class=\"board\"><tr><th>experiment</th><th>change</th>");
        for a in &self.algorithms {
            let _ = write!(h, "<th>{}</th>", esc(&a.to_uppercase()));
        }
        h.push_str("</tr>");
        for (e, c, cells) in &self.rows {
            let best = Self::best(cells);
            let _ = write!(h, "<tr><td>{}</td><td>{}</td>", esc(e), esc(c));
            for (i, (lines, _)) in cells.iter().enumerate() {
                let text: Vec<String> = lines.iter().map(|l| esc(l)).collect();
                let body = text.join("<br>");
                if Some(i) == best {
                    let _ = write!(h, "<td><b>{body}</b></td>");
                } else {
                    let _ = write!(h, "<td>{body}</td>");
                }
            }
            h.push_str("</tr>");
        }
        h.push_str("</table>");
        h
    }

    /// As a Markdown table.
    pub fn markdown(&self) -> String {
        let mut m = format!(
            "| experiment | change | {} |\n|---|---|{}\n",
            self.algorithms.iter().map(|a| a.to_uppercase()).collect::<Vec<_>>().join(" | "),
            "---|".repeat(self.algorithms.len())
        );
        for (e, c, cells) in &self.rows {
            let best = Self::best(cells);
            let cols: Vec<String> = cells
                .iter()
                .enumerate()
                .map(|(i, (lines, _))| {
                    let t = lines.join("<br>");
                    if Some(i) == best {
                        format!("**{t}**")
                    } else {
                        t
                    }
                })
                .collect();
            let _ = writeln!(m, "| {e} | {c} | {} |", cols.join(" | "));
        }
        m
    }
}
