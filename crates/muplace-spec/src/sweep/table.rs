//! The sweep's result table in memory: its columns and their types, the cells of a row, and the result cells of
//! a case's report. Storing it (the journal, Parquet, CSV) is [`super::store`]'s.

use crate::{DevicesEvaluationReport, EvaluationReport};

use super::{Sweep, SweepCase, SweepRun};

/// The type of a column of the sweep's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// 64-bit integers.
    Int,
    /// 64-bit floats.
    Float,
    /// Booleans.
    Bool,
    /// UTF-8 text (a varied value that is an array or a table is its JSON text).
    Text,
}

/// A column of the sweep's table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Its name: a canonical spec key (`device.l1`, `part[2].radius`) for a varied value, else a result key.
    pub name: String,
    /// Its type.
    pub kind: ColumnKind,
}

impl Column {
    fn new(name: &str, kind: ColumnKind) -> Self {
        Self { name: name.to_owned(), kind }
    }
}

/// One cell of the table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// No value (a varied key that this case does not set).
    Null,
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A boolean.
    Bool(bool),
    /// Text.
    Text(String),
}

impl Cell {
    /// The cell as JSON (a non-finite float is `null`, as serde_json writes it).
    #[must_use]
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Self::Null => serde_json::Value::Null,
            Self::Int(v) => (*v).into(),
            Self::Float(v) => serde_json::Number::from_f64(*v).map_or(serde_json::Value::Null, Into::into),
            Self::Bool(v) => (*v).into(),
            Self::Text(v) => v.clone().into(),
        }
    }

    /// A cell of `kind` from JSON (`null` is a NaN float, else [`Cell::Null`]); `None` for a value of another type.
    #[must_use]
    pub fn from_json(kind: ColumnKind, value: &serde_json::Value) -> Option<Self> {
        match (kind, value) {
            (ColumnKind::Float, serde_json::Value::Null) => Some(Self::Float(f64::NAN)),
            (_, serde_json::Value::Null) => Some(Self::Null),
            (ColumnKind::Int, v) => v.as_i64().map(Self::Int),
            (ColumnKind::Float, v) => v.as_f64().map(Self::Float),
            (ColumnKind::Bool, v) => v.as_bool().map(Self::Bool),
            (ColumnKind::Text, v) => v.as_str().map(|s| Self::Text(s.to_owned())),
        }
    }
}

