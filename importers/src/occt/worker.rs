//! Running an Open CASCADE import in a child process, and the child's side of it.
//!
//! # Protocol
//!
//! The parent runs `WORKER… FILE OPTIONS_JSON` (the caller's command with two arguments
//! appended), standard input closed. `OPTIONS_JSON` is the [`WorkerOptions`] of the read
//! (plane, faces, healing tolerance, size limit) as one JSON object. The worker prints one
//! line of JSON as the **last line** of its standard output, a [`WorkerAnswer`], and exits
//! with
//!
//! * `0`: the answer is `{"Drawing": {…}}`, the drawing;
//! * `1`: the answer is `{"Error": {"kind": …, "entity": …, "message": …}}`, the import
//!   error (the parent rebuilds it with its own path);
//! * `2`: the arguments were wrong (usage on standard error, no answer).
//!
//! Anything else — death by a signal (OCCT's segfaults), another exit code, no or an
//! unreadable answer, the time limit passed (the worker is then killed) — becomes an
//! [`ImportError`] naming the file and what happened, with the end of the worker's standard
//! error. Output printed before the answer is ignored, so stray prints of OCCT cannot
//! corrupt it (the worker also sends C++ `std::cout` to standard error).

use super::read_in_process;
use crate::{Drawing, ImportError, ImportOptions, OcctRun, PlaneChoice};
use serde::{Deserialize, Serialize};
use std::ffi::{OsStr, OsString};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Longest an isolated read may take by default: 10 minutes.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(600);

/// Bytes of the worker's standard error kept for error messages.
const STDERR_TAIL: usize = 4096;

/// How long the worker's output may still take to arrive once it has exited.
const PIPE_GRACE: Duration = Duration::from_secs(2);

/// The options a worker needs, as sent on its command line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkerOptions {
    /// The plane choice.
    pub plane: WorkerPlane,
    /// Faces by index or name.
    pub faces: Vec<String>,
    /// Healing tolerance, mm.
    pub heal_tol: Option<f64>,
    /// Size limit, bytes.
    pub max_file_size: u64,
}

/// [`PlaneChoice`] on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum WorkerPlane {
    /// [`PlaneChoice::Auto`].
    Auto,
    /// [`PlaneChoice::Z`].
    Z(f64),
    /// [`PlaneChoice::Plane`].
    Plane {
        /// A point of the plane.
        origin: [f64; 3],
        /// Its normal.
        normal: [f64; 3],
    },
}

impl WorkerOptions {
    /// The worker's part of `opts`.
    pub fn from_options(opts: &ImportOptions) -> WorkerOptions {
        WorkerOptions {
            plane: match opts.plane {
                PlaneChoice::Auto => WorkerPlane::Auto,
                PlaneChoice::Z(z) => WorkerPlane::Z(z),
                PlaneChoice::Plane { origin, normal } => WorkerPlane::Plane { origin, normal },
            },
            faces: opts.faces.clone(),
            heal_tol: opts.heal_tol,
            max_file_size: opts.max_file_size,
        }
    }
    /// Import options with these settings (the rest default).
    pub fn to_options(&self) -> ImportOptions {
        ImportOptions {
            plane: match self.plane {
                WorkerPlane::Auto => PlaneChoice::Auto,
                WorkerPlane::Z(z) => PlaneChoice::Z(z),
                WorkerPlane::Plane { origin, normal } => PlaneChoice::Plane { origin, normal },
            },
            faces: self.faces.clone(),
            heal_tol: self.heal_tol,
            max_file_size: self.max_file_size,
            occt: OcctRun::InProcess,
            ..ImportOptions::default()
        }
    }
}

/// The worker's answer: the last line of its standard output.
#[derive(Debug, Serialize, Deserialize)]
pub enum WorkerAnswer {
    /// The drawing (exit code 0).
    Drawing(Drawing),
    /// The import error (exit code 1).
    Error(WorkerError),
}

/// An [`ImportError`] without its path, as the worker sends it.
#[derive(Debug, Serialize, Deserialize)]
pub struct WorkerError {
    /// `io`, `invalid`, `unsupported`, `internal` or `unknown_format`.
    pub kind: String,
    /// The entity, for `invalid`.
    pub entity: Option<String>,
    /// The message (for `io`, the I/O error's text).
    pub message: String,
}

