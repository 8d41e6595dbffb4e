//! `muplace sweep SWEEP.toml --out results.parquet`: run every case of a sweep file (docs/sweeps.md) and write
//! one row per case, as Parquet or CSV.
//!
//! Resumable: after each finished case its row is appended to a journal beside the output (`OUT.journal.jsonl`,
//! one JSON object a line, written with one `write` call and flushed); the table is written once at the end,
//! atomically (temporary file + rename), and the journal removed. A rerun reads the output and the journal and
//! runs only the cases found in neither (matched by `case_id`, a hash of what the case runs), so an interrupted
//! run — Ctrl-C, or a killed process — loses and duplicates nothing.

use std::collections::HashMap;
use std::ffi::OsString;
use std::fmt::Write as _;
use std::io::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Instant;

use muplace_spec::{Cell, Column, ColumnKind, SpecError, Sweep, SweepCase, result_columns};

use super::{Failure, output};

/// `muplace sweep` arguments.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The sweep file (TOML): a base spec and the keys to vary (see docs/sweeps.md).
    sweep: PathBuf,
    /// The table to write, one row per case: FILE.parquet or FILE.csv. Cases already in it, or in its journal
    /// FILE.journal.jsonl after an interruption, are not run again.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Cases run at once. Each optimisation already spreads over every core, so more jobs gain little (10–20 % on
    /// 2 cores); they help most with many small cases on many cores. The rows do not depend on it.
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
    /// List the cases (their varied values, ids and whether they are done) and exit without running any.
    #[arg(long)]
    dry_run: bool,
    /// Print one JSON object on stdout: a summary with the best row (the rows themselves are in --out).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Parquet,
    Csv,
}

impl Format {
    fn of(path: &Path) -> Result<Self, Failure> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("parquet" | "pq") => Ok(Self::Parquet),
            Some("csv") => Ok(Self::Csv),
            _ => Err(Failure::usage(format!(
                "--out `{}`: the table is written as Parquet or CSV, chosen by its extension; use FILE.parquet or FILE.csv",
                path.display()
            ))),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Parquet => "parquet",
            Self::Csv => "csv",
        }
    }
}

/// The journal beside `out`: `out` + `.journal.jsonl`.
pub fn journal_path(out: &Path) -> PathBuf {
    let mut name = OsString::from(out.as_os_str());
    name.push(".journal.jsonl");
    PathBuf::from(name)
}

