//! `report.html`, `report.md`, `metrics.csv` and `plots/` from a results folder alone.

mod data;
mod figures;
mod html;

use std::path::Path;

pub use data::{summarize, MetricRow, ReportData, Summary};

use crate::fsutil::write_atomic;
use crate::BenchError;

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
pub fn write_report(dir: &Path) -> Result<ReportFiles, BenchError> {
    let data = ReportData::load(dir)?;
    let figs = figures::all(&data)?;
    let plots = dir.join("plots");
    for f in &figs {
        write_atomic(&plots.join(format!("{}.png", f.name)), &f.png)?;
        write_atomic(&plots.join(format!("{}.svg", f.name)), f.svg.as_bytes())?;
    }
    let rows = data.metric_rows();
    let summaries = summarize(&rows, &data.metrics_config);
    write_atomic(&dir.join("metrics.csv"), &data::metrics_csv(&rows)?)?;
    write_atomic(
        &dir.join("report.md"),
        html::markdown(&data, &summaries, &figs).as_bytes(),
    )?;
    let html_path = dir.join("report.html");
    write_atomic(&html_path, html::html(&data, &summaries, &figs).as_bytes())?;
    Ok(ReportFiles {
        html: html_path,
        runs: data.runs.len(),
        unfinished: data
            .runs
            .iter()
            .filter(|r| r.status != crate::store::Status::Done)
            .count(),
    })
}
