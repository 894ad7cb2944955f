//! # tb-results
//!
//! The results folder of transfer-bench as types and plain files: the compiled plan
//! ([`plan`]: runs, their roles and pairings, training nodes, loop and report settings), node
//! statuses and evaluations, `evals.csv`, `train.csv` and manifests ([`store`], [`evals`],
//! [`train_log`]). It knows nothing of MuJoCo or the agents, so results made elsewhere (a
//! cluster, a colleague, a Python agent) can be read, merged and reported.
//!
//! ```no_run
//! use tb_results::store::Store;
//! let store = Store::new("results/fig4a-x0.1");
//! let plan = store.read_plan()?.expect("a results folder");
//! for run in &plan.runs {
//!     println!("{} {:?}: {} evaluation rows", run.id, store.run_status(run)?, store.run_rows(run)?.len());
//! }
//! # Ok::<(), tb_results::ResultsError>(())
//! ```
#![warn(missing_docs)]

pub mod claims;
pub mod complete;
pub mod convention;
pub mod detection;
mod error;
pub mod evals;
pub mod json;
pub mod num;
pub mod plan;
pub mod settings;
pub mod store;
mod tensorboard;
pub mod train_log;

pub use claims::Claim;
pub use complete::Damage;
pub use convention::Convention;
pub use error::ResultsError;
pub use evals::{Eval, EvalRow};
pub use plan::{Comparison, Kind, Node, PhasePlan, Plan, Role, RunPlan};
pub use settings::{LoopConfig, MetricsConfig, UpdateSchedule};
pub use store::{NodeStatus, Status, Store};
