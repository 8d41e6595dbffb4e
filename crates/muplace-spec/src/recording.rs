//! MCAP recordings of a spec's results (feature `figure`), composed into muplace-viz's [`Recording`] with
//! Foxglove's well-known schemas: the edges open the recording at a path and finish it (the CLI's `--mcap`).
//!
//! Frames (all transforms on `/tf`):
//! - `world` → `device`: the device's kinematic frame (Y up) turned into Foxglove's Z-up world;
//! - `device` → `user`: the spec's user frame (`[device] origin`), a translation;
//! - `user` → `ew`: the EW's frame, origin at its CG: the placement. For an optimisation, one transform per
//!   generation of the search, generation `g` at log time `g` × [`GENERATION_NS`], so that scrubbing the timeline
//!   replays the search; the final placement follows.
//!
//! Topics:
//! - `/rw/mu` (`foxglove.PointCloud`, frame `device`): reachable points of the real workspace on a regular grid
//!   ([`rw_cloud`]), field `mu` and colour by μ;
//! - `/ew/mu` (`foxglove.PointCloud`, frame `user`): the EW's samples at the (final) placement, coloured by μ
//!   (grey where unreachable); at most [`MAX_EW_POINTS`] (every k-th sample beyond);
//! - `/ew/shape` (`foxglove.PointCloud`, frame `ew`, grey) and `/ew/outline` (`foxglove.SceneUpdate`, frame `ew`,
//!   the EW's bounding box): they ride on the `ew` frame and so follow the search;
//! - `/device/linkage` (`foxglove.SceneUpdate`, frame `device`): the device's links reaching the EW's centroid at
//!   the (final) placement, when the chain reaches it;
//! - `/search/progress` (JSON, optimisations only): per generation the evaluations, best objective and placement;
//! - `/result` (JSON): the report object (what `--json` prints);
//! - `/recording/info` (JSON): point counts and spacings of the clouds above.
//!
//! - [`map_recording`]: the frames, the RW cloud and a [`MapReport`];
//! - [`evaluation_recording`], [`optimisation_recording`]: the above and the EW at its placement (and the search);
//! - [`device_scene_recording`]: a spec with several devices, muplace-viz's [`DeviceScene`].

use muplace_core::{Device, ManipulabilityIndex, UserFrame};
use muplace_geometry::{Placement, Point};
use muplace_optim::GenerationRecord;
use muplace_viz::{ColorScale, DEVICE_Y_UP_IN_Z_UP_WORLD_WXYZ, DeviceScene, JsonSchema, Recording};
use serde::Serialize;
use serde_json::{Value, json};

use crate::{EvaluationReport, MapReport, Optimised, Placed, Spec, SpecError};

/// The most points of the real-workspace cloud.
pub const MAX_RW_POINTS: usize = 300_000;
/// The most points of the EW cloud.
pub const MAX_EW_POINTS: usize = 200_000;
/// The most points of the grey EW shape cloud that follows the search.
const MAX_SHAPE_POINTS: usize = 20_000;
/// Log time between two generations of the search, ns.
pub const GENERATION_NS: u64 = 100_000_000;

/// The colour scale of the clouds: [0, 1] for the inverse condition number, else [0, max].
fn scale(index: ManipulabilityIndex, mu: &[f64]) -> Result<ColorScale, SpecError> {
    let top = if index == ManipulabilityIndex::InverseCondition {
        1.0
    } else {
        mu.iter().copied().filter(|m| m.is_finite()).fold(0.0, f64::max).max(f64::MIN_POSITIVE)
    };
    let levels =
        if index == ManipulabilityIndex::InverseCondition { muplace_viz::default_levels() } else { Vec::new() };
    Ok(ColorScale::new(0.0, top, levels)?)
}

/// Reachable points of the RW on a grid (kinematic frame, mm) with μ, at most [`MAX_RW_POINTS`]; and the grid's
/// spacing (mm, never finer than 4 mm).
///
/// ```
/// use muplace_core::{ManipulabilityIndex, PhantomDevice};
/// let (points, mu, spacing) =
///     muplace_spec::recording::rw_cloud(&PhantomDevice::omni(), ManipulabilityIndex::InverseCondition);
/// assert_eq!(points.len(), mu.len());
/// assert!(points.len() <= muplace_spec::recording::MAX_RW_POINTS && spacing >= 4.0);
/// ```
#[must_use]
pub fn rw_cloud(device: &dyn Device, index: ManipulabilityIndex) -> (Vec<[f64; 3]>, Vec<f64>, f64) {
    let (lo, hi) = device.workspace_bounds();
    let volume = device.workspace_volume().max(1.0);
    // about MAX_RW_POINTS × 0.9 cells inside, never finer than 4 mm
    let mut spacing = (volume / (0.9 * MAX_RW_POINTS as f64)).cbrt().max(4.0);
    loop {
        let n = |k: usize| ((hi[k] - lo[k]) / spacing).ceil().max(1.0) as usize;
        let (nx, ny, nz) = (n(0), n(1), n(2));
        let mut points = Vec::new();
        let mut mu = Vec::new();
        'grid: for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = Point::new(
                        lo.x + (i as f64 + 0.5) * spacing,
                        lo.y + (j as f64 + 0.5) * spacing,
                        lo.z + (k as f64 + 0.5) * spacing,
                    );
                    if let (Some(m), true) = device.manipulability(&p, index) {
                        if points.len() == MAX_RW_POINTS {
                            break 'grid;
                        }
                        points.push([p.x, p.y, p.z]);
                        mu.push(m);
                    }
                }
            }
        }
        if points.len() < MAX_RW_POINTS {
            return (points, mu, spacing);
        }
        spacing *= 1.15;
    }
}

