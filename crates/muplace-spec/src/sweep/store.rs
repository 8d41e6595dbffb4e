//! A sweep's stored results (docs/sweeps.md#resuming): the journal beside the table, and the table itself
//! (Parquet or CSV). Every executor of a sweep — the CLI's threads, Python's `concurrent.futures` executors, Ray —
//! runs its cases through one [`SweepStore`], so that any of them can resume what any other left:
//!
//! 1. [`SweepStore::open`] reads the table (if it exists) and the journal `OUT.journal.jsonl` (which is newer) and
//!    keeps the finished rows of the sweep's current cases, matched by [`SweepCase::id`];
//! 2. [`SweepStore::todo`] lists the cases still to run (failed rows are not kept: a rerun retries them);
//! 3. [`SweepStore::record`] appends each case's row to the journal the moment it finishes — one JSON object a
//!    line, written with one `write` call and flushed — so an interruption (Ctrl-C, a crash, `kill -9`) loses
//!    only the cases that were running; a line torn by a kill is ignored on the next open. A failed case is a
//!    row too, its error in the `error` column;
//! 4. [`SweepStore::finish`] writes the table once every case has a row, atomically (a temporary file, then a
//!    rename), and removes the journal.
//!
//! The table's two formats are the sibling modules `parquet` ([`parquet_bytes`], [`read_parquet`]) and `csv`
//! ([`csv_text`], [`read_csv`]).

use crate::{Cell, Column, ColumnKind, SpecError, Sweep, SweepCase, result_columns};
use std::collections::{HashMap, HashSet};
use std::ffi::OsString;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::csv::{csv_text, read_csv};
use super::parquet::{parquet_bytes, read_parquet};

/// The table's last column: a failed case's error message, null for a case that ran.
pub const ERROR_COLUMN: &str = "error";

/// A JSON object: one row of a stored table or of the journal.
pub type JsonRow = serde_json::Map<String, serde_json::Value>;

/// The file format of a sweep's table, chosen by the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// `.parquet` or `.pq`.
    Parquet,
    /// `.csv` (RFC 4180).
    Csv,
}

impl TableFormat {
    /// The format of the table at `path`, by its extension.
    ///
    /// ```
    /// use muplace_spec::TableFormat;
    /// assert_eq!(TableFormat::of("study.parquet".as_ref())?, TableFormat::Parquet);
    /// assert!(TableFormat::of("study.xlsx".as_ref()).is_err());
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Table`] for another extension.
    pub fn of(path: &Path) -> Result<Self, SpecError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("parquet" | "pq") => Ok(Self::Parquet),
            Some("csv") => Ok(Self::Csv),
            _ => Err(table_error(
                path,
                "the table is written as Parquet or CSV, chosen by its extension; use FILE.parquet or FILE.csv",
            )),
        }
    }

    /// `"parquet"` or `"csv"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Parquet => "parquet",
            Self::Csv => "csv",
        }
    }
}

/// The journal beside the table `out`: `out` + `.journal.jsonl`.
#[must_use]
pub fn journal_path(out: &Path) -> PathBuf {
    let mut name = OsString::from(out.as_os_str());
    name.push(".journal.jsonl");
    PathBuf::from(name)
}

/// Every column of the stored table: [`Sweep::columns`], then [`ERROR_COLUMN`].
#[must_use]
pub fn table_columns(sweep: &Sweep) -> Vec<Column> {
    let mut columns = sweep.columns();
    columns.push(Column { name: ERROR_COLUMN.to_owned(), kind: ColumnKind::Text });
    columns
}

/// The table row of `case` (in the order of [`table_columns`]): its result cells, or null results and its error.
#[must_use]
pub fn table_row(case: &SweepCase, outcome: &Result<Vec<Cell>, String>) -> Vec<Cell> {
    match outcome {
        Ok(cells) => {
            let mut row = Sweep::row(case, cells);
            row.push(Cell::Null);
            row
        }
        Err(message) => {
            let mut row = Sweep::row(case, &vec![Cell::Null; case.result_columns().len()]);
            row.push(Cell::Text(message.clone()));
            row
        }
    }
}

/// A row as a JSON object, keyed by column name.
#[must_use]
pub fn row_json(columns: &[Column], row: &[Cell]) -> JsonRow {
    columns.iter().zip(row).map(|(c, v)| (c.name.clone(), v.to_json())).collect()
}

fn table_error(path: &Path, message: impl Into<String>) -> SpecError {
    SpecError::Table { file: path.display().to_string(), message: message.into() }
}

