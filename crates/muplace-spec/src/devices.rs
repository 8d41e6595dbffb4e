//! The built-in devices as one JSON object: `muplace devices --json` and `GET /v1/devices`.

use muplace_core::{Device, ManipulabilityIndex, PhantomDevice, RealWorkspace, UserFrame, builtin_devices};
use serde_json::{Value, json};

/// One device: its links, limit table, real-workspace volume and box, and where μ is highest.
#[must_use]
pub fn device_json(d: &PhantomDevice, rw: &RealWorkspace) -> Value {
    let p = d.params();
    json!({
        "name": d.name(),
        "family": "phantom",
        "l1_mm": p.l1,
        "l2_mm": p.l2,
        "theta1_deg": p.theta1_deg,
        "theta2_deg": p.limits.theta2_deg(),
        "theta3_min_deg": p.limits.theta3_min_deg(),
        "theta3_max_deg": p.limits.theta3_max_deg(),
        "rw_volume_mm3": rw.volume_mm3,
        "rw_bounds_mm": { "min": rw.bounds_min_mm, "max": rw.bounds_max_mm },
        "mu_max": rw.mu_max,
        "mu_max_at_mm": rw.mu_max_at_mm,
    })
}

/// `{ "devices": [..] }` for every built-in device (the RW analysed at 1 mm, inverse-condition).
///
/// ```
/// let listing = muplace_spec::device_listing();
/// assert_eq!(listing["devices"][0]["name"], "phantom-omni");
/// ```
#[must_use]
pub fn device_listing() -> Value {
    let devices: Vec<Value> = builtin_devices()
        .iter()
        .map(|d| {
            let rw = RealWorkspace::analyse(d, &UserFrame::default(), ManipulabilityIndex::InverseCondition, 1.0);
            device_json(d, &rw)
        })
        .collect();
    json!({ "devices": devices })
}
