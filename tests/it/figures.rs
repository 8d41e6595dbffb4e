//! Figures (`--png`), recordings (`--mcap`) and trajectory EWs (`shape = "trajectory"`), end to end.
//!
//! PNGs are decoded and probed: size, many distinct colours, the colour bar (a column holding every band colour
//! in order), the RW boundary, the EW outline and its unreachable hatching. MCAPs are read back with the `mcap`
//! crate and decoded with the Foxglove types: schemas, channels, counts, point counts, times. Trajectory EWs are
//! built from generated recordings whose answer is known (a helix tube, a straight tube = a capsule).
#![expect(clippy::unwrap_used, clippy::expect_used, clippy::panic, reason = "tests fail loudly on a broken fixture")]

use std::collections::{BTreeMap, HashMap, HashSet};
use std::f64::consts::PI;
use std::path::Path;

use muplace::geometry::Point;
use muplace::spec::{EvaluateOverrides, Spec, SpecError};
use muplace_viz::foxglove::Decode;
use muplace_viz::foxglove::messages::{FrameTransform, PointCloud};
use muplace_viz::{ColorScale, EW_OUTLINE_COLOR, POINT_STRIDE, RW_BOUNDARY_COLOR, UNREACHABLE_EW_COLOR};

use crate::common::{catalogue_names, muplace, s};

fn run_ok(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = muplace(args);
    assert_eq!(code, 0, "muplace {args:?}: {err}");
    serde_json::from_str(&out).unwrap_or(serde_json::Value::Null)
}

// --- images --------------------------------------------------------------------------------------------------

struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn open(path: &Path) -> Self {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        Self { width: info.width, height: info.height, rgb: buf }
    }

    fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let k = ((y * self.width + x) * 3) as usize;
        [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
    }

    fn distinct_colors(&self) -> usize {
        self.rgb.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect::<HashSet<_>>().len()
    }

    fn count(&self, c: [u8; 3]) -> usize {
        self.rgb.chunks_exact(3).filter(|p| [p[0], p[1], p[2]] == c).count()
    }

    /// A column in which every colour of `bands` fills a run of at least `min_run` pixels, from the bottom up in
    /// order: the colour bar.
    fn colorbar_column(&self, bands: &[[u8; 3]], min_run: u32) -> Option<u32> {
        (0..self.width).find(|&x| {
            let mut next = 0;
            let mut run = 0;
            for y in (0..self.height).rev() {
                if next < bands.len() && self.pixel(x, y) == bands[next] {
                    run += 1;
                    if run >= min_run {
                        next += 1;
                        run = 0;
                    }
                } else {
                    run = 0;
                }
            }
            next == bands.len()
        })
    }
}

fn inverse_condition_bands() -> Vec<[u8; 3]> {
    ColorScale::new(0.0, 1.0, muplace_viz::default_levels()).unwrap().band_colors()
}

fn no_temporary_files(dir: &Path) {
    let strays: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tmp"))
        .collect();
    assert!(strays.is_empty(), "temporary files left behind: {strays:?}");
}

#[test]
fn map_png_is_a_full_figure() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("map.png");
    let (code, out, err) = muplace(&["map", "--png", &s(&path)]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("real workspace of phantom-omni"), "the summary stays: {out}");
    let img = Image::open(&path);
    assert!(img.width >= 1200 && img.height >= 900, "{}×{}", img.width, img.height);
    assert!(img.distinct_colors() > 500, "{} colours", img.distinct_colors());
    let bands = inverse_condition_bands();
    assert_eq!(bands.len(), 10);
    let bar = img.colorbar_column(&bands, 30).expect("a colour bar with every band colour in order");
    assert!(bar > img.width / 2, "the colour bar is right of the plot: column {bar}");
    assert!(img.count(RW_BOUNDARY_COLOR) > 3000, "RW boundary pixels: {}", img.count(RW_BOUNDARY_COLOR));
    // the plane X = 0 of the Omni reaches μ > 0.9 (the paper's Fig. 2): the top band fills part of the plot
    let top = bands[9];
    let in_plot = (0..img.height)
        .flat_map(|y| (0..bar.saturating_sub(40)).map(move |x| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y) == top)
        .count();
    assert!(in_plot > 500, "μ ≥ 0.9 area in the plot: {in_plot} px");
    no_temporary_files(dir.path());
}

