//! report.html of small runs of every experiment kind, opened in headless Chromium at 1280 px
//! by tools/browser/check.mjs: no failed load, no console error, every image decoded, no
//! horizontal scrolling outside code blocks, figure text no smaller than the page's small text,
//! no overlapping labels, hover values, the per-seed toggle. Screenshots are kept under the
//! test's output folder (`target/tmp/browser/screenshots/`).

mod common;

use std::path::Path;
use std::process::Command;

use common::root;

const COMMON: &str = r#"
algorithms = ["td3", "ddpg"]
seeds = 2

[agent]
hidden = [16, 16]
batch_size = 8
start_steps = 100

[loop]
eval_every = 100
eval_episodes = 2
log_every = 50
"#;

/// One spec per experiment kind.
const KINDS: [(&str, &str); 4] = [
    (
        "baseline",
        r#"[[experiment]]
name = "ip"
kind = "baseline"
env = "InvertedPendulum-v5"
steps = 600
"#,
    ),
    (
        "multi_task",
        r#"[[experiment]]
name = "ip_to_idp"
kind = "multi_task"
source = "InvertedPendulum-v5"
target = "InvertedDoublePendulum-v5"
source_steps = 400
target_steps = 400
transfer = "l2"
"#,
    ),
    (
        "dynamics_change",
        r#"[[experiment]]
name = "pole_mass"
kind = "dynamics_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=3", "pole.mass*=4"]
pre_steps = 400
post_steps = 400
transfer = "l1,l2"
baseline = true
"#,
    ),
    (
        "chain",
        r#"[[experiment]]
name = "there_and_back"
kind = "chain"

[[experiment.phases]]
kind = "train"
env = "InvertedPendulum-v5"
steps = 300

[[experiment.phases]]
kind = "transfer"
layers = "l2"

[[experiment.phases]]
kind = "train"
env = "InvertedDoublePendulum-v5"
steps = 300
"#,
    ),
];

/// Why the check cannot run here, if it cannot.
fn missing() -> Option<String> {
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        return Some(format!("no Chromium at {chromium} (apt-get install chromium)"));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("no node on PATH".into());
    }
    if !root().join("tools/browser/node_modules/playwright-core").exists() {
        return Some("no tools/browser/node_modules (npm ci --prefix tools/browser)".into());
    }
    None
}

#[test]
fn reports_of_every_kind_pass_the_browser_check() {
    if let Some(why) = missing() {
        if std::env::var_os("CI").is_some() {
            panic!("CI must run the browser check: {why}");
        }
        eprintln!("skipped the browser check: {why}");
        return;
    }
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("browser");
    let _ = std::fs::remove_dir_all(&out);
    let mut reports = Vec::new();
    for (kind, experiment) in KINDS {
        let dir = out.join(kind);
        std::fs::create_dir_all(&dir).unwrap();
        let spec = dir.join("spec.toml");
        std::fs::write(&spec, format!("name = \"{kind}\"\n{COMMON}\n{experiment}")).unwrap();
        let run = common::bin()
            .arg("run")
            .arg(&spec)
            .arg("--out")
            .arg(dir.join("results"))
            .args(["--quiet", "--jobs", "2"])
            .current_dir(root())
            .output()
            .unwrap();
        assert!(run.status.success(), "{kind}: {}", String::from_utf8_lossy(&run.stderr));
        reports.push(dir.join("results/report.html"));
    }
    let shots = out.join("screenshots");
    let check = Command::new("node")
        .arg(root().join("tools/browser/check.mjs"))
        .arg(&shots)
        .args(&reports)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&check.stdout);
    assert!(check.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&check.stderr));
    for line in stdout.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(v["figures"].as_u64().unwrap() >= 1, "{line}");
        assert!(v["hover_titles"].as_u64().unwrap() > 0, "{line}");
    }
    for kind in ["baseline", "multi_task", "dynamics_change", "chain"] {
        assert!(shots.join(format!("{kind}.png")).exists(), "screenshot of {kind}");
    }
}
