//! What a careless or hostile user can do to a results folder from the command line (issue
//! 20): no write leaves the folder, a foreign folder is never overwritten, a finished phase
//! whose results were lost is redone (never taken as done), and a failed or killed `merge`
//! leaves nothing that reads as valid.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{bin, root, tmp_dir};

fn tmp(name: &str) -> PathBuf {
    tmp_dir("hardening", name)
}

fn run_cmd(args: &[&str], dir: &Path) -> Output {
    bin().args(args).current_dir(dir).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() && !p.is_symlink() {
                stack.push(p.clone());
            }
            out.push(p.strip_prefix(dir).unwrap().display().to_string());
        }
    }
    out.sort();
    out
}

/// The tiny fig4a (1 seed, two algorithms, three masses) at `--scale 0.01` into `out`.
fn tiny_run(dir: &Path, out: &str) -> Output {
    let spec = root().join("experiments/paper/fig4a.toml");
    run_cmd(&["run", spec.to_str().unwrap(), "--scale", "0.01", "--quiet", "--out", out], dir)
}

fn export_rows(dir: &Path, folder: &str) -> (bool, usize) {
    let o = run_cmd(&["export", folder, "-o", "rows.csv"], dir);
    let n = std::fs::read_to_string(dir.join("rows.csv")).map_or(0, |t| t.lines().count());
    let _ = std::fs::remove_file(dir.join("rows.csv"));
    (o.status.success(), n)
}