impl WorkerError {
    fn from_error(e: &ImportError) -> WorkerError {
        let (kind, entity, message) = match e {
            ImportError::Io { source, .. } => ("io", None, source.to_string()),
            ImportError::Invalid {
                entity, message, ..
            } => ("invalid", entity.clone(), message.clone()),
            ImportError::Unsupported { message, .. } => ("unsupported", None, message.clone()),
            ImportError::Internal { message, .. } => ("internal", None, message.clone()),
            ImportError::UnknownFormat { known, .. } => ("unknown_format", None, known.clone()),
        };
        WorkerError {
            kind: kind.into(),
            entity,
            message,
        }
    }

    fn into_error(self, path: &Path) -> ImportError {
        let path = path.to_path_buf();
        match self.kind.as_str() {
            "io" => ImportError::Io {
                path,
                source: std::io::Error::other(self.message),
            },
            "invalid" => ImportError::Invalid {
                path,
                entity: self.entity,
                message: self.message,
            },
            "unsupported" => ImportError::Unsupported {
                path,
                message: self.message,
            },
            "unknown_format" => ImportError::UnknownFormat {
                path,
                known: self.message,
            },
            _ => ImportError::Internal {
                path,
                reader: "STEP/IGES",
                message: self.message,
            },
        }
    }
}

/// Reads a STEP or IGES file in a child process running `worker` (see the module docs for
/// the protocol), with the [`DEFAULT_TIMEOUT`]. A crash, a signal or a hang of Open
/// CASCADE becomes an [`ImportError`] naming the file; this process is never at risk.
pub fn read_isolated(
    path: &Path,
    opts: &ImportOptions,
    worker: Command,
) -> Result<Drawing, ImportError> {
    read_isolated_timeout(path, opts, worker, DEFAULT_TIMEOUT)
}

/// [`read_isolated`] with a time limit of its own.
pub fn read_isolated_timeout(
    path: &Path,
    opts: &ImportOptions,
    worker: Command,
    timeout: Duration,
) -> Result<Drawing, ImportError> {
    read_isolated_limited(path, opts, worker, timeout, None)
}

/// Most bytes of the worker's answer read (its standard output); a larger answer is an
/// error.
pub const MAX_ANSWER: u64 = 4 << 30;

