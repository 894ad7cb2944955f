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