#[test]
fn map_png_other_planes_and_bad_planes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("z.png");
    let (code, _, err) = muplace(&["map", "--png", &s(&path), "--plane", "z=150", "--index", "yoshikawa"]);
    assert_eq!(code, 0, "{err}");
    let img = Image::open(&path);
    assert!(img.distinct_colors() > 300);
    assert!(img.count(RW_BOUNDARY_COLOR) > 2000);
    let (code, _, err) = muplace(&["map", "--png", &s(&path), "--plane", "w=3"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("x=0"), "{err}");
    let (code, _, _) = muplace(&["map", "--png", "/nonexistent-folder/m.png"]);
    assert_eq!(code, 1);
}

#[test]
fn evaluate_png_shows_slices_histogram_outline_and_unreachable_part() {
    let dir = tempfile::tempdir().unwrap();
    // A1 (CG at (0, 0, 150)) leaves part of the cube outside the RW: hatched
    let a1 = dir.path().join("a1.png");
    let v = run_ok(&["evaluate", "examples/A1.toml", "--json", "--png", &s(&a1)]);
    assert!(v["reachable_fraction"].as_f64().unwrap() < 1.0);
    let img = Image::open(&a1);
    assert!(img.width >= 1200 && img.height >= 900);
    assert!(img.distinct_colors() > 500);
    assert!(img.colorbar_column(&inverse_condition_bands(), 30).is_some(), "colour bar");
    assert!(img.count(EW_OUTLINE_COLOR) > 2000, "EW outline: {}", img.count(EW_OUTLINE_COLOR));
    let hatched = img.count(UNREACHABLE_EW_COLOR);
    assert!(img.count(RW_BOUNDARY_COLOR) > 1000);
    let a2 = dir.path().join("a2.png");
    let v = run_ok(&["evaluate", "examples/A2.toml", "--json", "--png", &s(&a2)]);
    assert!((v["reachable_fraction"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    // A2 lies wholly inside the RW: the hatching colour only in the legend's swatch
    let legend = Image::open(&a2).count(UNREACHABLE_EW_COLOR);
    assert!(legend < 300 && hatched > legend + 500, "hatching: A1 {hatched} px, A2 {legend} px");
    no_temporary_files(dir.path());
}

// --- recordings ----------------------------------------------------------------------------------------------

struct Read {
    topics: BTreeMap<String, (String, Option<String>)>,
    counts: HashMap<String, u64>,
    messages: Vec<(String, u64, Vec<u8>)>,
}

fn read_mcap(path: &Path) -> Read {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty(), "chunk indexes");
    let stats = summary.stats.as_ref().expect("statistics");
    let topics = summary
        .channels
        .values()
        .map(|c| (c.topic.clone(), (c.message_encoding.clone(), c.schema.as_ref().map(|x| x.name.clone()))))
        .collect();
    let counts = stats.channel_message_counts.iter().map(|(id, n)| (summary.channels[id].topic.clone(), *n)).collect();
    let mut messages = Vec::new();
    let mut last: HashMap<String, u64> = HashMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if let Some(prev) = last.insert(m.channel.topic.clone(), m.log_time) {
            assert!(m.log_time >= prev, "time goes back on {}", m.channel.topic);
        }
        messages.push((m.channel.topic.clone(), m.log_time, m.data.to_vec()));
    }
    assert_eq!(stats.message_count, messages.len() as u64);
    Read { topics, counts, messages }
}

impl Read {
    fn on(&self, topic: &str) -> Vec<(u64, &[u8])> {
        self.messages.iter().filter(|m| m.0 == topic).map(|m| (m.1, m.2.as_slice())).collect()
    }

    fn json(&self, topic: &str) -> serde_json::Value {
        serde_json::from_slice(self.on(topic)[0].1).unwrap()
    }

    fn cloud(&self, topic: &str) -> PointCloud {
        PointCloud::decode(self.on(topic)[0].1).unwrap()
    }
}

fn points_of(cloud: &PointCloud) -> usize {
    assert_eq!(cloud.point_stride, POINT_STRIDE);
    assert_eq!(cloud.data.len() % cloud.point_stride as usize, 0);
    cloud.data.len() / cloud.point_stride as usize
}

fn schema(name: &str) -> (String, Option<String>) {
    ("protobuf".into(), Some(name.into()))
}

#[test]
fn optimise_png_and_mcap_replay_the_search() {
    let dir = tempfile::tempdir().unwrap();
    let (png, mcap) = (dir.path().join("best.png"), dir.path().join("best.mcap"));
    let v =
        run_ok(&["optimise", "examples/A2.toml", "--budget", "1500", "--json", "--png", &s(&png), "--mcap", &s(&mcap)]);
    let img = Image::open(&png);
    assert!(img.width >= 1200 && img.height >= 900 && img.distinct_colors() > 500);
    assert!(img.count(EW_OUTLINE_COLOR) > 2000);

    let r = read_mcap(&mcap);
    assert_eq!(r.topics.get("/tf"), Some(&schema("foxglove.FrameTransform")));
    for t in ["/rw/mu", "/ew/mu", "/ew/shape"] {
        assert_eq!(r.topics.get(t), Some(&schema("foxglove.PointCloud")), "{t}");
    }
    assert_eq!(r.topics.get("/ew/outline"), Some(&schema("foxglove.SceneUpdate")));
    assert_eq!(r.topics.get("/search/progress"), Some(&("json".into(), Some("muplace.Generation".into()))));
    assert_eq!(r.topics.get("/result"), Some(&("json".into(), Some("muplace.Optimisation".into()))));
    let info = r.json("/recording/info");
    let generations = info["generations"].as_u64().unwrap();
    assert!(generations >= 10, "{generations}");
    assert_eq!(r.counts["/search/progress"], generations);
    assert_eq!(r.counts["/tf"], generations + 3, "world→device, device→user, one per generation, the final one");
    for t in ["/rw/mu", "/ew/mu", "/ew/shape", "/ew/outline", "/result"] {
        assert_eq!(r.counts[t], 1, "{t}");
    }
    // the EW frame moves once per generation, 100 ms apart, and ends at the reported placement
    let ew: Vec<(u64, FrameTransform)> = r
        .on("/tf")
        .into_iter()
        .map(|(t, d)| (t, FrameTransform::decode(d).unwrap()))
        .filter(|(_, tf)| tf.child_frame_id == "ew")
        .collect();
    assert_eq!(ew.len() as u64, generations + 1);
    assert!(ew.windows(2).all(|w| w[1].0 == w[0].0 + info["generation_ns"].as_u64().unwrap()));
    let last = ew.last().unwrap().1.translation.unwrap();
    let want = &v["placement"]["position_mm"];
    for (got, k) in [last.x, last.y, last.z].iter().zip(0..3) {
        assert!((got - want[k].as_f64().unwrap() / 1000.0).abs() < 1e-9, "mm → m");
    }
    // point counts: the EW cloud holds every sample (125 000 ≤ 200 000), the RW cloud is capped
    let samples = v["samples"].as_u64().unwrap() as usize;
    let cloud = r.cloud("/ew/mu");
    assert_eq!(cloud.frame_id, "user");
    assert_eq!(points_of(&cloud), samples);
    assert_eq!(samples, 125_000);
    let rw = points_of(&r.cloud("/rw/mu"));
    assert_eq!(rw as u64, info["rw_points"].as_u64().unwrap());
    assert!(rw > 50_000 && rw <= 300_000, "{rw}");
    assert_eq!(r.cloud("/ew/shape").frame_id, "ew");
    // the result message is the --json object
    assert_eq!(r.json("/result"), v);
    // μ in the cloud: the reachable EW's points carry μ in [0, 1] (A2 is wholly reachable)
    let mu_at = |k: usize| f32::from_le_bytes(cloud.data[k * 20 + 12..k * 20 + 16].try_into().unwrap());
    assert!((0..samples).step_by(101).all(|k| (0.0..=1.0).contains(&mu_at(k))));
    no_temporary_files(dir.path());
    // an output that cannot be written is refused before the search
    let (code, _, err) = muplace(&["optimise", "examples/A2.toml", "--mcap", "/nonexistent-folder/x.mcap"]);
    assert_eq!(code, 1);
    assert!(err.contains("folder does not exist") && !err.contains("evaluations"), "{err}");
}

#[test]
fn map_and_evaluate_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.mcap");
    let v = run_ok(&["map", "--json", "--mcap", &s(&map)]);
    let r = read_mcap(&map);
    assert_eq!(r.topics.len(), 4);
    assert_eq!(r.json("/result"), v);
    assert_eq!(r.cloud("/rw/mu").frame_id, "device");
    assert_eq!(points_of(&r.cloud("/rw/mu")) as u64, r.json("/recording/info")["rw_points"].as_u64().unwrap());

    let ev = dir.path().join("a2.mcap");
    let v = run_ok(&["evaluate", "examples/A2.toml", "--json", "--resolution", "5", "--mcap", &s(&ev)]);
    let r = read_mcap(&ev);
    assert!(!r.topics.contains_key("/search/progress"));
    assert_eq!(points_of(&r.cloud("/ew/mu")), v["samples"].as_u64().unwrap() as usize);
    assert_eq!(r.counts["/tf"], 3);
}

