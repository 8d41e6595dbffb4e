//! Human-readable tables of devices, maps and results.

use std::fmt::Write as _;

use muplace_core::ParameterValue;
use muplace_spec::{
    Comparison, DeviceReport, DevicesEvaluationReport, DevicesOptimisationReport, EvaluationReport, ListedDevice,
    MapReport, OptimisationReport, OptimiserReport,
};

fn triple([x, y, z]: [f64; 3]) -> String {
    format!("({x:.1}, {y:.1}, {z:.1})")
}

/// A device of the listing as a readable block.
pub fn device_table(d: &ListedDevice) -> String {
    let mut s = String::new();
    let d3 = |v: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", v[0], v[1], v[2]);
    let desc = &d.description;
    let _ = writeln!(s, "{} — {} ({} family, {} joints)", desc.name, desc.title, desc.family, desc.joint_count);
    for (key, value) in desc.parameters.iter() {
        let text = match value {
            ParameterValue::Number(n) => format!("{n}"),
            ParameterValue::List(l) => format!("[{}]", l.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")),
        };
        let _ = writeln!(s, "  {key:<15} {text}");
    }
    let _ = writeln!(s, "  frame origin    {}", desc.frame.origin);
    let _ = writeln!(s, "  frame axes      {}", desc.frame.axes);
    let _ = writeln!(s, "  RW volume       {:.0} mm³ ({:.3} L)", desc.rw_volume_mm3, desc.rw_volume_mm3 * 1e-6);
    let _ = writeln!(s, "  RW bounding box {} … {} mm", d3(desc.rw_bounds_mm.min), d3(desc.rw_bounds_mm.max));
    let _ = writeln!(s, "  highest μ       {:.4} ({}) at {} mm", d.mu_max, ListedDevice::INDEX, d3(d.mu_max_at_mm));
    for source in &desc.sources {
        let _ = writeln!(s, "  source          {}: {}", source.what, source.location);
    }
    for assumed in &desc.assumed {
        let _ = writeln!(s, "  assumed         {assumed}");
    }
    s
}

fn bar(fraction: f64, width: usize) -> String {
    let n = (fraction * width as f64).round().clamp(0.0, width as f64) as usize;
    "█".repeat(n)
}

/// The RW summary as a table.
pub fn map_table(m: &MapReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "real workspace of {} ({})", m.device, m.index);
    let _ = writeln!(s, "  volume          {:.0} mm³", m.rw_volume_mm3);
    let _ = writeln!(s, "  bounding box    {} … {} mm", triple(m.rw_bounds_mm.min), triple(m.rw_bounds_mm.max));
    let _ = writeln!(s, "  highest μ       {:.4} at {} mm", m.mu_max, triple(m.mu_max_at_mm));
    let _ = writeln!(s, "  volume by μ (fraction of the highest μ):");
    for (k, f) in m.mu_distribution.volume_fraction.iter().enumerate() {
        let (a, b) = (m.mu_max * k as f64 / 10.0, m.mu_max * (k + 1) as f64 / 10.0);
        let _ = writeln!(s, "    {a:>7.4} – {b:<7.4} {:>6.2} %  {}", f * 100.0, bar(*f, 40));
    }
    s
}

fn evaluation_block(s: &mut String, r: &EvaluationReport) {
    let [x, y, z] = r.placement.position_mm;
    let [w, i, j, k] = r.placement.quaternion_wxyz;
    let _ = writeln!(s, "  device          {} ({}, unreachable = {})", r.device, r.index, r.unreachable);
    let _ =
        writeln!(s, "  sampling        {} mm cells, {} samples, {:.0} mm³", r.resolution_mm, r.samples, r.volume_mm3);
    let _ = writeln!(
        s,
        "  placement       CG at ({x:.2}, {y:.2}, {z:.2}) mm, quaternion wxyz ({w:.4}, {i:.4}, {j:.4}, {k:.4})"
    );
    let ([ox, oy, oz], [rx, ry, rz]) = (r.mount.origin_mm, r.mount.rotate_xyz_deg);
    let _ = writeln!(
        s,
        "  device mount    origin at ({ox:.2}, {oy:.2}, {oz:.2}) mm in the EW frame, turned x {rx:.2}°, then y {ry:.2}°, \
         then z {rz:.2}° (about the EW's fixed axes)"
    );
    let _ = writeln!(s, "  μ_v             {:.4} ± {:.4}", r.mu_v, r.mu_v_error);
    let _ = writeln!(s, "  reachable       {:.2} % of the EW", r.reachable_fraction * 100.0);
    if r.map_boundary_fraction > 0.0 {
        let _ = writeln!(
            s,
            "  map boundary    {:.2} % of the EW lies in voxels on the device map's reach boundary (the bound of the \
             map's reach error)",
            r.map_boundary_fraction * 100.0
        );
    }
    let _ = writeln!(s, "  μ min/p05/p50   {:.4} / {:.4} / {:.4}", r.mu_min, r.mu_p05, r.mu_p50);
    if r.parts.len() > 1 || r.parts.first().is_some_and(|p| p.name != "ew") {
        let _ = writeln!(s, "  part                      μ_v   reachable      volume");
        for p in &r.parts {
            let _ = writeln!(
                s,
                "    {:<20} {:>7.4} {:>9.2} % {:>10.0} mm³",
                p.name,
                p.mu_v,
                p.reachable_fraction * 100.0,
                p.volume_mm3
            );
        }
    }
    let _ = writeln!(s, "  histogram (fraction of V_T by μ):");
    for (k, f) in r.histogram.volume_fraction.iter().enumerate() {
        let (a, b) = (r.histogram.edges[k], r.histogram.edges[k + 1]);
        let _ = writeln!(s, "    {a:>6.3} – {b:<6.3} {:>6.2} %  {}", f * 100.0, bar(*f, 40));
    }
}