/// Run `muplace sweep`.
#[allow(clippy::too_many_lines)] // the steps of a run, in order: read, resume, run, write, report
pub fn run(args: &SweepArgs) -> Result<(), Failure> {
    let start = Instant::now();
    let format = Format::of(&args.out)?;
    if args.jobs == 0 {
        return Err(Failure::usage("--jobs must be at least 1".to_owned()));
    }
    let sweep = Sweep::from_file(&args.sweep).map_err(Failure::from)?;
    let columns = sweep.columns();
    let results = result_columns(sweep.run);
    let journal = journal_path(&args.out);

    // What earlier runs finished: the output, then the journal (which is newer).
    let mut done: HashMap<String, Vec<Cell>> = HashMap::new();
    if args.out.exists() {
        let stored = match format {
            Format::Parquet => read_parquet(&args.out),
            Format::Csv => read_csv(&args.out, &columns),
        }
        .map_err(|e| {
            Failure::usage(format!(
                "cannot read the existing `{}` to resume the sweep: {e}; remove it or choose another --out",
                args.out.display()
            ))
        })?;
        for row in stored {
            if let Some((id, cells)) = stored_result(&row, &results) {
                done.insert(id, cells);
            }
        }
    }
    let mut torn = 0usize;
    if journal.exists() {
        let text = std::fs::read_to_string(&journal).map_err(|e| file_failure("read", &journal, &e))?;
        for line in text.lines().filter(|l| !l.trim().is_empty()) {
            let parsed = serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(line).ok();
            match parsed.and_then(|row| stored_result(&row, &results)) {
                Some((id, cells)) => {
                    done.insert(id, cells);
                }
                None => torn += 1,
            }
        }
    }
    let known = done.len();
    done.retain(|id, _| sweep.cases.iter().any(|c| c.id == *id));
    let stale = known - done.len();
    let reused = done.len();
    if args.dry_run {
        return list(&sweep, &done, args.json);
    }
    if torn > 0 {
        eprintln!(
            "muplace sweep: ignored {torn} unreadable line(s) of `{}` (a run killed mid-write)",
            journal.display()
        );
    }
    if stale > 0 {
        eprintln!(
            "muplace sweep: {stale} stored row(s) belong to no case of this sweep (the sweep changed) and are dropped"
        );
    }

    let todo: Vec<&SweepCase> = sweep.cases.iter().filter(|c| !done.contains_key(&c.id)).collect();
    let mut computed = 0usize;
    if !todo.is_empty() {
        // The journal holds exactly the reused rows from here on (torn lines gone), then grows by one line per case.
        let mut text = String::new();
        for case in sweep.cases.iter().filter(|c| done.contains_key(&c.id)) {
            if let Some(cells) = done.get(&case.id) {
                text.push_str(&journal_line(&columns, &Sweep::row(case, cells))?);
            }
        }
        output::write_atomic(&journal, text.as_bytes())?;
        let mut file =
            std::fs::OpenOptions::new().append(true).open(&journal).map_err(|e| file_failure("write", &journal, &e))?;
        computed = run_cases(&sweep, &todo, args.jobs, &columns, &mut done, &mut file, &journal)?;
    }

    let rows: Vec<Vec<Cell>> =
        sweep.cases.iter().filter_map(|case| done.get(&case.id).map(|cells| Sweep::row(case, cells))).collect();
    if rows.len() != sweep.cases.len() {
        return Err(Failure::internal(format!(
            "internal error: {} of {} cases have a row; the journal `{}` keeps them, rerun to resume",
            rows.len(),
            sweep.cases.len(),
            journal.display()
        )));
    }
    let bytes = match format {
        Format::Parquet => parquet_bytes(&sweep.file, &columns, &rows).map_err(Failure::internal)?,
        Format::Csv => csv_text(&columns, &rows).into_bytes(),
    };
    output::write_atomic(&args.out, &bytes)?;
    if journal.exists() {
        std::fs::remove_file(&journal).map_err(|e| file_failure("remove", &journal, &e))?;
    }
    summary(&Summary {
        sweep: &sweep,
        columns: &columns,
        rows: &rows,
        out: &args.out,
        format,
        computed,
        reused,
        seconds: start.elapsed().as_secs_f64(),
        json: args.json,
    })
}

