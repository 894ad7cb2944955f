//! `baseline`: one env from scratch, its learning curve the result.

use tb_results::plan::{EnvRef, Role};
use tb_results::Comparison;

use super::ExperimentKind;
use crate::plan::{Builder, PhaseSpec, RunSpec};
use crate::spec_check::{Check, Table};
use crate::BenchError;

/// A `baseline` experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// The env.
    pub env: EnvRef,
    /// Env steps.
    pub steps: u64,
}

impl ExperimentKind for Baseline {
    const NAME: &'static str = "baseline";
    const KEYS: &'static [&'static str] = &["name", "kind", "env", "changes", "steps"];
    const COMPARISON: Comparison = Comparison::Curves;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        let env = c.env(t, path, "env", "changes");
        let steps = c.steps(t, path, "steps", None, None);
        Some(Baseline { env: env?, steps: steps? })
    }

    /// One phase from scratch.
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        plan.run(RunSpec {
            condition: "baseline".into(),
            role: Role::Solo,
            reference: None,
            phases: vec![PhaseSpec::new("train", &self.env, self.steps)],
            detection: None,
        })
    }
}
