//! The project's one CSV format and its one writer: actions files (`a0,...`), traces
//! (`t,obs_0,...,reward,...`) and `progress.csv` all go through here.
//!
//! Writes are atomic: rows go to a temporary file beside the target, which is flushed and renamed, so a
//! failed or interrupted command never leaves a half-written file.

use crate::error::{Error, Result};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A table of numbers with named columns: what every CSV file of the project holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names, in order.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(columns: Vec<String>) -> Self {
        Table { columns, rows: Vec::new() }
    }

    /// The index of a column.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// One column's values.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// Reads a CSV file of numbers. Every row must have the header's length and hold finite numbers
    /// (empty cells read as NaN only where `allow_empty`).
    pub fn read(path: &Path, allow_empty: bool) -> Result<Table> {
        let text = fs::read_to_string(path).map_err(|e| Error::file(path, None, format!("cannot read: {e}")))?;
        Self::parse(path, &text, allow_empty)
    }

    /// [`Table::read`] on text already in memory; `path` names it in errors.
    pub fn parse(path: &Path, text: &str, allow_empty: bool) -> Result<Table> {
        let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(text.as_bytes());
        let columns: Vec<String> = reader
            .headers()
            .map_err(|e| Error::file(path, Some(1), format!("bad header: {e}")))?
            .iter()
            .map(|c| c.trim().to_string())
            .collect();
        if columns.is_empty() || columns.iter().all(|c| c.is_empty()) {
            return Err(Error::file(path, Some(1), "missing header"));
        }
        let mut rows = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line());
                Error::file(path, line, format!("unreadable row: {e}"))
            })?;
            let line = record.position().map(|p| p.line());
            if record.len() != columns.len() {
                return Err(Error::file(
                    path,
                    line,
                    format!("expected {} columns, found {}", columns.len(), record.len()),
                ));
            }
            let mut row = Vec::with_capacity(columns.len());
            for (cell, name) in record.iter().zip(&columns) {
                let cell = cell.trim();
                if cell.is_empty() && allow_empty {
                    row.push(f64::NAN);
                    continue;
                }
                let value: f64 = cell
                    .parse()
                    .map_err(|_| Error::file(path, line, format!("column '{name}': '{cell}' is not a number")))?;
                if !value.is_finite() {
                    return Err(Error::file(path, line, format!("column '{name}': '{cell}' is not a finite number")));
                }
                row.push(value);
            }
            rows.push(row);
        }
        Ok(Table { columns, rows })
    }

    /// Renders the table as CSV text. NaN cells are written empty (columns that do not apply).
    pub fn to_csv(&self) -> String {
        let mut out = self.columns.join(",");
        out.push('\n');
        for row in &self.rows {
            out.push_str(&format_row(row));
        }
        out
    }

    /// Writes the table atomically (see the module docs).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.to_csv().as_bytes())
    }
}

/// One CSV row of numbers, newline-terminated; NaN is written as an empty cell. Each value is written in
/// the shortest form that reads back exactly (as f32 when it is one, which all simulator values are).
pub fn format_row(row: &[f64]) -> String {
    let mut out = String::new();
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if v.is_nan() {
            continue;
        }
        if (*v as f32) as f64 == *v {
            out.push_str(&format!("{}", *v as f32));
        } else {
            out.push_str(&format!("{v}"));
        }
    }
    out.push('\n');
    out
}

/// The temporary file a write to `path` goes through.
fn temporary_for(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// Writes `bytes` to `path` through a flushed temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_for(path);
    let result = (|| {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        Error::file(path, None, format!("cannot write: {e}"))
    })
}

/// Appends one complete row to a CSV file (creating it with `header` if absent), in a single write that
/// is flushed before returning, so a crash leaves either the whole row or none of it.
pub fn append_row(path: &Path, header: &[&str], row: &[f64]) -> Result<()> {
    let exists = path.exists();
    let mut text = String::new();
    if !exists {
        text.push_str(&header.join(","));
        text.push('\n');
    }
    text.push_str(&format_row(row));
    let result = (|| {
        let mut file = fs::OpenOptions::new().create(true).append(true).open(path)?;
        file.write_all(text.as_bytes())?;
        file.sync_data()
    })();
    result.map_err(|e| Error::file(path, None, format!("cannot append: {e}")))
}

