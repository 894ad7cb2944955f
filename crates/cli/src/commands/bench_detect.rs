//! `transfer-bench bench-detect`: what a detector costs while it watches training (its
//! models' fit, their scores on every transition, the rounds of tracking models), against
//! plain training in the same process.

use tb_bench::estimate::{measure_loop, measure_watched_loop};
use tb_bench::spec::default_watch;

/// Full-loop env steps/s while each model-based detector watches, at its default (full-scale)
/// settings, against plain training; and the seconds of one fit of its models.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench bench-detect --env InvertedPendulum-v5 --steps 3000"
)]
pub struct Args {
    /// Env.
    #[arg(long, default_value = "InvertedPendulum-v5")]
    env: String,
    /// Algorithm.
    #[arg(long, default_value = "td3")]
    algo: String,
    /// Training steps before the watch (the models' first fit reads them).
    #[arg(long, default_value_t = 5000)]
    pre: u64,
    /// Timed steps watched (3000: three rounds of tracking models at the default window).
    #[arg(long, default_value_t = 3000)]
    steps: u64,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    println!(
        "{} on {}: {} steps before the watch, {} watched steps timed, default detector settings (5 members of 200-200, window 1000)",
        a.algo, a.env, a.pre, a.steps
    );
    // Plain training is timed again just before each detector, so that each ratio compares
    // two measurements taken under the same load of this shared machine.
    println!(
        "| detector | first fit (s) | plain steps/s | watched steps/s | against plain training | rounds | alarms |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, detector, track) in
        [("cusum", "cusum", false), ("cusum, track", "cusum", true), ("mbcd", "mbcd", false)]
    {
        let plain = measure_loop(&a.algo, &a.env, a.steps, 0)?;
        let c = measure_watched_loop(
            &a.algo,
            &a.env,
            a.pre,
            a.steps,
            default_watch(detector, track),
            0,
        )?;
        println!(
            "| {name} | {:.1} | {plain:.0} | {:.0} | {:.2}x | {} | {} |",
            c.fit_seconds,
            c.steps_per_s,
            c.steps_per_s / plain,
            c.rounds,
            c.alarms
        );
    }
    Ok(())
}
