//! Layer transfer between agents, by layer name and shape alone.
//!
//! Layers are named `net.lN`: `actor.l1` ... `actor.l3`, `critic1.l1` ..., `critic2.*` (TD3),
//! and the targets `actor_target.*`, `critic1_target.*`, `critic2_target.*`; `l1` and `l2` are
//! the hidden layers, `l3` the output. Each layer is its `weight` and `bias` tensors.
//!
//! Patterns: `actor.l3` or `critic1.l2` name one layer; a bare `l2` means layer 2 of the actor
//! and of every critic; `critic.l2` means layer 2 of every critic. A pattern naming a target
//! (`actor_target.l1`) copies the source's target into the destination's target.

use crate::agent::{Agent, NetMut};
use crate::error::{AgentError, Result};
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
        TransferOptions {
            layers: Vec::new(),
            targets: true,
            reset_optimizer: true,
        }
    }
}

impl TransferOptions {
    /// Default options for a comma-separated pattern list such as `"l1,l2"` or `"actor.l3"`.
    pub fn parse(layers: &str) -> Self {
        let layers = layers
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        TransferOptions {
            layers,
            ..Self::default()
        }
    }
}

/// One layer copy: `src_net.layer` into `dst_net.layer`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayerCopy {
    /// Source network (`actor`, `critic1`, ...).
    pub src_net: String,
    /// Destination network.
    pub dst_net: String,
    /// Layer, `l1`, `l2`, ...
    pub layer: String,
}

fn is_bare_layer(p: &str) -> bool {
    p.len() > 1 && p.starts_with('l') && p[1..].bytes().all(|b| b.is_ascii_digit())
}

/// Every layer name of `agent`, in network order.
pub fn layer_names(agent: &dyn Agent) -> Vec<String> {
    let mut v = Vec::new();
    for net in agent.nets() {
        for l in 1..=net.mlp.num_layers() {
            v.push(format!("{}.l{l}", net.name));
        }
    }
    v
}

/// The copies `opts` asks for on `dst`'s layer names (target copies added when `opts.targets`).
pub fn plan(dst: &dyn Agent, opts: &TransferOptions) -> Result<Vec<LayerCopy>> {
    let names = layer_names(dst);
    let mut picked: Vec<(String, String)> = Vec::new(); // (net, layer), first-seen order
    let mut problems = Vec::new();
    if opts.layers.is_empty() {
        problems.push(AgentError::Config(
            "no layers given to transfer (e.g. `l1,l2` or `actor.l3`)".into(),
        ));
    }
    for pattern in &opts.layers {
        let p = pattern.trim();
        let hits: Vec<&String> = if is_bare_layer(p) {
            names
                .iter()
                .filter(|n| n.ends_with(&format!(".{p}")) && !n.contains("_target"))
                .collect()
        } else if let Some(layer) = p.strip_prefix("critic.") {
            names
                .iter()
                .filter(|n| {
                    n.starts_with("critic")
                        && !n.contains("_target")
                        && n.ends_with(&format!(".{layer}"))
                })
                .collect()
        } else {
            names.iter().filter(|n| n.as_str() == p).collect()
        };
        if hits.is_empty() {
            let mut valid: Vec<String> = names.clone();
            valid.push("lN (layer N of the actor and every critic)".into());
            valid.push("critic.lN (layer N of every critic)".into());
            problems.push(AgentError::UnknownLayer {
                pattern: pattern.clone(),
                valid,
            });
        }
        for h in hits {
            let (net, layer) = h.split_once('.').unwrap();
            if !picked.iter().any(|(n, l)| n == net && l == layer) {
                picked.push((net.into(), layer.into()));
            }
        }
    }
    AgentError::from_list(problems)?;
    let mut copies: Vec<LayerCopy> = Vec::new();
    for (net, layer) in &picked {
        copies.push(LayerCopy {
            src_net: net.clone(),
            dst_net: net.clone(),
            layer: layer.clone(),
        });
    }
    if opts.targets {
        for (net, layer) in &picked {
            let target = format!("{net}_target");
            let explicit = picked.iter().any(|(n, l)| *n == target && l == layer);
            if !net.ends_with("_target")
                && !explicit
                && names.contains(&format!("{target}.{layer}"))
            {
                copies.push(LayerCopy {
                    src_net: net.clone(),
                    dst_net: target,
                    layer: layer.clone(),
                });
            }
        }
    }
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
    let copies = plan(dst, opts)?;
    let src_nets = src.nets();
    let mut dst_nets = dst.nets_mut();
    // Validate everything first.
    let mut problems = Vec::new();
    let mut resolved = Vec::new(); // (src net idx, dst net idx, weight tensor idx)
    for c in &copies {
        let Some(si) = src_nets.iter().position(|n| n.name == c.src_net) else {
            problems.push(AgentError::Config(format!(
                "source agent ({}) has no network `{}`",
                src.algorithm(),
                c.src_net
            )));
            continue;
        };
        let di = dst_nets
            .iter()
            .position(|n| n.name == c.dst_net)
            .expect("planned on dst");
        let k: usize = c.layer[1..].parse().expect("layer names are lN");
        let (st, dt) = (src_nets[si].mlp.tensors(), dst_nets[di].mlp.tensors());
        if k > src_nets[si].mlp.num_layers() {
            problems.push(AgentError::Config(format!(
                "source network `{}` has no layer {}",
                c.src_net, c.layer
            )));
            continue;
        }
        for t in [2 * (k - 1), 2 * (k - 1) + 1] {
            if st[t].1 != dt[t].1 {
                let tensor = format!("{}.{}", c.dst_net, dt[t].0);
                problems.push(AgentError::ShapeMismatch {
                    tensor,
                    src: st[t].1.clone(),
                    dst: dt[t].1.clone(),
                });
            }
        }
        resolved.push((si, di, 2 * (k - 1)));
    }
    AgentError::from_list(problems)?;
    for (si, di, t0) in resolved {
        let s = &src_nets[si];
        let NetMut { mlp, adam, .. } = &mut dst_nets[di];
        let (sr, dr) = (s.mlp.tensor_ranges(), mlp.tensor_ranges());
        for t in t0..t0 + 2 {
            let (a, b) = (sr[t].clone(), dr[t].clone());
            mlp.params_mut()[b.clone()].copy_from_slice(&s.mlp.params()[a.clone()]);
            if let (false, Some(sa), Some(da)) = (opts.reset_optimizer, s.adam, adam.as_deref_mut())
            {
                da.m[b.clone()].copy_from_slice(&sa.m[a.clone()]);
                da.v[b].copy_from_slice(&sa.v[a]);
                da.steps[t] = sa.steps[t];
            }
        }
    }
    if opts.reset_optimizer {
        for net in dst_nets.iter_mut() {
            if let Some(a) = net.adam.as_deref_mut() {
                a.reset();
            }
        }
    }
    Ok(copies)
}
