//! Layer transfer between agents, by layer name and shape alone, and the one grammar of layer
//! patterns (specs are checked with it before any training).
//!
//! An agent's layers are its parameter names without the last part: `actor.l1` ... `actor.l3`,
//! `critic1.l1` ..., `critic2.*` (TD3), the targets `actor_target.*`, `critic1_target.*`, and
//! whatever other algorithms name (`actor.mean`, `actor.log_std`). Each layer is its tensors
//! (`weight`, `bias`).
//!
//! Patterns:
//!
//! | pattern | selects |
//! | --- | --- |
//! | `NET.LAYER` (`actor.l3`, `critic1.l2`, `actor_target.l1`) | that layer |
//! | `LAYER` (`l2`) | that layer of every online (non-target) net that has it |
//! | `GROUP.LAYER` (`critic.l2`) | that layer of every online net named GROUP plus a number (`critic1`, `critic2`) |
//!
//! With `targets` set, each selected online layer is also copied into the destination's target
//! of the same net (`actor.l2` into `actor_target.l2`), unless that target layer is named itself.

use crate::agent::Agent;
use crate::error::{AgentError, Result};
use crate::params::{is_target, layer_of};
use serde::{Deserialize, Serialize};

/// What to copy and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransferOptions {
    /// Layer patterns, e.g. `["l1", "l2"]` or `["actor.l3"]`.
    pub layers: Vec<String>,
    /// The destination's target networks receive the same copied values as its online networks.
    pub targets: bool,
    /// Reset every Adam moment and step count of the destination (as building a new torch
    /// optimizer). When false, copied tensors take the source's Adam moments and step counts,
    /// and tensors not copied keep the destination's.
    pub reset_optimizer: bool,
}

impl Default for TransferOptions {
    fn default() -> Self {
        TransferOptions { layers: Vec::new(), targets: true, reset_optimizer: true }
    }
}

impl TransferOptions {
    /// Default options for a comma-separated pattern list such as `"l1,l2"` or `"actor.l3"`.
    pub fn parse(layers: &str) -> Self {
        TransferOptions { layers: split_patterns(layers), ..Self::default() }
    }
}

/// `"l1, l2"` -> `["l1", "l2"]` (empty items dropped).
pub fn split_patterns(list: &str) -> Vec<String> {
    tb_util::list::split(list)
}

/// One layer copy: source layer `src` into destination layer `dst` (equal, or `dst` the
/// target of `src`'s net).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayerCopy {
    /// Source layer (`critic1.l2`).
    pub src: String,
    /// Destination layer (`critic1.l2` or `critic1_target.l2`).
    pub dst: String,
}

/// `critic1` -> `Some("critic")`; `actor` -> `None`.
fn group_of(net: &str) -> Option<&str> {
    let stem = net.trim_end_matches(|c: char| c.is_ascii_digit());
    (stem.len() < net.len() && !stem.is_empty()).then_some(stem)
}

/// The layers of `layers` (an agent's layer names, in order) that one pattern selects.
fn matches<'a>(pattern: &str, layers: &'a [String]) -> Vec<&'a String> {
    match pattern.split_once('.') {
        None => layers
            .iter()
            .filter(|l| !is_target(l) && l.split_once('.').is_some_and(|(_, t)| t == pattern))
            .collect(),
        Some((net, layer)) => layers
            .iter()
            .filter(|l| {
                let (n, t) = l.split_once('.').unwrap_or((l, ""));
                t == layer && (n == net || (!is_target(n) && group_of(n) == Some(net)))
            })
            .collect(),
    }
}

/// The grammar in one line, for error messages.
pub const GRAMMAR: &str =
    "NET.LAYER, LAYER (that layer of every online net), GROUP.LAYER (e.g. critic.l2: every critic)";

