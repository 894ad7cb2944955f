//! Stop requests: Ctrl-C (SIGINT), SIGTERM (Slurm's preemption and `scancel`) and SIGUSR1
//! (`sbatch --signal=USR1@120` before a time limit) all stop every job after its next
//! checkpoint; a second Ctrl-C exits at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
use signal_hook::iterator::Signals;

/// Installs the handlers; the flag turns true on the first signal.
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGUSR1]) else {
        eprintln!("warning: could not install signal handlers; a signal kills the run without a checkpoint");
        return stop;
    };
    let s = stop.clone();
    // The handler only queues the signal; this thread prints and sets the flag.
    std::thread::spawn(move || {
        for sig in signals.forever() {
            let name = match sig {
                SIGINT => "Ctrl-C",
                SIGTERM => "SIGTERM",
                _ => "SIGUSR1",
            };
            if s.swap(true, Ordering::SeqCst) {
                if sig == SIGINT {
                    eprintln!("\nsecond Ctrl-C: exiting without a checkpoint");
                    std::process::exit(130);
                }
                continue;
            }
            eprintln!("\n{name}: stopping; each job writes a checkpoint; rerun the same command to resume");
        }
    });
    stop
}
