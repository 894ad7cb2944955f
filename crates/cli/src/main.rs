//! `transfer-bench`: the command line. Thin: parses arguments and calls the library crates.

mod commands;

use clap::{Parser, Subcommand};

/// Transfer learning benchmark for deep RL in continuous control (TD3, DDPG and any registered algorithm, on MuJoCo).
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
    Evaluate(commands::evaluate::Args),
    Video(commands::video::Args),
    Report(commands::experiment::ReportArgs),
    Claims(commands::claims::Args),
    Export(commands::experiment::ExportArgs),
    Status(commands::status::Args),
    Merge(commands::merge::Args),
    Slurm(commands::slurm::Args),
    Envs(commands::envs::Args),
    Algos(commands::algos::Args),
    Rollout(commands::rollout::Args),
    BenchEnvs(commands::bench_envs::Args),
    BenchGym(commands::bench_gym::Args),
    BenchLoop(commands::bench_loop::Args),
    BenchDetect(commands::bench_detect::Args),
}

fn main() {
    // No logger: tb-envs prints MuJoCo's warnings to stderr (`mujoco: ...`), keeping `--json`
    // output on stdout clean, and the plot renderer's `log` messages are dropped.
    // `transfer-bench plan ... | head` ends quietly, as other Unix tools do, instead of a panic
    // on the closed pipe. SAFETY: called first thing, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => commands::experiment::run(a),
        Command::Plan(a) => commands::experiment::plan(a),
        Command::Train(a) => commands::train::run(a),
        Command::Evaluate(a) => commands::evaluate::run(a),
        Command::Video(a) => commands::video::run(a),
        Command::Report(a) => commands::experiment::report(a),
        Command::Claims(a) => commands::claims::run(a),
        Command::Export(a) => commands::experiment::export(a),
        Command::Status(a) => commands::status::run(a),
        Command::Merge(a) => commands::merge::run(a),
        Command::Slurm(a) => commands::slurm::run(a),
        Command::Envs(a) => commands::envs::run(a),
        Command::Algos(a) => commands::algos::run(a),
        Command::Rollout(a) => commands::rollout::run(a),
        Command::BenchEnvs(a) => commands::bench_envs::run(a),
        Command::BenchGym(a) => commands::bench_gym::run(a),
        Command::BenchLoop(a) => commands::bench_loop::run(a),
        Command::BenchDetect(a) => commands::bench_detect::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