fn io_error(verb: &str, path: &Path, e: &std::io::Error) -> SpecError {
    table_error(path, format!("cannot {verb} it: {e}"))
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SpecError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(&dir).map_err(|e| io_error("write", path, &e))?;
    file.write_all(bytes).and_then(|()| file.flush()).map_err(|e| io_error("write", path, &e))?;
    file.persist(path).map_err(|e| io_error("write", path, &e.error))?;
    Ok(())
}

/// The stored rows of one sweep's output: what is finished, the journal that grows as cases finish, the table.
#[derive(Debug)]
pub struct SweepStore {
    out: PathBuf,
    format: TableFormat,
    journal: PathBuf,
    file: Option<std::fs::File>,
    columns: Vec<Column>,
    outcomes: HashMap<String, Result<Vec<Cell>, String>>,
    reused: usize,
    retried: usize,
    torn: usize,
    stale: usize,
    computed: usize,
    failed: usize,
    /// The journal's first lines: the reused rows, written by the first [`SweepStore::record`].
    reused_lines: String,
}

impl SweepStore {
    /// Open the output `out` of `sweep`: read the table (if it exists) and its journal, and keep the finished
    /// rows of the sweep's cases. Nothing is written until the first [`SweepStore::record`].
    ///
    /// ```
    /// # let dir = tempfile::tempdir()?;
    /// let sweep = muplace_spec::Sweep::from_toml(r#"
    ///     [base.placement]
    ///     position = [0.0, 0.0, 150.0]
    ///     [[base.part]]
    ///     shape = "sphere"
    ///     radius = 20.0
    ///     [sweep]
    ///     run = "evaluate"
    ///     [axes]
    ///     resolution = [8.0, 10.0]
    /// "#, "s.toml", ".".as_ref())?;
    /// let out = dir.path().join("study.parquet");
    /// let mut store = muplace_spec::SweepStore::open(&sweep, &out)?;
    /// for case in store.todo(&sweep) {
    ///     let outcome = case.run(None, &mut |_| std::ops::ControlFlow::Continue(())).map_err(|e| e.to_string());
    ///     store.record(case, outcome)?;
    /// }
    /// assert_eq!(store.finish(&sweep)?.len(), 2);
    /// assert_eq!(muplace_spec::SweepStore::open(&sweep, &out)?.todo(&sweep).len(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Table`] when `out` has another extension than `.parquet`, `.pq` or `.csv`, or an existing
    /// table or journal cannot be read.
    pub fn open(sweep: &Sweep, out: &Path) -> Result<Self, SpecError> {
        let format = TableFormat::of(out)?;
        let columns = table_columns(sweep);
        let journal = journal_path(out);
        let mut outcomes = HashMap::new();
        if out.exists() {
            let stored = match format {
                TableFormat::Parquet => read_parquet(out),
                TableFormat::Csv => read_csv(out, &columns),
            }
            .map_err(|e| {
                table_error(
                    out,
                    format!(
                        "cannot read the existing table to resume the sweep: {e}; remove it or choose another output"
                    ),
                )
            })?;
            for row in stored {
                if let Some((id, outcome)) = stored_outcome(sweep, &row) {
                    outcomes.insert(id, outcome);
                }
            }
        }
        let mut torn = 0usize;
        if journal.exists() {
            let text = std::fs::read_to_string(&journal).map_err(|e| io_error("read", &journal, &e))?;
            for line in text.lines().filter(|l| !l.trim().is_empty()) {
                let parsed = serde_json::from_str::<JsonRow>(line).ok();
                match parsed.and_then(|row| stored_outcome(sweep, &row)) {
                    Some((id, outcome)) => {
                        outcomes.insert(id, outcome);
                    }
                    None => torn += 1,
                }
            }
        }
        let ids: HashSet<&str> = sweep.cases.iter().map(|c| c.id.as_str()).collect();
        let known = outcomes.len();
        outcomes.retain(|id, _| ids.contains(id.as_str()));
        let stale = known - outcomes.len();
        let current = outcomes.len();
        outcomes.retain(|_, outcome| outcome.is_ok());
        let retried = current - outcomes.len();
        let mut reused_lines = String::new();
        for case in &sweep.cases {
            if let Some(outcome @ Ok(_)) = outcomes.get(&case.id) {
                let line = serde_json::Value::Object(row_json(&columns, &table_row(case, outcome)));
                let _ = writeln!(reused_lines, "{line}");
            }
        }
        Ok(Self {
            reused_lines,
            out: out.to_path_buf(),
            format,
            journal,
            file: None,
            columns,
            reused: outcomes.len(),
            outcomes,
            retried,
            torn,
            stale,
            computed: 0,
            failed: 0,
        })
    }

