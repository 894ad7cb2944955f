//! # tb-bench
//!
//! Joins [`tb_envs`] and [`tb_agents`] into experiments. Data flows one way:
//! spec ([`spec`]) -> plan ([`plan`]: runs with roles and pairings, shared training nodes,
//! every transfer checked) -> runner ([`runner`], [`node`], [`train`]) -> results folder
//! ([`tb_results`]) -> metrics and report ([`tb_report`], which reads the folder alone).
//!
//! ```no_run
//! use std::path::Path;
//! use tb_bench::{plan, runner, spec::Spec};
//! use tb_results::Store;
//!
//! let path = Path::new("experiments/paper/fig4a.toml");
//! let spec = Spec::from_file(path)?;
//! let compiled = plan::compile(&spec, 0.1)?; // every step count x 0.1
//! let store = Store::new("results/fig4a-x0.1");
//! let _lock = runner::lock(&store.dir, None)?;
//! runner::prepare(&store, &compiled.plan, &std::fs::read_to_string(path).unwrap(), false, None)?;
//! let opts = runner::RunOptions { jobs: 2, progress: true, stop: Default::default(), only: None };
//! let summary = runner::run(&compiled, &store, &opts)?;
//! tb_report::write_report(&store.dir)?;
//! println!("{} phases done", summary.done);
//! # Ok::<(), tb_bench::BenchError>(())
//! ```
#![warn(missing_docs)]

pub mod checkpoint;
pub mod clips;
pub mod diagnostics;
mod error;
pub mod estimate;
pub mod kinds;
pub mod limits;
pub mod node;
pub mod plan;
pub mod presets;
mod progress;
pub mod runner;
pub mod saved;
pub mod settings;
pub mod shard;
pub mod spec;
mod spec_check;
mod spec_lines;
pub mod train;
mod transfer;
pub mod video;
pub mod watch;

pub use error::BenchError;
pub use tb_report as report;
pub use tb_results as results;
pub use train::{Eval, LoopConfig, Outcome, Trainer, UpdateSchedule};