#[test]
fn names_that_would_leave_the_results_folder_are_refused_before_anything_is_written() {
    let d = tmp("names");
    let work = d.join("work");
    std::fs::create_dir_all(&work).unwrap();
    std::fs::write(d.join("report.md"), "mine").unwrap();
    let text = std::fs::read_to_string(root().join("experiments/paper/fig4a.toml")).unwrap();
    for name in ["..", "/abs/path", "../escape", "", ".", "a/b", "a\\nb"] {
        let spec = work.join("s.toml");
        std::fs::write(&spec, text.replace("name = \"fig4a\"", &format!("name = \"{name}\"")))
            .unwrap();
        let o = run_cmd(&["run", "s.toml", "--scale", "0.01", "--quiet"], &work);
        assert_eq!(o.status.code(), Some(2), "name {name:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("a name becomes a path"), "{name:?}: {}", stderr(&o));
    }
    assert_eq!(files(&work), vec!["s.toml"], "nothing was written");
    assert_eq!(std::fs::read_to_string(d.join("report.md")).unwrap(), "mine");
    assert!(!Path::new("/abs/path").exists());
}

#[test]
fn run_out_refuses_a_folder_that_is_not_a_results_folder() {
    let d = tmp("foreign");
    let mine = d.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("report.md"), "my notes").unwrap();
    let o = tiny_run(&d, "mine");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds no plan.json, so it is not a results folder"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(mine.join("report.md")).unwrap(), "my notes");
    // An empty folder is fine.
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let o = tiny_run(&d, "empty");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_finished_phase_whose_results_were_lost_is_redone_and_everything_else_names_it() {
    let d = tmp("lost");
    assert!(tiny_run(&d, "out").status.success());
    let (_, full) = export_rows(&d, "out");
    let out = d.join("out");
    let first = |k: usize| -> PathBuf {
        let mut nodes: Vec<PathBuf> =
            std::fs::read_dir(out.join("nodes")).unwrap().map(|e| e.unwrap().path()).collect();
        nodes.sort();
        nodes[k].clone()
    };
    let whole = std::fs::read(d.join("out/metrics.csv")).unwrap();
    // (what is done to a finished node, whether its checkpoint goes too)
    let damages: [(&str, bool); 4] = [
        ("truncate evals", false),
        ("drop evals", true),
        ("delete evals", false),
        ("truncate train", true),
    ];
    for (k, (what, no_checkpoint)) in damages.iter().enumerate() {
        let node = first(k);
        let evals = node.join("evals.json");
        match *what {
            "truncate evals" => {
                let t = std::fs::read(&evals).unwrap();
                std::fs::write(&evals, &t[..t.len() / 2]).unwrap();
            }
            "drop evals" => {
                let mut v: Vec<serde_json::Value> =
                    serde_json::from_slice(&std::fs::read(&evals).unwrap()).unwrap();
                v.truncate(v.len() - 3);
                std::fs::write(&evals, serde_json::to_vec(&v).unwrap()).unwrap();
            }
            "delete evals" => std::fs::remove_file(&evals).unwrap(),
            _ => {
                let train = node.join("train.csv");
                let t = std::fs::read_to_string(&train).unwrap();
                let keep: Vec<&str> = t.lines().take(3).collect();
                std::fs::write(&train, keep.join("\n") + "\n").unwrap();
            }
        }
        if *no_checkpoint {
            std::fs::remove_dir_all(node.join("checkpoint")).unwrap();
        }
        for cmd in
            [&["report", "out"][..], &["export", "out"], &["status", "out"], &["merge", "m", "out"]]
        {
            let o = run_cmd(cmd, &d);
            assert_eq!(o.status.code(), Some(2), "{what}: {cmd:?} must refuse: {}", stderr(&o));
            let e = stderr(&o);
            assert!(
                e.contains("damaged") && e.contains(node.file_name().unwrap().to_str().unwrap()),
                "{what}: {cmd:?}: {e}"
            );
        }
        assert!(!d.join("m").join("plan.json").exists(), "a refused merge writes nothing");
        // Told to go on, export leaves the damaged phase out and says so by its count.
        let o = run_cmd(&["export", "out", "--allow-damaged", "-o", "partial.csv"], &d);
        assert!(o.status.success(), "{}", stderr(&o));
        // The advice of the error leads to a whole folder: rerun the spec.
        let o =
            run_cmd(&["run", "out/spec.toml", "--out", "out", "--scale", "0.01", "--quiet"], &d);
        assert!(o.status.success(), "{what}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("changed after the phase ended")
                || stderr(&o).contains("is missing")
                || stderr(&o).contains("rows at steps"),
            "{what}: {}",
            stderr(&o)
        );
        assert_eq!(export_rows(&d, "out"), (true, full), "{what}: every row is back");
        assert_eq!(
            std::fs::read(d.join("out/metrics.csv")).unwrap(),
            whole,
            "{what}: the same numbers"
        );
    }
}

#[test]
fn a_failed_or_killed_merge_leaves_nothing_that_reads_as_valid() {
    let d = tmp("merge");
    assert!(tiny_run(&d, "a").status.success());
    let (_, full) = export_rows(&d, "a");
    // A bad folder among the inputs: nothing is written.
    std::fs::create_dir_all(d.join("bad")).unwrap();
    let o = run_cmd(&["merge", "m", "a", "bad"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!d.join("m/plan.json").exists());
    let (ok, _) = export_rows(&d, "m");
    assert!(!ok, "export of a failed merge's folder must fail");
    // Killed at any moment: OUT is absent (or not a results folder) or whole.
    for delay_ms in [0u64, 5, 10, 20, 40, 80, 160] {
        let _ = std::fs::remove_dir_all(d.join("k"));
        let mut child = bin()
            .args(["merge", "k", "a"])
            .current_dir(&d)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        child.wait().unwrap();
        if d.join("k/plan.json").exists() {
            assert_eq!(export_rows(&d, "k"), (true, full), "killed after {delay_ms} ms");
        } else {
            assert!(!export_rows(&d, "k").0, "killed after {delay_ms} ms: no plan, no export");
        }
    }
    // Merging one folder says so.
    let o = run_cmd(&["merge", "one", "a"], &d);
    assert!(stderr(&o).contains("merged 1 folder(s)"), "{}", stderr(&o));
}

#[test]
fn export_never_overwrites_the_folders_own_files_and_a_swapped_plan_is_noted() {
    let d = tmp("export");
    assert!(tiny_run(&d, "out").status.success());
    // The training before the change is shared by each seed's changed conditions: its rows
    // are listed under each, and marked `duplicate` under every run after the first.
    let o = run_cmd(&["export", "out", "-o", "rows.csv"], &d);
    assert!(stderr(&o).contains("marked `duplicate`"), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("rows.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",return,length,node,duplicate"));
    let mut first_run: std::collections::HashMap<String, String> = Default::default();
    let mut repeats = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (run, phase, node, dup) = (f[0], f[5], f[13], f[14]);
        let first = first_run.entry(node.to_string()).or_insert_with(|| run.to_string());
        assert_eq!(dup == "true", first != run, "{line}");
        if dup == "true" {
            assert_eq!(phase, "pre", "only the shared phase repeats: {line}");
            repeats += 1;
        }
    }
    assert!(repeats > 0, "fig4a's pre-change phase is shared");
    let plan = std::fs::read(d.join("out/plan.json")).unwrap();
    let o = run_cmd(&["export", "out", "-o", "out/plan.json"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("out/plan.json")).unwrap(), plan);
    // Another plan's plan.json swapped in: the report says what it leaves out.
    let other = root().join("experiments/paper/fig4b.toml");
    let o = run_cmd(
        &["run", other.to_str().unwrap(), "--scale", "0.001", "--quiet", "--out", "other"],
        &d,
    );
    assert!(o.status.success() || o.status.code() == Some(1), "{}", stderr(&o));
    std::fs::copy(d.join("other/plan.json"), d.join("out/plan.json")).unwrap();
    let o = run_cmd(&["report", "out", "--allow-damaged"], &d);
    assert!(stderr(&o).contains("that plan.json"), "{}", stderr(&o));
    // --jobs 0 is refused.
    let o = run_cmd(&["run", "x.toml", "--jobs", "0"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("at least 1"), "{}", stderr(&o));
}
