//! The PHANToM family of haptic devices (SPEC §1).

use std::f64::consts::PI;

use nalgebra::Matrix3;

use crate::{CoreError, Device, JointAngles, JointRange, LimitTable, ManipulabilityIndex, Point};

/// The parameters of a PHANToM-family device: two links driven by a yaw joint and two pitch joints, with the
/// coupled θ3 limits of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomParams {
    /// Model name.
    pub name: String,
    /// Crank length, mm.
    pub l1: f64,
    /// Connecting-rod length, mm.
    pub l2: f64,
    /// Yaw range `[min, max]`, degrees.
    pub theta1_deg: [f64; 2],
    /// θ3 limits as a function of θ2.
    pub limits: LimitTable,
}

impl PhantomParams {
    /// The PHANToM Omni of the paper: l1 = 129 mm, l2 = 133 mm, θ1 ∈ [−50°, 55°], Table 1.
    #[must_use]
    pub fn omni() -> Self {
        Self {
            name: "phantom-omni".to_owned(),
            l1: 129.0,
            l2: 133.0,
            theta1_deg: [-50.0, 55.0],
            limits: LimitTable::omni(),
        }
    }
}

/// A PHANToM-family device with its closed-form singular values and an exact, cheap reachability test.
#[derive(Debug, Clone)]
pub struct PhantomDevice {
    params: PhantomParams,
    theta1: (f64, f64),
    /// The yaw sector's edge directions `(sin, cos)` of θ1 min and max, for the sector test without atan2.
    sector: [(f64, f64); 2],
    bounds: (Point, Point),
    /// Built on first use (a few tens of ms), shared by clones.
    reach: std::sync::Arc<std::sync::OnceLock<crate::reach::PlanarReachGrid>>,
}

impl PartialEq for PhantomDevice {
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params
    }
}

/// The names of the built-in devices.
#[must_use]
pub fn builtin_devices() -> Vec<PhantomDevice> {
    vec![PhantomDevice::omni()]
}

impl PhantomDevice {
    /// The built-in `phantom-omni`.
    ///
    /// ```
    /// use muplace_core::{Device, PhantomDevice, Point};
    /// let omni = PhantomDevice::omni();
    /// assert_eq!(omni.name(), "phantom-omni");
    /// assert!(omni.reachable(&Point::new(0.0, 0.0, 150.0)));
    /// ```
    #[must_use]
    pub fn omni() -> Self {
        Self::build(PhantomParams::omni())
    }

    /// A built-in device by name.
    ///
    /// ```
    /// assert!(muplace_core::PhantomDevice::builtin("phantom-omni").is_ok());
    /// assert!(muplace_core::PhantomDevice::builtin("phantom-desktop").is_err());
    /// ```
    ///
    /// # Errors
    /// [`CoreError::UnknownDevice`] listing the built-in names.
    pub fn builtin(name: &str) -> Result<Self, CoreError> {
        builtin_devices().into_iter().find(|d| d.name() == name).ok_or_else(|| CoreError::UnknownDevice {
            name: name.to_owned(),
            known: builtin_devices().iter().map(|d| d.name().to_owned()).collect::<Vec<_>>().join(", "),
        })
    }

