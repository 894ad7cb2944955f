//! `dynamics_change`: train, change the physics, copy layers into a fresh agent, train on;
//! against the performance before the change.

use tb_envs::Change;
use tb_results::plan::{EnvRef, Role, TransferSpec};
use tb_results::Comparison;

use super::ExperimentKind;
use crate::plan::{Builder, PhaseSpec, RunSpec};
use crate::spec_check::{changes_text, Check, Table};
use crate::BenchError;

/// A `dynamics_change` experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicsChange {
    /// Env (with base changes) before the change.
    pub env: EnvRef,
    /// Alternative change lists, one run each.
    pub alternatives: Vec<Vec<Change>>,
    /// Steps before the change.
    pub pre_steps: u64,
    /// Steps after.
    pub post_steps: u64,
    /// The transfer.
    pub transfer: TransferSpec,
    /// Threshold = mean of the last k evaluations before the change.
    pub threshold_k: usize,
    /// Also train from scratch on each changed env for `post_steps`.
    pub baseline: bool,
}

impl ExperimentKind for DynamicsChange {
    const NAME: &'static str = "dynamics_change";
    const KEYS: &'static [&'static str] = &[
        "name",
        "kind",
        "env",
        "base_changes",
        "changes",
        "pre_steps",
        "post_steps",
        "transfer",
        "threshold_k",
        "baseline",
        "targets",
        "buffer",
        "optimizer",
    ];
    const COMPARISON: Comparison = Comparison::Change;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        let env = c.env(t, path, "env", "base_changes");
        let alternatives = c.alternatives(t, path, env.as_ref());
        let pre_steps = c.steps(t, path, "pre_steps", None, None);
        let post_steps = c.steps(t, path, "post_steps", None, None);
        let transfer = c.transfer(t, path, "transfer", "l1,l2");
        let threshold_k = c.steps(t, path, "threshold_k", Some(3), None).unwrap_or(3) as usize;
        let baseline = c.boolean(t, path, "baseline", false);
        Some(DynamicsChange {
            env: env?,
            alternatives,
            pre_steps: pre_steps?,
            post_steps: post_steps?,
            transfer,
            threshold_k,
            baseline,
        })
    }

    /// Per change: training before it, the transfer, training after it, and (with
    /// `baseline`) the changed env from scratch.
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        self.check_threshold(plan)?;
        for alt in &self.alternatives {
            let mut changed = self.env.clone();
            changed.changes.extend(alt.iter().map(ToString::to_string));
            let cond = changes_text(alt);
            let scratch = format!("scratch:{cond}");
            plan.run(RunSpec {
                condition: cond.clone(),
                role: Role::Change {
                    phase: 1,
                    threshold_phase: 0,
                    threshold_k: self.threshold_k,
                    reference: None,
                    strong_offset: 0,
                },
                reference: self.baseline.then(|| scratch.clone()),
                phases: vec![
                    PhaseSpec::new("pre", &self.env, self.pre_steps),
                    PhaseSpec::new("post", &changed, self.post_steps).after(&self.transfer),
                ],
                detection: None,
            })?;
            if self.baseline {
                plan.run(RunSpec {
                    condition: scratch,
                    role: Role::Reference,
                    reference: None,
                    phases: vec![PhaseSpec::new("scratch", &changed, self.post_steps)],
                    detection: None,
                })?;
            }
        }
        Ok(())
    }
}

impl DynamicsChange {
    /// The threshold averages `threshold_k` evaluations of the phase before the change, so
    /// that phase must have them at the plan's scale.
    fn check_threshold(&self, plan: &Builder) -> Result<(), BenchError> {
        let steps = plan.scaled(self.pre_steps);
        let every = plan.loop_config().eval_every;
        let evals = tb_results::complete::eval_count(steps, every);
        if self.threshold_k as u64 > evals {
            return Err(BenchError::invalid(format!(
                "experiment `{}`: threshold_k = {}, but the phase before the change has {evals} evaluations ({steps} steps, one every {every} and at step 0); give at most {evals}",
                plan.experiment(), self.threshold_k
            )));
        }
        Ok(())
    }
}
