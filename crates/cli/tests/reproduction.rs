//! The committed reproduction folders (reproduction/<preset>/, written by full-scale runs and
//! scripts/keep_results.sh) redraw their own report: `transfer-bench report` on a copy gives
//! report.md and metrics.csv byte for byte, without training.

mod common;

use std::path::Path;

use common::bin;

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

#[test]
fn every_committed_reproduction_redraws_its_report_byte_for_byte() {
    let root = common::root().join("reproduction");
    let entries = std::fs::read_dir(&root).expect("reproduction/ is committed");
    let mut checked = 0;
    for e in entries {
        let dir = e.unwrap().path();
        if !dir.join("plan.json").exists() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let tmp = common::tmp_dir("reproduction", &name);
        copy_tree(&dir, &tmp);
        let o = bin().arg("report").arg(&tmp).output().unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        for f in ["report.md", "metrics.csv"] {
            let (want, got) =
                (std::fs::read(dir.join(f)).unwrap(), std::fs::read(tmp.join(f)).unwrap());
            assert!(want == got, "{name}/{f}: the committed file differs from a redraw");
        }
        checked += 1;
    }
    assert!(checked >= 1, "no reproduction folder with a plan.json under {}", root.display());
}

#[test]
fn a_one_seed_report_gives_no_interval_and_no_probability_of_improvement() {
    // Figure 4a as the paper ran it: one seed per algorithm and pole mass.
    let dir = common::root().join("reproduction/fig4a");
    let tmp = common::tmp_dir("reproduction", "one-seed");
    copy_tree(&dir, &tmp);
    let o = bin().arg("report").arg(&tmp).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(tmp.join("report.md")).unwrap();
    assert!(
        md.contains("P(TD3 > DDPG): not computed, with one run of each per condition (n = 1)"),
        "{md}"
    );
    // The metric tables give the value alone: no `[lo, hi]` after a number.
    let table = md.lines().find(|l| l.starts_with("| pole.mass*=2.5 | td3 |")).unwrap();
    assert!(!table.contains(", "), "an interval at n = 1: {table}");
}

#[test]
fn fig4b_5seeds_flags_the_ddpg_seed_stuck_before_the_change_and_does_not_count_it() {
    let dir = common::root().join("reproduction/fig4b-5seeds");
    let tmp = common::tmp_dir("reproduction", "fig4b-stuck");
    copy_tree(&dir, &tmp);
    let o = bin().arg("report").arg(&tmp).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(tmp.join("report.md")).unwrap();
    // Its policy is frozen from 20k steps: 4.43 at every evaluation, the actor's gradient 0.
    for change in ["0.875", "0.75", "0.5"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| `foot_length.foot.length_x{change}.ddpg.s2` |")))
            .unwrap();
        assert!(row.contains("pre stuck from step 20000"), "{row}");
        let table = md
            .lines()
            .find(|l| l.starts_with(&format!("| foot.length*={change} | ddpg | 4 |")))
            .unwrap_or_else(|| panic!("ddpg at {change} counts 4 runs:\n{md}"));
        assert!(table.contains("| 1 (stuck before the change) |"), "{table}");
    }
    assert!(md.contains("(3 more not counted: stuck before the change, so without a threshold)"));
    // No other run is stuck: TD3's seeds learn, and a solved phase is not frozen.
    assert_eq!(md.matches(" stuck from step ").count(), 3, "{md}");
    // metrics.csv names the rule beside each of that seed's rows, and only there.
    let csv = std::fs::read_to_string(tmp.join("metrics.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let (seed, excluded) = (
        header.iter().position(|h| *h == "seed").unwrap(),
        header.iter().position(|h| *h == "excluded").unwrap(),
    );
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let (is_s2, ddpg) = (cells[seed] == "2", line.contains(",ddpg,"));
        assert_eq!(cells[excluded] == "stuck before the change", is_s2 && ddpg, "{line}");
    }
}

/// The folders named in the first column of `doc`'s claims block, in order.
fn claim_folders(doc: &str) -> Vec<String> {
    let block = doc.split("<!-- claims:begin -->").nth(1).unwrap();
    let block = block.split("<!-- claims:end -->").next().unwrap();
    let mut out: Vec<String> = Vec::new();
    for l in block.lines().skip(2).filter(|l| l.starts_with("| ")) {
        let f = l[2..].split(" |").next().unwrap().to_string();
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}

#[test]
fn the_verdict_table_of_docs_reproduction_is_the_judged_claims() {
    let root = common::root();
    let doc_path = root.join("docs/reproduction.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap();
    let folders = claim_folders(&doc);
    assert!(folders.len() >= 5, "{folders:?}");
    let o = bin()
        .current_dir(&root)
        .arg("claims")
        .args(&folders)
        .arg("--check")
        .arg(&doc_path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A stale block is refused, and --write mends it.
    let tmp = common::tmp_dir("reproduction", "claims-doc");
    std::fs::create_dir_all(&tmp).unwrap();
    let stale = tmp.join("doc.md");
    let begin = "<!-- claims:begin -->\n";
    std::fs::write(&stale, doc.replacen(begin, &format!("{begin}| stale |\n"), 1)).unwrap();
    let run = |mode: &str| {
        bin()
            .current_dir(&root)
            .arg("claims")
            .args(&folders)
            .arg(mode)
            .arg(&stale)
            .output()
            .unwrap()
    };
    let o = run("--check");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("the claims table differs"), "{o:?}");
    assert!(run("--write").status.success());
    assert_eq!(std::fs::read_to_string(&stale).unwrap(), doc, "--write restores the judged table");
}
