//! The `qdconvert` command: a thin layer over the library. Raw arguments are parsed by
//! clap, validated into [`qdconvert::pipeline::ConvertOptions`], and handed to the
//! library; this file only orchestrates files, prints and chooses exit codes.
//!
//! Exit codes: 0 when every file converted, 1 when any failed (each failure is reported
//! and the others still run), 2 for usage errors.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if let Some(code) = cli::worker(&args) {
        return code;
    }
    cli::run(args)
}
