//! Fuzz target `spec`: arbitrary bytes as a spec file (TOML), then — when it parses — an evaluation at a cheap
//! resolution, and now and then a short optimisation. Any panic, hang or runaway allocation is a bug; an `Err`
//! is the expected answer to a bad spec.
//!
//! Relative mesh and trajectory paths resolve against `tests/bad-specs/` (the seed corpus's own folder), so the
//! catalogue's `meshes/...` files load; `fuzz/seeds/spec/` has seeds that reach the valid meshes and trajectory
//! of `fuzz/seeds/`.
//!
//! Run it with `bash scripts/fuzz.sh spec SECONDS` (docs/fuzzing.md).

#![no_main]

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use muplace_geometry::{MAX_GRID_CELLS, MAX_SAMPLES, Placement};
use muplace_spec::{EvaluateOverrides, EvaluationReport, OptimiseOverrides, Spec, SpecError};

/// Samples an evaluation may take: a few milliseconds per input.
const EVALUATE_SAMPLES: f64 = 20_000.0;
/// Samples of the fine sampling of an optimisation (the refinement and the polish have fixed budgets).
const OPTIMISE_SAMPLES: f64 = 1_000.0;
/// Global-search budget of an optimisation.
const OPTIMISE_BUDGET: u64 = 50;

/// `MUPLACE_FUZZ_DEBUG=1` prints what each input did (for triage: run the binary on a file).
static DEBUG: LazyLock<bool> = LazyLock::new(|| std::env::var_os("MUPLACE_FUZZ_DEBUG").is_some());

/// `MUPLACE_FUZZ_OPTIMISE=1` optimises every input that parses (for triage).
static OPTIMISE: LazyLock<bool> = LazyLock::new(|| std::env::var_os("MUPLACE_FUZZ_OPTIMISE").is_some());

static BASE: LazyLock<PathBuf> = LazyLock::new(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/bad-specs"));

/// The grid cells and expected samples of sampling `spec` at `h`, as `SampledWorkspace::sample` counts them.
fn cost(spec: &Spec, h: f64) -> (f64, f64) {
    let (lo, hi) = spec.workspace.bounds();
    let counts = (hi - lo).map(|e| (e / h).ceil().max(1.0));
    (counts.x * counts.y * counts.z, spec.workspace.added_volume() / (h * h * h))
}

/// The spec's own resolution when it is cheap, else one that keeps the grid near `samples` cells.
fn cheap_resolution(spec: &Spec, samples: f64) -> f64 {
    let own = spec.evaluate.resolution_mm;
    let (cells, expected) = cost(spec, own);
    if cells <= samples && expected <= samples {
        return own;
    }
    let (lo, hi) = spec.workspace.bounds();
    // NaN (a degenerate bounding box) falls back to the spec's own value through the caller's `.max(own)`.
    (hi - lo).max() / samples.cbrt()
}

/// What every report must satisfy, whatever the spec: a unit quaternion, fractions in [0, 1], a finite μ_v
/// (in [0, 1] for the inverse condition) and at least one sample.
fn check(report: &EvaluationReport) {
    let q = report.placement.quaternion_wxyz;
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-9, "the placement's quaternion {q:?} has norm {norm}");
    assert!(report.samples > 0, "a report without samples");
    let fraction = |f: f64| (0.0..=1.0).contains(&f);
    assert!(fraction(report.reachable_fraction), "reachable_fraction {}", report.reachable_fraction);
    assert!(report.mu_v.is_finite() && report.mu_v >= 0.0, "mu_v {}", report.mu_v);
    assert!(report.mu_v_error.is_finite() && report.mu_v_error >= 0.0, "mu_v_error {}", report.mu_v_error);
    if report.index == "inverse-condition" {
        assert!(report.mu_v <= 1.0 + 1e-12, "an inverse condition μ_v of {}", report.mu_v);
    }
    for part in &report.parts {
        assert!(
            fraction(part.reachable_fraction),
            "part {}: reachable_fraction {}",
            part.name,
            part.reachable_fraction
        );
        assert!(part.mu_v.is_finite() && part.mu_v >= 0.0, "part {}: mu_v {}", part.name, part.mu_v);
    }
}

/// Render an error the ways the interfaces do (message, location), which must not panic either.
fn render(e: &SpecError) {
    if *DEBUG {
        eprintln!("error: {e}");
    }
    let _ = e.to_string();
    let _ = e.location();
    let _ = e.is_input_error();
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let spec = match Spec::from_toml(text, "fuzz.toml", &BASE) {
        Ok(spec) => spec,
        Err(e) => return render(&e),
    };
    // A sampling past the caps must be refused before it scans anything (else this input hangs: a finding).
    let own = spec.evaluate.resolution_mm;
    let (cells, expected) = cost(&spec, own);
    if cells > MAX_GRID_CELLS as f64 || expected > MAX_SAMPLES as f64 {
        assert!(spec.sample(own).is_err(), "a sampling past the caps was accepted");
    }
    let placement =
        spec.placement.unwrap_or_else(|| Placement::new([0.0, 100.0, 150.0], nalgebra::UnitQuaternion::identity()));
    let overrides = EvaluateOverrides {
        resolution_mm: Some(cheap_resolution(&spec, EVALUATE_SAMPLES).max(own)),
        placement: spec.placement.is_none().then_some(placement),
        ..EvaluateOverrides::default()
    };
    match spec.evaluate(&overrides) {
        Ok(report) => {
            if *DEBUG {
                eprintln!("evaluated: {} samples at {} mm, mu_v {}", report.samples, report.resolution_mm, report.mu_v);
            }
            check(&report);
            let _ = serde_json::to_string(&report);
            let _ = report.placement.to_toml();
        }
        Err(e) => render(&e),
    }
    // One input in 16 (by length), and those that ask for it, also run a short optimisation.
    if data.len() % 16 == 0 || text.starts_with("# fuzz: optimise") || *OPTIMISE {
        let overrides = OptimiseOverrides {
            evaluate: EvaluateOverrides {
                resolution_mm: Some(cheap_resolution(&spec, OPTIMISE_SAMPLES).max(own)),
                ..EvaluateOverrides::default()
            },
            budget: Some(OPTIMISE_BUDGET),
            ..OptimiseOverrides::default()
        };
        match spec.optimise(&overrides, &mut |_| ControlFlow::Continue(())) {
            Ok(optimised) => {
                if *DEBUG {
                    eprintln!(
                        "optimised: {} evaluations, mu_v {}",
                        optimised.report.optimiser.evaluations, optimised.report.best.mu_v
                    );
                }
                check(&optimised.report.best);
                if let Some(baseline) = &optimised.report.baseline {
                    check(baseline);
                }
                let _ = serde_json::to_string(&optimised.report);
            }
            Err(e) => render(&e),
        }
    }
});