/// Run `todo` on `jobs` threads; each finished row goes to the journal at once. Returns how many ran.
#[allow(clippy::too_many_lines)]
fn run_cases(
    sweep: &Sweep,
    todo: &[&SweepCase],
    jobs: usize,
    columns: &[Column],
    done: &mut HashMap<String, Vec<Cell>>,
    journal: &mut std::fs::File,
    journal_path: &Path,
) -> Result<usize, Failure> {
    let cancel = Arc::new(AtomicBool::new(false));
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let (cancel, interrupted) = (cancel.clone(), interrupted.clone());
        // A first Ctrl-C stops the running cases (their rows are not kept) and keeps the journal; a second one ends
        // the process at once.
        let _ = ctrlc::set_handler(move || {
            if interrupted.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            cancel.store(true, Ordering::SeqCst);
        });
    }
    let total = sweep.cases.len() as u64;
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cases  eta {eta}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(total - todo.len() as u64);
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut computed = 0usize;
    let mut failure: Option<Failure> = None;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<(usize, Result<Vec<Cell>, SpecError>)>();
        for _ in 0..jobs.min(todo.len()) {
            let tx = tx.clone();
            let (next, stop, cancel) = (&next, &stop, cancel.clone());
            scope.spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(case) = todo.get(i) else { break };
                    let result = case.run(Some(cancel.clone()), &mut |_| ControlFlow::Continue(()));
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, result) in rx {
            let case = todo[i];
            if interrupted.load(Ordering::SeqCst) {
                stop.store(true, Ordering::SeqCst);
                continue; // a cancelled search is not a result
            }
            match result {
                Ok(cells) if failure.is_none() => {
                    let row = Sweep::row(case, &cells);
                    let written = journal_line(columns, &row).and_then(|line| {
                        journal
                            .write_all(line.as_bytes())
                            .and_then(|()| journal.flush())
                            .map_err(|e| file_failure("write", journal_path, &e))
                    });
                    if let Err(f) = written {
                        failure = Some(f);
                        stop.store(true, Ordering::SeqCst);
                        cancel.store(true, Ordering::SeqCst);
                        continue;
                    }
                    let message = mu_v_message(columns, &row);
                    if bar.is_hidden() {
                        eprintln!(
                            "muplace sweep: case {} done ({}/{total}): {message}",
                            case.index,
                            bar.position() + 1
                        );
                    }
                    bar.set_message(format!("case {}: {message}", case.index));
                    bar.inc(1);
                    done.insert(case.id.clone(), cells);
                    computed += 1;
                }
                Ok(_) => {}
                Err(e) => {
                    if failure.is_none() {
                        failure = Some(case_failure(case, e));
                    }
                    stop.store(true, Ordering::SeqCst);
                    cancel.store(true, Ordering::SeqCst);
                }
            }
        }
    });
    bar.finish_and_clear();
    if interrupted.load(Ordering::SeqCst) {
        let mut f = Failure::usage(format!(
            "interrupted: {} of {} cases are done and kept in `{}`; run the same command again to resume",
            done.len(),
            sweep.cases.len(),
            journal_path.display()
        ));
        f.code = 130;
        return Err(f);
    }
    if let Some(f) = failure {
        eprintln!(
            "muplace sweep: stopped; {} of {} cases are done and kept in `{}`: fix the case and rerun to resume",
            done.len(),
            sweep.cases.len(),
            journal_path.display()
        );
        return Err(f);
    }
    Ok(computed)
}

/// A file that cannot be read or written (exit 1).
fn file_failure(verb: &str, path: &Path, e: &std::io::Error) -> Failure {
    Failure::internal(format!("cannot {verb} `{}`: {e}", path.display()))
}

/// A failed case: its error, named by the case when the error does not say it.
fn case_failure(case: &SweepCase, e: SpecError) -> Failure {
    match e {
        SpecError::Run { message } => Failure::from(SpecError::Run { message: format!("{}: {message}", case.name) }),
        other => Failure::from(other),
    }
}

fn mu_v_message(columns: &[Column], row: &[Cell]) -> String {
    let at = |name: &str| columns.iter().position(|c| c.name == name).and_then(|i| row.get(i));
    match (at("mu_v"), at("feasible")) {
        (Some(Cell::Float(mu)), Some(Cell::Bool(feasible))) => {
            format!("μ_v {mu:.4}{}", if *feasible { "" } else { " (infeasible)" })
        }
        _ => String::new(),
    }
}

/// The row as one JSON line of the journal.
fn journal_line(columns: &[Column], row: &[Cell]) -> Result<String, Failure> {
    let object: serde_json::Map<String, serde_json::Value> =
        columns.iter().zip(row).map(|(c, v)| (c.name.clone(), v.to_json())).collect();
    let mut line = serde_json::to_string(&object).map_err(Failure::internal)?;
    line.push('\n');
    Ok(line)
}

/// The case id and result cells of a stored row, when it has all of them.
fn stored_result(row: &serde_json::Map<String, serde_json::Value>, results: &[Column]) -> Option<(String, Vec<Cell>)> {
    let id = row.get("case_id")?.as_str()?.to_owned();
    let cells = results.iter().map(|c| Cell::from_json(c.kind, row.get(&c.name)?)).collect::<Option<Vec<_>>>()?;
    Some((id, cells))
}

// --- Parquet ----------------------------------------------------------------------------------------------------

