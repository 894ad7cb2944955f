//! # tb-bench
//!
//! Joins [`tb_envs`] and [`tb_agents`] into experiments. Data flows one way:
//! spec ([`spec`]) -> plan ([`plan`]: runs and shared training nodes) -> runner ([`runner`],
//! [`node`], [`train`]) -> store ([`store`]: plain files) -> metrics ([`metrics`], [`stats`])
//! -> report ([`report`], [`plot`]).
//!
//! ```no_run
//! use std::path::Path;
//! use tb_bench::{plan::Plan, runner, spec::Spec, store::Store};
//!
//! let spec = Spec::from_file(Path::new("experiments/paper/fig4a.toml"))?;
//! let plan = Plan::new(&spec, 0.1)?; // every step count x 0.1
//! let store = Store::new("results/fig4a-x0.1");
//! let _lock = runner::lock(&store.dir)?;
//! runner::prepare(&store, &plan, &std::fs::read_to_string("experiments/paper/fig4a.toml").unwrap(), false)?;
//! let opts = runner::RunOptions { jobs: 2, force: false, progress: true, stop: Default::default() };
//! let summary = runner::run(&plan, &store, &opts)?;
//! tb_bench::report::write_report(&store.dir)?;
//! println!("{} phases done", summary.done);
//! # Ok::<(), tb_bench::BenchError>(())
//! ```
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
