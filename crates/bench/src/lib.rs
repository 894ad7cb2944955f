//! # tb-bench
//!
//! Joins [`tb_envs`] and [`tb_agents`] into experiments: the training loop of one phase
//! ([`train`]), checkpoints ([`checkpoint`]), and (in later modules) specs, plans, the runner,
//! the results store, metrics and the report.
#![warn(missing_docs)]

pub mod algo;
pub mod checkpoint;
pub mod curve;
mod error;
pub mod estimate;
pub mod evals;
pub mod fsutil;
pub mod metrics;
pub mod node;
pub mod plan;
pub mod plot;
pub mod report;
pub mod runner;
pub mod settings;
pub mod spec;
mod spec_lines;
pub mod stats;
pub mod store;
pub mod train;

pub use algo::Algo;
pub use error::BenchError;
pub use train::{Eval, LoopConfig, Outcome, Trainer, UpdateSchedule};
