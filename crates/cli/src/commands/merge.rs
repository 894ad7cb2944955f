//! `transfer-bench merge`: joins results folders of the same plan run separately (shards on
//! two clusters, seeds run on different days) into one that `report` and `run` treat as if one
//! machine had written it.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use tb_bench::runner;
use tb_results::{NodeStatus, Plan, Status, Store};

/// Join results folders of the same spec and scale into OUT.
#[derive(clap::Args)]
#[command(after_help = "Example:
  transfer-bench merge results/fig4a cluster-a/fig4a cluster-b/fig4a
  transfer-bench report results/fig4a
Each phase is taken from the folder where it got furthest (finished before unfinished; the
first folder given wins a tie). Folders of different plans are refused. OUT may be new, or one
of the folders (then the others are merged into it); checkpoints are copied, so `run` can go
on from OUT.")]
pub struct Args {
    /// The merged folder.
    out: PathBuf,
    /// The folders to join.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
}

/// How far a node got: ended (done/diverged) first, then steps.
fn progress(s: &NodeStatus) -> (bool, u64) {
    (matches!(s.status, Status::Done | Status::Diverged), s.phase_step)
}

/// Copies `from` into the new folder `to`, skipping locks and temp files.
fn copy_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let name = e.file_name();
        let n = name.to_string_lossy();
        if n == ".lock" || tb_util::fs::is_temp_name(&n) {
            continue;
        }
        let kind = e.file_type()?;
        if kind.is_dir() {
            copy_tree(&e.path(), &to.join(&name))?;
        } else if kind.is_symlink() {
            std::os::unix::fs::symlink(std::fs::read_link(e.path())?, to.join(&name))?;
        } else {
            std::fs::copy(e.path(), to.join(&name))?;
        }
    }
    Ok(())
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut plans: Vec<(Store, Plan)> = Vec::new();
    for d in &a.dirs {
        let store = Store::new(d);
        let plan = store.plan()?;
        if let Some((first, p)) = plans.first() {
            if p.hash != plan.hash {
                bail!(
                    "{} holds plan {} of spec `{}` at scale {}, {} holds plan {} of `{}` at scale {}: merge joins folders of the same spec and scale only",
                    d.display(), plan.hash, plan.name, plan.scale,
                    first.dir.display(), p.hash, p.name, p.scale
                );
            }
        }
        plans.push((store, plan));
    }
    let plan = plans[0].1.clone();
    let out = Store::new(&a.out);
    if let Some(old) = out.read_plan()? {
        if old.hash != plan.hash {
            bail!(
                "{} holds plan {} of `{}`, the folders to merge plan {} of `{}`; use a new OUT",
                a.out.display(),
                old.hash,
                old.name,
                plan.hash,
                plan.name
            );
        }
    }
    // Nobody may be writing into any of them while they are merged.
    let _out_lock = runner::lock(&a.out, None)?;
    let mut locks = Vec::new();
    for (s, _) in &plans {
        if !same_dir(&s.dir, &a.out) {
            locks.push(runner::lock(&s.dir, None)?);
        }
    }
    let spec = std::fs::read_to_string(plans[0].0.dir.join("spec.toml"))
        .with_context(|| format!("cannot read {}/spec.toml", plans[0].0.dir.display()))?;
    runner::prepare(&out, &plan, &spec, false, None)?;
    let mut taken = vec![0usize; plans.len()];
    let mut differ = Vec::new();
    for n in &plan.nodes {
        let mut best: Option<(usize, NodeStatus)> = None;
        for (i, (s, _)) in plans.iter().enumerate() {
            let st = s.node_status(&n.id)?;
            if st.status == Status::Pending && st.phase_step == 0 {
                continue;
            }
            match &best {
                Some((b, bs)) if progress(&st) <= progress(bs) => {
                    // Two finished copies: the same plan and seed should give the same numbers.
                    if progress(&st).0 && progress(bs).0 {
                        let evals =
                            |s: &Store| std::fs::read(s.node_dir(&n.id).join("evals.json")).ok();
                        if evals(s) != evals(&plans[*b].0) {
                            differ.push(n.id.clone());
                        }
                    }
                }
                _ => best = Some((i, st)),
            }
        }
        let Some((i, _)) = best else { continue };
        let src = &plans[i].0;
        taken[i] += 1;
        if same_dir(&src.dir, &out.dir) {
            continue;
        }
        let to = out.node_dir(&n.id);
        tb_util::fs::write_dir_atomic(&to, |tmp| copy_tree(&src.node_dir(&n.id), tmp))
            .with_context(|| {
                format!("copying {} to {}", src.node_dir(&n.id).display(), to.display())
            })?;
    }
    for r in &plan.runs {
        out.write_run_logs(r, plan.loop_config.tensorboard)?;
        out.write_manifest(&plan, r)?;
    }
    for (i, (s, _)) in plans.iter().enumerate() {
        eprintln!("  {} phases from {}", taken[i], s.dir.display());
    }
    let total: usize = taken.iter().sum();
    eprintln!(
        "merged {} folders into {}: {total} of {} phases have results; `transfer-bench report {}` draws the report",
        plans.len(),
        a.out.display(),
        plan.nodes.len(),
        a.out.display()
    );
    if !differ.is_empty() {
        eprintln!(
            "note: {} phase(s) finished in several folders with different evaluations (other machines?); the first folder's were kept: {}",
            differ.len(),
            differ.join(", ")
        );
    }
    drop(locks);
    Ok(())
}