/// `muplace evaluate`'s table.
pub fn evaluation_table(file: &str, r: &EvaluationReport) -> String {
    let mut s = format!("muplace evaluate — {file}\n");
    evaluation_block(&mut s, r);
    s
}

/// The robustness report: one line an axis, the μ_v change of each move.
fn robustness_lines(s: &mut String, moves: &[muplace_spec::SensitivityReport]) {
    for pair in moves.chunks(2) {
        let text: Vec<String> = pair.iter().map(|p| format!("{:+} {}: {:+.4}", p.step, p.unit, -p.drop)).collect();
        let _ = writeln!(s, "    {:<3} {}", pair[0].axis, text.join("   "));
    }
}

/// The line that says how the search went: method, evaluations, restarts, time, seed, convergence.
fn search_line(s: &mut String, o: &OptimiserReport) {
    let _ = writeln!(
        s,
        "  search          {}: {} evaluations, {} restarts, {:.2} s, seed {}{}",
        o.method,
        o.evaluations,
        o.restarts,
        o.seconds,
        o.seed,
        if o.converged { "" } else { " (stopped before converging)" }
    );
}

/// `muplace optimise`'s table: the best placement beside the spec's own, robustness and the `[placement]`.
pub fn optimisation_table(file: &str, r: &OptimisationReport) -> String {
    let mut s = format!("muplace optimise — {file}\n");
    search_line(&mut s, &r.optimiser);
    let _ = writeln!(
        s,
        "  feasible        {}",
        if r.feasible { "yes" } else { "NO: no placement reaches the required fraction of the EW" }
    );
    let _ = writeln!(s, "\n  best placement");
    evaluation_block(&mut s, &r.best);
    if let Some(b) = &r.baseline {
        let _ = writeln!(s, "\n  the spec's own [placement] (baseline)");
        let _ = writeln!(s, "                  optimised   baseline");
        let _ = writeln!(s, "  μ_v             {:>9.4}  {:>9.4}", r.best.mu_v, b.mu_v);
        let _ = writeln!(
            s,
            "  reachable       {:>8.2} %  {:>8.2} %",
            r.best.reachable_fraction * 100.0,
            b.reachable_fraction * 100.0
        );
        for (p, q) in r.best.parts.iter().zip(&b.parts) {
            let _ = writeln!(s, "  {:<15} {:>9.4}  {:>9.4}", p.name, p.mu_v, q.mu_v);
        }
    }
    let _ = writeln!(s, "\n  robustness: μ_v drop when the optimum is moved");
    robustness_lines(&mut s, &r.sensitivity);
    let _ = writeln!(s, "\n  paste into the spec:\n");
    for line in r.best.placement.to_toml().lines() {
        let _ = writeln!(s, "    {line}");
    }
    s
}

/// `muplace compare`'s table: one row a device, best first; each placement in that device's frame.
pub fn comparison_table(c: &Comparison) -> String {
    let mut s = format!(
        "muplace compare — {} ({})
",
        c.spec, c.index
    );
    let _ = writeln!(
        s,
        "  {:>4}  {:<16} {:<8} {:>7} {:>10}  {:<28} {:<26} {:>8}",
        "rank", "device", "family", "μ_v", "reachable", "CG position (mm)", "turn (axis, deg)", "seconds"
    );
    for r in &c.devices {
        let [x, y, z] = r.placement.position_mm;
        let [w, i, j, k] = r.placement.quaternion_wxyz;
        let angle = 2.0 * w.clamp(-1.0, 1.0).acos().to_degrees();
        let norm = (i * i + j * j + k * k).sqrt();
        let turn = if norm > 1e-12 && angle > 1e-9 {
            format!("({:.2}, {:.2}, {:.2}) {angle:.1}", i / norm, j / norm, k / norm)
        } else {
            "none".to_owned()
        };
        let _ = writeln!(
            s,
            "  {:>4}  {:<16} {:<8} {:>7.4} {:>8.2} %  {:<28} {:<26} {:>8.2}{}",
            r.rank,
            r.device,
            r.family,
            r.mu_v,
            r.reachable_fraction * 100.0,
            format!("({x:.1}, {y:.1}, {z:.1})"),
            turn,
            r.seconds,
            match (r.feasible, r.interrupted) {
                (true, false) => "",
                (false, false) => "  (not feasible)",
                (true, true) => "  (interrupted: best so far)",
                (false, true) => "  (interrupted: best so far, not feasible)",
            }
        );
    }
    if c.interrupted {
        let _ = writeln!(s, "  interrupted before every search finished");
    }
    if !c.not_run.is_empty() {
        let _ = writeln!(s, "  not run: {}", c.not_run.join(", "));
    }
    s
}