/// The frames and the RW cloud at time 0; the recording's info so far.
fn start(
    rec: &mut Recording,
    device: &dyn Device,
    frame: &UserFrame,
    index: ManipulabilityIndex,
) -> Result<Value, SpecError> {
    rec.write_frame_transform("/tf", 0, "world", "device", [0.0; 3], DEVICE_Y_UP_IN_Z_UP_WORLD_WXYZ)?;
    rec.write_frame_transform("/tf", 0, "device", "user", frame.origin_mm(), [1.0, 0.0, 0.0, 0.0])?;
    let (points, mu, spacing) = rw_cloud(device, index);
    let s = scale(index, &mu)?;
    rec.write_point_cloud("/rw/mu", 0, "device", &points, &mu, &s)?;
    Ok(json!({ "rw_points": points.len(), "rw_spacing_mm": spacing }))
}

fn result_schema(name: &str) -> JsonSchema {
    JsonSchema::new(name, json!({ "type": "object", "description": "the object that `muplace --json` prints" }))
}

/// A report as the JSON of `/result`.
fn result_value(report: &impl Serialize) -> Result<Value, SpecError> {
    serde_json::to_value(report)
        .map_err(|e| SpecError::Run { message: format!("internal error: cannot serialise the report: {e}") })
}

/// The recording of `muplace map --mcap`: the frames, the RW cloud by μ and `report` on `/result`.
///
/// # Errors
/// [`SpecError::Figure`] when the recording cannot be written.
pub fn map_recording(
    rec: &mut Recording,
    device: &dyn Device,
    frame: &UserFrame,
    index: ManipulabilityIndex,
    report: &MapReport,
) -> Result<(), SpecError> {
    let info = start(rec, device, frame, index)?;
    rec.write_json("/result", 0, &result_value(report)?, Some(&result_schema("muplace.Map")))?;
    rec.write_json("/recording/info", 0, &info, None)?;
    Ok(())
}

/// Every k-th index so that at most `cap` remain.
fn stride(n: usize, cap: usize) -> usize {
    n.div_ceil(cap).max(1)
}

/// The edges of the EW's bounding box relative to its CG, EW axes.
fn outline(placed: &Placed<'_>) -> Vec<[[f64; 3]; 2]> {
    let (lo, hi) = placed.spec.workspace.bounds();
    let c = placed.sampled.centroid();
    let (lo, hi) = (lo - c, hi - c);
    let corner = |k: usize| {
        [
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        ]
    };
    let mut edges = Vec::with_capacity(12);
    for a in 0..8usize {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                edges.push([corner(a), corner(a | bit)]);
            }
        }
    }
    edges
}

/// The device's links (its own drawing: the PHANToM's two links, the delta's legs) reaching the EW's centroid at
/// `placement`, as segments in the device's kinematic frame; none when the centroid is out of the chain's reach.
fn device_linkage(spec: &Spec, placement: &Placement) -> Vec<[[f64; 3]; 2]> {
    let target = spec.frame.to_device(&muplace_core::Point::from(placement.position_mm()));
    spec.device.linkage_reaching(&target).iter().map(|[a, b]| [a.coords.into(), b.coords.into()]).collect()
}

/// The recording of `muplace evaluate --mcap`: the frames, the RW cloud, the EW at its placement coloured by μ
/// and `report` on `/result`.
///
/// # Errors
/// [`SpecError::Figure`] when the recording cannot be written.
pub fn evaluation_recording(
    rec: &mut Recording,
    placed: &Placed<'_>,
    report: &EvaluationReport,
) -> Result<(), SpecError> {
    placement_recording(rec, placed, &result_value(report)?, None)
}

/// The recording of `muplace optimise --mcap`: as [`evaluation_recording`] at the best placement, with the
/// search replayed (a `user` → `ew` transform and a `/search/progress` message per generation) and the
/// optimisation report on `/result`.
///
/// # Errors
/// [`SpecError::Figure`] when the recording cannot be written.
pub fn optimisation_recording(
    rec: &mut Recording,
    placed: &Placed<'_>,
    optimised: &Optimised,
) -> Result<(), SpecError> {
    placement_recording(rec, placed, &result_value(&optimised.report)?, Some(&optimised.history))
}

