//! Independent implementations used as oracles. Written from SPEC §1 without calling muplace-core.

/// The Omni's link lengths and limits from SPEC §1.
pub const L1: f64 = 129.0;
pub const L2: f64 = 133.0;
pub const THETA1: (f64, f64) = (-50.0, 55.0);
pub const TABLE: [(f64, f64, f64); 9] = [
    (0.0, -20.0, 65.0),
    (15.0, -15.0, 90.0),
    (30.0, -9.0, 105.0),
    (40.0, 0.0, 110.0),
    (50.0, 10.0, 112.0),
    (60.0, 20.0, 113.0),
    (80.0, 40.0, 114.0),
    (90.0, 50.0, 114.0),
    (105.0, 60.0, 110.0),
];

/// θ3 range (degrees) at θ2 (degrees) by linear interpolation of Table 1.
pub fn theta3_range(theta2: f64) -> Option<(f64, f64)> {
    TABLE.windows(2).find(|w| theta2 >= w[0].0 && theta2 <= w[1].0).map(|w| {
        let t = (theta2 - w[0].0) / (w[1].0 - w[0].0);
        (w[0].1 + t * (w[1].1 - w[0].1), w[0].2 + t * (w[1].2 - w[0].2))
    })
}

/// FK of SPEC §1, degrees in.
pub fn fk(q: [f64; 3]) -> [f64; 3] {
    let [t1, t2, t3] = q.map(f64::to_radians);
    let r = L1 * t2.cos() + L2 * t3.sin();
    [r * t1.sin(), L1 * t2.sin() - L2 * t3.cos(), r * t1.cos()]
}

/// IK of SPEC §1 with the sign fixed, degrees out.
pub fn ik(p: [f64; 3]) -> Option<[f64; 3]> {
    let [x, y, z] = p;
    let h = (x * x + z * z).sqrt();
    let l = (h * h + y * y).sqrt();
    let c = (l * l + L1 * L1 - L2 * L2) / (2.0 * L1 * l);
    if !(-1.0..=1.0).contains(&c) {
        return None;
    }
    let t2 = y.atan2(h) + c.acos();
    let t3 = (h - L1 * t2.cos()).atan2(L1 * t2.sin() - y);
    Some([x.atan2(z).to_degrees(), t2.to_degrees(), t3.to_degrees()])
}

/// Reachability: IK within all limits.
pub fn reachable(p: [f64; 3]) -> bool {
    ik(p).is_some_and(|[t1, t2, t3]| {
        (THETA1.0..=THETA1.1).contains(&t1) && theta3_range(t2).is_some_and(|(lo, hi)| (lo..=hi).contains(&t3))
    })
}

/// Singular values of the Jacobian from the closed form of SPEC §1, at joints in degrees, descending.
pub fn closed_form_singular_values(q: [f64; 3]) -> [f64; 3] {
    let [_, t2, t3] = q.map(f64::to_radians);
    let h = (L1 * t2.cos() + L2 * t3.sin()).abs();
    let s = L1 * L1 + L2 * L2;
    let p = L1 * L2 * (t2 - t3).cos().abs();
    let disc = (s * s - 4.0 * p * p).max(0.0).sqrt();
    let mut v = [h, ((s + disc) / 2.0).sqrt(), ((s - disc) / 2.0).sqrt()];
    v.sort_by(|a, b| b.total_cmp(a));
    v
}
