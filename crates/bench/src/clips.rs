//! The report's clips (`[report] videos = true`): for each experiment, condition and
//! algorithm, the done run of the lowest seed with two phases or more, drawn from its
//! checkpoints. A dynamics change shows the policy before the change, the same policy in the
//! changed physics (what the change does before any training), and the policy after the
//! transfer at the end; other kinds show each phase's final policy in its env. One episode
//! each from the run's evaluation seed, at most `video_seconds`, into
//! `plots/clips/RUN.gif`, indexed for the report ([`tb_report::clips`]). A clip whose
//! checkpoints and settings are unchanged is not drawn again.

use std::path::Path;

use crate::kinds::{DynamicsChange, ExperimentKind};
use tb_agents::checkpoint::load_saved_agent;
use tb_envs::make;
use tb_report::clips::{Clip, ClipIndex, ClipPanel, Skipped, CLIPS_DIR, INDEX_FILE};
use tb_results::plan::EnvRef;
use tb_results::{RunPlan, Status, Store};

use crate::node::changes;
use crate::saved::{find, SavedPhase};
use crate::video::{record, ClipOptions, Panel};
use crate::BenchError;

/// What [`write_clips`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClipsWritten {
    /// Clips drawn now.
    pub drawn: usize,
    /// Clips kept from before (unchanged).
    pub kept: usize,
    /// Runs without a clip.
    pub skipped: usize,
}

/// Draws the clips of results folder `dir` when its spec asks for them (else does nothing).
pub fn write_clips(dir: &Path) -> Result<ClipsWritten, BenchError> {
    let store = Store::new(dir);
    let plan = store.plan()?;
    let cfg = &plan.report;
    if !cfg.videos {
        return Ok(ClipsWritten::default());
    }
    let old = ClipIndex::read(dir);
    let mut index = ClipIndex::default();
    let mut written = ClipsWritten::default();
    let mut done = Vec::new();
    for r in &plan.runs {
        if store.run_status(r)?.0 == Status::Done {
            done.push(r.clone());
        }
    }
    let done = chosen(&done);
    for lowest in chosen(&plan.runs) {
        // The lowest seed among the done runs of this experiment, condition and algorithm.
        let same = |r: &&RunPlan| {
            (&r.experiment, &r.condition, &r.algo)
                == (&lowest.experiment, &lowest.condition, &lowest.algo)
        };
        let Some(run) = done.iter().copied().find(same) else {
            let status = store.run_status(lowest)?.0;
            index.skipped.push(Skipped {
                run: lowest.id.clone(),
                experiment: lowest.experiment.clone(),
                reason: format!("none of its seeds is done (seed {} is {status})", lowest.seed),
            });
            continue;
        };
        let skip = |reason: String| Skipped {
            run: run.id.clone(),
            experiment: run.experiment.clone(),
            reason,
        };
        let phases: Result<Vec<SavedPhase>, BenchError> =
            run.phases.iter().map(|p| find(dir, Some(&run.id), Some(&p.name))).collect();
        let phases = match phases {
            Ok(p) => p,
            Err(_) => {
                index.skipped.push(skip("its folder keeps no checkpoints".into()));
                continue;
            }
        };
        let shows = panels_of(run, &phases);
        let file = format!("{CLIPS_DIR}/{}.gif", run.id);
        let key = key_of(dir, &shows, cfg.video_seconds, cfg.video_size);
        if let Some(c) = old.clips.iter().find(|c| c.run == run.id && c.key == key) {
            if dir.join(&file).exists() {
                index.clips.push(c.clone());
                written.kept += 1;
                continue;
            }
        }
        match draw(&shows, phases[0].eval_seed, cfg.video_seconds, cfg.video_size, &dir.join(&file))
        {
            Ok((seconds, panels)) => {
                let experiment = run.experiment.clone();
                index.clips.push(Clip {
                    run: run.id.clone(),
                    experiment,
                    file,
                    seconds,
                    panels,
                    key,
                });
                written.drawn += 1;
            }
            // No OpenGL, or a backend that does not render: said in the report, not fatal.
            Err(e) => index.skipped.push(skip(e.to_string())),
        }
    }
    written.skipped = index.skipped.len();
    let json = serde_json::to_vec_pretty(&index).expect("serialises");
    let path = dir.join(CLIPS_DIR).join(INDEX_FILE);
    tb_util::fs::write_atomic(&path, &json).map_err(BenchError::File)?;
    Ok(written)
}

