//! The library's error: one line, naming the file or flag and what is wrong, which the `agent` command
//! prints as its `error: ...` line.

use std::fmt;

/// A failure a user can act on: bad input, a missing or damaged file, a diverged run.
#[derive(Debug, Clone, PartialEq)]
pub struct Error(pub String);

impl Error {
    /// An error about a file, with an optional 1-based line number.
    pub fn file(path: &std::path::Path, line: Option<u64>, what: impl fmt::Display) -> Self {
        match line {
            Some(line) => Error(format!("{}:{line}: {what}", path.display())),
            None => Error(format!("{}: {what}", path.display())),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

impl From<sim::SimError> for Error {
    fn from(e: sim::SimError) -> Self {
        Error(e.to_string())
    }
}

/// Results of this crate (`E` defaults to [`Error`]).
pub type Result<T, E = Error> = std::result::Result<T, E>;
