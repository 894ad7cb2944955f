//! `transfer-bench claims`: the claims of results folders judged, as one Markdown table; with
//! `--check` or `--write`, the table kept in a document between marker comments (how
//! docs/reproduction.md's verdict table is generated and checked in CI).

use std::path::PathBuf;

use anyhow::{bail, Context};

/// Judge the claims of results folders and print them as one table.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  transfer-bench claims reproduction/fig2a reproduction/fig4a-10seeds\n  transfer-bench claims reproduction/* --check docs/reproduction.md\nThe document holds the table between the lines `<!-- claims:begin -->` and `<!-- claims:end -->`;\n--write replaces it, --check fails when it differs."
)]
pub struct Args {
    /// Results folders (their plan.json holds the claims, from the spec's [[claim]] tables).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Fail unless this document's claims block equals the table.
    #[arg(long, conflicts_with = "write")]
    check: Option<PathBuf>,
    /// Replace this document's claims block with the table.
    #[arg(long)]
    write: Option<PathBuf>,
}

const BEGIN: &str = "<!-- claims:begin -->";
const END: &str = "<!-- claims:end -->";

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut folders = Vec::new();
    for dir in &a.dirs {
        let store = tb_results::Store::new(dir);
        store.check_undamaged(&store.plan()?)?;
        let judged = tb_report::claims::judge_folder(dir)?;
        if !judged.is_empty() {
            folders.push((dir.display().to_string(), judged));
        }
    }
    let table = tb_report::claims::markdown_table(&folders);
    let Some(doc) = a.check.as_ref().or(a.write.as_ref()) else {
        print!("{table}");
        return Ok(());
    };
    let text = std::fs::read_to_string(doc).with_context(|| format!("{}", doc.display()))?;
    let (Some(b), Some(e)) = (text.find(BEGIN), text.find(END)) else {
        bail!(
            "{}: no claims block; add the lines `{BEGIN}` and `{END}` where the table goes",
            doc.display()
        );
    };
    if e < b {
        bail!("{}: `{END}` comes before `{BEGIN}`", doc.display());
    }
    let current = text[b + BEGIN.len()..e].trim();
    if a.check.is_some() {
        if current != table.trim() {
            bail!("{}: the claims table differs from the judged claims; rerun `transfer-bench claims {} --write {}`", doc.display(), a.dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(" "), doc.display());
        }
        eprintln!("{}: the claims table is current ({} folder(s))", doc.display(), folders.len());
        return Ok(());
    }
    let new = format!("{}{BEGIN}\n{}\n{}", &text[..b], table.trim(), &text[e..]);
    tb_results::json::write_atomic(doc, new.as_bytes())?;
    eprintln!("{}: claims table written ({} folder(s))", doc.display(), folders.len());
    Ok(())
}