    /// A custom device of the family, validated: finite positive link lengths and a proper θ1 range (the limit
    /// table validates itself when it is built).
    ///
    /// ```
    /// use muplace_core::{PhantomDevice, PhantomParams};
    /// let mut params = PhantomParams::omni();
    /// params.l1 = 150.0;
    /// assert!(PhantomDevice::new(params.clone()).is_ok());
    /// params.l2 = -1.0;
    /// assert!(PhantomDevice::new(params).is_err());
    /// ```
    ///
    /// # Errors
    /// [`CoreError::NotPositive`] for a link length, [`CoreError::BadRange`] or [`CoreError::NotFinite`] for θ1.
    pub fn new(params: PhantomParams) -> Result<Self, CoreError> {
        for (key, value) in [("l1", params.l1), ("l2", params.l2)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CoreError::NotPositive { key, value });
            }
        }
        let [lo, hi] = params.theta1_deg;
        for value in [lo, hi] {
            if !value.is_finite() {
                return Err(CoreError::NotFinite { key: "theta1", value });
            }
        }
        if lo >= hi || hi - lo > 360.0 {
            return Err(CoreError::BadRange { key: "theta1", min: lo, max: hi });
        }
        Ok(Self::build(params))
    }

    fn build(params: PhantomParams) -> Self {
        let theta1 = (params.theta1_deg[0].to_radians(), params.theta1_deg[1].to_radians());
        let sector = [theta1.0.sin_cos(), theta1.1.sin_cos()];
        let mut device = Self {
            params,
            theta1,
            sector,
            bounds: (Point::origin(), Point::origin()),
            reach: std::sync::Arc::default(),
        };
        device.bounds = device.compute_bounds();
        device
    }

    /// The device's parameters.
    #[must_use]
    pub fn params(&self) -> &PhantomParams {
        &self.params
    }

    /// Inverse kinematics in the vertical plane of the arm: `(θ2, θ3)` reaching horizontal distance `h ≥ 0` and
    /// height `y`, on the branch of SPEC §1 (`θ2 = atan2(y, H) + acos(..)`), or `None` when out of reach.
    #[inline]
    #[must_use]
    pub fn planar_inverse(&self, h: f64, y: f64) -> Option<(f64, f64)> {
        let (l1, l2) = (self.params.l1, self.params.l2);
        let l_sq = h * h + y * y;
        let l = l_sq.sqrt();
        if l == 0.0 {
            return None;
        }
        let c = (l_sq + l1 * l1 - l2 * l2) / (2.0 * l1 * l);
        if !(-1.0..=1.0).contains(&c) {
            return None;
        }
        let theta2 = y.atan2(h) + c.acos();
        let (s2, c2) = theta2.sin_cos();
        let theta3 = (h - l1 * c2).atan2(l1 * s2 - y);
        Some((theta2, theta3))
    }

    /// Whether `(θ2, θ3)` (radians) is within the θ2 range and the θ3 table.
    #[inline]
    pub(crate) fn planar_within_limits(&self, theta2: f64, theta3: f64) -> bool {
        self.params.limits.contains(theta2, theta3)
    }

    /// Whether the arm's plane reaches `(h, y)` within the pitch limits (the yaw limit is not checked), by the
    /// inverse kinematics and the limit table: the definition of SPEC §1.
    #[inline]
    #[must_use]
    pub fn planar_reachable_exact(&self, h: f64, y: f64) -> bool {
        self.planar_inverse(h, y).is_some_and(|(t2, t3)| self.planar_within_limits(t2, t3))
    }

    /// The same answer as [`PhantomDevice::planar_reachable_exact`], from a classified grid: one array read
    /// away from the region's boundary, the exact test near it.
    #[inline]
    #[must_use]
    pub fn planar_reachable(&self, h: f64, y: f64) -> bool {
        let grid = self.reach.get_or_init(|| crate::reach::PlanarReachGrid::build(self));
        grid.classify(h, y).unwrap_or_else(|| self.planar_reachable_exact(h, y))
    }

    /// Whether the direction of `(x, z)` lies in the yaw range θ1 = atan2(x, z) ∈ [θ1min, θ1max], with the
    /// exact atan2 (the definition).
    #[inline]
    #[must_use]
    pub fn yaw_reachable_exact(&self, x: f64, z: f64) -> bool {
        let theta1 = x.atan2(z);
        let (lo, hi) = self.theta1;
        // A range wider than (−π, π] may wrap: test the angle and its turns.
        [theta1, theta1 - 2.0 * PI, theta1 + 2.0 * PI].iter().any(|t| (lo..=hi).contains(t))
    }

    /// The same as [`PhantomDevice::yaw_reachable_exact`] with two cross products instead of atan2: for a
    /// direction at angle θ, H·sin(θ − θmax) = x·cos θmax − z·sin θmax ≤ 0 and H·sin(θ − θmin) ≥ 0 together
    /// say θ ∈ [θmin, θmax] when the sector spans at most 180°; a wider sector is the complement of a narrow one.
    #[inline]
    #[must_use]
    pub fn yaw_reachable(&self, x: f64, z: f64) -> bool {
        if x == 0.0 && z == 0.0 {
            return self.yaw_reachable_exact(x, z);
        }
        let [(s_lo, c_lo), (s_hi, c_hi)] = self.sector;
        let below_max = x * c_hi - z * s_hi;
        let above_min = x * c_lo - z * s_lo;
        if self.theta1.1 - self.theta1.0 <= PI {
            below_max <= 0.0 && above_min >= 0.0
        } else {
            !(below_max > 0.0 && above_min < 0.0)
        }
    }

    /// The three singular values `(H, s+, s−)` of the Jacobian in closed form, from the horizontal reach `h` and
    /// the distance `l = |p|` only: by the law of cosines, sin(θ3 − θ2) = (L² − l1² − l2²)/(2 l1 l2), so
    /// s+·s− = l1·l2·|cos(θ2 − θ3)| and s+² + s−² = l1² + l2² need no trigonometric call. `None` out of reach.
    #[inline]
    #[must_use]
    pub fn closed_form_singular_values(&self, h: f64, l_sq: f64) -> Option<[f64; 3]> {
        let (l1, l2) = (self.params.l1, self.params.l2);
        let sin_diff = (l_sq - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&sin_diff) || l_sq == 0.0 {
            return None;
        }
        let product = l1 * l2 * (1.0 - sin_diff * sin_diff).max(0.0).sqrt();
        let sum_sq = l1 * l1 + l2 * l2;
        // (s+ + s−)² = S + 2P and (s+ − s−)² = S − 2P: stable, no cancellation.
        let a = (sum_sq + 2.0 * product).sqrt();
        let b = (sum_sq - 2.0 * product).max(0.0).sqrt();
        Some([h, 0.5 * (a + b), 0.5 * (a - b)])
    }

    /// The index in the arm's plane at `(h, y)` from the closed form; `None` out of reach.
    #[inline]
    #[must_use]
    pub fn planar_manipulability(&self, h: f64, y: f64, index: ManipulabilityIndex) -> Option<f64> {
        self.closed_form_singular_values(h, h * h + y * y).map(|sv| index.from_singular_values(sv))
    }

    fn compute_bounds(&self) -> (Point, Point) {
        // The planar extent of the reachable region is the image of the joint domain: sample it densely.
        let (mut h_lo, mut h_hi, mut y_lo, mut y_hi) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        let (t2_lo, t2_hi) = self.params.limits.theta2_range();
        let steps = 400;
        for i in 0..=steps {
            let t2 = t2_lo + (t2_hi - t2_lo) * f64::from(i) / f64::from(steps);
            let Some((t3_lo, t3_hi)) = self.params.limits.theta3_range(t2) else {
                continue;
            };
            for j in 0..=steps {
                let t3 = t3_lo + (t3_hi - t3_lo) * f64::from(j) / f64::from(steps);
                let (h, y) = self.planar_forward(t2, t3);
                h_lo = h_lo.min(h);
                h_hi = h_hi.max(h);
                y_lo = y_lo.min(y);
                y_hi = y_hi.max(y);
            }
        }
        let h_lo = h_lo.max(0.0);
        let (t1_lo, t1_hi) = self.theta1;
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut z = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yaw_samples: Vec<f64> = (0..=360).map(|k| t1_lo + (t1_hi - t1_lo) * f64::from(k) / 360.0).collect();
        yaw_samples.extend((-4..=4).map(|k| f64::from(k) * PI / 2.0).filter(|t| (t1_lo..=t1_hi).contains(t)));
        for t1 in yaw_samples {
            let (s, c) = t1.sin_cos();
            for h in [h_lo, h_hi] {
                x = (x.0.min(h * s), x.1.max(h * s));
                z = (z.0.min(h * c), z.1.max(h * c));
            }
        }
        // Pad by a millimetre so that grids built on the box enclose the sampled extremes.
        (Point::new(x.0 - 1.0, y_lo - 1.0, z.0 - 1.0), Point::new(x.1 + 1.0, y_hi + 1.0, z.1 + 1.0))
    }

    /// Forward kinematics in the arm's plane: `(r, y)` for `(θ2, θ3)` in radians.
    #[inline]
    pub(crate) fn planar_forward(&self, theta2: f64, theta3: f64) -> (f64, f64) {
        let (l1, l2) = (self.params.l1, self.params.l2);
        let (s2, c2) = theta2.sin_cos();
        let (s3, c3) = theta3.sin_cos();
        (l1 * c2 + l2 * s3, l1 * s2 - l2 * c3)
    }
}

