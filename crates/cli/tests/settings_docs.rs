//! The settings tables of docs/spec.md are the ones the code declares (`tb_util::settings!`):
//! a field added, renamed or given another default fails here until the docs say so.

use tb_results::{LoopConfig, MetricsConfig};
use tb_util::settings::Settings;

#[test]
fn the_spec_docs_hold_the_declared_settings_tables() {
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/spec.md"))
        .unwrap();
    for (table, what) in
        [(LoopConfig::doc_table(), "[loop]"), (MetricsConfig::doc_table(), "[report]")]
    {
        assert!(docs.contains(&table), "docs/spec.md lacks the {what} table as declared:\n{table}");
    }
}
