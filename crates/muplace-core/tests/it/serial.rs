//! The serial family against independent oracles: forward kinematics against a DH product written here with
//! plain 4×4 arrays, the Jacobian against central differences of the forward kinematics, the voxel map against
//! random configurations drawn outside its Halton sequence, and every bad input refused with its key.

use muplace_core::{
    CacheMiss, CoreError, Device, JointKind, ManipulabilityIndex, MapSource, SerialDevice, SerialKeys, family,
};
use proptest::prelude::*;

/// SplitMix64: random numbers for the oracles, unrelated to the map's Halton sequence.
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

type M4 = [[f64; 4]; 4];

fn mul(a: &M4, b: &M4) -> M4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            c[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Rz(θ)·Tz(d)·Tx(a)·Rx(α) written out (classic DH).
fn classic(a: f64, alpha: f64, d: f64, theta: f64) -> M4 {
    let (ct, st, ca, sa) = (theta.cos(), theta.sin(), alpha.cos(), alpha.sin());
    [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
}

/// Rx(α)·Tx(a)·Rz(θ)·Tz(d) written out (modified DH, Craig).
fn modified(a: f64, alpha: f64, d: f64, theta: f64) -> M4 {
    let (ct, st, ca, sa) = (theta.cos(), theta.sin(), alpha.cos(), alpha.sin());
    [[ct, -st, 0.0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0.0, 0.0, 0.0, 1.0]]
}

/// The tip of a DH chain at joint angles `q` (radians): the product of the rows, applied to `tip`.
fn dh_oracle(rows: &[[f64; 4]], is_classic: bool, q: &[f64], tip: [f64; 3]) -> [f64; 3] {
    dh_oracle_with(rows, is_classic, q, tip, &[])
}

/// [`dh_oracle`] with the rows whose `prismatic` entry is true sliding: their `q` (mm) adds to d, not θ.
fn dh_oracle_with(rows: &[[f64; 4]], is_classic: bool, q: &[f64], tip: [f64; 3], prismatic: &[bool]) -> [f64; 3] {
    let mut t: M4 = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    for (i, (r, qi)) in rows.iter().zip(q).enumerate() {
        let slides = prismatic.get(i).copied().unwrap_or(false);
        let (dq, tq) = if slides { (*qi, 0.0) } else { (0.0, *qi) };
        let (a, alpha, d, theta) = (r[0], r[1].to_radians(), r[2] + dq, r[3].to_radians() + tq);
        let m = if is_classic { classic(a, alpha, d, theta) } else { modified(a, alpha, d, theta) };
        t = mul(&t, &m);
    }
    std::array::from_fn(|i| t[i][0] * tip[0] + t[i][1] * tip[1] + t[i][2] * tip[2] + t[i][3])
}

fn dh_keys(rows: &[[f64; 4]], convention: &str, tip: [f64; 3], voxel: f64) -> String {
    let rows: Vec<String> = rows.iter().map(|r| format!("[{}, {}, {}, {}]", r[0], r[1], r[2], r[3])).collect();
    let limits = vec!["[-170.0, 170.0]"; rows.len()].join(", ");
    format!(
        "dh = [{}]\ndh_convention = \"{convention}\"\nlimits = [{limits}]\ntip = [{}, {}, {}]\nvoxel = {voxel}\n",
        rows.join(", "),
        tip[0],
        tip[1],
        tip[2]
    )
}

fn serial(text: &str) -> Result<std::sync::Arc<dyn Device>, CoreError> {
    family("serial")?.build_from_toml("test", text)
}

fn keys(text: &str) -> SerialKeys {
    toml::from_str(text).unwrap_or_else(|e| unreachable!("{e}"))
}

fn row() -> impl Strategy<Value = [f64; 4]> {
    (-200.0..200.0f64, -180.0..180.0f64, -200.0..200.0f64, -180.0..180.0f64).prop_map(|(a, b, c, d)| [a, b, c, d])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn forward_kinematics_is_the_dh_product(
        rows in prop::collection::vec(row(), 3..7),
        is_classic in any::<bool>(),
        tip in prop::array::uniform3(-50.0..50.0f64),
        q in prop::collection::vec(-3.0..3.0f64, 6),
    ) {
        let text = dh_keys(&rows, if is_classic { "classic" } else { "modified" }, tip, 50.0);
        let chain = keys(&text).chain().unwrap_or_else(|e| unreachable!("{e}"));
        let q = &q[..rows.len()];
        let got = chain.forward(q);
        let want = dh_oracle(&rows, is_classic, q, tip);
        for a in 0..3 {
            prop_assert!((got[a] - want[a]).abs() < 1e-9, "{got:?} {want:?}");
        }
    }

    #[test]
    fn forward_kinematics_with_prismatic_rows_is_the_dh_product(
        rows in prop::collection::vec(row(), 3..7),
        is_classic in any::<bool>(),
        prismatic in prop::collection::vec(any::<bool>(), 6),
        q in prop::collection::vec(-3.0..3.0f64, 6),
    ) {
        let n = rows.len();
        let kinds: Vec<&str> = prismatic[..n].iter().map(|&p| if p { "\"prismatic\"" } else { "\"revolute\"" }).collect();
        let text = format!(
            "{}dh_joints = [{}]\n",
            dh_keys(&rows, if is_classic { "classic" } else { "modified" }, [5.0, -3.0, 8.0], 50.0),
            kinds.join(", ")
        );
        let chain = keys(&text).chain().unwrap_or_else(|e| unreachable!("{e}"));
        let want_kinds: Vec<JointKind> =
            prismatic[..n].iter().map(|&p| if p { JointKind::Prismatic } else { JointKind::Revolute }).collect();
        prop_assert_eq!(chain.joints().iter().map(|j| j.kind).collect::<Vec<_>>(), want_kinds);
        // A prismatic coordinate is mm: scale the random value to tens of mm.
        let q: Vec<f64> = q[..n].iter().zip(&prismatic).map(|(v, &p)| if p { 40.0 * v } else { *v }).collect();
        let got = chain.forward(&q);
        let want = dh_oracle_with(&rows, is_classic, &q, [5.0, -3.0, 8.0], &prismatic[..n]);
        for a in 0..3 {
            prop_assert!((got[a] - want[a]).abs() < 1e-9, "{got:?} {want:?}");
        }
        // The limits of a prismatic row are mm: [-170, 170] mm, not degrees.
        for (j, &p) in chain.joints().iter().zip(&prismatic) {
            let want = if p { 170.0 } else { 170.0f64.to_radians() };
            prop_assert!((j.range[1] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn the_jacobian_is_the_central_difference_of_the_forward_kinematics(
        rows in prop::collection::vec(row(), 3..7),
        is_classic in any::<bool>(),
        q in prop::collection::vec(-3.0..3.0f64, 6),
        coupling in -1.0..1.0f64,
    ) {
        let n = rows.len();
        // An actuation map with one coupling, like a parallelogram: joint 3 = motor 3 + c·motor 2.
        let actuation: Vec<String> = (0..n)
            .map(|i| {
                let row: Vec<String> = (0..n)
                    .map(|k| if i == k { "1.0".to_owned() } else if i == 2 && k == 1 { format!("{coupling}") } else { "0.0".to_owned() })
                    .collect();
                format!("[{}]", row.join(", "))
            })
            .collect();
        let text = format!("{}actuation = [{}]\n", dh_keys(&rows, if is_classic { "classic" } else { "modified" }, [10.0, 0.0, 5.0], 50.0), actuation.join(", "));
        let chain = keys(&text).chain().unwrap_or_else(|e| unreachable!("{e}"));
        let q = &q[..n];
        let (_, j) = chain.forward_and_jacobian(q);
        let h = 1e-6;
        for k in 0..n {
            let (mut plus, mut minus) = (q.to_vec(), q.to_vec());
            plus[k] += h;
            minus[k] -= h;
            let d = (chain.forward(&plus) - chain.forward(&minus)) / (2.0 * h);
            for a in 0..3 {
                prop_assert!((j[(a, k)] - d[a]).abs() < 1e-4 * (1.0 + d.norm()), "column {k}: {:?} vs {d:?}", j.column(k));
            }
        }
    }
}

/// A URDF with a revolute, a prismatic and a continuous joint and a fixed joint folded in.
const URDF: &str = r#"<?xml version="1.0"?>
<robot name="rpc">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.2" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0 0.02 0" rpy="0.3 0 0"/>
    <axis xyz="1 0 0"/></joint>
  <joint name="flange" type="fixed"><parent link="c"/><child link="tool"/><origin xyz="0 0.08 0" rpy="0 0 0"/></joint>
</robot>
"#;

/// A URDF written to a temporary folder, and the keys that read it.
fn urdf_keys(dir: &tempfile::TempDir, urdf: &str, rest: &str) -> String {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.path().join(format!("robot{k}.urdf"));
    std::fs::write(&path, urdf).unwrap_or_else(|e| unreachable!("{e}"));
    format!("urdf = {:?}\n{rest}", path.to_string_lossy())
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"))
}

#[test]
fn a_urdf_chain_is_read_in_millimetres_with_its_joint_types() {
    let dir = tempdir();
    let text = urdf_keys(&dir, URDF, "base_link = \"base\"\ntip_link = \"tool\"\ntip = [0.0, 0.0, 10.0]\n");
    let chain = keys(&text).chain().unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(chain.motor_count(), 3);
    let kinds: Vec<_> = chain.joints().iter().map(|j| (j.name.as_str(), j.kind)).collect();
    assert_eq!(kinds, vec![("j1", JointKind::Revolute), ("j2", JointKind::Prismatic), ("j3", JointKind::Revolute)]);
    assert_eq!(chain.joints()[1].range, [0.0, 200.0]);
    assert!((chain.joints()[2].range[1] - std::f64::consts::PI).abs() < 1e-15);
    // At zero: up 100 mm, 50 mm along x; the prismatic axis is the pitched z = +x (0 at zero); then 20 mm along
    // y, rolled by 0.3 rad about x: the flange (0, 80, 0) and the tip (0, 0, 10) in the rolled frame.
    let p = chain.forward(&[0.0, 0.0, 0.0]);
    // Frame after j2's origin: R = Ry(π/2) maps (x, y, z) → (z, y, −x). Then j3's origin (0, 0.02, 0) → +20 along y,
    // and Rx(0.3) applied to (0, 80, 10) = (0, 80cos − 10sin, 80sin + 10cos), then Ry(π/2) of that.
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let local = [0.0, 80.0 * c - 10.0 * s, 80.0 * s + 10.0 * c];
    let want = [50.0 + local[2], 20.0 + local[1], 100.0 - local[0]];
    for a in 0..3 {
        assert!((p[a] - want[a]).abs() < 1e-9, "{p:?} {want:?}");
    }
    // The prismatic joint moves the tip along the pitched axis (+x), mm for mm.
    let moved = chain.forward(&[0.0, 30.0, 0.0]);
    assert!(((moved - p) - nalgebra::Vector3::new(30.0, 0.0, 0.0)).norm() < 1e-9);
}

fn error(text: &str) -> String {
    match serial(text) {
        Ok(_) => unreachable!("accepted: {text}"),
        Err(e) => {
            let key = e.key().unwrap_or("-");
            format!("{key}: {e}")
        }
    }
}

#[test]
fn bad_chains_are_refused_with_their_key() {
    let dir = tempdir();
    let base = "base_link = \"base\"\ntip_link = \"tool\"\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (urdf_keys(&dir, "<robot name=\"x\">\n<link name=\"a\">\n</robot>", base), "urdf:", "not well-formed XML: expected 'link' tag, not 'robot' at 3:1"),
        (urdf_keys(&dir, URDF, "base_link = \"nope\"\ntip_link = \"tool\"\n"), "base_link:", "no link `nope`"),
        (urdf_keys(&dir, URDF, "base_link = \"tool\"\ntip_link = \"base\"\n"), "tip_link:", "not downstream"),
        (urdf_keys(&dir, &URDF.replace("<link name=\"c\"/>", "<link name=\"c\"/><link name=\"a\"/>"), base), "urdf:", "`a` is defined twice"),
        (urdf_keys(&dir, &URDF.replace("name=\"j3\"", "name=\"j1\""), base), "urdf:", "joint `j1` is defined twice"),
        (urdf_keys(&dir, &URDF.replace("<child link=\"b\"/>", "<child link=\"zz\"/>"), base), "urdf:", "`zz`, which the file does not define"),
        (urdf_keys(&dir, &URDF.replace("type=\"prismatic\"", "type=\"floating\""), base), "urdf:", "type `floating`"),
        (urdf_keys(&dir, URDF, "base_link = \"c\"\ntip_link = \"tool\"\n"), "tip_link:", "no movable joint"),
        (urdf_keys(&dir, URDF, "base_link = \"a\"\ntip_link = \"tool\"\n"), "tip_link:", "at least three"),
        (urdf_keys(&dir, &URDF.replace("lower=\"-1.5\"", "lower=\"1.5\""), base), "limits:", "min < max"),
        (urdf_keys(&dir, URDF, &format!("{base}limits = [[0.0, 1.0], [5.0, 5.0], [0.0, 1.0]]\n")), "limits:", "min < max"),
        (urdf_keys(&dir, URDF, &format!("{base}actuation = [[1.0, 0.0], [0.0, 1.0]]\n")), "actuation:", "must be 3 rows of 3"),
        (urdf_keys(&dir, URDF, &format!("{base}actuation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 1.0]]\n")), "actuation:", "mixes a revolute and a prismatic"),
        (urdf_keys(&dir, URDF, &format!("{base}actuation = [[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]]\n")), "actuation:", "singular"),
        (urdf_keys(&dir, URDF, &format!("{base}coupled_limits = [{{ coefficients = [1.0, 0.0], max = 3.0 }}]\n")), "coupled_limits:", "2 coefficients"),
        (urdf_keys(&dir, URDF, &format!("{base}voxel = 0.1\n")), "voxel:", "more than the cap"),
        (urdf_keys(&dir, URDF, &format!("{base}dh_convention = \"classic\"\n")), "dh_convention:", "is for a DH table"),
        ("urdf = \"/no/such/robot.urdf\"\nbase_link = \"a\"\ntip_link = \"b\"\n".to_owned(), "urdf:", "cannot read"),
        ("dh = [[0.0, 90.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0]]\nlimits = [[-90.0, 90.0], [0.0, 90.0], [-90.0, 0.0]]\n".to_owned(), "dh_convention:", "classic"),
        ("dh = [[0.0, 90.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0]]\ndh_convention = \"classic\"\n".to_owned(), "limits:", "no joint ranges"),
        ("voxel = 2.0\n".to_owned(), "urdf:", "needs `urdf"),
    ];
    for (text, key, words) in cases {
        let e = error(&text);
        assert!(e.starts_with(key) && e.contains(words), "{text}\n  → {e}\n  expected {key} … {words}");
    }
    // A key that is not the family's is refused by name.
    let e = error("dh_table = 3\n");
    assert!(e.contains("unknown field `dh_table`"), "{e}");
}

const PLANAR: &str = "dh = [[0.0, 90.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0], [80.0, 0.0, 0.0, 0.0]]\n\
                      dh_convention = \"classic\"\nlimits = [[-90.0, 90.0], [0.0, 90.0], [-120.0, 0.0]]\nvoxel = 4.0\n";

#[test]
fn the_voxel_map_covers_configurations_drawn_outside_its_sequence() {
    let device = serial(PLANAR).unwrap_or_else(|e| unreachable!("{e}"));
    let keys = keys(PLANAR);
    let chain = keys.chain().unwrap_or_else(|e| unreachable!("{e}"));
    let mut rng = SplitMix(7);
    let ranges = [[-90.0f64, 90.0], [0.0, 90.0], [-120.0, 0.0]];
    let (mut missed, mut boundary, mut sliver, total) = (0_i32, 0_i32, 0_i32, 20_000_i32);
    for _ in 0..total {
        let q: Vec<f64> = ranges.iter().map(|[lo, hi]| rng.uniform(*lo, *hi).to_radians()).collect();
        let p = chain.forward(&q);
        let on_boundary = device.on_map_boundary(&p);
        boundary += i32::from(on_boundary);
        if !device.reachable(&p) {
            missed += 1;
            // A reachable tip the map calls unreachable lies in a voxel on the map's reach boundary, or in a
            // part of the workspace thinner than a voxel that holds no voxel centre (here the cap near full
            // stretch, where q2 ≤ 90° leaves a shell a fraction of a millimetre thick).
            sliver += i32::from(!on_boundary);
        }
    }
    eprintln!("{missed} of {total} reachable tips missed: {} in boundary voxels, {sliver} in slivers", missed - sliver);
    // Measured: 26 of 20 000 (0.13 %).
    assert!(sliver <= total / 200, "{sliver} reachable tips missed outside the boundary voxels");
    // A boundary voxel is decided by its centre: about half the tips in the boundary voxels that are reachable
    // are in voxels whose centre is outside, and the boundary fraction bounds the misses.
    assert!(missed < boundary, "{missed} missed, {boundary} in boundary voxels, of {total}");
    // μ at a voxel is μ at its centre: close to the exact inverse condition of a point in it.
    let q = [0.3, 0.8, -1.0];
    let (p, j) = chain.forward_and_jacobian(&q);
    let sv = j.svd(false, false).singular_values;
    let exact = sv.min() / sv.max();
    let (mu, reached) = device.manipulability(&p, ManipulabilityIndex::InverseCondition);
    assert!(reached);
    let mu = mu.unwrap_or(f64::NAN);
    assert!((mu - exact).abs() < 0.02, "{mu} vs {exact}");
    // The inverse kinematics from the voxel's sample lands on the point, within the limits.
    let angles = device.inverse(&p).unwrap_or_else(|| unreachable!("no inverse at {p:?}"));
    assert!((device.forward(&angles) - p).norm() < 1e-6);
}

#[test]
fn the_reachable_volume_converges_to_the_monte_carlo_volume() {
    // The planar arm's workspace is a solid of revolution about z (yaw ±90°): its volume is π/2·∫∫ r dr dz over
    // the two-link arm's planar region, estimated here by Monte Carlo over the joint box (the area element
    // is |det| of the planar Jacobian, l1·l2·|sin q3|), independent of the voxel map.
    let mut rng = SplitMix(11);
    let (l1, l2) = (100.0f64, 80.0f64);
    let n = 400_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let q2 = rng.uniform(0.0, 90.0).to_radians();
        let q3 = rng.uniform(-120.0, 0.0).to_radians();
        let r = l1 * q2.cos() + l2 * (q2 + q3).cos();
        sum += r.abs() * l1 * l2 * q3.sin().abs();
    }
    // Joint area (π/2 · 2π/3) times the mean integrand, times the yaw range π.
    let volume =
        std::f64::consts::PI * (std::f64::consts::FRAC_PI_2 * 2.0 * std::f64::consts::FRAC_PI_3) * sum / f64::from(n);
    let error = |voxel: f64| {
        let device =
            serial(&PLANAR.replace("voxel = 4.0", &format!("voxel = {voxel}"))).unwrap_or_else(|e| unreachable!("{e}"));
        device.workspace_volume() / volume - 1.0
    };
    // Reach decided at the voxel centres has no outward lean: the error changes sign along the boundary and is
    // a small part of the half voxel layer (≈ 2 % per mm of voxel here) occupancy would add. The Monte Carlo
    // estimate's own error is about 0.2 %.
    let (coarse, fine) = (error(4.0), error(2.0));
    eprintln!("reachable volume error: 4 mm {coarse:+.4}, 2 mm {fine:+.4}");
    assert!(coarse.abs() < 0.02, "4 mm: {coarse}");
    assert!(fine.abs() < 0.01, "2 mm: {fine}");
}

/// The UR5 of `examples/devices/ur5.toml`: its `[device]` table, less the family key.
fn ur5_keys(voxel: f64) -> (String, Vec<[f64; 4]>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/devices/ur5.toml");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| unreachable!("{e}"));
    let spec: toml::Table = toml::from_str(&text).unwrap_or_else(|e| unreachable!("{e}"));
    let mut device = spec["device"].as_table().cloned().unwrap_or_else(|| unreachable!("no [device]"));
    device.remove("family");
    device.insert("voxel".into(), toml::Value::Float(voxel));
    let rows = device["dh"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|r| {
            let r: Vec<f64> = r.as_array().into_iter().flatten().filter_map(toml::Value::as_float).collect();
            [r[0], r[1], r[2], r[3]]
        })
        .collect();
    (toml::to_string(&device).unwrap_or_else(|e| unreachable!("{e}")), rows)
}

#[test]
fn the_ur5s_reachable_volume_matches_monte_carlo_over_its_joint_box() {
    // Every UR5 joint turns ±360°, so the flange centre's workspace is a solid of revolution about the base's z
    // axis. Monte Carlo over the joint box: 4 million random configurations through the DH product written
    // here, their tips binned by (r, z) into 4 mm cells of the half plane; the volume is Σ 2π·r·(4 mm)² over the
    // cells hit. Independent of the map's Halton sampling, its binning in 3-D and its FK.
    let voxel = 20.0;
    let (text, rows) = ur5_keys(voxel);
    let mut rng = SplitMix(5);
    let cell = 4.0;
    let (nr, nz, z0) = (300_usize, 600_usize, -1200.0);
    let mut hit = vec![false; nr * nz];
    for _ in 0..4_000_000 {
        let q: Vec<f64> = (0..6).map(|_| rng.uniform(-std::f64::consts::PI, std::f64::consts::PI)).collect();
        let p = dh_oracle(&rows, true, &q, [0.0; 3]);
        let (r, z) = (p[0].hypot(p[1]), p[2]);
        let (i, k) = ((r / cell) as usize, ((z - z0) / cell) as usize);
        assert!(i < nr && k < nz, "{p:?} outside the oracle's grid");
        hit[k * nr + i] = true;
    }
    let area = cell * cell;
    let volume: f64 = (0..nz)
        .flat_map(|k| (0..nr).map(move |i| (k, i)))
        .filter(|&(k, i)| hit[k * nr + i])
        .map(|(_, i)| 2.0 * std::f64::consts::PI * (i as f64 + 0.5) * cell * area)
        .sum();
    // The surface of the solid (boundary cells of the cross-section swept around z) sizes occupancy's lean.
    let surface: f64 = (1..nz - 1)
        .flat_map(|k| (1..nr - 1).map(move |i| (k, i)))
        .filter(|&(k, i)| {
            hit[k * nr + i]
                && [k * nr + i - 1, k * nr + i + 1, (k - 1) * nr + i, (k + 1) * nr + i].iter().any(|&c| !hit[c])
        })
        .map(|(_, i)| 2.0 * std::f64::consts::PI * (i as f64 + 0.5) * cell * cell)
        .sum();
    let device = serial(&text).unwrap_or_else(|e| unreachable!("{e}"));
    let map = device.workspace_volume();
    // The first joint turns a full turn: the map is a solid of revolution, its reach decided at the voxel centres
    // through an (r, z) table whose occupancy leans outward by up to one table cell (a quarter voxel) over the
    // surface. The Monte Carlo cells lean outward too (half a 4 mm cell over the surface, about 0.6 % here), so
    // the map may come out below the oracle by that much, but not by a voxel layer.
    let lean = voxel / 4.0 * surface;
    eprintln!(
        "UR5 at {voxel} mm: map {map:.4e} mm³, Monte Carlo {volume:.4e} mm³ ({:+.4}), the table's lean at most {:+.4}",
        map / volume - 1.0,
        lean / volume
    );
    assert!(map > 0.98 * volume, "the map misses part of the workspace: {map} vs {volume}");
    assert!(map < volume + lean + 0.01 * volume, "{map} vs {volume} + {lean}");
}

#[test]
fn the_map_cache_reads_back_what_it_wrote_and_rebuilds_every_bad_file() {
    let dir = tempdir();
    let keys = keys(PLANAR);
    let device = || {
        SerialDevice::new("arm", &keys).unwrap_or_else(|e| unreachable!("{e}")).with_map_cache(Some(dir.path().into()))
    };
    let points: Vec<nalgebra::Point3<f64>> = (0..200)
        .map(|i| {
            let t = f64::from(i);
            nalgebra::Point3::new(60.0 + (t * 0.37).sin() * 50.0, (t * 0.11).cos() * 60.0, (t * 0.23).sin() * 80.0)
        })
        .collect();
    let values = |d: &SerialDevice| -> Vec<Option<u64>> {
        ManipulabilityIndex::ALL
            .iter()
            .flat_map(|&index| points.iter().map(move |p| d.manipulability(p, index).0.map(f64::to_bits)))
            .collect()
    };
    let first = device();
    assert_eq!(first.map_source(), MapSource::Rebuilt(CacheMiss::Missing));
    let want = values(&first);
    assert!(want.iter().filter(|v| v.is_some()).count() > 100, "the probe points miss the workspace");
    let file = first.map_cache_file().unwrap_or_else(|| unreachable!("the cache is on"));
    // The write was atomic: the folder holds the map file and no temporary one.
    let names: Vec<_> = std::fs::read_dir(dir.path()).into_iter().flatten().flatten().map(|e| e.path()).collect();
    assert_eq!(names, vec![file.clone()]);
    // Read back: the same values, bit for bit.
    let second = device();
    assert_eq!(second.map_source(), MapSource::Cached);
    assert_eq!(values(&second), want);
    let whole = std::fs::read(&file).unwrap_or_else(|e| unreachable!("{e}"));
    let mut stale_version = whole.clone();
    stale_version[8] ^= 0x7F;
    let mut stale_key = whole.clone();
    // The key's first line names muplace's version; a changed byte in it is another key.
    stale_key[20] ^= 1;
    let mut corrupt = whole.clone();
    let middle = whole.len() / 2;
    corrupt[middle] ^= 0x10;
    let bad: Vec<(&str, Vec<u8>, CacheMiss)> = vec![
        ("foreign", b"not a map at all".to_vec(), CacheMiss::Foreign),
        ("empty", Vec::new(), CacheMiss::Foreign),
        ("stale version", stale_version, CacheMiss::Stale),
        ("stale key", stale_key, CacheMiss::Stale),
        ("truncated", whole[..whole.len() - 100].to_vec(), CacheMiss::Truncated),
        ("truncated header", whole[..30].to_vec(), CacheMiss::Truncated),
        ("corrupt", corrupt, CacheMiss::Corrupt),
    ];
    for (what, bytes, miss) in bad {
        std::fs::write(&file, bytes).unwrap_or_else(|e| unreachable!("{e}"));
        let again = device();
        assert_eq!(again.map_source(), MapSource::Rebuilt(miss), "{what}");
        assert_eq!(values(&again), want, "{what}");
        // The rebuilt map replaced the bad file.
        assert_eq!(std::fs::read(&file).unwrap_or_else(|e| unreachable!("{e}")), whole, "{what}");
    }
    // Another voxel size is another file; the cache off builds without touching the folder.
    let other = SerialDevice::new(
        "arm",
        &toml::from_str(&PLANAR.replace("voxel = 4.0", "voxel = 5.0")).unwrap_or_else(|e| unreachable!("{e}")),
    )
    .unwrap_or_else(|e| unreachable!("{e}"))
    .with_map_cache(Some(dir.path().into()));
    assert_ne!(other.map_cache_file(), Some(file));
    let off = SerialDevice::new("arm", &keys).unwrap_or_else(|e| unreachable!("{e}")).with_map_cache(None);
    assert_eq!(off.map_source(), MapSource::Built);
    assert_eq!(values(&off), want);
    // Two devices building the same new map at once both end with a whole file.
    let fresh = tempdir();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                let d = SerialDevice::new("arm", &keys)
                    .unwrap_or_else(|e| unreachable!("{e}"))
                    .with_map_cache(Some(fresh.path().into()));
                assert_eq!(values(&d), want);
            });
        }
    });
    let d = SerialDevice::new("arm", &keys)
        .unwrap_or_else(|e| unreachable!("{e}"))
        .with_map_cache(Some(fresh.path().into()));
    assert_eq!(d.map_source(), MapSource::Cached);
}
