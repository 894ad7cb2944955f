//! Parameters seen by name, as PyTorch's `named_parameters()` plus the optimizer state of each.
//!
//! This is all the training loop, layer transfer and checkpoints know of an agent's networks,
//! so an agent with any kind of network (a Gaussian policy, an ensemble) fits: it lists its
//! tensors as `net.layer.tensor` (`actor.l1.weight`, `critic2_target.l3.bias`, `actor.mean.bias`).
//! A *layer* is a name without its last part (`actor.l1`); a *net* is the first part (`actor`);
//! nets whose name ends in `_target` are target networks.

use crate::nn::{Adam, Mlp};

/// Adam state of one tensor.
#[derive(Debug)]
pub struct OptimState<'a> {
    /// First moment (`exp_avg`).
    pub exp_avg: &'a [f32],
    /// Second moment (`exp_avg_sq`).
    pub exp_avg_sq: &'a [f32],
    /// Step count (torch keeps one per tensor).
    pub step: u64,
}

/// Adam state of one tensor, mutable.
#[derive(Debug)]
pub struct OptimStateMut<'a> {
    /// First moment (`exp_avg`).
    pub exp_avg: &'a mut [f32],
    /// Second moment (`exp_avg_sq`).
    pub exp_avg_sq: &'a mut [f32],
    /// Step count.
    pub step: &'a mut u64,
}

impl OptimStateMut<'_> {
    /// Zero moments and step (as a new torch optimizer).
    pub fn reset(&mut self) {
        self.exp_avg.fill(0.0);
        self.exp_avg_sq.fill(0.0);
        *self.step = 0;
    }
}

/// A parameter tensor by name: `actor.l1.weight` with shape `[400, obs]`, row-major.
#[derive(Debug)]
pub struct Param<'a> {
    /// Full name, `net.layer.tensor`.
    pub name: String,
    /// PyTorch shape: `[out, in]` for dense weights, `[out]` for biases.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: &'a [f32],
    /// Optimizer state (none for target networks and tensors nothing trains).
    pub optim: Option<OptimState<'a>>,
}

/// A parameter tensor by name, mutable.
#[derive(Debug)]
pub struct ParamMut<'a> {
    /// Full name, `net.layer.tensor`.
    pub name: String,
    /// PyTorch shape.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: &'a mut [f32],
    /// Optimizer state.
    pub optim: Option<OptimStateMut<'a>>,
}

/// The layer of a tensor name: `actor.l1.weight` -> `actor.l1`.
pub fn layer_of(tensor: &str) -> &str {
    tensor.rsplit_once('.').map_or(tensor, |(l, _)| l)
}

/// The net of a tensor or layer name: `actor.l1.weight` -> `actor`.
pub fn net_of(name: &str) -> &str {
    name.split_once('.').map_or(name, |(n, _)| n)
}

/// Whether a net, layer or tensor name belongs to a target network.
pub fn is_target(name: &str) -> bool {
    net_of(name).ends_with("_target")
}

/// Layer names of a tensor list, in first-seen order.
pub fn layer_names<'a>(tensor_names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for t in tensor_names {
        let l = layer_of(t);
        if out.last().is_none_or(|last| last != l) && !out.iter().any(|o| o == l) {
            out.push(l.to_string());
        }
    }
    out
}

/// How a net's tensors are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Naming {
    /// By layer: `net.l1.weight`, `net.l1.bias`, `net.l2.weight`, ... (sfujim's `nn.Linear`s).
    Layers,
    /// A one-layer net by the net alone: `net.weight`, `net.bias` (SAC's heads, as CleanRL's
    /// `fc_mean`, are `actor.mean.weight`).
    Head,
}

impl Naming {
    /// The parameter name of `mlp` tensor `tensor` ([`Mlp::tensors`]'s `l1.weight`, ...) in net
    /// `net`.
    pub fn name(self, net: &str, tensor: &str) -> String {
        match self {
            Naming::Layers => format!("{net}.{tensor}"),
            Naming::Head => {
                let kind = tensor.strip_prefix("l1.").expect("a head has one layer");
                format!("{net}.{kind}")
            }
        }
    }
}