/// Puts the worker in a process group of its own (so a timeout kills whatever it started),
/// has the kernel kill it when this process dies (Linux), and limits its address space to
/// `memory` bytes when given. Runs in the child between fork and exec.
#[cfg(unix)]
fn limit_child(worker: &mut Command, memory: Option<u64>) {
    use std::os::unix::process::CommandExt;
    worker.process_group(0);
    // SAFETY: only async-signal-safe calls (setrlimit, prctl) between fork and exec.
    unsafe {
        worker.pre_exec(move || {
            if let Some(m) = memory {
                let lim = libc::rlimit {
                    rlim_cur: m as libc::rlim_t,
                    rlim_max: m as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
            }
            #[cfg(target_os = "linux")]
            {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            }
            Ok(())
        });
    }
}

/// Kills the worker and its process group.
fn kill_all(child: &mut std::process::Child) {
    #[cfg(unix)]
    {
        // SAFETY: signals the group the worker leads (its pid), which it alone started.
        unsafe {
            libc::kill(-(child.id() as libc::pid_t), libc::SIGKILL);
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// [`read_isolated`] with a time limit and, when given, a limit on the worker's address
/// space in bytes (an import that needs more fails as a crash of the reader, and says
/// which limit it met).
pub fn read_isolated_limited(
    path: &Path,
    opts: &ImportOptions,
    mut worker: Command,
    timeout: Duration,
    memory: Option<u64>,
) -> Result<Drawing, ImportError> {
    #[cfg(unix)]
    limit_child(&mut worker, memory);
    // The file's own I/O errors come from here, with their kind.
    std::fs::metadata(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let json = serde_json::to_string(&WorkerOptions::from_options(opts))
        .map_err(|e| internal(path, format!("the worker options cannot be written: {e}")))?;
    let program = PathBuf::from(worker.get_program());
    worker
        .arg(path)
        .arg(json)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = worker.spawn().map_err(|e| {
        internal(
            path,
            format!(
                "the import worker {} cannot be started: {e}",
                program.display()
            ),
        )
    })?;
    // The pipes are drained on threads of their own; their results come back through
    // channels, so that a grandchild holding a pipe open cannot block this read.
    let (out_tx, out_rx) = mpsc::channel();
    let (err_tx, err_rx) = mpsc::channel();
    if let Some(mut o) = child.stdout.take() {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = (&mut o).take(MAX_ANSWER + 1).read_to_end(&mut buf);
            // keep draining, so that the worker is not blocked on a full pipe
            let _ = std::io::copy(&mut o, &mut std::io::sink());
            let _ = out_tx.send(buf);
        });
    }
    if let Some(mut e) = child.stderr.take() {
        std::thread::spawn(move || {
            let mut tail: Vec<u8> = Vec::new();
            let mut chunk = [0u8; 8192];
            while let Ok(n) = e.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                tail.extend_from_slice(&chunk[..n]);
                if tail.len() > 2 * STDERR_TAIL {
                    tail.drain(..tail.len() - STDERR_TAIL);
                }
            }
            if tail.len() > STDERR_TAIL {
                tail.drain(..tail.len() - STDERR_TAIL);
            }
            let _ = err_tx.send(tail);
        });
    }

    let start = Instant::now();
    let mut nap = Duration::from_millis(1);
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if start.elapsed() >= timeout => {
                kill_all(&mut child);
                break None;
            }
            Ok(None) => {
                std::thread::sleep(nap);
                nap = (nap * 2).min(Duration::from_millis(50));
            }
            Err(e) => {
                kill_all(&mut child);
                return Err(internal(
                    path,
                    format!("waiting for the import worker: {e}"),
                ));
            }
        }
    };
    let grace = Instant::now() + PIPE_GRACE;
    let left = || grace.saturating_duration_since(Instant::now());
    let stdout = out_rx.recv_timeout(left()).unwrap_or_default();
    let stderr = err_rx.recv_timeout(left()).unwrap_or_default();
    let stderr = String::from_utf8_lossy(&stderr).trim().to_string();
    let with_stderr = |msg: String| {
        if stderr.is_empty() {
            msg
        } else {
            format!(
                "{msg}; the reader's last output: {}",
                last_lines(&stderr, 3)
            )
        }
    };
    let Some(status) = status else {
        return Err(ImportError::invalid(
            path,
            None,
            with_stderr(format!(
                "reading took longer than {} s; the import worker was stopped",
                timeout.as_secs_f64()
            )),
        ));
    };
    if stdout.len() as u64 > MAX_ANSWER {
        return Err(ImportError::invalid(
            path,
            None,
            format!("the import worker's answer is larger than {MAX_ANSWER} bytes"),
        ));
    }
    let memory_hint = |msg: String| match memory {
        Some(m) => format!(
            "{msg} (the reader may have met its memory limit of {} MiB: --occt-memory raises it)",
            m >> 20
        ),
        None => msg,
    };
    match status.code() {
        Some(0) | Some(1) => {
            let text = String::from_utf8_lossy(&stdout);
            let line = text
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("");
            match serde_json::from_str::<WorkerAnswer>(line) {
                Ok(WorkerAnswer::Drawing(d)) => Ok(d),
                Ok(WorkerAnswer::Error(e)) => Err(e.into_error(path)),
                Err(e) => Err(internal(
                    path,
                    with_stderr(format!("the import worker's answer cannot be read: {e}")),
                )),
            }
        }
        Some(code) => Err(internal(
            path,
            with_stderr(memory_hint(format!(
                "the import worker exited with code {code}"
            ))),
        )),
        None => Err(ImportError::invalid(
            path,
            None,
            with_stderr(memory_hint(format!(
                "Open CASCADE crashed reading this file ({}); the read ran in a separate \
                 process, so only this file is affected",
                signal_text(&status)
            ))),
        )),
    }
}

fn internal(path: &Path, message: String) -> ImportError {
    ImportError::Internal {
        path: path.to_path_buf(),
        reader: "STEP/IGES",
        message,
    }
}

fn last_lines(s: &str, n: usize) -> String {
    let lines: Vec<&str> = s.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(n)..].join(" | ")
}

#[cfg(unix)]
fn signal_text(status: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match status.signal() {
        Some(sig) => {
            let name = match sig {
                4 => " (SIGILL)",
                6 => " (SIGABRT)",
                7 => " (SIGBUS)",
                8 => " (SIGFPE)",
                9 => " (SIGKILL, perhaps out of memory)",
                11 => " (SIGSEGV)",
                15 => " (SIGTERM)",
                31 => " (SIGSYS)",
                _ => "",
            };
            format!("killed by signal {sig}{name}")
        }
        None => format!("{status}"),
    }
}

