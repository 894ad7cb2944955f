//! The largest values a spec may ask for. Each is far beyond any experiment of the paper (its
//! largest phase is 1M steps, its largest network 400-300) and small enough that `plan` stays
//! cheap and no step count can wrap around; docs/spec.md lists them.

/// Env steps of one phase (and of a phase after `--scale`): 10^9, about 20 days at 600 steps/s.
pub const MAX_STEPS: u64 = 1_000_000_000;
/// Seeds of one spec.
pub const MAX_SEEDS: usize = 1000;
/// The largest seed value (an integer that JSON readers keep exact).
pub const MAX_SEED: u64 = 1 << 52;
/// The largest `--scale`.
pub const MAX_SCALE: f64 = 1000.0;
/// Episodes of one evaluation (checked with the loop settings).
pub use tb_results::settings::MAX_EVAL_EPISODES;
/// Training phases of one plan.
pub const MAX_NODES: usize = 100_000;

/// `Err` naming `what` and the limit when `steps` is over [`MAX_STEPS`].
pub fn check_steps(what: &str, steps: u64) -> Result<(), String> {
    if steps > MAX_STEPS {
        Err(format!("{what} = {steps} is over the limit of {MAX_STEPS} env steps per phase"))
    } else {
        Ok(())
    }
}
