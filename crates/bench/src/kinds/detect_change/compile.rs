//! The runs of a `detect_change` experiment. Per algorithm and seed: the training before the
//! watch (shared with every detector and change), then per detector a watched phase up to
//! the change step drawn for the seed (shared by that detector's changes and its control),
//! then per change a watched phase on the changed env, and a control phase on the same env.

use serde_json::json;
use tb_results::plan::{DetectionPlan, Role, ScoreSource, Watch};

use super::DetectChange;
use crate::plan::{hash, Builder, PhaseSpec, RunSpec};
use crate::spec_check::changes_text;
use crate::BenchError;

/// The change step of `seed` in `lo..=hi` (unscaled): a hash of the experiment and the seed,
/// so it is the same for every algorithm, detector and change of that seed.
pub fn change_step(experiment: &str, seed: u64, (lo, hi): (u64, u64)) -> u64 {
    let h = hash(&json!({"change_step": experiment, "seed": seed}));
    let x = u64::from_str_radix(&h[..15], 16).expect("hex");
    lo + x % (hi - lo + 1)
}

/// The runs of `d`, seed by seed.
pub(super) fn compile(d: &DetectChange, plan: &mut Builder) -> Result<(), BenchError> {
    let name = plan.experiment().to_string();
    if !plan.spec().external.is_empty() {
        return Err(BenchError::invalid(format!(
                "experiment `{name}`: detect_change runs built-in algorithms only (the detectors watch transitions inside the training loop); remove external_algorithms or put this experiment in a spec of its own"
            )));
    }
    // Each seed draws its own change step, so the runs of one seed are built together.
    let seeds = plan.spec().seeds.clone();
    for seed in seeds {
        let c = change_step(&name, seed, d.pre_steps);
        let watch_steps = c - d.pre_steps.0;
        for w in &d.detectors {
            let mut lead = vec![PhaseSpec::new("pre", &d.env, d.pre_steps.0)];
            if watch_steps > 0 {
                lead.push(PhaseSpec::new("watch", &d.env, watch_steps).watched(w.clone()));
            }
            let detection = |change: String, step: Option<u64>| DetectionPlan {
                detector: w.detector.clone(),
                change,
                change_step: step,
                window_start: 0,
                end: 0,
                horizon: 0,
            };
            for alt in &d.alternatives {
                let mut changed = d.env.clone();
                changed.changes.extend(alt.iter().map(ToString::to_string));
                let cond = changes_text(alt);
                let mut phases = lead.clone();
                let post = Watch { change_here: true, ..w.clone() };
                phases.push(PhaseSpec::new("post", &changed, d.post_steps).watched(post));
                let last = phases.len() - 1;
                let run = RunSpec {
                    condition: format!("{}:{cond}", w.detector),
                    role: Role::Change {
                        phase: last,
                        threshold_phase: last - 1,
                        threshold_k: d.threshold_k,
                        reference: None,
                        strong_offset: 0,
                    },
                    reference: None,
                    phases,
                    detection: Some(detection(cond, Some(c))),
                };
                plan.run_seeds(run, &[seed])?;
            }
            // The oracle never alarms without a change: its control is plain training.
            if d.controls && w.score != ScoreSource::None {
                let mut phases = lead.clone();
                phases.push(PhaseSpec::new("control", &d.env, d.post_steps).watched(w.clone()));
                let run = RunSpec {
                    condition: format!("{}:control", w.detector),
                    role: Role::Solo,
                    reference: None,
                    phases,
                    detection: Some(detection(String::new(), None)),
                };
                plan.run_seeds(run, &[seed])?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::change_step;

    #[test]
    fn change_steps_are_in_range_and_differ_by_seed() {
        let steps: Vec<u64> = (0..20).map(|s| change_step("e", s, (50_000, 100_000))).collect();
        assert!(steps.iter().all(|s| (50_000..=100_000).contains(s)));
        assert!(steps.windows(2).any(|w| w[0] != w[1]));
        assert_eq!(change_step("e", 3, (7, 7)), 7);
    }
}