impl Device for PhantomDevice {
    fn name(&self) -> &str {
        &self.params.name
    }

    fn joint_ranges(&self) -> [JointRange; 3] {
        let (t2_lo, t2_hi) = self.params.limits.theta2_range();
        let (t3_lo, t3_hi) = self.params.limits.theta3_envelope();
        let deg = |lo: f64, hi: f64| JointRange { min_deg: lo.to_degrees(), max_deg: hi.to_degrees() };
        [deg(self.theta1.0, self.theta1.1), deg(t2_lo, t2_hi), deg(t3_lo, t3_hi)]
    }

    fn forward(&self, joints: &JointAngles) -> Point {
        let [t1, t2, t3] = joints.radians();
        let (r, y) = self.planar_forward(t2, t3);
        let (s1, c1) = t1.sin_cos();
        Point::new(r * s1, y, r * c1)
    }

    fn inverse(&self, point: &Point) -> Option<JointAngles> {
        let theta1 = point.x.atan2(point.z);
        let h = point.x.hypot(point.z);
        self.planar_inverse(h, point.y).map(|(t2, t3)| JointAngles::from_radians([theta1, t2, t3]))
    }

    fn jacobian(&self, joints: &JointAngles) -> Matrix3<f64> {
        let (l1, l2) = (self.params.l1, self.params.l2);
        let [t1, t2, t3] = joints.radians();
        let (s1, c1) = t1.sin_cos();
        let (s2, c2) = t2.sin_cos();
        let (s3, c3) = t3.sin_cos();
        let r = l1 * c2 + l2 * s3;
        Matrix3::new(r * c1, -l1 * s2 * s1, l2 * c3 * s1, 0.0, l1 * c2, l2 * s3, -r * s1, -l1 * s2 * c1, l2 * c3 * c1)
    }