    /// The table's path.
    #[must_use]
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The journal's path (`OUT.journal.jsonl`).
    #[must_use]
    pub fn journal(&self) -> &Path {
        &self.journal
    }

    /// The table's format.
    #[must_use]
    pub fn format(&self) -> TableFormat {
        self.format
    }

    /// The table's columns ([`table_columns`]).
    #[must_use]
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Rows found finished by [`SweepStore::open`] and kept.
    #[must_use]
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// Failed rows found by [`SweepStore::open`]: their cases run again.
    #[must_use]
    pub fn retried(&self) -> usize {
        self.retried
    }

    /// Journal lines that could not be read (torn by a kill in the middle of a write); ignored.
    #[must_use]
    pub fn torn(&self) -> usize {
        self.torn
    }

    /// Stored rows of cases that are no longer in the sweep (the sweep changed); dropped.
    #[must_use]
    pub fn stale(&self) -> usize {
        self.stale
    }

    /// Cases recorded since [`SweepStore::open`] that ran.
    #[must_use]
    pub fn computed(&self) -> usize {
        self.computed
    }

    /// Cases recorded since [`SweepStore::open`] that failed.
    #[must_use]
    pub fn failed(&self) -> usize {
        self.failed
    }

    /// Whether `case` has a row (finished or failed).
    #[must_use]
    pub fn has(&self, case: &SweepCase) -> bool {
        self.outcomes.contains_key(&case.id)
    }

    /// Whether `case` has a finished row (not a failed one).
    #[must_use]
    pub fn is_done(&self, case: &SweepCase) -> bool {
        self.outcomes.get(&case.id).is_some_and(Result::is_ok)
    }

    /// The cases without a row yet, in case order.
    #[must_use]
    pub fn todo<'a>(&self, sweep: &'a Sweep) -> Vec<&'a SweepCase> {
        sweep.cases.iter().filter(|c| !self.has(c)).collect()
    }

    /// Record a case's outcome — its result cells, or its error message — by appending its row to the journal
    /// (one write, flushed). The first call rewrites the journal with exactly the reused rows. Returns the row.
    ///
    /// # Errors
    /// [`SpecError::Table`] when the journal cannot be written.
    pub fn record(&mut self, case: &SweepCase, outcome: Result<Vec<Cell>, String>) -> Result<Vec<Cell>, SpecError> {
        // An empty error would read back from CSV as null, i.e. as no error: every failure says something.
        let outcome =
            outcome.map_err(|m| if m.trim().is_empty() { "the case failed without a message".to_owned() } else { m });
        let row = table_row(case, &outcome);
        let mut line = serde_json::to_string(&row_json(&self.columns, &row))
            .map_err(|e| table_error(&self.journal, format!("a row has no JSON form: {e}")))?;
        line.push('\n');
        let journal = self.journal.clone();
        let file = self.begin()?;
        file.write_all(line.as_bytes()).and_then(|()| file.flush()).map_err(|e| io_error("write", &journal, &e))?;
        if outcome.is_ok() {
            self.computed += 1;
        } else {
            self.failed += 1;
        }
        self.outcomes.insert(case.id.clone(), outcome);
        Ok(row)
    }

    /// The journal, open for appending; the first time, rewritten to hold the reused rows only.
    fn begin(&mut self) -> Result<&mut std::fs::File, SpecError> {
        if self.file.is_none() {
            let text = std::mem::take(&mut self.reused_lines);
            write_atomic(&self.journal, text.as_bytes())?;
            let file = std::fs::OpenOptions::new()
                .append(true)
                .open(&self.journal)
                .map_err(|e| io_error("write", &self.journal, &e))?;
            self.file = Some(file);
        }
        self.file.as_mut().ok_or_else(|| table_error(&self.journal, "the journal is not open"))
    }

    /// The rows recorded so far (reused, computed and failed), in case order.
    #[must_use]
    pub fn rows(&self, sweep: &Sweep) -> Vec<Vec<Cell>> {
        sweep.cases.iter().filter_map(|case| self.outcomes.get(&case.id).map(|o| table_row(case, o))).collect()
    }

    /// Write the table — every case's row, in case order — atomically, and remove the journal. Returns the rows.
    ///
    /// # Errors
    /// [`SpecError::Table`] when a case has no row yet (the journal is kept: rerun to resume), or the table
    /// cannot be written.
    pub fn finish(&mut self, sweep: &Sweep) -> Result<Vec<Vec<Cell>>, SpecError> {
        let rows = self.rows(sweep);
        if rows.len() != sweep.cases.len() {
            return Err(table_error(
                &self.out,
                format!(
                    "{} of {} cases have a row; the journal `{}` keeps them: rerun the sweep to resume",
                    rows.len(),
                    sweep.cases.len(),
                    self.journal.display()
                ),
            ));
        }
        let bytes = match self.format {
            TableFormat::Parquet => parquet_bytes(&sweep.file, &self.columns, &rows)
                .map_err(|e| table_error(&self.out, format!("cannot encode the table: {e}")))?,
            TableFormat::Csv => csv_text(&self.columns, &rows).into_bytes(),
        };
        write_atomic(&self.out, &bytes)?;
        self.file = None;
        if self.journal.exists() {
            std::fs::remove_file(&self.journal).map_err(|e| io_error("remove", &self.journal, &e))?;
        }
        Ok(rows)
    }
}

