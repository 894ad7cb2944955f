//! Under which convention a metric compares a run with its reference (docs/metrics.md).

use serde::{Deserialize, Serialize};

/// A metric's convention, written lowercase in `metrics.csv` and specs. The order is the names'
/// alphabetical order, so tables sorted by it read as before it was typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// A `detect_change` run's detection (delay, false alarms).
    Detection,
    /// A baseline's or chain's own curve: first, final, area.
    Final,
    /// Multi-task and dynamics change, source (or pre-change) steps counted: global x.
    Strong,
    /// Source steps free: both curves from their first step after the transfer.
    Weak,
}

impl Convention {
    /// The name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Detection => "detection",
            Self::Final => "final",
            Self::Strong => "strong",
            Self::Weak => "weak",
        }
    }
}

impl std::fmt::Display for Convention {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_sort_as_strings() {
        let all = [Convention::Detection, Convention::Final, Convention::Strong, Convention::Weak];
        for c in all {
            assert_eq!(serde_json::to_string(&c).unwrap(), format!("\"{}\"", c.name()));
            assert_eq!(serde_json::from_str::<Convention>(&format!("\"{c}\"")).unwrap(), c);
        }
        let mut names: Vec<&str> = all.iter().map(|c| c.name()).collect();
        names.sort_unstable();
        assert_eq!(names, all.map(Convention::name));
    }
}
