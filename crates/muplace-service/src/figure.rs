//! The placement figure (PNG) of an evaluation, drawn by muplace-viz: μ on three planes through the placed
//! EW's centroid, the EW's outline with its unreachable part hatched, the histogram and the numbers.

use muplace_core::{ManipulabilityField, ManipulabilityIndex, Point, Vector};
use muplace_spec::{EvaluateOverrides, EvaluationReport, Spec, SpecError};
use muplace_viz::{Axis, Histogram, PlacementFigure, ScalarSlice, SlicePanel, render_placement_png};

/// Samples per side of a slice panel.
const PANEL_SAMPLES: usize = 161;

/// Evaluate `spec` with `o` and draw the placement figure; returns the report and the PNG's bytes.
///
/// # Errors
/// The spec's errors, and [`SpecError::Run`] when drawing fails.
pub fn placement_figure(
    spec: &Spec,
    o: &EvaluateOverrides,
    title: &str,
) -> Result<(EvaluationReport, Vec<u8>), SpecError> {
    let report = spec.evaluate(o)?;
    let (index, resolution, _) = spec.settings(o);
    let placement =
        o.placement.or(spec.placement).ok_or_else(|| SpecError::Run { message: "no placement to draw".to_owned() })?;
    // The CG that the evaluation used: the centroid of the sampled EW at the same resolution.
    let centroid = spec.sample(resolution)?.centroid();
    let field = spec.field(index);
    let inverse = placement.rotation.inverse();
    let inside = |p: &Point| -> bool {
        let relative: Vector = inverse * (p - placement.position);
        spec.workspace.contains(&(centroid + relative))
    };
    // Half-width of the panels: the EW's farthest bounding-box corner from its CG, plus a margin.
    let (lo, hi) = spec.workspace.bounds();
    let mut radius: f64 = 0.0;
    for corner in 0..8 {
        let c = Point::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        radius = radius.max((c - centroid).norm());
    }
    let half = (radius * 1.25 + 10.0).ceil();
    let [px, py, pz] = placement.position_mm();
    let run = |e: muplace_viz::VizError| SpecError::Run { message: format!("cannot draw the figure: {e}") };
    let panel = |title: String,
                 (hl, vl): (&str, &str),
                 (u0, v0): (f64, f64),
                 to3: &dyn Fn(f64, f64) -> Point|
     -> Result<SlicePanel, muplace_viz::VizError> {
        let n = PANEL_SAMPLES;
        let slice = ScalarSlice::from_fn(
            Axis::new(hl, u0 - half, u0 + half),
            Axis::new(vl, v0 - half, v0 + half),
            n,
            n,
            |u, v| {
                let at = field.at(&to3(u, v));
                (if at.reachable { at.mu } else { f64::NAN }, at.reachable)
            },
        )?;
        let mut mask = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let (u, v) = slice.coords(i, j);
                mask.push(inside(&to3(u, v)));
            }
        }
        Ok(SlicePanel::new(title, slice.with_inside_ew(mask)?))
    };
    let panels = [
        panel(format!("XY plane, Z = {pz:.1} mm"), ("X (mm)", "Y (mm)"), (px, py), &|u, v| Point::new(u, v, pz))
            .map_err(run)?,
        panel(format!("ZY plane, X = {px:.1} mm"), ("Z (mm)", "Y (mm)"), (pz, py), &|u, v| Point::new(px, v, u))
            .map_err(run)?,
        panel(format!("XZ plane, Y = {py:.1} mm"), ("X (mm)", "Z (mm)"), (px, pz), &|u, v| Point::new(u, py, v))
            .map_err(run)?,
    ];
    let histogram = Histogram::new(report.histogram.edges.clone(), report.histogram.volume_fraction.clone())
        .map_err(run)?
        .with_mean(report.mu_v);
    let [w, x, y, z] = report.placement.quaternion_wxyz;
    let mut lines = vec![
        format!(
            "μ_v = {:.4} ± {:.4}   ({}, unreachable = {})",
            report.mu_v, report.mu_v_error, report.index, report.unreachable
        ),
        format!(
            "reachable fraction = {:.2} %   ({} samples of {} mm, {:.0} mm³)",
            report.reachable_fraction * 100.0,
            report.samples,
            report.resolution_mm,
            report.volume_mm3
        ),
        format!("CG at ({px:.1}, {py:.1}, {pz:.1}) mm, quaternion wxyz ({w:.3}, {x:.3}, {y:.3}, {z:.3})"),
    ];
    if report.parts.len() > 1 || report.parts.first().is_some_and(|p| p.name != "ew") {
        for p in &report.parts {
            lines.push(format!("{}: μ_v = {:.4}, reachable {:.1} %", p.name, p.mu_v, p.reachable_fraction * 100.0));
        }
    }
    let mut figure = PlacementFigure::new(title, panels, histogram, lines);
    if index == ManipulabilityIndex::InverseCondition {
        "μ = σmin / σmax".clone_into(&mut figure.colorbar_label);
        figure.value_range = Some((0.0, 1.0));
    } else {
        figure.colorbar_label = format!("μ ({})", index.name());
        figure.levels = Vec::new();
    }
    let dir =
        tempfile::tempdir().map_err(|e| SpecError::Run { message: format!("cannot make a temporary folder: {e}") })?;
    let path = dir.path().join("placement.png");
    render_placement_png(&path, &figure).map_err(run)?;
    let bytes =
        std::fs::read(&path).map_err(|e| SpecError::Run { message: format!("cannot read the figure back: {e}") })?;
    Ok((report, bytes))
}
