//! What the plug-in tests share: a compiled spec trained and reported in a fresh folder.

use tb_bench::plan::Compiled;
use tb_bench::runner::{self, RunOptions};
use tb_report::ReportFiles;
use tb_results::Store;

/// Trains every node of `compiled` (from spec `text`) in a fresh folder with two jobs, checks
/// that every node finished, and writes the report: the folder, its store and the report.
pub fn run_and_report(compiled: &Compiled, text: &str) -> (tempfile::TempDir, Store, ReportFiles) {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let _lock = runner::lock(&store.dir, None).unwrap();
    runner::prepare(&store, &compiled.plan, text, false, None).unwrap();
    let opts = RunOptions { jobs: 2, progress: false, stop: Default::default(), only: None };
    let summary = runner::run(compiled, &store, &opts).unwrap();
    let nodes = compiled.plan.nodes.len();
    assert_eq!((summary.done, summary.failed.len()), (nodes, 0), "{summary:?}");
    let files = tb_report::write_report(dir.path()).unwrap();
    assert_eq!(files.unfinished, 0);
    (dir, store, files)
}