// --- every catalogue device ----------------------------------------------------------------------------------

/// Pixels of the linkage colour beyond what the legend's sample line holds.
const LINK_PIXELS: usize = 400;

#[test]
fn every_catalogue_device_optimises_evaluates_maps_and_records_with_its_own_links() {
    let names = catalogue_names();
    assert!(names.len() >= 3 && names.iter().any(|n| n == "touch") && names.iter().any(|n| n == "novint-falcon"));
    let dir = tempfile::tempdir().unwrap();
    for name in &names {
        let body = format!(
            "[device]\nmodel = \"{name}\"\n[evaluate]\nresolution = 4.0\n[[part]]\nshape = \"sphere\"\nradius = 20.0\n"
        );
        let spec = dir.path().join(format!("{name}.toml"));
        std::fs::write(&spec, &body).unwrap();
        let file = |ext: &str| dir.path().join(format!("{name}.{ext}"));

        // optimise: the search, its figure and its recording, each drawing this device's links.
        let (png, mcap) = (file("optimise.png"), file("optimise.mcap"));
        let best =
            run_ok(&["optimise", &s(&spec), "--budget", "300", "--json", "--png", &s(&png), "--mcap", &s(&mcap)]);
        assert_eq!(best["device"], name.as_str());
        let mu_v = best["mu_v"].as_f64().unwrap();
        assert!(mu_v > 0.0 && mu_v <= 1.0, "{name}: {best}");
        let links = Image::open(&png).count(muplace_viz::LINKAGE_COLOR);
        assert!(links > LINK_PIXELS, "{name}: {links} link pixels in the figure");
        let r = read_mcap(&mcap);
        let segments = r.json("/recording/info")["linkage_segments"].as_u64().unwrap();
        assert_eq!(segments, if name == "novint-falcon" { 18 } else { 2 }, "{name}");
        assert_eq!(r.counts["/device/linkage"], 1, "{name}");

        // evaluate at the optimum's position: the same device, a μ_v near the optimum's.
        let position = &best["placement"]["position_mm"];
        let placed = dir.path().join(format!("{name}-placed.toml"));
        std::fs::write(&placed, format!("{body}[placement]\nposition = {position}\n")).unwrap();
        let (png, mcap) = (file("evaluate.png"), file("evaluate.mcap"));
        let v = run_ok(&["evaluate", &s(&placed), "--json", "--png", &s(&png), "--mcap", &s(&mcap)]);
        assert_eq!(v["device"], name.as_str());
        assert!((v["mu_v"].as_f64().unwrap() - mu_v).abs() < 0.05, "{name}: {v} against {mu_v}");
        assert!(Image::open(&png).count(muplace_viz::LINKAGE_COLOR) > LINK_PIXELS, "{name}: evaluate figure");
        assert_eq!(read_mcap(&mcap).counts["/device/linkage"], 1, "{name}");

        // map: the summary, the plane's figure with the links, the recording.
        let (png, mcap) = (file("map.png"), file("map.mcap"));
        let v = run_ok(&["map", "--device", name, "--json", "--spacing", "3", "--png", &s(&png), "--mcap", &s(&mcap)]);
        assert_eq!(v["device"], name.as_str());
        assert!(v["rw_volume_mm3"].as_f64().unwrap() > 1e5, "{name}: {v}");
        let img = Image::open(&png);
        assert!(img.count(RW_BOUNDARY_COLOR) > 1000, "{name}: RW boundary");
        assert!(img.count(muplace_viz::LINKAGE_COLOR) > LINK_PIXELS, "{name}: map figure");
        assert_eq!(read_mcap(&mcap).json("/result"), v, "{name}");
    }
    no_temporary_files(dir.path());
}