/// The case id and outcome of a stored row: its result cells when it has all of them, its error when it failed.
fn stored_outcome(sweep: &Sweep, row: &JsonRow) -> Option<(String, Result<Vec<Cell>, String>)> {
    let id = row.get("case_id")?.as_str()?.to_owned();
    if let Some(serde_json::Value::String(message)) = row.get(ERROR_COLUMN) {
        return Some((id, Err(message.clone())));
    }
    let results = result_columns(sweep.run, &sweep.devices);
    let cells = results.iter().map(|c| Cell::from_json(c.kind, row.get(&c.name)?)).collect::<Option<Vec<_>>>()?;
    Some((id, Ok(cells)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SWEEP: &str = r#"
[base.placement]
position = [0.0, 100.0, 150.0]
[[base.part]]
shape = "box"
size = [40.0, 40.0, 40.0]
[sweep]
run = "evaluate"
[axes]
resolution = [8.0, 10.0, 20.0]
"#;

    fn sweep() -> Sweep {
        Sweep::from_toml(SWEEP, "t.toml", Path::new(".")).unwrap_or_else(|e| unreachable!("{e}"))
    }

    fn run(case: &SweepCase) -> Result<Vec<Cell>, String> {
        case.run(None, &mut |_| std::ops::ControlFlow::Continue(())).map_err(|e| e.to_string())
    }

    #[test]
    fn a_journal_resumes_and_failed_rows_are_retried() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
        let s = sweep();
        for name in ["t.parquet", "t.csv"] {
            let out = dir.path().join(name);
            let mut store = SweepStore::open(&s, &out).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!(store.todo(&s).len(), 3);
            let first = store.record(&s.cases[0], run(&s.cases[0])).unwrap_or_else(|e| unreachable!("{e}"));
            store.record(&s.cases[1], Err("boom".to_owned())).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!(first.last(), Some(&Cell::Null));
            assert!(store.finish(&s).is_err(), "a case has no row yet");
            drop(store);
            // A torn line is ignored; the finished row is kept, the failed one retried.
            let mut j = std::fs::OpenOptions::new()
                .append(true)
                .open(journal_path(&out))
                .unwrap_or_else(|e| unreachable!("{e}"));
            j.write_all(b"{\"case_id\": \"12").unwrap_or_else(|e| unreachable!("{e}"));
            drop(j);
            let mut store = SweepStore::open(&s, &out).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!((store.reused(), store.retried(), store.torn()), (1, 1, 1));
            let todo: Vec<usize> = store.todo(&s).iter().map(|c| c.index).collect();
            assert_eq!(todo, [1, 2]);
            store.record(&s.cases[1], Err("boom again".to_owned())).unwrap_or_else(|e| unreachable!("{e}"));
            store.record(&s.cases[2], run(&s.cases[2])).unwrap_or_else(|e| unreachable!("{e}"));
            let rows = store.finish(&s).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!(rows[0], first);
            assert_eq!(rows[1].last(), Some(&Cell::Text("boom again".to_owned())));
            assert!(!journal_path(&out).exists());
            // The table reads back: the finished rows are reused, the failed one is to run.
            let store = SweepStore::open(&s, &out).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!((store.reused(), store.retried()), (2, 1));
            assert_eq!(store.rows(&s)[0], first);
        }
    }
}