fn placement_recording(
    rec: &mut Recording,
    placed: &Placed<'_>,
    result: &Value,
    history: Option<&[GenerationRecord]>,
) -> Result<(), SpecError> {
    let spec = placed.spec;
    let mut info = start(rec, spec.device.as_ref(), &spec.frame, placed.index)?;
    let n = placed.sampled.len();

    // The EW's shape in its own frame: it follows the ew transforms.
    let k = stride(n, MAX_SHAPE_POINTS);
    let shape: Vec<[f64; 3]> = (0..n).step_by(k).map(|i| placed.sampled.relative(i).into()).collect();
    let grey = vec![f64::NAN; shape.len()];
    let unit = ColorScale::new(0.0, 1.0, Vec::new())?;
    rec.write_point_cloud("/ew/shape", 0, "ew", &shape, &grey, &unit)?;
    rec.write_scene_lines("/ew/outline", 0, "ew", "ew", &outline(placed), [1.0, 1.0, 1.0, 1.0])?;

    let tf = |rec: &mut Recording, t: u64, p: &Placement| {
        rec.write_frame_transform("/tf", t, "user", "ew", p.position_mm(), p.quaternion_wxyz())
    };
    let mut end = 0;
    if let Some(history) = history {
        let schema = JsonSchema::new(
            "muplace.Generation",
            json!({
                "type": "object",
                "properties": {
                    "generation": { "type": "integer" },
                    "evaluations": { "type": "integer" },
                    "best_objective": { "type": "number" },
                    "polish": { "type": "boolean" },
                    "position_mm": { "type": "array", "items": { "type": "number" } },
                    "quaternion_wxyz": { "type": "array", "items": { "type": "number" } }
                }
            }),
        );
        for (g, record) in history.iter().enumerate() {
            let t = g as u64 * GENERATION_NS;
            tf(rec, t, &record.placement)?;
            let progress = json!({
                "generation": g,
                "evaluations": record.evaluations,
                "best_objective": record.best_objective,
                "polish": record.polish,
                "position_mm": record.placement.position_mm(),
                "quaternion_wxyz": record.placement.quaternion_wxyz(),
            });
            rec.write_json("/search/progress", t, &progress, Some(&schema))?;
        }
        end = history.len() as u64 * GENERATION_NS;
        info["generations"] = json!(history.len());
        info["generation_ns"] = json!(GENERATION_NS);
    }
    tf(rec, end, &placed.placement)?;
    let linkage = device_linkage(spec, &placed.placement);
    if !linkage.is_empty() {
        rec.write_scene_lines("/device/linkage", end, "device", "linkage", &linkage, [0.9, 0.6, 0.2, 1.0])?;
    }
    info["linkage_segments"] = json!(linkage.len());

    // The EW's samples at the placement, coloured by μ (grey where unreachable).
    let values = placed.values();
    let k = stride(n, MAX_EW_POINTS);
    let (mut points, mut mu) = (Vec::with_capacity(n / k + 1), Vec::with_capacity(n / k + 1));
    for i in (0..n).step_by(k) {
        let p = placed.placement.apply(&placed.sampled.relative(i));
        points.push([p.x, p.y, p.z]);
        let (m, reachable) = values[i];
        mu.push(if reachable { m } else { f64::NAN });
    }
    let s = scale(placed.index, &mu)?;
    rec.write_point_cloud("/ew/mu", end, "user", &points, &mu, &s)?;
    let name = if history.is_some() { "muplace.Optimisation" } else { "muplace.Evaluation" };
    rec.write_json("/result", end, result, Some(&result_schema(name)))?;
    info["ew_samples"] = json!(n);
    info["ew_points"] = json!(points.len());
    info["ew_stride"] = json!(k);
    info["ew_shape_points"] = json!(shape.len());
    rec.write_json("/recording/info", end, &info, None)?;
    Ok(())
}

/// The recording of `muplace evaluate|optimise --mcap` on a spec with several devices: the scene in frame
/// `simulator` (the world is Z up, the simulator Y up), a frame `device/<name>` per device at its mount, the
/// bodies, links, obstacles and EW samples ([`Recording::write_device_scene`]).
///
/// # Errors
/// [`SpecError::Figure`] when the recording cannot be written.
pub fn device_scene_recording(rec: &mut Recording, scene: &DeviceScene) -> Result<(), SpecError> {
    rec.write_frame_transform("/tf", 0, "world", "simulator", [0.0; 3], DEVICE_Y_UP_IN_Z_UP_WORLD_WXYZ)?;
    rec.write_device_scene(0, "simulator", scene)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rw_cloud_is_capped_and_reachable() {
        let device = muplace_core::PhantomDevice::omni();
        let (points, mu, spacing) = rw_cloud(&device, ManipulabilityIndex::InverseCondition);
        assert!(points.len() <= MAX_RW_POINTS && points.len() > 50_000, "{}", points.len());
        assert_eq!(points.len(), mu.len());
        assert!(spacing >= 4.0);
        assert!(mu.iter().all(|m| (0.0..=1.0).contains(m)));
    }

    #[test]
    fn strides_cap_counts() {
        assert_eq!(stride(10, 200), 1);
        assert_eq!(stride(400_001, 200_000), 3);
        assert!((0..400_001).step_by(stride(400_001, 200_000)).count() <= 200_000);
    }
}