/// The layers `patterns` select among `layers`, in first-seen order; every pattern that
/// selects nothing is an error listing the valid layer names.
pub fn select_layers(patterns: &[String], layers: &[String]) -> Result<Vec<String>> {
    let mut picked: Vec<String> = Vec::new();
    let mut problems = Vec::new();
    if patterns.is_empty() {
        problems.push(AgentError::Config(
            "no layers given to transfer (e.g. `l1,l2` or `actor.l3`)".into(),
        ));
    }
    for pattern in patterns {
        let hits = matches(pattern.trim(), layers);
        if hits.is_empty() {
            let mut valid = layers.to_vec();
            valid.push(format!("(patterns: {GRAMMAR})"));
            problems.push(AgentError::UnknownLayer { pattern: pattern.clone(), valid });
        }
        for h in hits {
            if !picked.contains(h) {
                picked.push(h.clone());
            }
        }
    }
    AgentError::from_list(problems)?;
    Ok(picked)
}

/// The copies `opts` asks for, given the destination's layer names.
fn copies(dst_layers: &[String], opts: &TransferOptions) -> Result<Vec<LayerCopy>> {
    let picked = select_layers(&opts.layers, dst_layers)?;
    let mut out: Vec<LayerCopy> =
        picked.iter().map(|l| LayerCopy { src: l.clone(), dst: l.clone() }).collect();
    if opts.targets {
        for l in picked.iter().filter(|l| !is_target(l)) {
            let (net, layer) = l.split_once('.').unwrap_or((l, ""));
            let target = format!("{net}_target.{layer}");
            if !picked.contains(&target) && dst_layers.contains(&target) {
                out.push(LayerCopy { src: l.clone(), dst: target });
            }
        }
    }
    Ok(out)
}

/// Every problem with copying from `src` into `dst` (unknown pattern, a layer the source lacks,
/// a shape mismatch), found without changing anything; on success, the copies to make.
pub fn check_transfer(
    src: &dyn Agent,
    dst: &dyn Agent,
    opts: &TransferOptions,
) -> Result<Vec<LayerCopy>> {
    let copies = copies(&dst.layer_names(), opts)?;
    let (sp, dp) = (src.params(), dst.params());
    let mut problems = Vec::new();
    for c in &copies {
        let src_tensors: Vec<_> = sp.iter().filter(|p| layer_of(&p.name) == c.src).collect();
        if src_tensors.is_empty() {
            problems.push(AgentError::Config(format!(
                "the source agent ({}) has no layer `{}`; its layers: {}",
                src.algorithm(),
                c.src,
                src.layer_names().join(", ")
            )));
            continue;
        }
        for d in dp.iter().filter(|p| layer_of(&p.name) == c.dst) {
            let kind = &d.name[c.dst.len()..]; // `.weight`
            match src_tensors.iter().find(|s| &s.name[c.src.len()..] == kind) {
                None => problems.push(AgentError::Config(format!(
                    "the source agent ({}) has no tensor `{}{kind}`",
                    src.algorithm(),
                    c.src
                ))),
                Some(s) if s.shape != d.shape => problems.push(AgentError::ShapeMismatch {
                    tensor: d.name.clone(),
                    src: s.shape.clone(),
                    dst: d.shape.clone(),
                }),
                Some(_) => {}
            }
        }
    }
    AgentError::from_list(problems)?;
    Ok(copies)
}

/// Copy layers from `src` into `dst`. Layers not named keep their values. Every problem
/// (unknown pattern, missing source layer, shape mismatch) is reported before anything changes.
/// Returns the copies made.
pub fn transfer_layers(
    src: &dyn Agent,
    dst: &mut dyn Agent,
    opts: &TransferOptions,
) -> Result<Vec<LayerCopy>> {
    let copies = check_transfer(src, &*dst, opts)?;
    let sp = src.params();
    let mut dp = dst.params_mut();
    for c in &copies {
        for d in dp.iter_mut().filter(|p| layer_of(&p.name) == c.dst) {
            let name = format!("{}{}", c.src, &d.name[c.dst.len()..]);
            let s = sp.iter().find(|s| s.name == name).expect("checked");
            d.data.copy_from_slice(s.data);
            if let (false, Some(so), Some(dopt)) = (opts.reset_optimizer, &s.optim, &mut d.optim) {
                dopt.exp_avg.copy_from_slice(so.exp_avg);
                dopt.exp_avg_sq.copy_from_slice(so.exp_avg_sq);
                *dopt.step = so.step;
            }
        }
    }
    if opts.reset_optimizer {
        for o in dp.iter_mut().filter_map(|p| p.optim.as_mut()) {
            o.reset();
        }
    }
    Ok(copies)
}
