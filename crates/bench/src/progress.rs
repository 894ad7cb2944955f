//! Progress of a run: bars on a terminal; on anything else (a cluster's log file) a plain line
//! per job every 30 s (run, phase, step/total, steps/s, last evaluation, ETA).

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use tb_report::format::duration;

/// Seconds between plain lines of one job.
const PLAIN_EVERY: Duration = Duration::from_secs(30);

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).expect("valid template").progress_chars("=> ")
}

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Bars,
    Plain,
    Quiet,
}

/// The progress display of one runner invocation.
pub struct Progress {
    mode: Mode,
    multi: MultiProgress,
    overall: ProgressBar,
}

impl Progress {
    /// Bars when `show` and stderr is a terminal, plain lines when `show` and it is not.
    pub fn new(show: bool, name: &str, total_steps: u64, done_steps: u64) -> Self {
        let mode = match (show, std::io::stderr().is_terminal()) {
            (false, _) => Mode::Quiet,
            (true, true) => Mode::Bars,
            (true, false) => Mode::Plain,
        };
        let multi = MultiProgress::with_draw_target(if mode == Mode::Bars {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        });
        let overall = multi.add(ProgressBar::new(total_steps));
        overall.set_style(style(
            "{prefix:.bold} [{elapsed_precise}] [{wide_bar}] {pos}/{len} steps  ETA {eta}  {msg}",
        ));
        overall.set_prefix(name.to_string());
        overall.set_position(done_steps);
        Progress { mode, multi, overall }
    }

    /// Sets the overall message (`3/8 phases done`).
    pub fn set_message(&self, msg: String) {
        self.overall.set_message(msg);
    }

    /// Prints a line above the bars (to stderr when there are none).
    pub fn println(&self, line: String) {
        if self.mode == Mode::Bars {
            let _ = self.multi.println(line);
        } else {
            eprintln!("{line}");
        }
    }

    /// A job's display, labelled `label`, over `total` steps starting at `start`.
    pub fn job(&self, label: String, total: u64, start: u64) -> Job {
        let bar = (self.mode == Mode::Bars).then(|| {
            let b = self.multi.add(ProgressBar::new(total));
            b.set_style(style("  {prefix:<60!} [{bar:30}] {pos:>7}/{len:7} {msg}"));
            b.set_prefix(label.clone());
            b.set_position(start);
            b
        });
        Job {
            label,
            total,
            bar,
            overall: self.overall.clone(),
            plain: self.mode == Mode::Plain,
            started: Instant::now(),
            first_step: start,
            reported: start,
            last_line: Instant::now(),
            last_return: None,
        }
    }

    /// Clears the bars.
    pub fn finish(&self) {
        self.overall.finish_and_clear();
    }
}

/// The display of one job (one node being trained).
pub struct Job {
    label: String,
    total: u64,
    bar: Option<ProgressBar>,
    overall: ProgressBar,
    plain: bool,
    started: Instant,
    first_step: u64,
    reported: u64,
    last_line: Instant,
    last_return: Option<f64>,
}

impl Job {
    /// Records the last evaluation's mean return.
    pub fn eval(&mut self, mean_return: f64) {
        self.last_return = Some(mean_return);
    }

    /// Called after every env step; cheap unless something is due.
    pub fn step(&mut self, phase_step: u64) {
        if !(phase_step.is_multiple_of(250) || phase_step == self.total) {
            return;
        }
        let secs = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = phase_step.saturating_sub(self.first_step) as f64 / secs;
        let ret = self.last_return.map_or("-".to_string(), |r| format!("{r:.1}"));
        self.overall.inc(phase_step.saturating_sub(self.reported));
        self.reported = phase_step;
        if let Some(bar) = &self.bar {
            bar.set_position(phase_step);
            bar.set_message(format!("{rate:>5.0} steps/s  last eval {ret}"));
        }
        if self.plain && (self.last_line.elapsed() >= PLAIN_EVERY || phase_step == self.total) {
            self.last_line = Instant::now();
            let eta = if rate > 0.0 {
                duration(self.total.saturating_sub(phase_step) as f64 / rate)
            } else {
                "-".into()
            };
            eprintln!(
                "{}: step {phase_step}/{}, {rate:.0} steps/s, last eval {ret}, ETA {eta}",
                self.label, self.total
            );
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
