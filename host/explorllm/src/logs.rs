//! The CSV logs of a run. Files are appended row by row; on `--resume` each
//! is cut back to the rows at or before the checkpoint's step, so a killed
//! and resumed run has every completed step exactly once.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One CSV file with a fixed header whose first column is the step.
///
/// Columns added to a log in a later version go at the end of its header. A
/// run folder written before (its header a leading part of the current one)
/// is resumed in its own format: its header stays and every row is cut to
/// its columns, so one file never mixes row lengths.
pub struct CsvLog {
    path: PathBuf,
    out: BufWriter<File>,
    columns: usize,
}

impl CsvLog {
    /// Opens `path` for appending, writing `header` if the file is new. With
    /// `keep_until = Some(s)`, rows whose step is above `s` are dropped first.
    pub fn open(path: &Path, header: &[&str], keep_until: Option<u64>) -> Result<Self> {
        let head = header.join(",");
        let mut has_header = false;
        let mut columns = header.len();
        if path.exists() {
            let text =
                std::fs::read_to_string(path).map_err(|e| Error::io("cannot read", path, e))?;
            // Only whole lines count: a kill can leave a row (or the
            // header) cut short at the end of the file.
            let lines: Vec<&str> = text
                .split_inclusive('\n')
                .filter(|l| l.ends_with('\n'))
                .map(|l| l.trim_end_matches(['\n', '\r']))
                .collect();
            if lines.is_empty() && head.starts_with(text.trim_end()) {
                // Empty or a partial header: the process died before its
                // first flush; the log starts afresh.
                crate::checkpoint::write_atomic(path, format!("{head}\n").as_bytes())?;
            } else {
                let first = lines.first().copied().unwrap_or("");
                let older = first.split(',').collect::<Vec<_>>();
                let is_older = !first.is_empty()
                    && older.len() < header.len()
                    && older[..] == header[..older.len()];
                if is_older {
                    columns = older.len();
                } else if first != head {
                    return Err(Error::Checkpoint {
                        path: path.to_path_buf(),
                        message: format!(
                            "this log has the header `{first}`, expected `{head}`; use a fresh --out folder"
                        ),
                    });
                }
                if let Some(limit) = keep_until {
                    let mut kept = format!("{first}\n");
                    for l in &lines[1..] {
                        let step: Option<u64> = l.split(',').next().and_then(|s| s.parse().ok());
                        if step.is_some_and(|s| s <= limit) {
                            kept.push_str(l);
                            kept.push('\n');
                        }
                    }
                    crate::checkpoint::write_atomic(path, kept.as_bytes())?;
                }
            }
            has_header = true;
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::io("cannot open", path, e))?;
        let mut out = BufWriter::new(file);
        if !has_header {
            writeln!(out, "{head}").map_err(|e| Error::io("cannot write", path, e))?;
        }
        Ok(CsvLog {
            path: path.to_path_buf(),
            out,
            columns,
        })
    }

    /// The columns this file has: the header's, or fewer for a log of an
    /// older version.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Appends one row (values already formatted, in the current header's
    /// order; values beyond an older log's columns are left out).
    pub fn row(&mut self, values: &[String]) -> Result<()> {
        let n = values.len().min(self.columns);
        writeln!(self.out, "{}", values[..n].join(","))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// What a SIGKILL can leave behind (found by scripts/fault-inject.py):
    /// an empty log or a cut header (killed before the first flush), and a
    /// last row cut short (a buffer flushed half-way).
    #[test]
    fn a_killed_log_reopens() {
        let t = tempfile::tempdir().unwrap();
        let header = ["step", "value"];
        for left in ["", "st", "step,va"] {
            let p = t.path().join("empty.csv");
            std::fs::write(&p, left).unwrap();
            let mut log = CsvLog::open(&p, &header, Some(0)).unwrap();
            log.row(&["1".into(), "x".into()]).unwrap();
            log.flush().unwrap();
            assert_eq!(std::fs::read_to_string(&p).unwrap(), "step,value\n1,x\n");
        }
        let p = t.path().join("cut.csv");
        std::fs::write(&p, "step,value\n10,a\n20,b\n3").unwrap();
        drop(CsvLog::open(&p, &header, Some(20)).unwrap());
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "step,value\n10,a\n20,b\n",
            "the cut row (step `3` of `30,...`) is dropped, not kept as step 3"
        );
        std::fs::write(&p, "other,header\n").unwrap();
        assert!(CsvLog::open(&p, &header, Some(0)).is_err());
    }

    /// A log of an older version, whose header lacks the columns added since
    /// at its end, is resumed in its own format; any other header is refused.
    #[test]
    fn an_older_log_keeps_its_columns() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("old.csv");
        std::fs::write(&p, "step,value\n10,a\n20,b\n").unwrap();
        let header = ["step", "value", "init"];
        let mut log = CsvLog::open(&p, &header, Some(10)).unwrap();
        assert_eq!(log.columns(), 2);
        log.row(&["15".into(), "c".into(), "ao".into()]).unwrap();
        log.flush().unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "step,value\n10,a\n15,c\n"
        );
        // A new file gets every column.
        let q = t.path().join("new.csv");
        let mut log = CsvLog::open(&q, &header, None).unwrap();
        assert_eq!(log.columns(), 3);
        log.row(&["1".into(), "x".into(), "no".into()]).unwrap();
        log.flush().unwrap();
        assert_eq!(
            std::fs::read_to_string(&q).unwrap(),
            "step,value,init\n1,x,no\n"
        );
        // Not a leading part: refused.
        std::fs::write(&p, "step,init\n").unwrap();
        assert!(CsvLog::open(&p, &header, Some(0)).is_err());
        std::fs::write(&p, "step,value,init,more\n").unwrap();
        assert!(CsvLog::open(&p, &header, Some(0)).is_err());
    }
}
