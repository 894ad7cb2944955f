//! `transfer-bench`: the command line. Thin: parses arguments and calls the library crates.

mod commands;

use clap::{Parser, Subcommand};

/// Transfer learning benchmark for deep RL in continuous control (TD3, DDPG on MuJoCo).
#[derive(Parser)]
#[command(name = "transfer-bench", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Run(commands::experiment::RunArgs),
    Plan(commands::experiment::PlanArgs),
    Train(commands::train::Args),
    Report(commands::experiment::ReportArgs),
    Export(commands::experiment::ExportArgs),
    Envs(commands::envs::Args),
    Rollout(commands::rollout::Args),
    BenchEnvs(commands::bench_envs::Args),
    BenchLoop(commands::bench_loop::Args),
}

/// Sends MuJoCo's warnings to stderr, so that `--json` output on stdout stays clean.
struct StderrLog;

impl log::Log for StderrLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        // Only MuJoCo's messages; the plot renderer's are noise.
        m.level() <= log::Level::Warn && m.target().starts_with("mujoco")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("{}: {}", r.target(), r.args());
        }
    }
    fn flush(&self) {}
}

fn main() {
    static LOGGER: StderrLog = StderrLog;
    let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Warn));
    // SAFETY: no other thread exists yet.
    unsafe { mujoco_rs::prelude::install_logging_hook() };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => commands::experiment::run(a),
        Command::Plan(a) => commands::experiment::plan(a),
        Command::Train(a) => commands::train::run(a),
        Command::Report(a) => commands::experiment::report(a),
        Command::Export(a) => commands::experiment::export(a),
        Command::Envs(a) => commands::envs::run(a),
        Command::Rollout(a) => commands::rollout::run(a),
        Command::BenchEnvs(a) => commands::bench_envs::run(a),
        Command::BenchLoop(a) => commands::bench_loop::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
