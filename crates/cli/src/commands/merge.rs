//! `transfer-bench merge`: joins results folders of the same plan run separately (shards on
//! two clusters, seeds run on different days) into one that `report` and `run` treat as if one
//! machine had written it.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use tb_bench::{runner, shard};
use tb_results::{Damage, NodeStatus, Plan, Status, Store};

/// Join results folders of the same spec and scale into OUT.
#[derive(clap::Args)]
#[command(after_help = "Example:
  transfer-bench merge results/fig4a cluster-a/fig4a cluster-b/fig4a
  transfer-bench report results/fig4a
Each tree of the plan (a source phase and the phases forked from it) is taken whole from the
folder where it got furthest (most phases finished, then most steps; OUT itself, then the
folders in the order given, win a tie). Folders of different plans are refused. OUT may be new, or one
of the folders (then the others are merged into it); checkpoints are copied, so `run` can go
on from OUT.")]
pub struct Args {
    /// The merged folder.
    out: PathBuf,
    /// The folders to join.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Leave out phases whose results are damaged in every folder (listed), instead of
    /// stopping; `run` on OUT then retrains them.
    #[arg(long)]
    allow_damaged: bool,
}

/// How far a node got: ended (done/diverged), and steps.
fn progress(s: &NodeStatus) -> (bool, u64) {
    (matches!(s.status, Status::Done | Status::Diverged), s.phase_step)
}

/// How far node `id` got in folder `s`: a damaged node counts as not started (and is
/// returned, to be named).
fn node_progress(
    s: &Store,
    plan: &Plan,
    id: &str,
) -> anyhow::Result<((bool, u64), Option<Damage>)> {
    let node = plan.node(id).context("a node of the plan")?;
    if let Some(d) = s.damage(plan, node)? {
        return Ok(((false, 0), Some(d)));
    }
    Ok((progress(&s.node_status(id)?), None))
}

/// How far each node of a tree got in one folder (ended, steps).
type Progress = Vec<(bool, u64)>;

/// What [`merge_trees`] did: phases taken from each folder, phases whose evaluations differ
/// between folders, phases damaged in every folder that has them.
type Merged = (Vec<usize>, Vec<String>, Vec<Damage>);

/// Copies each tree of `plan` whole into `out` from the folder where it got furthest (a
/// phase forked from a parent is kept with that parent).
fn merge_trees(plan: &Plan, plans: &[(Store, Plan)], out: &Store) -> anyhow::Result<Merged> {
    let mut taken = vec![0usize; plans.len()];
    let mut differ = Vec::new();
    let mut damaged: Vec<Damage> = Vec::new();
    for tree in shard::all_trees(plan) {
        // The best folder so far: its index, how far each node got, its damaged nodes.
        let mut best: Option<(usize, Progress, Vec<Damage>)> = None;
        let mut seen: Vec<Damage> = Vec::new();
        for (i, (s, _)) in plans.iter().enumerate() {
            let mut p = Vec::new();
            let mut bad = Vec::new();
            for id in &tree.nodes {
                let (prog, d) = node_progress(s, plan, id)?;
                p.push(prog);
                bad.extend(d);
            }
            let score = |p: &[(bool, u64)]| {
                (p.iter().filter(|x| x.0).count(), p.iter().map(|x| x.1).sum::<u64>())
            };
            seen.extend(bad.iter().cloned());
            match &best {
                Some((b, bp, _)) if score(&p) <= score(bp) => {
                    // The same tree finished in two folders: the same plan and seed should
                    // give the same numbers.
                    if score(&p) == score(bp) && p.iter().all(|x| x.0) {
                        for id in &tree.nodes {
                            let evals =
                                |s: &Store| std::fs::read(s.node_dir(id).join("evals.json")).ok();
                            if evals(s) != evals(&plans[*b].0) {
                                differ.push(id.clone());
                            }
                        }
                    }
                }
                _ => best = Some((i, p, bad)),
            }
        }
        let Some((i, p, bad)) = best else { continue };
        // A damaged phase is named unless another folder has it whole.
        damaged.extend(seen.into_iter().filter(|d| {
            let k = tree.nodes.iter().position(|n| *n == d.node);
            k.is_some_and(|k| !p[k].0)
        }));
        if p.iter().all(|x| *x == (false, 0)) {
            continue; // nowhere started
        }
        let src = &plans[i].0;
        taken[i] += tree.nodes.len();
        for id in &tree.nodes {
            let (from, to) = (src.node_dir(id), out.node_dir(id));
            // A damaged copy is left behind: OUT then has the phase as not started.
            if !from.exists() || bad.iter().any(|d| d.node == *id) {
                continue;
            }
            copy_tree(&from, &to)
                .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
        }
    }
    damaged.dedup();
    Ok((taken, differ, damaged))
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

/// The plan of each folder to merge; they must be one plan (spec and scale), and OUT, if it
/// holds one, the same.
fn read_plans(a: &Args) -> anyhow::Result<Vec<(Store, Plan)>> {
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
    let plan = &plans[0].1;
    if let Some(old) = Store::new(&a.out).read_plan()? {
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
    Ok(plans)
}

/// `transfer-bench merge`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut plans = read_plans(&a)?;
    let plan = plans[0].1.clone();
    let out = Store::new(&a.out);
    if out.read_plan()?.is_none() {
        runner::refuse_foreign(&a.out)?;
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
    // OUT's own results count too (first, so that they win a tie), unless it is an input.
    let kept_own =
        out.read_plan()?.is_some() && !plans.iter().any(|(s, _)| same_dir(&s.dir, &out.dir));
    if kept_own {
        plans.insert(0, (Store::new(&a.out), plan.clone()));
    }
    // The merged folder is built beside OUT and renamed into place whole: a merge that fails
    // or is killed leaves OUT as it was (and a hidden temp folder that the next merge ignores).
    let mut taken = vec![0usize; plans.len()];
    let mut differ = Vec::new();
    tb_util::fs::write_dir_atomic(&a.out, |tmp| -> anyhow::Result<()> {
        let staged = Store::new(tmp);
        staged.write_plan(&plan, &spec)?;
        let damaged;
        (taken, differ, damaged) = merge_trees(&plan, &plans, &staged)?;
        if !damaged.is_empty() {
            let list: Vec<String> = damaged.iter().map(|d| format!("  {d}")).collect();
            if !a.allow_damaged {
                bail!(
                    "{} phase(s) are damaged in every folder that has them (ended, but results are missing or changed); nothing was written:\n{}\npass --allow-damaged to merge without them (`run` on OUT then redoes them)",
                    damaged.len(),
                    list.join("\n")
                );
            }
            eprintln!("left out {} damaged phase(s):\n{}", damaged.len(), list.join("\n"));
        }
        for r in &plan.runs {
            staged.write_run_logs(r, plan.loop_config.tensorboard)?;
            staged.write_manifest(&plan, r)?;
        }
        Ok(())
    })?;
    for (i, (s, _)) in plans.iter().enumerate() {
        eprintln!("  {} phases from {}", taken[i], s.dir.display());
    }
    let total: usize = taken.iter().sum();
    eprintln!(
        "merged {} folder(s) into {}{}: {total} of {} phases have results; `transfer-bench report {}` draws the report",
        a.dirs.len(),
        a.out.display(),
        if kept_own { " (beside its own results)" } else { "" },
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