#[test]
fn a_placement_out_of_the_chains_reach_draws_no_links() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("far.toml");
    std::fs::write(
        &spec,
        "[evaluate]\nresolution = 5.0\n[[part]]\nshape = \"sphere\"\nradius = 20.0\n[placement]\nposition = [0.0, 0.0, 900.0]\n",
    )
    .unwrap();
    let png = dir.path().join("far.png");
    let v = run_ok(&["evaluate", &s(&spec), "--json", "--png", &s(&png)]);
    assert_eq!(v["reachable_fraction"], 0.0);
    // No links, and no legend entry for them.
    assert_eq!(Image::open(&png).count(muplace_viz::LINKAGE_COLOR), 0);
}

// --- trajectory EWs ------------------------------------------------------------------------------------------

/// A helix of radius 60 mm and pitch 40 mm, two turns, sampled every `step` mm of arc; and its length.
fn helix(step: f64) -> (Vec<[f64; 3]>, f64) {
    let (a, b) = (60.0, 40.0 / (2.0 * PI));
    let speed = (a * a + b * b).sqrt();
    let length = 4.0 * PI * speed;
    let n = (length / step).round() as usize;
    let points = (0..=n)
        .map(|k| {
            let t = 4.0 * PI * k as f64 / n as f64;
            [a * t.cos(), b * t, a * t.sin()]
        })
        .collect();
    (points, length)
}

