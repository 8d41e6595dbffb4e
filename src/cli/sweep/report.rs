//! What `muplace sweep` prints: the cases of `--dry-run`, and the summary (text or `--json`) with the best row.

use std::fmt::Write as _;
use std::path::Path;

use muplace_spec::{Cell, Column, Sweep, SweepStore, TableFormat};

use crate::cli::{Failure, output};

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
pub(super) fn list(sweep: &Sweep, store: &SweepStore, json: bool) -> Result<(), Failure> {
    if json {
        let cases: Vec<serde_json::Value> = sweep
            .cases
            .iter()
            .map(|c| {
                let values: serde_json::Map<String, serde_json::Value> =
                    sweep.value_columns.iter().zip(&c.values).map(|(col, v)| (col.name.clone(), v.to_json())).collect();
                serde_json::json!({ "case": c.index, "case_id": c.id, "values": values, "done": store.is_done(c) })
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
        let _ = write!(out, "{:>4}  {}  {:<4}", case.index, case.id, if store.is_done(case) { "yes" } else { "no" });
        for v in &case.values {
            let _ = write!(out, "  {}", cell_text(v));
        }
        out.push('\n');
    }
    print!("{out}");
    Ok(())
}

pub(super) struct Summary<'a> {
    pub(super) sweep: &'a Sweep,
    pub(super) columns: &'a [Column],
    pub(super) rows: &'a [Vec<Cell>],
    pub(super) out: &'a Path,
    pub(super) format: TableFormat,
    pub(super) computed: usize,
    pub(super) failed: usize,
    pub(super) reused: usize,
    pub(super) seconds: f64,
    pub(super) json: bool,
}

pub(super) fn summary(s: &Summary<'_>) -> Result<(), Failure> {
    let at = |name: &str| s.columns.iter().position(|c| c.name == name);
    // μ_v for one device, the combined `value` of several.
    let objective = muplace_spec::objective_column(s.columns);
    let mu = |row: &Vec<Cell>| {
        at(objective).and_then(|i| if let Some(Cell::Float(v)) = row.get(i) { Some(*v) } else { None })
    };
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
            "failed": s.failed,
            "reused": s.reused,
            "seconds": s.seconds,
            "columns": s.columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
            "best": best,
        }));
    }
    let mut text = format!(
        "{}: {} cases ({} run, {} failed, {} reused) in {:.1} s\nwrote {} ({} rows, {} columns)\n",
        s.sweep.file,
        s.rows.len(),
        s.computed,
        s.failed,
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
            "best {} {:.4}{} at case {case}{}{}",
            if objective == "mu_v" { "μ_v" } else { "value" },
            mu(row).unwrap_or(f64::NAN),
            if feasible(row) { "" } else { " (no case is feasible)" },
            if values.is_empty() { "" } else { ": " },
            values.join(", ")
        );
    }
    print!("{text}");
    Ok(())
}
