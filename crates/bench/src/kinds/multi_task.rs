//! `multi_task`: train on a source task, copy layers into a fresh agent for the target task,
//! train on; against a from-scratch baseline on the target.

use tb_results::plan::{BufferMode, EnvRef, Role, TransferSpec};
use tb_results::Comparison;

use super::ExperimentKind;
use crate::plan::{Builder, PhaseSpec, RunSpec};
use crate::spec_check::{join, Check, Table};
use crate::BenchError;

/// A `multi_task` experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiTask {
    /// Source env.
    pub source: EnvRef,
    /// Target env.
    pub target: EnvRef,
    /// Steps on the source.
    pub source_steps: u64,
    /// Steps on the target after the transfer.
    pub target_steps: u64,
    /// The transfer.
    pub transfer: TransferSpec,
    /// Steps of the baseline on the target (0: none).
    pub baseline_steps: u64,
}

impl ExperimentKind for MultiTask {
    const NAME: &'static str = "multi_task";
    const KEYS: &'static [&'static str] = &[
        "name",
        "kind",
        "source",
        "source_changes",
        "target",
        "target_changes",
        "source_steps",
        "target_steps",
        "transfer",
        "baseline_steps",
        "targets",
        "buffer",
        "optimizer",
    ];
    const COMPARISON: Comparison = Comparison::Transfer;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        let source = c.env(t, path, "source", "source_changes");
        let target = c.env(t, path, "target", "target_changes");
        let source_steps = c.steps(t, path, "source_steps", None, None);
        let target_steps = c.steps(t, path, "target_steps", None, None);
        let transfer = c.transfer(t, path, "transfer", "l2");
        let baseline_steps = c.steps(
            t,
            path,
            "baseline_steps",
            Some(source_steps.unwrap_or(0) + target_steps.unwrap_or(0)),
            Some("no baseline"),
        );
        if let (Some(s), Some(tg)) = (&source, &target) {
            if transfer.buffer == BufferMode::Keep && s.id != tg.id {
                c.problem(
                    &join(path, "buffer"),
                    "`keep` needs the same env (observation sizes) in source and target; use `clear`",
                );
            }
        }
        Some(MultiTask {
            source: source?,
            target: target?,
            source_steps: source_steps?,
            target_steps: target_steps?,
            transfer,
            baseline_steps: baseline_steps?,
        })
    }

    /// Source, transfer, target, and the from-scratch baseline on the target (unless its
    /// steps are 0).
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        let has_baseline = self.baseline_steps > 0;
        plan.run(RunSpec {
            condition: "transfer".into(),
            role: Role::Transfer { phase: 1, reference: None, strong_offset: 0 },
            reference: has_baseline.then(|| "baseline".into()),
            phases: vec![
                PhaseSpec::new("source", &self.source, self.source_steps),
                PhaseSpec::new("target", &self.target, self.target_steps).after(&self.transfer),
            ],
            detection: None,
        })?;
        if has_baseline {
            plan.run(RunSpec {
                condition: "baseline".into(),
                role: Role::Reference,
                reference: None,
                phases: vec![PhaseSpec::new("baseline", &self.target, self.baseline_steps)],
                detection: None,
            })?;
        }
        Ok(())
    }
}
