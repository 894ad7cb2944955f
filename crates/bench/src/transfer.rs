//! A plan's transfer as the agents crate's options: one conversion, used both where the plan
//! checks a transfer before training and where a node makes it.

use tb_agents::TransferOptions;
use tb_results::plan::{OptimizerMode, TransferSpec};

/// The options that carry out `t`.
pub fn options(t: &TransferSpec) -> TransferOptions {
    TransferOptions {
        layers: t.layers.patterns().to_vec(),
        targets: t.targets,
        reset_optimizer: t.optimizer == OptimizerMode::Reset,
    }
}