/// Writes `points` as JSON {x, y, z} messages on `/stylus/position`, with another channel beside it.
fn write_recording(path: &Path, points: &[[f64; 3]]) {
    let mut rec = muplace_viz::Recording::create(path).unwrap();
    for (k, p) in points.iter().enumerate() {
        let t = k as u64 * 1_000_000;
        rec.write_json("/stylus/position", t, &serde_json::json!({"x": p[0], "y": p[1], "z": p[2]}), None).unwrap();
        if k % 100 == 0 {
            rec.write_json("/stylus/buttons", t, &serde_json::json!({"pressed": k % 200 == 0}), None).unwrap();
        }
    }
    rec.finish().unwrap();
}

fn trajectory_spec(dir: &Path, body: &str) -> Result<Spec, SpecError> {
    let text = format!(
        "[[part]]\nname = \"motion\"\nshape = \"trajectory\"\n{body}\n[placement]\nposition = [0.0, 80.0, 160.0]\n"
    );
    Spec::from_toml(&text, "trajectory.toml", dir)
}

#[test]
fn trajectory_from_a_recorded_helix_is_the_tube_around_it() {
    let dir = tempfile::tempdir().unwrap();
    let (points, length) = helix(0.5);
    write_recording(&dir.path().join("stylus.mcap"), &points);
    let r = 5.0;
    let spec =
        trajectory_spec(dir.path(), "path = \"stylus.mcap\"\ntopic = \"/stylus/position\"\nradius = 5.0").unwrap();

    // Volume. The tube of radius r about a curve of length L whose curvature radius (60.7 mm) exceeds r and whose
    // turns (40 mm apart) do not meet has the volume π r² L (Weyl's tube formula), plus two half balls at the ends.
    // The union of balls about points d = 0.5 mm apart falls short of it by d²/(12 r²) = 0.08 %; a grid count at
    // h = 1 mm errs by about √(2π r L / h²) cells ≈ 0.3 %. 1 % is three times their sum.
    let tube = PI * r * r * length + 4.0 / 3.0 * PI * r.powi(3);
    let sampled = spec.sample(1.0).unwrap();
    let v = sampled.volume_mm3();
    assert!((v - tube).abs() < 0.01 * tube, "sampled volume {v:.0} vs the tube's {tube:.0}");
    let estimate = spec.workspace.added_volume();
    assert!((estimate - tube).abs() < 0.01 * tube, "volume estimate {estimate:.0} vs {tube:.0}");

    // Containment is exact: just inside and just outside the radius, outward from the helix axis, at recorded
    // positions (whose neighbours are farther from these points than the position itself).
    for p in points.iter().step_by(37) {
        let out = [p[0], 0.0, p[2]];
        let norm = (out[0] * out[0] + out[2] * out[2]).sqrt();
        let u = [out[0] / norm, 0.0, out[2] / norm];
        let at = |d: f64| Point::new(p[0] + d * u[0], p[1], p[2] + d * u[2]);
        assert!(spec.workspace.contains(&at(r - 1e-9)), "{p:?}");
        assert!(!spec.workspace.contains(&at(r + 1e-6)), "{p:?}");
        assert!(spec.workspace.contains(&at(-(r - 1e-9))), "{p:?} inwards");
    }
    // and agrees with a brute-force nearest-position test everywhere
    let mut seed = 7u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut inside = 0;
    for _ in 0..4000 {
        let q = Point::new(uniform(-66.0, 66.0), uniform(-6.0, 46.0), uniform(-66.0, 66.0));
        let brute = points.iter().any(|p| (q.x - p[0]).powi(2) + (q.y - p[1]).powi(2) + (q.z - p[2]).powi(2) <= r * r);
        assert_eq!(spec.workspace.contains(&q), brute, "{q:?}");
        inside += usize::from(brute);
    }
    assert!(inside > 50, "the random points hit the tube {inside} times");
    // the centre of the helix is empty
    assert!(!spec.workspace.contains(&Point::new(0.0, 20.0, 0.0)));
    // and it evaluates
    let report = spec.evaluate(&EvaluateOverrides::default()).unwrap();
    assert!(report.mu_v > 0.0 && report.samples == spec.sample(2.0).unwrap().len());
}

