//! `[[claim]]` in a spec: the paper presets' claims compile, and each mistake is refused with
//! its line, field and the valid choices before anything trains.

use std::path::{Path, PathBuf};

use tb_bench::plan::compile;
use tb_bench::spec::Spec;
use tb_results::claims::ClaimKind;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn preset(name: &str) -> String {
    std::fs::read_to_string(root().join("experiments/paper").join(name)).unwrap()
}

fn error(text: &str) -> Option<String> {
    match Spec::parse(text) {
        Err(problems) => Some(problems.join("\n")),
        Ok(spec) => compile(&spec, 1.0).err().map(|e| e.to_string()),
    }
}

const HEAD: &str = "name = \"c\"\nalgorithms = [\"td3\", \"ddpg\"]\nseeds = 2\n\n[[experiment]]\nname = \"pole_mass\"\nkind = \"dynamics_change\"\nenv = \"InvertedPendulum-v5\"\nchanges = [\"pole.mass*=3\", \"pole.mass*=4\"]\npre_steps = 1000\npost_steps = 1000\ntransfer = \"l1,l2\"\nthreshold_k = 1\n\n[[experiment]]\nname = \"multi\"\nkind = \"multi_task\"\nsource = \"InvertedPendulum-v5\"\ntarget = \"InvertedDoublePendulum-v5\"\nsource_steps = 1000\ntarget_steps = 1000\ntransfer = \"l2\"\n";

fn with_claim(body: &str) -> String {
    format!("{HEAD}\n[[claim]]\ntext = \"t\"\n{body}\n")
}

#[test]
fn the_paper_presets_carry_their_claims_into_the_plan() {
    for (file, n) in [
        ("fig2a.toml", 2),
        ("fig2b.toml", 2),
        ("fig3.toml", 2),
        ("fig4a.toml", 6),
        ("fig4a-10seeds.toml", 6),
        ("fig4b-5seeds.toml", 6),
    ] {
        let spec = Spec::parse(&preset(file)).unwrap_or_else(|e| panic!("{file}: {e:?}"));
        let plan = compile(&spec, 1.0).unwrap().plan;
        assert_eq!(plan.claims.len(), n, "{file}");
        assert!(plan.claims.iter().all(|c| c.source.starts_with("paper, section VII")), "{file}");
    }
    let fig4a = compile(&Spec::parse(&preset("fig4a.toml")).unwrap(), 1.0).unwrap().plan;
    let fails: Vec<_> = fig4a.claims.iter().filter(|c| c.kind == ClaimKind::Fails).collect();
    assert_eq!(fails.len(), 1, "TD3 at 4x is the one the paper says does not recover");
    // Claims are report settings: they do not change what is trained.
    let mut bare = preset("fig4a.toml");
    bare.truncate(bare.find("\n# The paper's claims").unwrap());
    let without = compile(&Spec::parse(&bare).unwrap(), 1.0).unwrap().plan;
    assert_eq!(without.hash, fig4a.hash);
    assert!(without.claims.is_empty());
}

#[test]
fn a_mistaken_claim_names_its_line_field_and_choices() {
    let base = "experiment = \"pole_mass\"\ncondition = \"pole.mass*=3\"\nalgorithm = \"td3\"\n";
    let cases: Vec<(String, &str)> = vec![
        (
            with_claim(&format!("{base}kind = \"wins\"")),
            "unknown variant `wins`, expected one of `positive`, `negative`, `beats`, `recovers`, `fails`",
        ),
        (with_claim(&format!("{base}kind = \"recovers\"\ncolour = 1")), "unknown field `colour`"),
        (
            with_claim("experiment = \"nope\"\nalgorithm = \"td3\"\nkind = \"positive\"\nmetric = \"asymptotic\""),
            "`claim[0].experiment`: `nope` is not an experiment of this spec; valid: pole_mass, multi",
        ),
        (
            with_claim("experiment = \"pole_mass\"\ncondition = \"pole.mass*=3\"\nalgorithm = \"sac\"\nkind = \"recovers\""),
            "`claim[0].algorithm`: `sac` is not an algorithm of this spec; valid: td3, ddpg",
        ),
        (
            with_claim(&format!("{base}kind = \"positive\"\nmetric = \"speed\"")),
            "`speed` is not a metric of this kind of experiment; valid: jumpstart, asymptotic",
        ),
        (with_claim(&format!("{base}kind = \"positive\"")), "`claim[0].metric`: missing; valid:"),
        (
            with_claim("experiment = \"pole_mass\"\nalgorithm = \"td3\"\nkind = \"recovers\""),
            "`claim[0].condition`: missing: recovers and fails judge one change",
        ),
        (
            with_claim("experiment = \"multi\"\nalgorithm = \"td3\"\nkind = \"recovers\"\ncondition = \"transfer\""),
            "recovers and fails judge a dynamics change",
        ),
        (with_claim(&format!("{base}kind = \"recovers\"\nrate = 1.5")), "must be a share strictly between 0 and 1"),
        (
            with_claim(&format!("{base}kind = \"beats\"\nmetric = \"asymptotic\"")),
            "`claim[0].versus`: missing: beats compares",
        ),
        (
            with_claim(&format!("{base}kind = \"beats\"\nmetric = \"asymptotic\"\nversus = \"td3\"")),
            "the same algorithm as `algorithm`",
        ),
        (
            with_claim(&format!("{base}kind = \"positive\"\nmetric = \"asymptotic\"\nconvention = \"final\"")),
            "`claim[0].convention`: `final`; valid: weak, strong",
        ),
        (
            with_claim(&format!("{base}kind = \"positive\"\nmetric = \"asymptotic\"\nrate = 0.9")),
            "only recovers and fails use a rate",
        ),
        (
            with_claim("experiment = \"pole_mass\"\ncondition = \"pole.mass*=9\"\nalgorithm = \"td3\"\nkind = \"recovers\""),
            "`claim[0].condition`: `pole.mass*=9` is not a condition of experiment `pole_mass`; valid: `pole.mass*=3`, `pole.mass*=4`",
        ),
        (
            with_claim("experiment = \"pole_mass\"\nalgorithm = \"td3\"\nkind = \"positive\"\nmetric = \"asymptotic\""),
            "`claim[0].condition`: missing; experiment `pole_mass` has these conditions: `pole.mass*=3`, `pole.mass*=4`",
        ),
        (format!("claim = 3\n{HEAD}"), "`claim`: expected [[claim]] tables"),
    ];
    for (text, want) in cases {
        let got = error(&text).unwrap_or_else(|| panic!("accepted:\n{text}"));
        assert!(got.contains(want), "want `{want}` in:\n{got}\nfor:\n{text}");
    }
    // The line of the field is named (the claim starts at line 24).
    let got = error(&with_claim(&format!("{base}kind = \"recovers\"\nrate = 0"))).unwrap();
    assert!(got.starts_with("30: `claim[0].rate`"), "{got}");
    // A multi-task claim without a condition judges its one condition, `transfer`.
    let ok = with_claim("experiment = \"multi\"\nalgorithm = \"ddpg\"\nkind = \"positive\"\nmetric = \"asymptotic\"\nconvention = \"strong\"");
    assert_eq!(error(&ok), None);
}
