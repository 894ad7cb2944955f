//! The report as one self-contained HTML file (plots inline) and as Markdown.

use std::fmt::Write;

use super::data::{ReportData, Summary};
use crate::escape::{escape as esc, prose};
use crate::format::{duration as fmt_duration, tally};
use crate::render::RenderedFigure;
use crate::sections;
use crate::stats;
use tb_results::store::versions;
use tb_results::{Comparison, Convention, Status};

/// (convention, metric, column title) per comparison.
fn columns(comparison: Option<Comparison>) -> Vec<(Convention, &'static str, &'static str)> {
    match comparison {
        Some(Comparison::Transfer) => vec![
            (Convention::Strong, "jumpstart", "jumpstart (strong)"),
            (Convention::Strong, "asymptotic", "asymptotic (strong)"),
            (Convention::Strong, "time_to_threshold", "time to threshold (strong)"),
            (Convention::Strong, "transfer_ratio", "transfer ratio (strong)"),
            (Convention::Weak, "jumpstart", "jumpstart (weak)"),
            (Convention::Weak, "asymptotic", "asymptotic (weak)"),
            (Convention::Weak, "time_to_threshold", "time to threshold (weak)"),
            (Convention::Weak, "transfer_ratio", "transfer ratio (weak)"),
        ],
        Some(Comparison::Change) => vec![
            (Convention::Weak, "threshold", "threshold (spec: last k pre-change evals)"),
            (Convention::Weak, "jumpstart", "jumpstart"),
            (Convention::Weak, "asymptotic", "asymptotic"),
            (Convention::Weak, "time_to_threshold", "steps to threshold after the change"),
            (Convention::Weak, "threshold_paper", "threshold (paper: last pre-change eval)"),
            (Convention::Weak, "asymptotic_paper", "asymptotic vs the paper's threshold"),
            (Convention::Weak, "time_to_threshold_paper", "steps to the paper's threshold"),
            (Convention::Weak, "area", "area above threshold"),
            (Convention::Weak, "transfer_ratio", "transfer ratio vs scratch"),
        ],
        _ => vec![
            (Convention::Final, "jumpstart", "first evaluation"),
            (Convention::Final, "asymptotic", "final (last k evals)"),
            (Convention::Final, "area", "area under curve"),
        ],
    }
}

/// What an experiment's metrics table says while none of its runs has an evaluation.
const NO_RUN_DONE: &str = "No run of this experiment has an evaluation yet, so it has no metrics.";

/// Experiment, kind, header, rows.
type Table = (String, String, Vec<String>, Vec<Vec<String>>);