#[test]
fn a_straight_recording_scores_like_the_capsule_it_sweeps() {
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<String> = (0..=400)
        .map(|k| format!("{},{},{},{}", f64::from(k) * 0.001, 0.0, -50.0 + 0.25 * f64::from(k), 0.0))
        .collect();
    let csv = format!("time_s,x,y,z\n{}\n", rows.join("\n"));
    std::fs::write(dir.path().join("line.csv"), csv).unwrap();
    let traj = trajectory_spec(dir.path(), "path = \"line.csv\"\nradius = 20.0").unwrap();
    let capsule = Spec::from_toml(
        "[[part]]\nshape = \"capsule\"\nradius = 20.0\nheight = 100.0\n[placement]\nposition = [0.0, 80.0, 160.0]\n",
        "capsule.toml",
        dir.path(),
    )
    .unwrap();
    let (a, b) = (
        traj.evaluate(&EvaluateOverrides::default()).unwrap(),
        capsule.evaluate(&EvaluateOverrides::default()).unwrap(),
    );
    assert!((a.mu_v - b.mu_v).abs() < 1e-3, "{} vs {}", a.mu_v, b.mu_v);
    assert!((a.reachable_fraction - b.reachable_fraction).abs() < 1e-3);
    let n = (a.samples as f64 - b.samples as f64).abs();
    assert!(n <= 0.002 * b.samples as f64, "{} vs {} samples", a.samples, b.samples);
    // millimetres to metres and back: the same file in metres with scale = 1000
    let metres: String = std::fs::read_to_string(dir.path().join("line.csv"))
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l}\n")
            } else {
                let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                format!("{},{},{},{}\n", f[0], f[1] / 1000.0, f[2] / 1000.0, f[3] / 1000.0)
            }
        })
        .collect();
    std::fs::write(dir.path().join("line_m.csv"), metres).unwrap();
    let scaled = trajectory_spec(dir.path(), "path = \"line_m.csv\"\nradius = 20.0\nscale = 1000.0").unwrap();
    let c = scaled.evaluate(&EvaluateOverrides::default()).unwrap();
    assert!((c.mu_v - a.mu_v).abs() < 1e-6);
}

