//! The serial chain: movable joints between fixed transforms, a tip point, a linear actuation map from motor
//! coordinates to joint coordinates, joint ranges and coupled limits on the motors.

use nalgebra::{DMatrix, Isometry3, Matrix3xX, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::CoreError;

/// The most movable joints a chain may have (a bound on the sampled joint space's dimension).
pub const MAX_SERIAL_JOINTS: usize = 12;

/// How a movable joint moves (`"revolute"` or `"prismatic"` in a spec's `dh_joints`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// A rotation about the joint's axis (URDF `revolute` and `continuous`); its coordinate is an angle
    /// (degrees at the interface, radians inside).
    Revolute,
    /// A translation along the joint's axis (URDF `prismatic`); its coordinate is a length in mm.
    Prismatic,
}

/// One movable joint of a [`SerialChain`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// The joint's name (the URDF's, or `joint<i>` for a DH row).
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// The fixed transform from the previous joint's moved frame (or the base) to this joint's frame, mm.
    pub origin: Isometry3<f64>,
    /// The joint's axis in its own frame.
    pub axis: Unit<Vector3<f64>>,
    /// The joint coordinate's range: radians for a revolute joint, mm for a prismatic one.
    pub range: [f64; 2],
}

impl ChainJoint {
    /// The joint's motion at coordinate `q` (radians or mm).
    #[inline]
    fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&self.axis, q))
            }
            JointKind::Prismatic => {
                Isometry3::from_parts(Translation3::from(self.axis.into_inner() * q), UnitQuaternion::identity())
            }
        }
    }
}

/// A linear inequality on the motor coordinates: `Σ coefficients[i] · motor[i] ≤ max`, in the interface units
/// (degrees for a revolute motor, mm for a prismatic one).
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledLimit {
    /// One coefficient per motor.
    pub coefficients: Vec<f64>,
    /// The bound, degrees (or mm).
    pub max: f64,
}

/// A serial chain of revolute and prismatic joints, in its base frame (mm).
///
/// The motors drive the joints through a linear `actuation` map, `joint = A · motor` (the identity for a
/// directly driven chain; the PHANToM's parallelogram gives elbow = θ3 − θ2). Kinematics and Jacobians are
/// taken with respect to the motor coordinates. A motor configuration is admissible when every joint lies in its
/// range and every coupled limit holds.
#[derive(Debug, Clone)]
pub struct SerialChain {
    joints: Vec<ChainJoint>,
    /// The fixed transform from the last joint's moved frame to the tip link's frame, mm.
    tail: Isometry3<f64>,
    /// The tip point in the tip link's frame, mm.
    tip: Point3<f64>,
    actuation: DMatrix<f64>,
    /// Whether the actuation map is the identity (the motors drive the joints directly): the sampler's inner
    /// loops skip the products with it.
    direct: bool,
    /// The coupled limits with coefficients per internal unit (radians or mm).
    coupled: Vec<(Vec<f64>, f64)>,
    coupled_user: Vec<CoupledLimit>,
    /// The bounding box of the admissible motor coordinates (internal units), from the joint ranges.
    motor_box: Vec<[f64; 2]>,
}

/// Whether motor `k` drives joint `k` alone (column and row `k` of the actuation map are the unit vector) and
/// no coupled limit involves it: then the motor is the joint, free within the joint's range.
fn drives_alone(actuation: &DMatrix<f64>, coupled: &[(Vec<f64>, f64)], k: usize) -> bool {
    let n = actuation.nrows();
    let unit = |i: usize| f64::from(u8::from(i == k));
    (0..n).all(|i| (actuation[(i, k)] - unit(i)).abs() < f64::EPSILON)
        && (0..n).all(|i| (actuation[(k, i)] - unit(i)).abs() < f64::EPSILON)
        && coupled.iter().all(|(c, _)| c[k] == 0.0)
}

/// The key a chain's structural errors are reported under.
fn bad(key: &'static str, message: impl Into<String>) -> CoreError {
    CoreError::BadKey { key, message: message.into() }
}

