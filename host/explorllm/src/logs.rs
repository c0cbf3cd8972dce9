//! The CSV logs of a run. Files are appended row by row; on `--resume` each
//! is cut back to the rows at or before the checkpoint's step, so a killed
//! and resumed run has every completed step exactly once.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One CSV file with a fixed header whose first column is the step.
pub struct CsvLog {
    path: PathBuf,
    out: BufWriter<File>,
}

impl CsvLog {
    /// Opens `path` for appending, writing `header` if the file is new. With
    /// `keep_until = Some(s)`, rows whose step is above `s` are dropped first.
    pub fn open(path: &Path, header: &[&str], keep_until: Option<u64>) -> Result<Self> {
        let head = header.join(",");
        let exists = path.exists();
        if exists {
            let text =
                std::fs::read_to_string(path).map_err(|e| Error::io("cannot read", path, e))?;
            let mut lines = text.lines();
            let first = lines.next().unwrap_or("");
            if first != head {
                return Err(Error::Checkpoint {
                    path: path.to_path_buf(),
                    message: format!(
                        "this log has the header `{first}`, expected `{head}`; use a fresh --out folder"
                    ),
                });
            }
            if let Some(limit) = keep_until {
                let mut kept = String::from(first);
                kept.push('\n');
                for l in lines {
                    let step: Option<u64> = l.split(',').next().and_then(|s| s.parse().ok());
                    if step.is_some_and(|s| s <= limit) {
                        kept.push_str(l);
                        kept.push('\n');
                    }
                }
                crate::checkpoint::write_atomic(path, kept.as_bytes())?;
            }
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::io("cannot open", path, e))?;
        let mut out = BufWriter::new(file);
        if !exists {
            writeln!(out, "{head}").map_err(|e| Error::io("cannot write", path, e))?;
        }
        Ok(CsvLog {
            path: path.to_path_buf(),
            out,
        })
    }

    /// Appends one row (values already formatted).
    pub fn row(&mut self, values: &[String]) -> Result<()> {
        writeln!(self.out, "{}", values.join(","))
            .map_err(|e| Error::io("cannot write", &self.path, e))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.out
            .flush()
            .map_err(|e| Error::io("cannot write", &self.path, e))
    }
}

/// Reads a CSV written by [`CsvLog`] into its header and rows.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("cannot read", path, e))?;
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    Ok((header, rows))
}
