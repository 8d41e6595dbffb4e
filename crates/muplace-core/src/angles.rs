//! Joint angles with explicit units.

/// The three joint angles of a positional manipulator. Stored in radians; built from and read as degrees at
/// every interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointAngles {
    radians: [f64; 3],
}

impl JointAngles {
    /// Joint angles from degrees.
    ///
    /// ```
    /// let q = muplace_core::JointAngles::from_degrees([0.0, 90.0, 45.0]);
    /// assert!((q.radians()[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    /// ```
    #[must_use]
    pub fn from_degrees(degrees: [f64; 3]) -> Self {
        Self { radians: degrees.map(f64::to_radians) }
    }

    /// Joint angles from radians (inside the code only).
    ///
    /// ```
    /// let q = muplace_core::JointAngles::from_radians([0.0, 1.0, 0.5]);
    /// assert_eq!(q.radians(), [0.0, 1.0, 0.5]);
    /// ```
    #[must_use]
    pub fn from_radians(radians: [f64; 3]) -> Self {
        Self { radians }
    }

    /// The angles in degrees.
    #[must_use]
    pub fn degrees(&self) -> [f64; 3] {
        self.radians.map(f64::to_degrees)
    }

    /// The angles in radians.
    #[must_use]
    pub fn radians(&self) -> [f64; 3] {
        self.radians
    }
}
