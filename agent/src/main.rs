//! The `agent` command line: train, evaluate, replay and benchmark.

use agent::cli::{self, RunError};
use std::process::ExitCode;

fn main() -> ExitCode {
    // TD3 runs its two halves of each update on two threads of its own; matrixmultiply's threads on top
    // of them would only queue (see agent::learn::nn). Set before any other thread exists.
    // SAFETY: first statement of main, single-threaded.
    unsafe { agent::learn::nn::set_gemm_threads(1) };
    // Rust ignores SIGPIPE, which turns `agent crosscheck | head` into a panic on the next print;
    // a command-line tool should end quietly instead, as `cat` does.
    // SAFETY: restoring a signal's default disposition before any thread exists.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    match cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(RunError::Usage(e)) => e.exit(),
        Err(RunError::Setting(e) | RunError::Failed(e)) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