/// The table as a Parquet file: one row group, every column OPTIONAL (null where a case does not set a varied
/// key), text as UTF-8 strings, no compression. pandas (pyarrow) and polars read it.
pub fn parquet_bytes(
    sweep_file: &str,
    columns: &[Column],
    rows: &[Vec<Cell>],
) -> Result<Vec<u8>, parquet::errors::ParquetError> {
    use parquet::basic::{LogicalType, Repetition, Type as Physical};
    use parquet::column::writer::ColumnWriter;
    use parquet::data_type::ByteArray;
    use parquet::file::metadata::KeyValue;
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::types::Type;

    let fields = columns
        .iter()
        .map(|c| {
            let physical = match c.kind {
                ColumnKind::Int => Physical::INT64,
                ColumnKind::Float => Physical::DOUBLE,
                ColumnKind::Bool => Physical::BOOLEAN,
                ColumnKind::Text => Physical::BYTE_ARRAY,
            };
            let builder = Type::primitive_type_builder(&c.name, physical).with_repetition(Repetition::OPTIONAL);
            let builder =
                if c.kind == ColumnKind::Text { builder.with_logical_type(Some(LogicalType::String)) } else { builder };
            builder.build().map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let schema = Arc::new(Type::group_type_builder("muplace_sweep").with_fields(fields).build()?);
    let properties = WriterProperties::builder()
        .set_created_by(format!("muplace {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(vec![KeyValue::new("muplace.sweep".to_owned(), sweep_file.to_owned())]))
        .build();
    let mut bytes = Vec::new();
    let mut writer = SerializedFileWriter::new(&mut bytes, schema, Arc::new(properties))?;
    let mut group = writer.next_row_group()?;
    let mut k = 0;
    while let Some(mut column) = group.next_column()? {
        let cells: Vec<&Cell> = rows.iter().map(|r| r.get(k).unwrap_or(&Cell::Null)).collect();
        let defs: Vec<i16> = cells.iter().map(|c| i16::from(!matches!(c, Cell::Null))).collect();
        match column.untyped() {
            ColumnWriter::Int64ColumnWriter(w) => {
                let v: Vec<i64> =
                    cells.iter().filter_map(|c| if let Cell::Int(v) = c { Some(*v) } else { None }).collect();
                w.write_batch(&v, Some(&defs), None)?;
            }
            ColumnWriter::DoubleColumnWriter(w) => {
                let v: Vec<f64> =
                    cells.iter().filter_map(|c| if let Cell::Float(v) = c { Some(*v) } else { None }).collect();
                w.write_batch(&v, Some(&defs), None)?;
            }
            ColumnWriter::BoolColumnWriter(w) => {
                let v: Vec<bool> =
                    cells.iter().filter_map(|c| if let Cell::Bool(v) = c { Some(*v) } else { None }).collect();
                w.write_batch(&v, Some(&defs), None)?;
            }
            ColumnWriter::ByteArrayColumnWriter(w) => {
                let v: Vec<ByteArray> = cells
                    .iter()
                    .filter_map(|c| if let Cell::Text(v) = c { Some(ByteArray::from(v.as_str())) } else { None })
                    .collect();
                w.write_batch(&v, Some(&defs), None)?;
            }
            _ => return Err(parquet::errors::ParquetError::General("unexpected column type".to_owned())),
        }
        let expected = cells.iter().filter(|c| !matches!(c, Cell::Null)).count();
        debug_assert_eq!(expected, defs.iter().filter(|d| **d == 1).count());
        column.close()?;
        k += 1;
    }
    group.close()?;
    writer.close()?;
    Ok(bytes)
}

/// The rows of a Parquet file as JSON objects (to find the cases it holds).
pub fn read_parquet(path: &Path) -> Result<Vec<serde_json::Map<String, serde_json::Value>>, String> {
    use parquet::file::reader::SerializedFileReader;
    use parquet::record::Field;

    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let reader = SerializedFileReader::new(file).map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    for row in reader {
        let row = row.map_err(|e| e.to_string())?;
        let object = row
            .into_columns()
            .into_iter()
            .map(|(name, field)| {
                let value = match field {
                    Field::Bool(v) => v.into(),
                    Field::Long(v) => v.into(),
                    Field::Int(v) => v.into(),
                    Field::Double(v) => serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into),
                    Field::Str(v) => v.into(),
                    _ => serde_json::Value::Null,
                };
                (name, value)
            })
            .collect();
        rows.push(object);
    }
    Ok(rows)
}

// --- CSV --------------------------------------------------------------------------------------------------------

fn csv_field(out: &mut String, text: &str, force_quotes: bool) {
    if force_quotes || text.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&text.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(text);
    }
}

/// The table as CSV (RFC 4180): a header of column names, then one line per case. Floats are written in Rust's
/// shortest round-trip form (`0.1`, `1.0`, `NaN`), so reading them back gives the same bits; a missing value is an
/// empty field, an empty text `""`.
pub fn csv_text(columns: &[Column], rows: &[Vec<Cell>]) -> String {
    let mut out = String::new();
    for (i, c) in columns.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        csv_field(&mut out, &c.name, false);
    }
    out.push('\n');
    for row in rows {
        for (i, cell) in row.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            match cell {
                Cell::Null => {}
                Cell::Int(v) => {
                    let _ = write!(out, "{v}");
                }
                Cell::Float(v) => {
                    let _ = write!(out, "{v:?}");
                }
                Cell::Bool(v) => out.push_str(if *v { "true" } else { "false" }),
                Cell::Text(v) => csv_field(&mut out, v, v.is_empty()),
            }
        }
        out.push('\n');
    }
    out
}

