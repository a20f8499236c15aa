//! The error every `agent` command reports: one line, naming the file or flag and what is wrong.

use std::fmt;

/// A user-facing failure. `main` prints it as one `error: ...` line and exits non-zero.
#[derive(Debug, Clone, PartialEq)]
pub struct CliError(pub String);

impl CliError {
    /// An error about a file, with an optional 1-based line number.
    pub fn file(path: &std::path::Path, line: Option<u64>, what: impl fmt::Display) -> Self {
        match line {
            Some(line) => CliError(format!("{}:{line}: {what}", path.display())),
            None => CliError(format!("{}: {what}", path.display())),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CliError {}

impl From<sim::SimError> for CliError {
    fn from(e: sim::SimError) -> Self {
        CliError(e.to_string())
    }
}

/// Shorthand for results of the CLI layer.
pub type CliResult<T> = Result<T, CliError>;