/// The tensors of `mlp` as parameters of net `net` (`net.l1.weight`, ...), with `adam`'s state.
pub fn mlp_params<'a>(net: &str, mlp: &'a Mlp, adam: Option<&'a Adam>) -> Vec<Param<'a>> {
    named_params(net, Naming::Layers, mlp, adam)
}

/// The tensors of `mlp`, named by `naming`, with `adam`'s state.
pub fn named_params<'a>(
    net: &str,
    naming: Naming,
    mlp: &'a Mlp,
    adam: Option<&'a Adam>,
) -> Vec<Param<'a>> {
    mlp.tensors()
        .into_iter()
        .enumerate()
        .map(|(i, (name, shape, r))| Param {
            name: naming.name(net, &name),
            shape,
            data: &mlp.params()[r.clone()],
            optim: adam.map(|a| OptimState {
                exp_avg: &a.m[r.clone()],
                exp_avg_sq: &a.v[r],
                step: a.steps[i],
            }),
        })
        .collect()
}

/// Splits `v` into consecutive pieces of the given lengths.
fn split_lengths<'a>(mut v: &'a mut [f32], lengths: &[usize]) -> Vec<&'a mut [f32]> {
    let mut out = Vec::with_capacity(lengths.len());
    for &n in lengths {
        let (head, tail) = std::mem::take(&mut v).split_at_mut(n);
        out.push(head);
        v = tail;
    }
    out
}

/// As [`mlp_params`], mutable.
pub fn mlp_params_mut<'a>(
    net: &str,
    mlp: &'a mut Mlp,
    adam: Option<&'a mut Adam>,
) -> Vec<ParamMut<'a>> {
    named_params_mut(net, Naming::Layers, mlp, adam)
}

/// As [`named_params`], mutable.
pub fn named_params_mut<'a>(
    net: &str,
    naming: Naming,
    mlp: &'a mut Mlp,
    adam: Option<&'a mut Adam>,
) -> Vec<ParamMut<'a>> {
    let tensors = mlp.tensors();
    // Tensors are laid out back to back from offset 0; the splits below rely on it.
    debug_assert!(tensors
        .windows(2)
        .all(|w| w[0].2.end == w[1].2.start && tensors[0].2.start == 0));
    let lengths: Vec<usize> = tensors.iter().map(|t| t.2.len()).collect();
    let data = split_lengths(mlp.params_mut(), &lengths);
    let mut optim: Vec<Option<OptimStateMut<'a>>> = match adam {
        None => (0..lengths.len()).map(|_| None).collect(),
        Some(a) => {
            let m = split_lengths(&mut a.m, &lengths);
            let v = split_lengths(&mut a.v, &lengths);
            m.into_iter()
                .zip(v)
                .zip(a.steps.iter_mut())
                .map(|((exp_avg, exp_avg_sq), step)| {
                    Some(OptimStateMut { exp_avg, exp_avg_sq, step })
                })
                .collect()
        }
    };
    tensors
        .into_iter()
        .zip(data)
        .zip(optim.drain(..))
        .map(|(((name, shape, _), data), optim)| ParamMut {
            name: naming.name(net, &name),
            shape,
            data,
            optim,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_split_into_net_and_layer() {
        assert_eq!(layer_of("critic1_target.l3.bias"), "critic1_target.l3");
        assert_eq!(net_of("critic1_target.l3.bias"), "critic1_target");
        assert!(is_target("critic1_target.l3") && !is_target("critic1.l3"));
        let names = ["a.l1.weight", "a.l1.bias", "a.l2.weight", "b.mean.bias"];
        assert_eq!(layer_names(names), ["a.l1", "a.l2", "b.mean"]);
        assert_eq!(Naming::Layers.name("actor", "l2.bias"), "actor.l2.bias");
        assert_eq!(Naming::Head.name("actor.mean", "l1.weight"), "actor.mean.weight");
    }
}