/// The records of CSV text: each field with whether it was quoted.
fn csv_records(text: &str) -> Result<Vec<Vec<(String, bool)>>, String> {
    let mut records = Vec::new();
    let mut record = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    let mut at_start = true;
    while let Some(c) = chars.next() {
        match c {
            '"' if at_start => {
                quoted = true;
                at_start = false;
                loop {
                    match chars.next() {
                        Some('"') if chars.peek() == Some(&'"') => {
                            chars.next();
                            field.push('"');
                        }
                        Some('"') => break,
                        Some(other) => field.push(other),
                        None => return Err("a quoted field is not closed".to_owned()),
                    }
                }
            }
            ',' => {
                record.push((std::mem::take(&mut field), quoted));
                quoted = false;
                at_start = true;
            }
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                record.push((std::mem::take(&mut field), quoted));
                records.push(std::mem::take(&mut record));
                quoted = false;
                at_start = true;
            }
            other => {
                field.push(other);
                at_start = false;
            }
        }
    }
    if !at_start || !field.is_empty() || !record.is_empty() {
        record.push((field, quoted));
        records.push(record);
    }
    Ok(records)
}

/// The rows of a CSV table written by [`csv_text`], as JSON objects typed by `columns` (found by name).
fn read_csv(path: &Path, columns: &[Column]) -> Result<Vec<serde_json::Map<String, serde_json::Value>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let mut records = csv_records(&text)?.into_iter();
    let header: Vec<String> = records.next().map(|h| h.into_iter().map(|(name, _)| name).collect()).unwrap_or_default();
    let kinds: Vec<Option<ColumnKind>> =
        header.iter().map(|name| columns.iter().find(|c| c.name == *name).map(|c| c.kind)).collect();
    let mut rows = Vec::new();
    for record in records {
        let mut object = serde_json::Map::new();
        for ((name, kind), (field, quoted)) in header.iter().zip(&kinds).zip(record) {
            let value = match kind {
                _ if field.is_empty() && !quoted => serde_json::Value::Null,
                Some(ColumnKind::Int) => field.parse::<i64>().map_or(serde_json::Value::Null, Into::into),
                Some(ColumnKind::Float) => field
                    .parse::<f64>()
                    .ok()
                    .and_then(serde_json::Number::from_f64)
                    .map_or(serde_json::Value::Null, Into::into),
                Some(ColumnKind::Bool) => match field.as_str() {
                    "true" => true.into(),
                    "false" => false.into(),
                    _ => serde_json::Value::Null,
                },
                Some(ColumnKind::Text) | None => field.into(),
            };
            object.insert(name.clone(), value);
        }
        rows.push(object);
    }
    Ok(rows)
}

// --- Reporting --------------------------------------------------------------------------------------------------

fn cell_text(cell: &Cell) -> String {
    match cell {
        Cell::Null => "-".to_owned(),
        Cell::Int(v) => v.to_string(),
        Cell::Float(v) => format!("{v:?}"),
        Cell::Bool(v) => v.to_string(),
        Cell::Text(v) if v.chars().count() > 40 => format!("{}…", v.chars().take(39).collect::<String>()),
        Cell::Text(v) => v.clone(),
    }
}