    fn within_limits(&self, joints: &JointAngles) -> bool {
        let [t1, t2, t3] = joints.radians();
        (self.theta1.0..=self.theta1.1).contains(&t1) && self.planar_within_limits(t2, t3)
    }

    fn reachable(&self, point: &Point) -> bool {
        self.yaw_reachable(point.x, point.z)
            && self.planar_reachable((point.x * point.x + point.z * point.z).sqrt(), point.y)
    }

    fn singular_values(&self, joints: &JointAngles) -> [f64; 3] {
        let p = self.forward(joints);
        let h = p.x.hypot(p.z);
        let mut values = self.closed_form_singular_values(h, p.coords.norm_squared()).unwrap_or_else(|| {
            // Numerically on the edge of reach (|sin(θ3 − θ2)| rounding past 1): fall back to the SVD.
            let svd = self.jacobian(joints).svd(false, false);
            svd.singular_values.into()
        });
        values.sort_by(|a, b| b.total_cmp(a));
        values
    }

    fn yaw_symmetric(&self) -> bool {
        true
    }

    fn manipulability(&self, point: &Point, index: ManipulabilityIndex) -> (Option<f64>, bool) {
        let h_sq = point.x * point.x + point.z * point.z;
        let h = h_sq.sqrt();
        let value =
            self.closed_form_singular_values(h, h_sq + point.y * point.y).map(|sv| index.from_singular_values(sv));
        let reachable = value.is_some() && self.yaw_reachable(point.x, point.z) && self.planar_reachable(h, point.y);
        (value, reachable)
    }

    fn workspace_bounds(&self) -> (Point, Point) {
        self.bounds
    }

    /// Exact to quadrature precision: in cylindrical coordinates the RW is the yaw sector times the planar
    /// region, V = Δθ1 ∫∫ H dH dy, and the planar region is the image of the joint domain (Table 1 with
    /// cos(θ2 − θ3) ≥ 0, the IK branch of SPEC §1) under a map with Jacobian determinant l1·l2·cos(θ2 − θ3).
    /// Each linear piece of the table is a smooth quadrilateral in (θ2, θ3): Gauss–Legendre converges fast.
    fn workspace_volume(&self) -> f64 {
        let (l1, l2) = (self.params.l1, self.params.l2);
        let rule = crate::quadrature::gauss_legendre(48);
        let mut area_moment = 0.0;
        for [a, b, min_a, min_b, max_a, max_b] in self.params.limits.pieces() {
            for &(u, wu) in &rule {
                let t = 0.5 * (u + 1.0);
                let theta2 = a + t * (b - a);
                let lo = min_a + t * (min_b - min_a);
                let hi = max_a + t * (max_b - max_a);
                for &(v, wv) in &rule {
                    let theta3 = lo + 0.5 * (v + 1.0) * (hi - lo);
                    let jac = l1 * l2 * (theta2 - theta3).cos();
                    if jac <= 0.0 {
                        continue;
                    }
                    let (r, _) = self.planar_forward(theta2, theta3);
                    let weight = wu * wv * 0.25 * (b - a) * (hi - lo);
                    area_moment += weight * r * jac;
                }
            }
        }
        (self.theta1.1 - self.theta1.0) * area_moment
    }
}