fn invalid(result: Result<Spec, SpecError>) -> (String, String) {
    match result {
        Err(e @ SpecError::Invalid { .. }) => {
            let SpecError::Invalid { ref key, .. } = e else { unreachable!() };
            (key.clone(), e.to_string())
        }
        Err(other) => panic!("expected SpecError::Invalid, got {other}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn bad_trajectories_are_located_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("ok.csv"), "1,2,3\n4,5,6\n").unwrap();
    std::fs::write(d.join("empty.csv"), "").unwrap();
    std::fs::write(d.join("header.csv"), "x,y,z\n").unwrap();
    std::fs::write(d.join("nan.csv"), "1,2,3\n4,NaN,6\n").unwrap();
    std::fs::write(d.join("text.csv"), "1,2,3\n4,five,6\n").unwrap();
    write_recording(&d.join("rec.mcap"), &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]);
    let cases: [(&str, &str, &str); 11] = [
        ("path = \"missing.csv\"\nradius = 5.0", "part[1].path", "cannot read"),
        ("path = \"empty.csv\"\nradius = 5.0", "part[1].path", "empty"),
        ("path = \"header.csv\"\nradius = 5.0", "part[1].path", "no position"),
        ("path = \"nan.csv\"\nradius = 5.0", "part[1].path", "line 2"),
        ("path = \"text.csv\"\nradius = 5.0", "part[1].path", "`five` is not a number"),
        ("path = \"ok.csv\"\nradius = 0.0", "part[1].radius", "greater than 0"),
        ("path = \"ok.csv\"\nradius = -1.0", "part[1].radius", "greater than 0"),
        ("path = \"ok.csv\"\nradius = 5.0\nscale = 0.0", "part[1].scale", "greater than 0"),
        ("path = \"ok.csv\"\nradius = 5.0\ntopic = \"/a\"", "part[1].topic", ".mcap recordings only"),
        ("path = \"rec.mcap\"\nradius = 5.0\ntopic = \"/nope\"", "part[1].topic", "/stylus/position"),
        ("path = \"rec.mcap\"\nradius = 5.0", "part[1].path", "set `topic`"),
    ];
    for (body, key, words) in cases {
        let (k, message) = invalid(trajectory_spec(d, body));
        assert_eq!(k, key, "{body}: {message}");
        assert!(message.contains(words), "{body}: {message}");
        assert!(message.starts_with("trajectory.toml:"), "located: {message}");
    }
    // a radius is required, `height` does not apply
    let (k, m) = invalid(trajectory_spec(d, "path = \"ok.csv\""));
    assert!(k == "part[1]" && m.contains("needs `radius`"), "{m}");
    let (k, _) = invalid(trajectory_spec(d, "path = \"ok.csv\"\nradius = 5.0\nheight = 3.0"));
    assert_eq!(k, "part[1].height");
    // the CLI reports them with exit code 2
    std::fs::write(d.join("bad.toml"), "[[part]]\nshape = \"trajectory\"\npath = \"nan.csv\"\nradius = 5.0\n[placement]\nposition = [0.0, 80.0, 160.0]\n").unwrap();
    let (code, _, err) = muplace(&["evaluate", &s(&d.join("bad.toml"))]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml:3:8") && err.contains("part[1].path"), "{err}");
}

#[test]
fn several_devices_draw_and_record_every_device_in_its_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (png, mcap) = (dir.path().join("bimanual.png"), dir.path().join("bimanual.mcap"));
    let v = run_ok(&[
        "optimise",
        "examples/shoulder-bimanual.toml",
        "--budget",
        "500",
        "--resolution",
        "4",
        "--json",
        "--png",
        &s(&png),
        "--mcap",
        &s(&mcap),
    ]);
    assert!(v["devices"].as_array().is_some_and(|d| d.len() == 2), "{v}");
    // The figure: both devices' body colours are drawn.
    let image = Image::open(&png);
    assert!(image.width > 0 && image.height > 0 && image.distinct_colors() > 10);
    for colour in &muplace_viz::DEVICE_COLORS[..2] {
        assert!(image.count(*colour) > 100, "device colour {colour:?}: {} px", image.count(*colour));
    }
    // The recording: a frame per device under the simulator, their bodies, links, the table top and the EW.
    let r = read_mcap(&mcap);
    assert_eq!(r.topics.get("/tf"), Some(&schema("foxglove.FrameTransform")));
    for topic in ["/scene/bodies", "/scene/links", "/scene/obstacles"] {
        assert_eq!(r.topics.get(topic), Some(&schema("foxglove.SceneUpdate")), "{topic}");
    }
    assert_eq!(r.topics.get("/ew/points"), Some(&schema("foxglove.PointCloud")));
    let frames: Vec<(String, String)> = r
        .on("/tf")
        .into_iter()
        .map(|(_, d)| FrameTransform::decode(d).unwrap())
        .map(|t| (t.parent_frame_id, t.child_frame_id))
        .collect();
    for (parent, child) in [("world", "simulator"), ("simulator", "device/scope"), ("simulator", "device/instrument")] {
        assert!(frames.contains(&(parent.to_owned(), child.to_owned())), "{child} in {frames:?}");
    }
    assert!(points_of(&r.cloud("/ew/points")) > 100);
    no_temporary_files(dir.path());
}