/// One table per experiment: rows (condition, algorithm), a column per metric.
fn tables(data: &ReportData, sums: &[Summary]) -> Vec<Table> {
    let mut out = Vec::new();
    for exp in data.experiments() {
        let cols = columns(data.comparison(&exp));
        let kind = data.experiment_runs(&exp).next().map_or("", |r| r.plan.kind.name()).to_string();
        let mut header = vec![
            "condition".to_string(),
            "algorithm".into(),
            "n (runs counted)".into(),
            "not counted".into(),
            "stuck".into(),
            "diverged".into(),
        ];
        header.extend(cols.iter().map(|c| c.2.to_string()));
        let mut keys: Vec<(String, String)> = Vec::new();
        for s in sums.iter().filter(|s| s.experiment == exp) {
            let k = (s.condition.clone(), s.algorithm.clone());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        let mut rows = Vec::new();
        for (cond, algo) in keys {
            let find = |conv: Convention, m: &str| {
                sums.iter().find(|s| {
                    s.experiment == exp
                        && s.condition == cond
                        && s.algorithm == algo
                        && s.convention == conv
                        && s.metric == m
                })
            };
            // The row's n is the most runs any of its metrics counts; a metric that counts
            // fewer (a threshold against a stuck baseline) says its own n.
            let group: Vec<&Summary> = sums
                .iter()
                .filter(|s| s.experiment == exp && s.condition == cond && s.algorithm == algo)
                .collect();
            let any = group.iter().max_by_key(|s| s.excluded.len()).expect("group exists");
            let n = group.iter().map(|s| s.n).max().unwrap_or(0);
            let mut row = vec![
                cond.clone(),
                algo.clone(),
                n.to_string(),
                tally(&any.excluded),
                tally(&any.stuck),
                any.diverged.to_string(),
            ];
            row.extend(cols.iter().map(|(conv, m, _)| {
                let s = find(*conv, m);
                match s {
                    Some(s) if s.n < n && s.n > 0 => {
                        format!("{} (n = {})", crate::data::cell(Some(s)), s.n)
                    }
                    _ => crate::data::cell(s),
                }
            }));
            rows.push(row);
        }
        out.push((exp, kind, header, rows));
    }
    out
}

/// For each pair of algorithms (in plan order), the probability that the first beats the
/// second on the final performance, tasks = conditions.
fn improvement(data: &ReportData, exp: &str) -> Vec<String> {
    let mut algos: Vec<&str> = Vec::new();
    for r in data.experiment_runs(exp) {
        if !algos.contains(&r.plan.algo.as_str()) {
            algos.push(&r.plan.algo);
        }
    }
    let mut out = Vec::new();
    for (i, a) in algos.iter().enumerate() {
        for b in &algos[i + 1..] {
            out.extend(improvement_of(data, exp, a, b));
        }
    }
    out
}

/// The probability that algorithm `x` beats `y` on the final performance in `exp`.
fn improvement_of(data: &ReportData, exp: &str, x: &str, y: &str) -> Option<String> {
    let k = data.metrics_config.asymptote_k;
    let all = crate::profile::finals(data, exp);
    let of = |a: &str| all.iter().find(|f| f.0 == a).map(|f| f.1.clone()).unwrap_or_default();
    // The conditions where both have runs counted.
    let (xs, ys): (Vec<Vec<f64>>, Vec<Vec<f64>>) =
        of(x).into_iter().zip(of(y)).filter(|(a, b)| !a.is_empty() && !b.is_empty()).unzip();
    if xs.is_empty() {
        return None;
    }
    // With one run of each per condition, P(X > Y) is 0, ½ or 1 by construction and its
    // bootstrap interval a point: neither says anything about the algorithms.
    if xs.iter().chain(&ys).all(|v| v.len() == 1) {
        return Some(format!("P({} > {}): not computed, with one run of each per condition (n = 1): a single comparison is not a probability and has no interval", x.to_uppercase(), y.to_uppercase()));
    }
    let iv = stats::probability_of_improvement_interval(
        &xs,
        &ys,
        data.metrics_config.bootstrap_reps,
        data.metrics_config.bootstrap_seed,
    );
    let runs = |v: &[Vec<f64>]| v.iter().map(Vec::len).sum::<usize>();
    Some(format!("P({} > {}) on the final performance (mean of the last {k} evaluations of the last phase; runs stuck before the change not counted), averaged over {} condition(s), n = {} and {} runs: {:.2} [{:.2}, {:.2}]", x.to_uppercase(), y.to_uppercase(), xs.len(), runs(&xs), runs(&ys), iv.point, iv.lo, iv.hi))
}

fn missing(data: &ReportData) -> Vec<String> {
    data.runs
        .iter()
        .filter(|r| !matches!(r.status, Status::Done | Status::Diverged))
        .map(|r| {
            let total: u64 = r.plan.phases.iter().map(|p| p.steps).sum();
            let err = r.error.as_deref().map(|e| format!(": {e}")).unwrap_or_default();
            format!("{} is {:?} ({} of {} steps){err}", r.plan.id, r.status, r.steps_done, total)
                .replace("Pending", "pending")
                .replace("Running", "unfinished")
        })
        .collect()
}

const HOW_TO_READ: &str = "Each curve is the mean evaluation return across seeds (10 episodes without exploration noise per evaluation), with a shaded 95% interval of the mean. Multi-task plots use the strong-transfer x-axis: the source task's steps count, so the transfer curve starts at the dashed transfer line and the baseline (trained from scratch on the target) is compared at equal total steps. Dynamics-change plots show the training before the change, the change, and each changed condition after it; the dotted horizontal lines are the threshold (the performance before the change: the mean of the last k evaluations, and the paper's definition, the last evaluation, when k > 1). Jumpstart is the first evaluation after the transfer minus the reference's (the baseline's at the same step, or the threshold); asymptotic is the mean of the last k evaluations minus the reference's; time to threshold is the first step where the curve reaches the threshold; the transfer ratio compares areas under the curves above a common floor (docs/metrics.md). Intervals in the tables are 95% Student-t intervals of the mean across seeds (their coverage holds at 3 seeds, where a percentile bootstrap's does not; docs/metrics.md); n is the number of runs counted, and one run has no interval. A phase is stuck when its actor's gradient is exactly 0, or its evaluations are identical to the last digit, over its last evaluations (docs/metrics.md). Stuck phases are named in the Runs table and drawn as thin dotted lines; a dynamics-change run stuck before the change has no threshold and is not counted in the aggregates, and against a stuck multi-task baseline the threshold metrics are not counted; both are listed under \"not counted\" with why, and the \"stuck\" column counts every run with something stuck (its own phases, or its baseline). Diverged runs are counted. Nothing is dropped silently.";

/// How to read the detection table.
const DETECTION: &str = "The change happens at a step drawn per seed and not told to the agent; the detector sees only the agent's transitions and returns. Delay: env steps from the change to the first alarm at or after it, within the horizon (the steps after the change); a miss counts as the whole horizon in the median and the 90th percentile. False alarms: alarms before the change, and every alarm of a control run (no change), per million steps watched; first false alarms: each run's first, per million steps watched until it (later alarms cluster after the first one's transfer, so only this count has independent events). Intervals: the median's is distribution-free (order statistics), at least 95% or, with too few runs for that, the sample's range with its coverage in parentheses; the rates' are exact Poisson; the costs against the oracle are Student-t intervals of the mean. The oracle alarms exactly at the change: the paper's informed procedure, the reference of every other row.";

/// What only the HTML page has.
const HOW_TO_READ_HTML: &str = "Hovering over a point shows its values (run, step, return); \"show each seed\" adds every run's own line beside the mean.";

/// `mujoco 3.17.0, ...`: the versions of what made the report, as words.
fn versions_line() -> String {
    let v = versions();
    let pairs = v.as_object().into_iter().flatten();
    pairs
        .map(|(k, v)| format!("{k} {}", v.as_str().unwrap_or_default()))
        .collect::<Vec<_>>()
        .join(", ")
}

fn header_lines(data: &ReportData) -> Vec<String> {
    let done = data.runs.iter().filter(|r| r.status == Status::Done).count();
    let diverged = data.runs.iter().filter(|r| r.status == Status::Diverged).count();
    vec![
        format!("spec `{}`, plan {}, scale {}", data.plan.name, data.plan.hash, data.plan.scale),
        format!("{} runs: {done} done, {diverged} diverged, {} not finished; {} training phases; training wall time {} (sum over jobs)", data.runs.len(), data.runs.len() - done - diverged, data.plan.nodes.len(), fmt_duration(data.wall_s)),
        format!("versions: {}", versions_line()),
    ]
}

/// The page's style: figures are drawn no wider than the page's content (1200 px), so their
/// text (12 px and up) is never smaller than the page's small text (captions, 12 px).
const CSS: &str = "body{font-family:sans-serif;font-size:15px;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:14px;display:block;max-width:100%;overflow-x:auto}\
td,th{border:1px solid #ccc;padding:4px 5px;text-align:right}td:first-child,td:nth-child(2){text-align:left}\
th{background:#f3f3f3}caption{text-align:left;font-weight:bold;padding:4px 0}\
.settings{display:flex;flex-wrap:wrap;gap:0 2em;align-items:flex-start}.settings td{text-align:left}\
tr.changed td{background:#fff3c4;font-weight:bold}tr.changed td:last-child{font-weight:normal}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}figcaption{font-size:12px;color:#444}\
pre{background:#f6f6f6;padding:1em;overflow-x:auto;white-space:pre}.warn{color:#b00}\
svg .seed{display:none}input.seeds:checked+label+figure svg .seed{display:inline}label{font-size:13px}";

/// A table with a header row, cells escaped.
fn html_table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut h = String::from("<table><tr>");
    for c in header {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr>");
    for r in rows {
        h.push_str("<tr>");
        for c in r {
            let _ = write!(h, "<td>{}</td>", prose(c));
        }
        h.push_str("</tr>");
    }
    h.push_str("</table>");
    h
}

/// The HTML report.
pub fn html(data: &ReportData, sums: &[Summary], figs: &[RenderedFigure]) -> String {
    let metric_rows = data.metric_rows();
    let mut h = String::new();
    let _ = write!(h, "<!doctype html><html><head><meta charset=\"utf-8\"><title>transfer-bench: {}</title><style>body{{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}}{CSS}</style></head><body>", esc(&data.plan.name));
    let _ = write!(h, "<h1>transfer-bench report: {}</h1>", esc(&data.plan.name));
    for l in header_lines(data) {
        let _ = write!(h, "<p>{}</p>", prose(&l));
    }
    let miss = missing(data);
    if !miss.is_empty() {
        let _ = write!(h, "<h2 class=\"warn\">Missing: {} run(s) not done</h2><p>Rerun the same <code>transfer-bench run</code> command to resume.</p><ul>", miss.len());
        for m in miss {
            let _ = write!(h, "<li>{}</li>", prose(&m));
        }
        h.push_str("</ul>");
    }
    let _ = write!(
        h,
        "<h2>How to read this report</h2><p>{} {}</p>",
        prose(HOW_TO_READ),
        prose(HOW_TO_READ_HTML)
    );
    for table in tables(data, sums) {
        experiment_html(&mut h, data, figs, &metric_rows, &table);
    }
    let judged = crate::claims::judge_all(data, &metric_rows);
    if !judged.is_empty() {
        let rows: Vec<Vec<String>> = judged.iter().map(|j| j.cells()).collect();
        let _ = write!(
            h,
            "<h2>Claims</h2><p>{}</p>{}",
            prose(crate::claims::HOW_TO_READ),
            html_table(&crate::claims::header(), &rows)
        );
    }
    if let Some(board) = sections::leaderboard(data, sums) {
        let _ = write!(h, "<h2>Leaderboard: dynamics changes</h2><p>Per env and change, each algorithm's jumpstart, steps to the threshold after the change and asymptotic performance (against the spec's threshold; means across seeds with 95% Student-t intervals). The highest final return of a row (asymptote plus that algorithm's threshold) is in bold.</p>{}", board.html());
    }
    let _ = write!(h, "<h2>Runs</h2>{}", sections::runs_html(data));
    let _ = write!(h, "<h2>Settings</h2><p>Values that differ from the defaults are highlighted, with the default beside them.</p>{}", sections::settings_html(data));
    let _ = write!(h, "<h2>Spec</h2><pre>{}</pre>", esc(&data.spec_text));
    h.push_str("<p>Per-run data: <code>runs/&lt;run&gt;/evals.csv</code>, per-run metrics: <code>metrics.csv</code>, plots: <code>plots/</code>.</p></body></html>");
    h
}

/// One experiment's section of the HTML report: its figures, clips, metrics table and notes.
fn experiment_html(
    h: &mut String,
    data: &ReportData,
    figs: &[RenderedFigure],
    metric_rows: &[crate::MetricRow],
    (exp, kind, header, rows): &Table,
) {
    let _ = write!(h, "<h2>Experiment <code>{}</code> ({})</h2>", esc(exp), esc(kind));
    for f in figs.iter().filter(|f| f.experiment == *exp) {
        // Inline SVG: every point carries its values as a <title> (shown on hover), and
        // the per-seed lines can be shown with a checkbox (CSS, no script).
        let id = esc(&f.name);
        let seeds = if f.svg_raw.contains("class=\"seed\"") {
            format!("<input type=\"checkbox\" id=\"seeds-{id}\" class=\"seeds\"><label for=\"seeds-{id}\">show each seed</label>")
        } else {
            String::new()
        };
        let _ = write!(h, "<div class=\"fig\">{seeds}<figure>{}<figcaption>{} <a href=\"plots/{id}.png\">PNG</a> <a href=\"plots/{id}.svg\">SVG</a></figcaption></figure></div>", f.svg_raw, prose(&f.caption));
    }
    for c in data.clips.of(exp) {
        let (file, caption) = (esc(&c.file), prose(&crate::clips::ClipIndex::caption(c)));
        let _ = write!(h, "<div class=\"fig\"><figure><img src=\"{file}\" alt=\"{}\" loading=\"lazy\"><figcaption>{caption}</figcaption></figure></div>", esc(&c.run));
    }
    for l in data.clips.skipped_lines(exp) {
        let _ = write!(h, "<p>{}</p>", prose(&l));
    }
    if rows.is_empty() {
        let _ = write!(h, "<p>{NO_RUN_DONE}</p>");
    } else {
        h.push_str(&html_table(header, rows));
    }
    for p in improvement(data, exp).into_iter().chain(crate::profile::iqm_lines(data, exp)) {
        let _ = write!(h, "<p>{}</p>", prose(&p));
    }
    let det = crate::detection::rows(data, exp);
    if !det.is_empty() {
        let (header, rows) = crate::detection::table(&det);
        let _ = write!(
            h,
            "<h3>Detection</h3><p>{}</p>{}",
            prose(DETECTION),
            html_table(&header, &rows)
        );
    }
    let sensitivity = sections::threshold_sensitivity(data, metric_rows, exp);
    if !sensitivity.is_empty() {
        h.push_str("<h3>Threshold definitions</h3>");
        for p in sensitivity {
            let _ = write!(h, "<p>{}</p>", prose(&p));
        }
    }
}

/// The Markdown report (plots linked from `plots/`).
pub fn markdown(data: &ReportData, sums: &[Summary], figs: &[RenderedFigure]) -> String {
    let metric_rows = data.metric_rows();
    let mut m = format!("# transfer-bench report: {}\n\n", data.plan.name);
    for l in header_lines(data) {
        let _ = writeln!(m, "{l}  ");
    }
    let miss = missing(data);
    if !miss.is_empty() {
        let _ = writeln!(m, "\n## Missing: {} run(s) not done\n", miss.len());
        for x in miss {
            let _ = writeln!(m, "- {x}");
        }
    }
    let _ = writeln!(m, "\n## How to read this report\n\n{HOW_TO_READ}\n");
    for (exp, kind, header, rows) in tables(data, sums) {
        let _ = writeln!(m, "## Experiment `{exp}` ({kind})\n");
        for f in figs.iter().filter(|f| f.experiment == exp) {
            let _ = writeln!(m, "![{}](plots/{}.png)\n\n{}\n", f.name, f.name, f.caption);
        }
        for c in data.clips.of(&exp) {
            let _ = writeln!(
                m,
                "![{}]({})\n\n{}\n",
                c.run,
                c.file,
                crate::clips::ClipIndex::caption(c)
            );
        }
        for l in data.clips.skipped_lines(&exp) {
            let _ = writeln!(m, "{l}\n");
        }
        if rows.is_empty() {
            let _ = writeln!(m, "{NO_RUN_DONE}");
        } else {
            m.push_str(&crate::format::markdown_table(&header, &rows));
        }
        for p in improvement(data, &exp).into_iter().chain(crate::profile::iqm_lines(data, &exp)) {
            let _ = writeln!(m, "\n{p}");
        }
        let det = crate::detection::rows(data, &exp);
        if !det.is_empty() {
            let (header, rows) = crate::detection::table(&det);
            let _ = write!(
                m,
                "\n### Detection\n\n{DETECTION}\n\n{}",
                crate::format::markdown_table(&header, &rows)
            );
        }
        for p in sections::threshold_sensitivity(data, &metric_rows, &exp) {
            let _ = writeln!(m, "\n{p}");
        }
        m.push('\n');
    }
    let judged = crate::claims::judge_all(data, &metric_rows);
    if !judged.is_empty() {
        let rows: Vec<Vec<String>> = judged.iter().map(crate::claims::markdown_cells).collect();
        let _ = writeln!(
            m,
            "## Claims\n\n{}\n\n{}",
            crate::claims::HOW_TO_READ,
            crate::format::markdown_table(&crate::claims::header(), &rows)
        );
    }
    let _ = writeln!(
        m,
        "{}## Runs\n\n{}\n## Settings\n\n{}## Spec\n\n```toml\n{}\n```",
        sections::leaderboard(data, sums).map_or(String::new(), |b| format!(
            "## Leaderboard: dynamics changes\n\n{}\n",
            b.markdown()
        )),
        sections::runs_markdown(data),
        sections::settings_markdown(data),
        data.spec_text.trim_end()
    );
    m
}