/// Per experiment, condition and algorithm, the run of the lowest seed with several phases.
fn chosen(runs: &[RunPlan]) -> Vec<&RunPlan> {
    let mut out: Vec<&RunPlan> = Vec::new();
    for r in runs.iter().filter(|r| r.phases.len() >= 2) {
        let same = |o: &&RunPlan| {
            (o.experiment.as_str(), o.condition.as_str(), o.algo.as_str())
                == (r.experiment.as_str(), r.condition.as_str(), r.algo.as_str())
        };
        match out.iter().position(same) {
            Some(i) if out[i].seed > r.seed => out[i] = r,
            Some(_) => {}
            None => out.push(r),
        }
    }
    out
}

/// One panel to draw: a title, the phase whose final policy acts, and the env it acts in.
struct Show<'a> {
    title: String,
    phase: &'a str,
    policy: &'a SavedPhase,
    env: &'a EnvRef,
}

fn panels_of<'a>(run: &'a RunPlan, saved: &'a [SavedPhase]) -> Vec<Show<'a>> {
    let show = |title: String, policy: usize, env: usize| Show {
        title,
        phase: &run.phases[policy].name,
        policy: &saved[policy],
        env: &run.phases[env].env,
    };
    if run.kind == DynamicsChange::kind() && run.phases.len() == 2 {
        return vec![
            show("before the change".into(), 0, 0),
            show("the change, no training".into(), 0, 1),
            show("after the transfer".into(), 1, 1),
        ];
    }
    let names = run.phases.iter().map(|p| format!("end of {}", p.name));
    names.enumerate().map(|(i, title)| show(title, i, i)).collect()
}

/// The checkpoints' agent files with their sizes and times, and the settings.
fn key_of(dir: &Path, shows: &[Show], seconds: f64, size: u32) -> String {
    let mut key = format!("{seconds} {size}");
    for s in shows {
        let f = s.policy.agent_dir.join(tb_agents::checkpoint::AGENT_FILE);
        let meta = std::fs::metadata(&f).ok();
        let stamp = meta
            .as_ref()
            .and_then(|m| m.modified().ok())
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok().map(|d| d.as_nanos()));
        let len = meta.map_or(0, |m| m.len());
        let file = f.strip_prefix(dir).unwrap_or(&f).display();
        key.push_str(&format!(" | {file} {len} {stamp:?} {}", s.env.label()));
    }
    key
}

fn draw(
    shows: &[Show],
    seed: u64,
    seconds: f64,
    size: u32,
    out: &Path,
) -> Result<(f64, Vec<ClipPanel>), BenchError> {
    let mut panels = Vec::with_capacity(shows.len());
    for s in shows {
        let agent = load_saved_agent(&s.policy.agent_dir)?;
        let env = make(&s.env.id, &changes(s.env)?)?;
        panels.push(Panel { agent, env, label: s.title.clone() });
    }
    let opts = ClipOptions {
        episodes: 1,
        seed,
        width: size,
        height: size,
        max_seconds: Some(seconds),
        ..ClipOptions::default()
    };
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(BenchError::File)?;
    }
    let summary = record(&mut panels, &opts, out)?;
    let shown = summary.frames as f64 * summary.frame_seconds;
    let panels = shows
        .iter()
        .zip(&summary.panels)
        .map(|(s, p)| ClipPanel {
            title: s.title.clone(),
            phase: s.phase.to_string(),
            env: s.env.label(),
            episode_return: p.returns.first().copied(),
        })
        .collect();
    Ok((shown, panels))
}
