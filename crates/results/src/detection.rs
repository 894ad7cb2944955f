//! `nodes/<node>/detection.json`: what a detector saw and did during one watched node.

use serde::{Deserialize, Serialize};

/// The record of one watched node.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeDetection {
    /// Run env steps of the alarms raised in this node.
    pub alarms: Vec<u64>,
    /// Run env step of each score the rule judged.
    pub steps: Vec<u64>,
    /// The scores (what the rule read).
    pub scores: Vec<f64>,
    /// The rule's statistic after each score (what it compared with its threshold).
    pub statistics: Vec<f64>,
}

impl NodeDetection {
    /// Appends the scores and alarms of `later` (the next node of the same run).
    pub fn extend(&mut self, later: &NodeDetection) {
        self.alarms.extend(&later.alarms);
        self.steps.extend(&later.steps);
        self.scores.extend(&later.scores);
        self.statistics.extend(&later.statistics);
    }
}
