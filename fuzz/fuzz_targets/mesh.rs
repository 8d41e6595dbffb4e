//! Fuzz target `mesh`: arbitrary bytes as a mesh file, loaded with `muplace_geometry::load_mesh`, then — when
//! it loads — sampled coarsely as a one-part EW and probed with a few inside tests. Any panic, hang or runaway
//! allocation is a bug; an `Err` is the expected answer to a bad mesh.
//!
//! The bytes are written to a temporary file whose extension is chosen by the first byte: odd → `.stl`, even →
//! `.obj` (`s`olid and binary-STL headers starting with `S` are odd, `v`ertex lines are even).
//!
//! Run it with `bash scripts/fuzz.sh mesh SECONDS` (docs/fuzzing.md).

#![no_main]

use std::path::PathBuf;
use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use muplace_geometry::{EffectiveWorkspace, Mode, Part, Point, SampledWorkspace, Shape, load_mesh};

/// Cells of the coarse sampling grid (about 20 per side).
const CELLS: f64 = 8_000.0;

/// `MUPLACE_FUZZ_DEBUG=1` prints what each input did (for triage: run the binary on a file).
static DEBUG: LazyLock<bool> = LazyLock::new(|| std::env::var_os("MUPLACE_FUZZ_DEBUG").is_some());

static FILES: LazyLock<(PathBuf, PathBuf)> = LazyLock::new(|| {
    let dir = std::env::temp_dir();
    let stem = format!("muplace-fuzz-mesh-{}", std::process::id());
    (dir.join(format!("{stem}.stl")), dir.join(format!("{stem}.obj")))
});

fuzz_target!(|data: &[u8]| {
    let Some(&first) = data.first() else { return };
    let path = if first % 2 == 1 { &FILES.0 } else { &FILES.1 };
    if std::fs::write(path, data).is_err() {
        return;
    }
    let mesh = match load_mesh(path, 1.0) {
        Ok(mesh) => mesh,
        Err(e) => {
            if *DEBUG {
                eprintln!("error: {e}");
            }
            return;
        }
    };
    let (lo, hi) = mesh.bounds();
    assert!(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z, "inverted bounds {lo} {hi}");
    assert!(mesh.volume().is_finite() && mesh.volume() > 0.0, "volume {}", mesh.volume());
    assert!(mesh.triangle_count() >= 4, "a closed mesh has at least 4 triangles, found {}", mesh.triangle_count());
    // Inside tests at the corners, the centre and points along the diagonal.
    let centre = Point::from((lo.coords + hi.coords) / 2.0);
    for t in [-0.1, 0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0, 1.1] {
        let _ = mesh.contains(&Point::from(lo.coords + (hi - lo) * t));
    }
    let _ = mesh.contains(&centre);
    let _ = mesh.contains(&Point::new(f64::NAN, centre.y, centre.z));
    // A coarse sampling of the mesh as an EW (grid of about CELLS cells whatever the size).
    let h = (hi - lo).max() / CELLS.cbrt();
    let part = Part::new("ew", Shape::Mesh(mesh.into()), [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
    let Ok(ew) = EffectiveWorkspace::new(vec![part]) else { return };
    let sampled = SampledWorkspace::new(&ew, h);
    if *DEBUG {
        eprintln!("loaded, sampled at {h} mm: {:?}", sampled.as_ref().map(SampledWorkspace::len));
    }
    if let Ok(sampled) = sampled {
        assert!(!sampled.is_empty());
        assert!(sampled.centroid().coords.iter().all(|c| c.is_finite()), "centroid {}", sampled.centroid());
        let _ = ew.contains(&sampled.centroid());
    }
});