pub(super) fn count(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

pub(super) fn report_cells(r: &EvaluationReport, feasible: bool) -> Vec<Cell> {
    let [x, y, z] = r.placement.position_mm;
    let [qw, qx, qy, qz] = r.placement.quaternion_wxyz;
    vec![
        Cell::Text(r.device.clone()),
        Cell::Text(r.index.clone()),
        Cell::Text(r.unreachable.clone()),
        Cell::Float(r.resolution_mm),
        Cell::Float(r.mu_v),
        Cell::Float(r.mu_v_error),
        Cell::Float(r.reachable_fraction),
        Cell::Bool(feasible),
        Cell::Float(x),
        Cell::Float(y),
        Cell::Float(z),
        Cell::Float(qw),
        Cell::Float(qx),
        Cell::Float(qy),
        Cell::Float(qz),
        Cell::Int(count(r.samples)),
    ]
}

/// The per-device columns of a several-device sweep, after the device's name and a dot (`scope.mu_v`).
const DEVICE_COLUMNS: [(&str, ColumnKind); 11] = [
    ("device", ColumnKind::Text),
    ("mu_v", ColumnKind::Float),
    ("mu_v_error", ColumnKind::Float),
    ("reachable_fraction", ColumnKind::Float),
    ("mount_x_mm", ColumnKind::Float),
    ("mount_y_mm", ColumnKind::Float),
    ("mount_z_mm", ColumnKind::Float),
    ("mount_rx_deg", ColumnKind::Float),
    ("mount_ry_deg", ColumnKind::Float),
    ("mount_rz_deg", ColumnKind::Float),
    ("samples", ColumnKind::Int),
];

/// The result cells of a several-device report, in the order of [`result_columns`] up to the last device's.
pub(super) fn devices_report_cells(r: &DevicesEvaluationReport) -> Vec<Cell> {
    let first = r.devices.first().map(|d| &d.evaluation);
    let text = |f: fn(&EvaluationReport) -> &String| first.map_or(Cell::Null, |e| Cell::Text(f(e).clone()));
    let mut cells = vec![
        text(|e| &e.index),
        text(|e| &e.unreachable),
        Cell::Float(first.map_or(f64::NAN, |e| e.resolution_mm)),
        Cell::Text(r.objective.clone()),
        Cell::Float(r.value),
        Cell::Bool(r.feasible),
        r.message.clone().map_or(Cell::Null, Cell::Text),
        // A float that is absent is NaN, as a stored row reads it back (JSON writes NaN as null).
        Cell::Float(r.clearance.as_ref().map_or(f64::NAN, |c| c.smallest_mm)),
        r.clearance.as_ref().map_or(Cell::Null, |c| Cell::Text(format!("{} / {}", c.between[0], c.between[1]))),
        Cell::Float(r.arm_clearance.as_ref().and_then(|a| a.smallest_mm).unwrap_or(f64::NAN)),
    ];
    for d in &r.devices {
        let e = &d.evaluation;
        let [x, y, z] = e.mount.origin_mm;
        let [rx, ry, rz] = e.mount.rotate_xyz_deg;
        cells.extend([
            Cell::Text(e.device.clone()),
            Cell::Float(e.mu_v),
            Cell::Float(e.mu_v_error),
            Cell::Float(e.reachable_fraction),
            Cell::Float(x),
            Cell::Float(y),
            Cell::Float(z),
            Cell::Float(rx),
            Cell::Float(ry),
            Cell::Float(rz),
            Cell::Int(count(e.samples)),
        ]);
    }
    cells
}

/// The result columns of a case, in the order of [`SweepCase::run`]'s cells: those of a one-device spec when
/// `devices` is empty, else those of a spec with these `[[device]]` names (docs/sweeps.md#several-devices).
#[must_use]
pub fn result_columns(run: SweepRun, devices: &[String]) -> Vec<Column> {
    use ColumnKind::{Bool, Float, Int, Text};
    let named = |list: &[(&str, ColumnKind)]| list.iter().map(|(n, k)| Column::new(n, *k)).collect::<Vec<_>>();
    let mut columns: Vec<Column> = if devices.is_empty() {
        named(&[
            ("device", Text),
            ("index", Text),
            ("unreachable", Text),
            ("resolution_mm", Float),
            ("mu_v", Float),
            ("mu_v_error", Float),
            ("reachable_fraction", Float),
            ("feasible", Bool),
            ("position_x_mm", Float),
            ("position_y_mm", Float),
            ("position_z_mm", Float),
            ("quaternion_w", Float),
            ("quaternion_x", Float),
            ("quaternion_y", Float),
            ("quaternion_z", Float),
            ("samples", Int),
        ])
    } else {
        let mut columns = named(&[
            ("index", Text),
            ("unreachable", Text),
            ("resolution_mm", Float),
            ("objective", Text),
            ("value", Float),
            ("feasible", Bool),
            ("message", Text),
            ("clearance_mm", Float),
            ("clearance_between", Text),
            ("arm_clearance_mm", Float),
        ]);
        for d in devices {
            columns.extend(DEVICE_COLUMNS.iter().map(|(n, k)| Column { name: format!("{d}.{n}"), kind: *k }));
        }
        columns
    };
    columns.extend(named(&[("evaluations", Int), ("seconds", Float)]));
    if run == SweepRun::Optimise {
        columns.extend(named(&[("seed", Int), ("restarts", Int), ("converged", Bool)]));
    }
    columns
}

/// The column a sweep ranks its rows by: `mu_v` for one device, the combined `value` for several.
#[must_use]
pub fn objective_column(columns: &[Column]) -> &'static str {
    if columns.iter().any(|c| c.name == "mu_v") { "mu_v" } else { "value" }
}

impl Sweep {
    /// Every column of the table, in order: `case`, `case_id`, the varied keys, then the results.
    #[must_use]
    pub fn columns(&self) -> Vec<Column> {
        let mut columns = vec![Column::new("case", ColumnKind::Int), Column::new("case_id", ColumnKind::Text)];
        columns.extend(self.value_columns.iter().cloned());
        columns.extend(result_columns(self.run, &self.devices));
        columns
    }

    /// The full row of `case` with its result cells, in the order of [`Sweep::columns`].
    #[must_use]
    pub fn row(case: &SweepCase, result: &[Cell]) -> Vec<Cell> {
        let mut row = vec![Cell::Int(count(case.index)), Cell::Text(case.id.clone())];
        row.extend(case.values.iter().cloned());
        row.extend(result.iter().cloned());
        row
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_round_trip_through_json() {
        for (kind, c) in [
            (ColumnKind::Float, Cell::Float(0.1 + 0.2)),
            (ColumnKind::Int, Cell::Int(-7)),
            (ColumnKind::Bool, Cell::Bool(true)),
            (ColumnKind::Text, Cell::Text("a,\"b\"".to_owned())),
            (ColumnKind::Int, Cell::Null),
        ] {
            assert_eq!(Cell::from_json(kind, &c.to_json()), Some(c));
        }
        assert!(
            matches!(Cell::from_json(ColumnKind::Float, &serde_json::Value::Null), Some(Cell::Float(v)) if v.is_nan())
        );
        assert_eq!(Cell::from_json(ColumnKind::Int, &serde_json::json!("x")), None);
    }
}
