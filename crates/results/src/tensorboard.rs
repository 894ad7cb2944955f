//! TensorBoard events of a run (`runs/<run>/tensorboard/`): evaluation returns and training
//! diagnostics on the run's step axis, so `tensorboard --logdir DIR` shows every run with its
//! phases one after the other.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use tb_tfevents::{file_name, EventsFile, Scalar};

use crate::evals::EvalRow;
use crate::json::write_atomic;
use crate::train_log::RunTrainRow;
use crate::ResultsError;

/// The file name of every run's events (one file, rewritten whole).
const HOST: &str = "transfer-bench";

/// Rewrites the run's events file in `dir` from its evaluation and training rows.
pub fn write(dir: &Path, evals: &[EvalRow], train: &[RunTrainRow]) -> Result<(), ResultsError> {
    let start = train.first().map_or(0.0, |r| r.row.wall_time - 1.0).max(0.0);
    let mut events = EventsFile::new(start);
    // Evaluation mean return per (phase, step), in order: a phase's last evaluation and the
    // next phase's first share a step, and both are shown.
    let mut means: Vec<(&str, u64, f64, usize)> = Vec::new();
    for r in evals {
        match means.last_mut() {
            Some(m) if m.0 == r.phase && m.1 == r.global_step => {
                m.2 += r.ret;
                m.3 += 1;
            }
            _ => means.push((&r.phase, r.global_step, r.ret, 1)),
        }
    }
    let wall_at = |step: u64| {
        train
            .iter()
            .find(|t| t.global_step >= step)
            .or(train.last())
            .map_or(start, |t| t.row.wall_time)
    };
    for (_, step, sum, n) in means {
        events.push(&Scalar {
            tag: "eval/return",
            step: step as i64,
            value: (sum / n as f64) as f32,
            wall_time: wall_at(step),
        });
    }
    for t in train {
        for (name, value) in t.row.scalars() {
            if let Some(v) = value {
                let tag = format!("train/{name}");
                events.push(&Scalar {
                    tag: &tag,
                    step: t.global_step as i64,
                    value: v as f32,
                    wall_time: t.row.wall_time,
                });
            }
        }
    }
    // TensorBoard loads every file whose name contains "tfevents", so the temp file must not.
    // Its name is unique to this call: runners of two splits of a folder (and two jobs of one
    // runner sharing a run) may rewrite one run's events at once, and with a shared temp name
    // one's rename found the file already moved by the other (the clock's nanoseconds tell
    // apart equal pids on two hosts). A killed writer's temp is cleaned as every other
    // (`.….tmp-…`).
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let n = CALLS.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let partial = dir.join(format!(".events.tmp-{}-{n}-{nanos}", std::process::id()));
    write_atomic(&partial, &events.into_bytes())?;
    let path = dir.join(file_name(0, HOST));
    std::fs::rename(&partial, &path).map_err(|e| ResultsError::io(&path, e))
}
