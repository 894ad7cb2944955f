//! `chain`: explicit phases, each transfer into a fresh agent for the train phase after it.

use serde::{Deserialize, Serialize};
use tb_results::plan::{EnvRef, Role, TransferSpec};
use tb_results::Comparison;

use super::ExperimentKind;
use crate::plan::{Builder, PhaseSpec, RunSpec};
use crate::spec_check::{join, Check, Table};
use crate::BenchError;

/// One phase of a `chain` experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ChainPhase {
    /// Train on an env.
    Train {
        /// Phase name.
        name: String,
        /// The env.
        env: EnvRef,
        /// Env steps.
        steps: u64,
    },
    /// Copy layers into a fresh agent for the next train phase.
    Transfer(TransferSpec),
}

/// A `chain` experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// Phases in order; starts and ends with a train phase.
    pub phases: Vec<ChainPhase>,
}

impl ExperimentKind for Chain {
    const NAME: &'static str = "chain";
    const KEYS: &'static [&'static str] = &["name", "kind", "phases"];
    const COMPARISON: Comparison = Comparison::Curves;

    fn parse(c: &mut Check, t: &Table, path: &str) -> Option<Self> {
        let p = join(path, "phases");
        let Some(items) = t.get("phases").and_then(|v| v.as_array()) else {
            c.problem(
                &p,
                "missing: [[experiment.phases]] tables with kind = \"train\" or \"transfer\"",
            );
            return None;
        };
        let mut phases = Vec::new();
        let mut ok = true;
        for (i, item) in items.iter().enumerate() {
            let path = format!("{p}[{i}]");
            let Some(t) = item.as_table() else {
                c.problem(&path, "expected a table");
                ok = false;
                continue;
            };
            match c.string(t, &path, "kind", None).as_deref() {
                Some("train") => {
                    c.keys(t, &path, &["kind", "name", "env", "changes", "steps"]);
                    // A phase's name is a checkpoint link's (runs/<run>/checkpoints/<phase>) and
                    // tells the phases apart in evals.csv: an id, unique in its chain.
                    let name = c.id(t, &path, "name", Some(&format!("train{}", i + 1)));
                    let taken = phases.iter().any(
                        |p| matches!(p, ChainPhase::Train { name: n, .. } if Some(n) == name.as_ref()),
                    );
                    if taken {
                        let n = name.clone().unwrap_or_default();
                        c.problem(
                            &join(&path, "name"),
                            format!("`{n}` names another phase of this chain"),
                        );
                        ok = false;
                    }
                    let Some(name) = name else {
                        ok = false;
                        continue;
                    };
                    match (
                        c.env(t, &path, "env", "changes"),
                        c.steps(t, &path, "steps", None, None),
                    ) {
                        (Some(env), Some(steps)) => {
                            phases.push(ChainPhase::Train { name, env, steps })
                        }
                        _ => ok = false,
                    }
                }
                Some("transfer") => {
                    c.keys(t, &path, &["kind", "layers", "targets", "buffer", "optimizer"]);
                    phases.push(ChainPhase::Transfer(c.transfer(t, &path, "layers", "l2")));
                }
                Some(other) => {
                    c.problem(&join(&path, "kind"), format!("`{other}`; valid: train, transfer"));
                    ok = false;
                }
                None => ok = false,
            }
        }
        if ok && !matches!(phases.first(), Some(ChainPhase::Train { .. })) {
            c.problem(&p, "a chain starts with a train phase");
            ok = false;
        }
        if ok
            && phases.windows(2).any(|w| {
                matches!((&w[0], &w[1]), (ChainPhase::Transfer(_), ChainPhase::Transfer(_)))
            })
        {
            c.problem(&p, "two transfers in a row");
            ok = false;
        }
        if ok && matches!(phases.last(), Some(ChainPhase::Transfer(_))) {
            c.problem(&p, "a chain ends with a train phase");
            ok = false;
        }
        ok.then_some(Chain { phases })
    }

    /// One run through the phases in order.
    fn compile(&self, plan: &mut Builder) -> Result<(), BenchError> {
        let mut out = Vec::new();
        let mut pending: Option<&TransferSpec> = None;
        for p in &self.phases {
            match p {
                ChainPhase::Train { name, env, steps } => {
                    let phase = PhaseSpec::new(name, env, *steps);
                    out.push(match pending.take() {
                        Some(t) => phase.after(t),
                        None => phase,
                    })
                }
                ChainPhase::Transfer(t) => pending = Some(t),
            }
        }
        plan.run(RunSpec {
            condition: "chain".into(),
            role: Role::Solo,
            reference: None,
            phases: out,
            detection: None,
        })
    }
}