/// The columns of an actions file: `a0..a{dim-1}`.
fn action_columns(dim: usize) -> Vec<String> {
    (0..dim).map(|i| format!("a{i}")).collect()
}

/// Writes `actions` (`dim` per step, row after row) as the actions file [`read_actions`] reads, atomically.
pub fn write_actions(path: &Path, actions: &[f32], dim: usize) -> Result<()> {
    let mut table = Table::new(action_columns(dim));
    table.rows = actions.chunks_exact(dim).map(|a| a.iter().map(|&x| f64::from(x)).collect()).collect();
    table.write(path)
}

/// Reads an actions file: header `a0,...,a{dim-1}`, one row per step, finite numbers.
pub fn read_actions(path: &Path, dim: usize) -> Result<Vec<Vec<f32>>> {
    let table = Table::read(path, false)?;
    let expected = action_columns(dim);
    if table.columns != expected {
        return Err(Error::file(
            path,
            Some(1),
            format!("header must be '{}', found '{}'", expected.join(","), table.columns.join(",")),
        ));
    }
    if table.rows.is_empty() {
        return Err(Error::file(path, None, "no actions (the file has only a header)"));
    }
    Ok(table.rows.iter().map(|r| r.iter().map(|v| *v as f32).collect()).collect())
}

#[cfg(test)]
mod tests {
    use super::{Table, format_row, read_actions};
    use crate::error::{Error, Result};
    use std::fs;
    use std::path::Path;

    fn parse_actions(text: &str) -> Result<Vec<Vec<f32>>> {
        let dir = std::env::temp_dir().join(format!("csvio-{}-{}", std::process::id(), text.len()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("A.csv");
        fs::write(&path, text).unwrap();
        let result = read_actions(&path, 4).map_err(|e| Error(e.0.replace(&path.display().to_string(), "A.csv")));
        fs::remove_dir_all(&dir).unwrap();
        result
    }

    #[test]
    fn actions_parse() {
        assert_eq!(parse_actions("a0,a1,a2,a3\n1,0,-0.5,0.25\n").unwrap(), vec![vec![1.0, 0.0, -0.5, 0.25]]);
    }

    #[test]
    fn bad_actions_name_file_and_line() {
        assert_eq!(
            parse_actions("a0,a1,a2,a3\n1,0,0,0\n1,0,0\n").unwrap_err().0,
            "A.csv:3: expected 4 columns, found 3"
        );
        assert_eq!(parse_actions("a0,a1,a2,a3\n1,0,x,0\n").unwrap_err().0, "A.csv:2: column 'a2': 'x' is not a number");
        assert_eq!(
            parse_actions("a0,a1,a2,a3\nNaN,0,0,0\n").unwrap_err().0,
            "A.csv:2: column 'a0': 'NaN' is not a finite number"
        );
        assert_eq!(
            parse_actions("a0,a1,a2\n1,0,0\n").unwrap_err().0,
            "A.csv:1: header must be 'a0,a1,a2,a3', found 'a0,a1,a2'"
        );
        assert_eq!(parse_actions("a0,a1,a2,a3\n").unwrap_err().0, "A.csv: no actions (the file has only a header)");
        assert!(
            read_actions(Path::new("/nonexistent/A.csv"), 4)
                .unwrap_err()
                .0
                .starts_with("/nonexistent/A.csv: cannot read")
        );
    }

    #[test]
    fn rows_round_trip_and_nan_is_empty() {
        let row = format_row(&[3.0, 0.1234567, f64::NAN, -1.0, 0.7f32 as f64]);
        assert_eq!(row, "3,0.1234567,,-1,0.7\n");
        let table = Table::parse(Path::new("p.csv"), &format!("a,b,c,d,e\n{row}"), true).unwrap();
        assert_eq!(table.rows[0][1], 0.1234567);
        assert_eq!(table.rows[0][4] as f32, 0.7f32);
        assert!(table.rows[0][2].is_nan());
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("csvio-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("T.csv");
        Table { columns: vec!["t".into()], rows: vec![vec![1.0]] }.write(&path).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "t\n1\n");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }
}