impl SerialChain {
    /// A chain from its movable joints, the fixed tail to the tip link, the tip point in that link (mm), the
    /// actuation map (rows: joints, columns: motors; `None` for the identity) and the coupled limits.
    ///
    /// ```
    /// use muplace_core::{ChainJoint, JointKind, SerialChain};
    /// use nalgebra::{Isometry3, Point3, Vector3};
    /// let joint = |x: f64| ChainJoint {
    ///     name: "j".into(), kind: JointKind::Revolute, axis: Vector3::z_axis(), range: [-1.0, 1.0],
    ///     origin: Isometry3::translation(x, 0.0, 0.0),
    /// };
    /// let chain = SerialChain::new(vec![joint(0.0), joint(100.0), joint(100.0)], Isometry3::identity(),
    ///                              Point3::new(50.0, 0.0, 0.0), None, Vec::new())?;
    /// assert!((chain.forward(&[0.0; 3]).x - 250.0).abs() < 1e-12);
    /// # Ok::<(), muplace_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::BadKey`] for no movable joint, more than [`MAX_SERIAL_JOINTS`], a range with min ≥ max, an
    /// actuation map of the wrong size, not finite, singular or mixing revolute and prismatic coordinates, and a
    /// coupled limit of the wrong length or not finite.
    #[expect(clippy::too_many_lines, reason = "one validation after the other, each with its message")]
    pub fn new(
        joints: Vec<ChainJoint>,
        tail: Isometry3<f64>,
        tip: Point3<f64>,
        actuation: Option<Vec<Vec<f64>>>,
        coupled_limits: Vec<CoupledLimit>,
    ) -> Result<Self, CoreError> {
        let n = joints.len();
        if n == 0 {
            return Err(bad("tip_link", "the chain has no movable joint (revolute, continuous or prismatic)"));
        }
        if n > MAX_SERIAL_JOINTS {
            return Err(bad("tip_link", format!("the chain has {n} movable joints, more than {MAX_SERIAL_JOINTS}")));
        }
        for j in &joints {
            let [lo, hi] = j.range;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                let (lo, hi) = match j.kind {
                    JointKind::Revolute => (lo.to_degrees(), hi.to_degrees()),
                    JointKind::Prismatic => (lo, hi),
                };
                return Err(bad(
                    "limits",
                    format!("joint `{}` has the range [{lo}, {hi}]: a range needs min < max", j.name),
                ));
            }
        }
        let actuation = match actuation {
            None => DMatrix::identity(n, n),
            Some(rows) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    let shape = rows.iter().map(|r| r.len().to_string()).collect::<Vec<_>>().join(", ");
                    return Err(bad(
                        "actuation",
                        format!(
                            "must be {n} rows of {n} numbers (joint = actuation · motor, one row a movable joint), \
                             found {} rows of lengths [{shape}]",
                            rows.len()
                        ),
                    ));
                }
                let m = DMatrix::from_fn(n, n, |i, k| rows[i][k]);
                if m.iter().any(|v| !v.is_finite()) {
                    return Err(bad("actuation", "every entry must be a finite number"));
                }
                for i in 0..n {
                    for k in 0..n {
                        if m[(i, k)] != 0.0 && joints[i].kind != joints[k].kind {
                            return Err(bad(
                                "actuation",
                                format!(
                                    "row {} (joint `{}`) mixes a revolute and a prismatic coordinate: an angle and \
                                     a length cannot be added",
                                    i + 1,
                                    joints[i].name
                                ),
                            ));
                        }
                    }
                }
                m
            }
        };
        let scale = actuation.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let tolerance = (0..n).fold(1e-9, |t, _| t * scale);
        let inverse = actuation.clone().try_inverse().filter(|_| actuation.determinant().abs() > tolerance);
        let Some(inverse) = inverse else {
            return Err(bad("actuation", "the map is singular: the motors would not determine the joints"));
        };
        let unit = |k: usize| match joints[k].kind {
            JointKind::Revolute => 180.0 / std::f64::consts::PI,
            JointKind::Prismatic => 1.0,
        };
        let mut coupled: Vec<(Vec<f64>, f64)> = Vec::with_capacity(coupled_limits.len());
        for (i, c) in coupled_limits.iter().enumerate() {
            if c.coefficients.len() != n {
                return Err(bad(
                    "coupled_limits",
                    format!("entry {} has {} coefficients, the chain has {n} motors", i + 1, c.coefficients.len()),
                ));
            }
            if c.coefficients.iter().chain([&c.max]).any(|v| !v.is_finite()) {
                return Err(bad("coupled_limits", format!("entry {} has a number that is not finite", i + 1)));
            }
            coupled.push((c.coefficients.iter().enumerate().map(|(k, a)| a * unit(k)).collect(), c.max));
        }
        // The motor box: each motor's extent over the joint box mapped through the inverse actuation.
        let motor_box = (0..n)
            .map(|i| {
                let (mut lo, mut hi) = (0.0, 0.0);
                for (k, j) in joints.iter().enumerate() {
                    let a = inverse[(i, k)];
                    let (x, y) = (a * j.range[0], a * j.range[1]);
                    lo += x.min(y);
                    hi += x.max(y);
                }
                [lo, hi]
            })
            .collect();
        let mut motor_box: Vec<[f64; 2]> = motor_box;
        for (k, m) in motor_box.iter_mut().enumerate() {
            // A coupled limit on one motor alone narrows the box the sampler draws from.
            let alone = coupled.iter().filter(|(c, _)| c.iter().enumerate().all(|(i, a)| i == k || *a == 0.0));
            for (c, max) in alone {
                let a = c[k];
                if a > 0.0 {
                    m[1] = m[1].min(max / a);
                } else if a < 0.0 {
                    m[0] = m[0].max(max / a);
                }
            }
            if m[0] >= m[1] {
                return Err(bad(
                    "coupled_limits",
                    format!("the limits leave no admissible value of motor {} (joint `{}`)", k + 1, joints[k].name),
                ));
            }
            // A revolute motor that drives its joint alone, free of coupled limits, with a range of a turn or
            // more reaches every angle: one turn of samples covers it.
            let turn = 2.0 * std::f64::consts::PI;
            if drives_alone(&actuation, &coupled, k) && joints[k].kind == JointKind::Revolute && m[1] - m[0] > turn {
                let centre = 0.5 * (m[0] + m[1]);
                *m = [centre - 0.5 * turn, centre + 0.5 * turn];
            }
        }
        let direct = actuation == DMatrix::identity(n, n);
        Ok(Self { joints, tail, tip, actuation, direct, coupled, coupled_user: coupled_limits, motor_box })
    }

    /// The first joint's axis in the base frame (a point on it and its direction) when the whole chain turns
    /// about it: a revolute joint whose range covers a full turn, driven alone by the first motor, in no coupled
    /// limit. Turning it turns the tip, every joint axis and so the translational Jacobian rigidly about the
    /// axis, which leaves the Jacobian's singular values (every μ) and the admissibility of the other motors
    /// unchanged: the chain's μ map is a solid of revolution about this axis.
    pub(crate) fn revolution_axis(&self) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let j = &self.joints[0];
        let full = j.range[1] - j.range[0] >= 2.0 * std::f64::consts::PI - 1e-12;
        (j.kind == JointKind::Revolute && full && drives_alone(&self.actuation, &self.coupled, 0))
            .then(|| (Point3::from(j.origin.translation.vector), j.origin.rotation * j.axis))
    }

    /// How many of the last joints move nothing: revolute joints driven alone by their motor, in no coupled
    /// limit, whose axis passes through the tip (whatever the joints after them, which move nothing either, do).
    /// Their Jacobian columns are zero and any angle in their range leaves the tip and μ where they are. At most
    /// all but two joints.
    pub(crate) fn idle_tail(&self) -> usize {
        let n = self.joints.len();
        // The tip in the frame the joint's motion turns (after its fixed origin).
        let mut p = self.tail * self.tip;
        let mut idle = 0;
        for (k, j) in self.joints.iter().enumerate().rev() {
            let off_axis = j.axis.cross(&p.coords).norm();
            let on_axis = off_axis <= 1e-9 * (1.0 + p.coords.norm());
            if idle + 2 >= n
                || j.kind != JointKind::Revolute
                || !on_axis
                || !drives_alone(&self.actuation, &self.coupled, k)
            {
                break;
            }
            idle += 1;
            p = j.origin * p;
        }
        idle
    }

    /// The movable joints, base to tip.
    #[must_use]
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The number of motors (= movable joints).
    #[must_use]
    pub fn motor_count(&self) -> usize {
        self.joints.len()
    }

    /// The fixed transform after the last joint and the tip point in the tip link (mm).
    pub(crate) fn tail_and_tip(&self) -> (&Isometry3<f64>, &Point3<f64>) {
        (&self.tail, &self.tip)
    }

    /// The actuation map (rows: joints, columns: motors).
    pub(crate) fn actuation(&self) -> &DMatrix<f64> {
        &self.actuation
    }

    /// The coupled limits with coefficients per internal unit (radians or mm).
    pub(crate) fn coupled_internal(&self) -> &[(Vec<f64>, f64)] {
        &self.coupled
    }

    /// The coupled limits as given (interface units).
    #[must_use]
    pub fn coupled_limits(&self) -> &[CoupledLimit] {
        &self.coupled_user
    }

    /// The box of motor coordinates (internal units) that contains every admissible configuration.
    #[must_use]
    pub fn motor_box(&self) -> &[[f64; 2]] {
        &self.motor_box
    }

    /// The joint coordinates of motor coordinates `motor` (internal units), written into `joint`.
    #[inline]
    fn joint_coordinates(&self, motor: &[f64], joint: &mut [f64]) {
        if self.direct {
            joint.copy_from_slice(motor);
            return;
        }
        for (i, q) in joint.iter_mut().enumerate() {
            *q = (0..motor.len()).map(|k| self.actuation[(i, k)] * motor[k]).sum();
        }
    }

    /// Whether motor coordinates `motor` (internal units) respect every joint range and coupled limit.
    #[must_use]
    pub fn admissible(&self, motor: &[f64]) -> bool {
        let mut q = [0.0; MAX_SERIAL_JOINTS];
        let q = &mut q[..self.joints.len()];
        self.joint_coordinates(motor, q);
        self.joints.iter().zip(q.iter()).all(|(j, &v)| j.range[0] <= v && v <= j.range[1])
            && self.coupled.iter().all(|(c, max)| c.iter().zip(motor).map(|(a, m)| a * m).sum::<f64>() <= *max)
    }

    /// The frames of every joint (after its fixed origin, before its motion) and the tip point, at motor
    /// coordinates `motor` (internal units), written into `frames`; returns the tip.
    fn frames(&self, motor: &[f64], frames: &mut [Isometry3<f64>]) -> Point3<f64> {
        let mut q = [0.0; MAX_SERIAL_JOINTS];
        let q = &mut q[..self.joints.len()];
        self.joint_coordinates(motor, q);
        let mut t = Isometry3::identity();
        for (i, j) in self.joints.iter().enumerate() {
            t *= j.origin;
            frames[i] = t;
            t *= j.motion(q[i]);
        }
        (t * self.tail) * self.tip
    }

    /// The tip position at motor coordinates `motor` (radians or mm), in the base frame, mm.
    ///
    /// # Panics
    /// When `motor` does not have one entry per motor.
    #[must_use]
    pub fn forward(&self, motor: &[f64]) -> Point3<f64> {
        assert_eq!(motor.len(), self.joints.len(), "one coordinate per motor");
        let mut frames = [Isometry3::identity(); MAX_SERIAL_JOINTS];
        self.frames(motor, &mut frames)
    }

    /// The joint origins and the tip at motor coordinates `motor`: the chain drawn as points, base to tip.
    #[must_use]
    pub fn skeleton(&self, motor: &[f64]) -> Vec<Point3<f64>> {
        let mut frames = [Isometry3::identity(); MAX_SERIAL_JOINTS];
        let tip = self.frames(motor, &mut frames);
        let mut points = vec![Point3::origin()];
        points.extend(frames[..self.joints.len()].iter().map(|f| f * Point3::origin()));
        points.push(tip);
        points
    }

    /// The tip position and the translational 3×n Jacobian ∂tip/∂motor (mm/rad, or mm/mm for a prismatic
    /// motor) at motor coordinates `motor`.
    ///
    /// # Panics
    /// When `motor` does not have one entry per motor.
    #[must_use]
    pub fn forward_and_jacobian(&self, motor: &[f64]) -> (Point3<f64>, Matrix3xX<f64>) {
        let n = self.joints.len();
        assert_eq!(motor.len(), n, "one coordinate per motor");
        let mut frames = [Isometry3::identity(); MAX_SERIAL_JOINTS];
        let tip = self.frames(motor, &mut frames);
        let mut columns = [Vector3::zeros(); MAX_SERIAL_JOINTS];
        self.joint_columns(&frames, &tip, &mut columns);
        let mut j = Matrix3xX::zeros(n);
        for k in 0..n {
            let col: Vector3<f64> = (0..n).map(|i| columns[i] * self.actuation[(i, k)]).sum();
            j.set_column(k, &col);
        }
        (tip, j)
    }

    /// ∂tip/∂joint for each joint, from its frame and the tip.
    #[inline]
    fn joint_columns(&self, frames: &[Isometry3<f64>], tip: &Point3<f64>, columns: &mut [Vector3<f64>]) {
        for (i, j) in self.joints.iter().enumerate() {
            let axis = frames[i].rotation * j.axis.into_inner();
            columns[i] = match j.kind {
                JointKind::Revolute => axis.cross(&(tip.coords - frames[i].translation.vector)),
                JointKind::Prismatic => axis,
            };
        }
    }

    /// The tip and the columns of the motor Jacobian ∂tip/∂motor at motor coordinates `motor` (written into
    /// `motor_columns`, one per motor), without allocating.
    #[inline]
    pub(crate) fn tip_and_columns(
        &self,
        motor: &[f64],
        motor_columns: &mut [Vector3<f64>; MAX_SERIAL_JOINTS],
    ) -> Point3<f64> {
        let n = self.joints.len();
        let mut frames = [Isometry3::identity(); MAX_SERIAL_JOINTS];
        let tip = self.frames(motor, &mut frames);
        if self.direct {
            self.joint_columns(&frames, &tip, motor_columns);
            return tip;
        }
        let mut columns = [Vector3::zeros(); MAX_SERIAL_JOINTS];
        self.joint_columns(&frames, &tip, &mut columns);
        for (k, col) in motor_columns[..n].iter_mut().enumerate() {
            *col = Vector3::zeros();
            for (i, c) in columns[..n].iter().enumerate() {
                *col += c * self.actuation[(i, k)];
            }
        }
        tip
    }

    /// The tip and `J·Jᵀ` (the 3×3 Gram matrix of the motor Jacobian, mm²) at motor coordinates `motor`, and
    /// each column's norm: what the voxel sampler needs, without allocating.
    #[inline]
    pub(crate) fn tip_and_gram(
        &self,
        motor: &[f64],
    ) -> (Point3<f64>, nalgebra::Matrix3<f64>, [f64; MAX_SERIAL_JOINTS]) {
        let n = self.joints.len();
        let mut columns = [Vector3::zeros(); MAX_SERIAL_JOINTS];
        let tip = self.tip_and_columns(motor, &mut columns);
        let mut gram = nalgebra::Matrix3::zeros();
        let mut norms = [0.0; MAX_SERIAL_JOINTS];
        for (norm, col) in norms[..n].iter_mut().zip(&columns[..n]) {
            *norm = col.norm();
            gram += col * col.transpose();
        }
        (tip, gram, norms)
    }

    /// The tip position at motor coordinates `motor` (internal units), without the length check of
    /// [`SerialChain::forward`]: the voxel sampler's inner loop.
    #[inline]
    pub(crate) fn tip(&self, motor: &[f64]) -> Point3<f64> {
        let mut frames = [Isometry3::identity(); MAX_SERIAL_JOINTS];
        self.frames(motor, &mut frames)
    }

    /// A bound on the tip's distance from the base origin: the sum of every fixed offset, every prismatic
    /// joint's longest extension and the tip offset.
    #[must_use]
    pub fn reach_bound(&self) -> f64 {
        let fixed: f64 = self.joints.iter().map(|j| j.origin.translation.vector.norm()).sum();
        let slide: f64 = self
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .map(|j| j.range[0].abs().max(j.range[1].abs()))
            .sum();
        fixed + slide + self.tail.translation.vector.norm() + self.tip.coords.norm()
    }
}
