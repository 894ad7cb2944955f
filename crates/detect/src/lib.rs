//! # tb-detect
//!
//! Detecting a change of dynamics from what an agent sees. A detector here is a *rule* over a
//! stream of scalar scores: a score per transition (the standardised negative log-likelihood
//! of a transition under a dynamics model fitted before the change) or per episode (the mean
//! of those, or the episode's return). The scores are computed elsewhere (the models live with
//! the agents' networks); this crate holds what is pure arithmetic, so that a recorded score
//! stream can be replayed at any threshold without retraining:
//!
//! - [`Cusum`]: Page's cumulative sum, the decision rule of MBCD (Alegre, Bazzan and da Silva
//!   2021) on model residuals;
//! - [`PageHinkley`]: the Page-Hinkley test, two-sided, the naive baseline on episode returns;
//! - [`Bocpd`]: Bayesian online change-point detection (Adams and MacKay 2007) with a
//!   Normal-Gamma model and a constant hazard;
//! - [`metrics`]: detection delay, false alarms and misses of one run, and the
//!   delay-versus-false-alarm curve of a threshold sweep.
//!
//! ```
//! use tb_detect::{alarms, Cusum, Rule};
//! // In control (score about 0) then shifted by +2 from index 100.
//! let scores: Vec<f64> = (0..200).map(|i| if i < 100 { 0.0 } else { 2.0 }).collect();
//! let mut rule = Cusum::new(0.5, 10.0);
//! // g grows by 2 - 0.5 = 1.5 a step after the shift: above 10 at the 7th shifted score.
//! assert_eq!(alarms(&mut rule, &scores), vec![106, 113, 120, 127, 134, 141, 148, 155, 162, 169, 176, 183, 190, 197]);
//! ```

#![warn(missing_docs)]

mod bocpd;
mod cusum;
pub mod metrics;
mod page_hinkley;
mod rule;
pub mod special;

pub use bocpd::Bocpd;
pub use cusum::Cusum;
pub use page_hinkley::PageHinkley;
pub use rule::{alarms, AnyRule, Rule, RuleConfig};
