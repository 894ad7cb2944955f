//! # tb-report
//!
//! The analysis side of transfer-bench: learning curves ([`curve`]), the transfer metrics
//! ([`metrics`]), rliable-grade statistics ([`stats`]), plots ([`plot`]) and the report
//! (`report.html`, `report.md`, `metrics.csv`, `plots/`). It reads a results folder alone
//! (plan.json holds the roles, pairings and report settings) and depends on neither MuJoCo nor
//! the agents, so it works on results made on a cluster, by a colleague or by a Python agent.
//!
//! ```no_run
//! let files = tb_report::write_report(std::path::Path::new("results/fig4a-x0.1"))?;
//! println!("{} runs: {}", files.runs, files.html.display());
//! # Ok::<(), tb_results::ResultsError>(())
//! ```
#![warn(missing_docs)]

pub mod claims;
pub mod clips;
pub mod curve;
mod data;
mod detection;
mod diagnostics;
pub mod escape;
pub mod exact;
mod figures;
pub mod format;
mod html;
pub mod metrics;
pub mod plot;
mod profile;
mod render;
mod sections;
pub mod stats;
pub mod stuck;
pub mod student;

use std::path::Path;

pub use data::{summarize, MetricRow, ReportData, RunData, Summary};
pub use figures::condition_colors;
use tb_results::json::write_atomic;
use tb_results::ResultsError;

/// What `write_report` produced.
#[derive(Debug, Clone)]
pub struct ReportFiles {
    /// The HTML report.
    pub html: std::path::PathBuf,
    /// Number of runs reported.
    pub runs: usize,
    /// Runs not done.
    pub unfinished: usize,
}

/// Writes the report of results folder `dir` into it.
pub fn write_report(dir: &Path) -> Result<ReportFiles, ResultsError> {
    write_report_with(dir, false)
}

/// [`write_report`]; with `allow_damaged`, phases whose results are damaged
/// ([`tb_results::complete`]) make their runs "not done" instead of stopping the report.
pub fn write_report_with(dir: &Path, allow_damaged: bool) -> Result<ReportFiles, ResultsError> {
    if !allow_damaged {
        let store = tb_results::Store::new(dir);
        store.check_undamaged(&store.plan()?)?;
    }
    let data = ReportData::load(dir)?;
    let figs = render::all(&data)?;
    let plots = dir.join("plots");
    for f in &figs {
        write_atomic(&plots.join(format!("{}.png", f.name)), &f.png)?;
        write_atomic(&plots.join(format!("{}.svg", f.name)), f.svg.as_bytes())?;
    }
    let rows = data.metric_rows();
    let summaries = summarize(&rows);
    write_atomic(&dir.join("metrics.csv"), &data::metrics_csv(&rows)?)?;
    write_atomic(&dir.join("report.md"), html::markdown(&data, &summaries, &figs).as_bytes())?;
    let html_path = dir.join("report.html");
    write_atomic(&html_path, html::html(&data, &summaries, &figs).as_bytes())?;
    Ok(ReportFiles {
        html: html_path,
        runs: data.runs.len(),
        unfinished: data.runs.iter().filter(|r| r.status != tb_results::Status::Done).count(),
    })
}