/// `--dry-run`: the cases, their values and whether a stored row already covers them.
fn list(sweep: &Sweep, done: &HashMap<String, Vec<Cell>>, json: bool) -> Result<(), Failure> {
    if json {
        let cases: Vec<serde_json::Value> = sweep
            .cases
            .iter()
            .map(|c| {
                let values: serde_json::Map<String, serde_json::Value> =
                    sweep.value_columns.iter().zip(&c.values).map(|(col, v)| (col.name.clone(), v.to_json())).collect();
                serde_json::json!({ "case": c.index, "case_id": c.id, "values": values, "done": done.contains_key(&c.id) })
            })
            .collect();
        return output::print_json(
            &serde_json::json!({ "sweep": sweep.file, "run": sweep.run.name(), "cases": cases }),
        );
    }
    let mut out = format!(
        "{} ({} cases, run = \"{}\")\ncase  case_id           done",
        sweep.file,
        sweep.cases.len(),
        sweep.run.name()
    );
    for c in &sweep.value_columns {
        let _ = write!(out, "  {}", c.name);
    }
    out.push('\n');
    for case in &sweep.cases {
        let _ = write!(
            out,
            "{:>4}  {}  {:<4}",
            case.index,
            case.id,
            if done.contains_key(&case.id) { "yes" } else { "no" }
        );
        for v in &case.values {
            let _ = write!(out, "  {}", cell_text(v));
        }
        out.push('\n');
    }
    print!("{out}");
    Ok(())
}

struct Summary<'a> {
    sweep: &'a Sweep,
    columns: &'a [Column],
    rows: &'a [Vec<Cell>],
    out: &'a Path,
    format: Format,
    computed: usize,
    reused: usize,
    seconds: f64,
    json: bool,
}

fn summary(s: &Summary<'_>) -> Result<(), Failure> {
    let at = |name: &str| s.columns.iter().position(|c| c.name == name);
    let mu =
        |row: &Vec<Cell>| at("mu_v").and_then(|i| if let Some(Cell::Float(v)) = row.get(i) { Some(*v) } else { None });
    let feasible = |row: &Vec<Cell>| at("feasible").is_some_and(|i| row.get(i) == Some(&Cell::Bool(true)));
    let any_feasible = s.rows.iter().any(feasible);
    let best = s
        .rows
        .iter()
        .filter(|r| !any_feasible || feasible(r))
        .filter(|r| mu(r).is_some_and(f64::is_finite))
        .max_by(|a, b| mu(a).unwrap_or(f64::NAN).total_cmp(&mu(b).unwrap_or(f64::NAN)));
    if s.json {
        let best = best.map(|row| {
            s.columns.iter().zip(row).map(|(c, v)| (c.name.clone(), v.to_json())).collect::<serde_json::Map<_, _>>()
        });
        return output::print_json(&serde_json::json!({
            "sweep": s.sweep.file,
            "out": s.out.display().to_string(),
            "format": s.format.name(),
            "run": s.sweep.run.name(),
            "cases": s.rows.len(),
            "computed": s.computed,
            "reused": s.reused,
            "seconds": s.seconds,
            "columns": s.columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
            "best": best,
        }));
    }
    let mut text = format!(
        "{}: {} cases ({} run, {} reused) in {:.1} s\nwrote {} ({} rows, {} columns)\n",
        s.sweep.file,
        s.rows.len(),
        s.computed,
        s.reused,
        s.seconds,
        s.out.display(),
        s.rows.len(),
        s.columns.len()
    );
    if let Some(row) = best {
        let case = at("case").and_then(|i| row.get(i)).map(cell_text).unwrap_or_default();
        let values: Vec<String> = s
            .sweep
            .value_columns
            .iter()
            .filter_map(|c| at(&c.name).and_then(|i| row.get(i)).map(|v| format!("{} = {}", c.name, cell_text(v))))
            .collect();
        let _ = writeln!(
            text,
            "best μ_v {:.4}{} at case {case}{}{}",
            mu(row).unwrap_or(f64::NAN),
            if feasible(row) { "" } else { " (no case is feasible)" },
            if values.is_empty() { "" } else { ": " },
            values.join(", ")
        );
    }
    print!("{text}");
    Ok(())
}
