//! The Python worker process and its framed protocol (worker.py describes the frames).

use std::collections::VecDeque;
use std::io::{BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::EnvError;

/// worker.py, adapters.py and the call that starts it.
fn source() -> String {
    format!("{}\n{}\nmain()\n", include_str!("worker.py"), include_str!("adapters.py"))
}

/// The worker's script, written once under a name made of its content
/// (`$TMPDIR/transfer-bench-gym/worker-<hash>.py`, atomically), so that tracebacks name its
/// lines and `ps` shows a short command.
fn script() -> std::io::Result<std::path::PathBuf> {
    use std::hash::{Hash, Hasher};
    let text = source();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    let dir = std::env::temp_dir().join("transfer-bench-gym");
    let path = dir.join(format!("worker-{:016x}.py", h.finish()));
    if !path.exists() {
        std::fs::create_dir_all(&dir)?;
        // Each call has its own temporary file: threads starting workers at once on a fresh
        // machine would otherwise race on one.
        tb_util::fs::write_atomic(&path, text.as_bytes())?;
    }
    Ok(path)
}

/// How much of the worker's stderr is kept for error messages.
const STDERR_TAIL: usize = 4000;

/// One worker process: its pipes, a reusable frame buffer and the tail of its stderr.
pub struct Worker {
    env: String,
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
    frame: Vec<u8>,
    stderr: Arc<Mutex<VecDeque<u8>>>,
}

/// Writes all of `buf` to the worker's stdin with SIGPIPE blocked in this thread: writing to a
/// worker that died gives EPIPE, an error, instead of the signal that would kill the runner
/// (whose SIGPIPE is the default action, for `transfer-bench plan | head`). A SIGPIPE the write
/// raised is taken off before the old mask returns. (A socket pair written with MSG_NOSIGNAL
/// does the same, but was slower per step in `transfer-bench bench-gym`.)
fn write_all_nosignal(input: &mut ChildStdin, buf: &[u8]) -> std::io::Result<()> {
    // SAFETY: plain signal-mask calls on local sets; no handler is installed.
    unsafe {
        let mut pipe: libc::sigset_t = std::mem::zeroed();
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut pipe);
        libc::sigaddset(&mut pipe, libc::SIGPIPE);
        libc::pthread_sigmask(libc::SIG_BLOCK, &pipe, &mut old);
        let r = input.write_all(buf);
        if matches!(&r, Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe) {
            let none = libc::timespec { tv_sec: 0, tv_nsec: 0 };
            libc::sigtimedwait(&pipe, std::ptr::null_mut(), &none);
        }
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        r
    }
}

impl Worker {
    /// Starts the interpreter of [`super::python`] on the worker's script.
    pub fn start(env: &str) -> Result<Self, EnvError> {
        let python = super::python();
        let script = script().map_err(|e| EnvError::Worker {
            env: env.into(),
            message: format!(
                "cannot write the worker's script under {}: {e}",
                std::env::temp_dir().display()
            ),
        })?;
        let mut child = Command::new(&python)
            .arg("-u")
            .arg(&script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| EnvError::Worker {
                env: env.into(),
                message: format!(
                    "cannot start the Python interpreter {} ({e}): run `make pybullet` to create \
                     the default venv ({}), or set {} to an interpreter that has gymnasium and \
                     the env's package",
                    python.display(),
                    super::default_venv().display(),
                    super::PYTHON_VAR
                ),
            })?;
        let stderr = Arc::new(Mutex::new(VecDeque::with_capacity(STDERR_TAIL)));
        if let Some(mut err) = child.stderr.take() {
            let tail = Arc::clone(&stderr);
            std::thread::spawn(move || {
                let mut buf = [0u8; 4096];
                while let Ok(n) = err.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    let mut t = tail.lock().unwrap_or_else(|e| e.into_inner());
                    t.extend(&buf[..n]);
                    let extra = t.len().saturating_sub(STDERR_TAIL);
                    t.drain(..extra);
                }
            });
        }
        let input = child.stdin.take().expect("piped stdin");
        let output = BufReader::new(child.stdout.take().expect("piped stdout"));
        Ok(Self { env: env.into(), child, input, output, frame: Vec::new(), stderr })
    }

    /// Sends one request and reads its reply into `reply`: an error when the worker refused
    /// it or is gone.
    pub fn call(&mut self, tag: u8, payload: &[u8], reply: &mut Vec<u8>) -> Result<(), EnvError> {
        let sent = (|| {
            // One frame, one send: the worker reads it with one read.
            self.frame.clear();
            self.frame.push(tag);
            self.frame.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            self.frame.extend_from_slice(payload);
            write_all_nosignal(&mut self.input, &self.frame)?;
            let mut head = [0u8; 5];
            self.output.read_exact(&mut head)?;
            let n = u32::from_le_bytes(head[1..].try_into().expect("4 bytes")) as usize;
            reply.resize(n, 0);
            self.output.read_exact(reply)?;
            Ok::<u8, std::io::Error>(head[0])
        })();
        match sent {
            Ok(b'O') => Ok(()),
            Ok(b'C') => Err(EnvError::GymChanges {
                env: self.env.clone(),
                message: String::from_utf8_lossy(reply).into_owned(),
            }),
            Ok(_) => Err(EnvError::Worker {
                env: self.env.clone(),
                message: String::from_utf8_lossy(reply).into_owned(),
            }),
            Err(e) => Err(self.gone(e)),
        }
    }

    /// The worker's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// An error of this worker's env with the tail of its stderr.
    pub fn error(&self, message: String) -> EnvError {
        let tail = self.stderr_tail();
        let message =
            if tail.is_empty() { message } else { format!("{message}\nits stderr ends:\n{tail}") };
        EnvError::Worker { env: self.env.clone(), message }
    }

    fn gone(&mut self, e: std::io::Error) -> EnvError {
        // Give the stderr reader a moment to collect the traceback of a dying worker.
        let deadline = Instant::now() + Duration::from_millis(500);
        let status = loop {
            match self.child.try_wait() {
                Ok(Some(s)) => break Some(s),
                _ if Instant::now() > deadline => break None,
                _ => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        std::thread::sleep(Duration::from_millis(50));
        let what =
            status.map_or_else(|| format!("stopped answering ({e})"), |s| format!("exited ({s})"));
        self.error(format!("the Python worker {what}"))
    }

    fn stderr_tail(&self) -> String {
        let t = self.stderr.lock().unwrap_or_else(|e| e.into_inner());
        let text = String::from_utf8_lossy(&t.iter().copied().collect::<Vec<u8>>()).into_owned();
        text.trim().to_string()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = write_all_nosignal(&mut self.input, b"Q\0\0\0\0");
        let deadline = Instant::now() + Duration::from_secs(2);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use tb_util::fs::write_atomic;

    #[test]
    fn threads_writing_the_script_at_once_all_succeed() {
        let dir = std::env::temp_dir().join(format!("tb-write-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("worker.py");
        let handles: Vec<_> = (0..8)
            .map(|_| {
                let path = path.clone();
                std::thread::spawn(move || {
                    (0..50).map(|_| write_atomic(&path, b"print(1)\n")).collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for r in h.join().unwrap() {
                r.unwrap();
            }
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "print(1)\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a .partial file was left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