#[cfg(not(unix))]
fn signal_text(status: &ExitStatus) -> String {
    format!("{status}")
}

/// The worker's side: reads `FILE` with the options `OPTIONS_JSON` in this process and
/// prints the answer (see the module docs); returns the exit code. `args` are the
/// arguments after the program name and any subcommand, exactly `[FILE, OPTIONS_JSON]`.
///
/// The `qdconvert` binary calls this for its hidden first argument `__occt-worker`:
/// `qdconvert __occt-worker FILE OPTIONS_JSON`.
pub fn worker_main<I, S>(args: I) -> i32
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args: Vec<OsString> = args
        .into_iter()
        .map(|a| a.as_ref().to_os_string())
        .collect();
    if args.len() != 2 {
        eprintln!(
            "usage: WORKER FILE OPTIONS_JSON (the Open CASCADE import worker; got {} argument(s))",
            args.len()
        );
        return 2;
    }
    let path = PathBuf::from(&args[0]);
    let Some(json) = args[1].to_str() else {
        eprintln!("OPTIONS_JSON is not UTF-8");
        return 2;
    };
    let wopts: WorkerOptions = match serde_json::from_str(json) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("OPTIONS_JSON cannot be read: {e}");
            return 2;
        }
    };
    super::ffi::init_occt(true);
    let (answer, code) = match read_in_process(&path, &wopts.to_options()) {
        Ok(d) => (WorkerAnswer::Drawing(d), 0),
        Err(e) => (WorkerAnswer::Error(WorkerError::from_error(&e)), 1),
    };
    let line = match serde_json::to_string(&answer) {
        Ok(l) => l,
        Err(e) => {
            let err = WorkerAnswer::Error(WorkerError {
                kind: "internal".into(),
                entity: None,
                message: format!("the drawing cannot be written as JSON: {e}"),
            });
            match serde_json::to_string(&err) {
                Ok(l) => l,
                Err(_) => return 3,
            }
        }
    };
    let stdout = std::io::stdout();
    let mut lock = stdout.lock();
    let ok = writeln!(lock)
        .and_then(|_| writeln!(lock, "{line}"))
        .and_then(|_| lock.flush());
    if ok.is_err() {
        return 3;
    }
    code
}

/// Runs [`read_isolated_timeout`] for an [`OcctRun::Worker`].
pub(crate) fn read_with_worker(
    path: &Path,
    opts: &ImportOptions,
    program: &Path,
    args: &[OsString],
    timeout: Duration,
) -> Result<Drawing, ImportError> {
    let mut cmd = Command::new(program);
    cmd.args(args);
    read_isolated_timeout(path, opts, cmd, timeout)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_round_trip() {
        let opts = ImportOptions {
            plane: PlaneChoice::Plane {
                origin: [1.0, 2.0, 3.0],
                normal: [0.0, 1.0, 0.0],
            },
            faces: vec!["3".into(), "top".into()],
            heal_tol: Some(0.01),
            max_file_size: 1234,
            ..ImportOptions::default()
        };
        let w = WorkerOptions::from_options(&opts);
        let back: WorkerOptions =
            serde_json::from_str(&serde_json::to_string(&w).unwrap()).unwrap();
        let o = back.to_options();
        assert_eq!(o.plane, opts.plane);
        assert_eq!(o.faces, opts.faces);
        assert_eq!(o.heal_tol, opts.heal_tol);
        assert_eq!(o.max_file_size, 1234);
        assert_eq!(o.occt, OcctRun::InProcess);
    }

    #[test]
    fn errors_keep_their_kind() {
        let p = Path::new("/x/a.step");
        let e = ImportError::invalid(p, Some("#12".into()), "bad");
        let back = WorkerError::from_error(&e).into_error(Path::new("/y/a.step"));
        match back {
            ImportError::Invalid {
                path,
                entity,
                message,
            } => {
                assert_eq!(path, Path::new("/y/a.step"));
                assert_eq!(entity.as_deref(), Some("#12"));
                assert_eq!(message, "bad");
            }
            other => panic!("{other:?}"),
        }
    }
}