/// The combined lines of a several-device report: objective, feasibility, clearance.
fn devices_summary(s: &mut String, r: &DevicesEvaluationReport) {
    let _ = writeln!(s, "  objective       {} of the devices' μ_v = {:.4}", r.objective, r.value);
    let _ = writeln!(s, "  feasible        {}", if r.feasible { "yes" } else { "NO" });
    if let Some(message) = &r.message {
        let _ = writeln!(s, "  {message}");
    }
    match &r.clearance {
        Some(c) => {
            let _ = writeln!(
                s,
                "  clearance       {:.1} mm between {} and {} (required {:.1} mm)",
                c.smallest_mm, c.between[0], c.between[1], c.required_mm
            );
        }
        None => {
            let _ = writeln!(s, "  clearance       no two bodies to check");
        }
    }
    if let Some(a) = &r.arm_clearance {
        let at = match (a.smallest_mm, &a.device, &a.against) {
            (Some(d), Some(device), Some(against)) => format!("{d:.1} mm from the arm of {device} to {against}"),
            _ => "nothing within reach to measure".to_owned(),
        };
        let _ = writeln!(
            s,
            "  arm clearance   {at} (required {:.1} mm, links as capsules of {:.1} mm; {} of {} reached points blocked)",
            a.required_mm, a.radius_mm, a.blocked, a.points_checked
        );
    }
}

fn device_blocks(s: &mut String, r: &DevicesEvaluationReport) {
    for d in &r.devices {
        let _ =
            writeln!(s, "\n  device \"{}\" (weight {}, must reach {:.1} %)", d.name, d.weight, d.min_reachable * 100.0);
        evaluation_block(s, &d.evaluation);
    }
}

/// `muplace evaluate`'s table for a spec with several devices.
pub fn devices_evaluation_table(file: &str, r: &DevicesEvaluationReport) -> String {
    let mut s = format!("muplace evaluate — {file} ({} devices)\n", r.devices.len());
    devices_summary(&mut s, r);
    device_blocks(&mut s, r);
    s
}

/// A device's mount as a `[device.mount]` table to paste into the spec (turns about the simulator's x, y, z).
fn mount_toml(d: &DeviceReport) -> String {
    let [x, y, z] = d.evaluation.mount.origin_mm;
    let mut out = format!("[[device]] name = \"{}\"\n[device.mount]\nposition = [{x:.3}, {y:.3}, {z:.3}]\n", d.name);
    let turns: Vec<String> = ["x", "y", "z"]
        .iter()
        .zip(d.evaluation.mount.rotate_xyz_deg)
        .filter(|(_, deg)| deg.abs() > 1e-9)
        .map(|(axis, deg)| format!("{{ axis = \"{axis}\", deg = {deg:.4} }}"))
        .collect();
    if !turns.is_empty() {
        let _ = writeln!(out, "rotate = [{}]", turns.join(", "));
    }
    out
}

/// `muplace optimise`'s table for a spec with several devices.
pub fn devices_optimisation_table(file: &str, r: &DevicesOptimisationReport) -> String {
    let mut s = format!("muplace optimise — {file} ({} devices)\n", r.best.devices.len());
    search_line(&mut s, &r.optimiser);
    devices_summary(&mut s, &r.best);
    let _ = writeln!(s, "\n  the spec's own mounts (baseline)");
    let _ = writeln!(s, "                  optimised   baseline");
    let _ = writeln!(s, "  {:<15} {:>9.4}  {:>9.4}", r.best.objective, r.best.value, r.baseline.value);
    for (d, b) in r.best.devices.iter().zip(&r.baseline.devices) {
        let _ = writeln!(s, "  {:<15} {:>9.4}  {:>9.4}", d.name, d.evaluation.mu_v, b.evaluation.mu_v);
    }
    device_blocks(&mut s, &r.best);
    for d in &r.sensitivity {
        let _ = writeln!(s, "\n  robustness of \"{}\": μ_v drop when its optimum is moved", d.device);
        robustness_lines(&mut s, &d.moves);
    }
    let _ = writeln!(s, "\n  paste into the spec (each under its [[device]]):\n");
    for d in &r.best.devices {
        for line in mount_toml(d).lines() {
            let _ = writeln!(s, "    {line}");
        }
    }
    s
}
