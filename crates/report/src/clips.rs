//! The report's clips (`[report] videos = true`): GIFs of the policies, rendered from the
//! runs' checkpoints by `transfer-bench report` into `plots/clips/`, with an index
//! (`plots/clips/clips.json`) that the report reads to show them under their experiment.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The clips' folder in a results folder.
pub const CLIPS_DIR: &str = "plots/clips";
/// The index's file name in [`CLIPS_DIR`].
pub const INDEX_FILE: &str = "clips.json";

/// One panel of a clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipPanel {
    /// What it shows ("before the change").
    pub title: String,
    /// The phase whose final policy acts.
    pub phase: String,
    /// The env with its changes.
    pub env: String,
    /// The shown episode's return (`None` when the clip ended first).
    pub episode_return: Option<f64>,
}

/// One clip: a run's policies side by side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    /// The run.
    pub run: String,
    /// Its experiment.
    pub experiment: String,
    /// The GIF, relative to the results folder.
    pub file: String,
    /// Seconds shown.
    pub seconds: f64,
    /// Left to right.
    pub panels: Vec<ClipPanel>,
    /// What the clip was drawn from (checkpoints and settings): unchanged means the file
    /// need not be drawn again.
    pub key: String,
}

/// A run that would have had a clip, and why it has none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skipped {
    /// The run.
    pub run: String,
    /// Its experiment.
    pub experiment: String,
    /// Why (no checkpoint, not done, no OpenGL).
    pub reason: String,
}

/// What [`CLIPS_DIR`] holds: the clips, and the runs that have none, with why.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ClipIndex {
    /// The clips, in plan order.
    pub clips: Vec<Clip>,
    /// The runs that would have had a clip and have none.
    pub skipped: Vec<Skipped>,
}

impl ClipIndex {
    /// The index of results folder `dir` (empty when there is none or it cannot be read:
    /// clips are an extra, never a reason for the report to fail).
    pub fn read(dir: &Path) -> Self {
        std::fs::read(dir.join(CLIPS_DIR).join(INDEX_FILE))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or_default()
    }

    /// The clips of `experiment`.
    pub fn of<'a>(&'a self, experiment: &'a str) -> impl Iterator<Item = &'a Clip> + 'a {
        self.clips.iter().filter(move |c| c.experiment == experiment)
    }

    /// "No clip of RUN: reason" for each run of `experiment` without one.
    pub fn skipped_lines(&self, experiment: &str) -> Vec<String> {
        let of = self.skipped.iter().filter(|s| s.experiment == experiment);
        of.map(|s| format!("No clip of {}: {}", s.run, s.reason)).collect()
    }

    /// A caption for a clip: each panel with its env and return.
    pub fn caption(clip: &Clip) -> String {
        let panels: Vec<String> = clip
            .panels
            .iter()
            .map(|p| {
                let ret = p
                    .episode_return
                    .map_or("the clip ends first".into(), |r| format!("return {r:.1}"));
                format!("{} ({}'s final policy on {}: {ret})", p.title, p.phase, p.env)
            })
            .collect();
        format!("{}, first {:.0} s, left to right: {}.", clip.run, clip.seconds, panels.join("; "))
    }
}
