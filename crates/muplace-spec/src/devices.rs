//! The catalogue as one listing: `muplace devices --json`, `GET /v1/devices` and `muplace.builtin_devices()`.

use muplace_core::{Device, DeviceDescription, ManipulabilityIndex, RealWorkspace, UserFrame, catalogue};
use serde::Serialize;

/// One device of the listing: its description (family, parameters, frame, sources, real-workspace box and
/// volume) and where its inverse condition number is highest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ListedDevice {
    /// What the device says about itself.
    #[serde(flatten)]
    pub description: DeviceDescription,
    /// The highest inverse condition number in the real workspace.
    pub mu_max: f64,
    /// A point where it is attained, kinematic frame, mm.
    pub mu_max_at_mm: [f64; 3],
}

impl ListedDevice {
    /// The index of [`ListedDevice::mu_max`].
    pub const INDEX: ManipulabilityIndex = ManipulabilityIndex::InverseCondition;

    /// The listing of one device (its real workspace analysed at 1 mm).
    #[must_use]
    pub fn new(device: &dyn Device) -> Self {
        let rw = RealWorkspace::analyse(device, &UserFrame::default(), Self::INDEX, 1.0);
        Self { description: device.description(), mu_max: rw.mu_max, mu_max_at_mm: rw.mu_max_at_mm }
    }
}

/// `{ "devices": [..] }`: every catalogue device.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceListing {
    /// The catalogue devices, in catalogue order.
    pub devices: Vec<ListedDevice>,
}

/// The listing of every catalogue device.
///
/// ```
/// let listing = muplace_spec::device_listing();
/// assert_eq!(listing.devices[0].description.name, "phantom-omni");
/// assert!(!listing.devices[0].description.sources.is_empty());
/// ```
#[must_use]
pub fn device_listing() -> DeviceListing {
    DeviceListing { devices: catalogue().iter().map(|d| ListedDevice::new(d.as_ref())).collect() }
}
