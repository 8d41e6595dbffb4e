#!/usr/bin/env python3
"""muplace against independent Python baselines, on the same inputs, in one process (issues #7 and #17).

    python3 benches/compare.py --write docs/performance.md      # everything, and regenerate the document
    python3 benches/compare.py --quick                          # a shorter run, printed only

What it measures (ratios are the claims; absolute times depend on the machine and its load):

1. μ + reachability per point on the same 1 000 000 points (the paper's 100 mm cube at 1 mm, placed as case A2):
   a vectorised numpy closed form written here (independent code: docs/model.md's inverse kinematics and limits, the
   singular values from the quadratic they solve), the Python binding (``Device.manipulability``), the Rust
   batch kernel (criterion's ``point_cube_a2`` group, when the benches have run), and the CLI
   (``muplace evaluate --resolution 1``, the whole command: sampling, μ_v, report). The μ_v of every path is
   printed: they must agree. The same for 1 000 000 random points of the device's RW bounding box (about
   half of them reachable): numpy, the binding and the Rust batch kernel (criterion's ``point_rw_box``).
2. The placement search on the cube and on the shoulder, full 6 DoF: scipy's ``differential_evolution`` on the
   same objective as the Rust optimiser (μ_v with unreachable = 0, minus the near-hard penalty
   ``0.05 + 2·(1 − reachable_fraction)`` when the EW is not wholly reachable), over the same six variables (CG
   position in the device's RW bounding box, rotation vector in [−π, π]³) — each DE evaluation calls the
   binding's ``Spec.evaluate`` at the spec's resolution — against ``muplace optimise`` (CLI and binding).
3. Peak memory (each CLI run's own peak RSS, by ``/usr/bin/time``; the in-process steps' peak RSS, reset before
   each step) and the machine's description.
4. The per-stage costs and the scaling tables, from criterion's estimates (``scripts/bench-quick.sh`` runs the
   benches first unless ``--no-criterion``).

Python: the interpreter running this script is used when it has numpy, scipy and muplace; otherwise the script
builds ``.venv-bench`` (numpy, scipy, maturin), builds the wheel from the sources into ``target/bench-wheels``,
installs it and re-runs itself there (``--python PY`` picks another interpreter that has them).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv-bench"
CLI = ROOT / "target" / "release" / "muplace"

# Benchmarks re-run in criterion's normal mode after the quick pass (criterion filters are regular expressions).
FULL_RUNS = [("kernels", "^point_cube_a2/analytic_batch"), ("workspace", "^mu_v/(cube|shoulder)_2mm$")]

CUBE = '[[part]]\nname = "cube"\nshape = "box"\nsize = [100.0, 100.0, 100.0]\n'
# One sample: a 1 mm box at 1 mm, placed in the middle of the workspace (the service's fixed cost per request).
ONE_SAMPLE = ('[evaluate]\nresolution = 1.0\n[[part]]\nname = "grain"\nshape = "box"\nsize = [1.0, 1.0, 1.0]\n'
              '[placement]\nposition = [0.0, 100.0, 150.0]\n')
A2 = (-10.0, 94.0, 151.0)


# ---------------------------------------------------------------------------------------------------------------
# Bootstrap: a Python with numpy, scipy and the muplace wheel built from these sources.


def have_modules() -> bool:
    try:
        import muplace  # noqa: F401
        import numpy  # noqa: F401
        import scipy  # noqa: F401
    except ImportError:
        return False
    return True


def run_quiet(cmd: list[str], **kw) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if done.returncode != 0:
        sys.stderr.write(done.stdout + done.stderr)
        raise SystemExit(f"compare.py: failed: {' '.join(map(str, cmd))}")


def bootstrap(argv: list[str]) -> None:
    """Create .venv-bench with numpy, scipy and the wheel, then re-run this script with its python."""
    py = VENV / "bin" / "python"
    if not py.exists():
        print("compare.py: creating .venv-bench (numpy, scipy, maturin)", file=sys.stderr)
        run_quiet([sys.executable, "-m", "venv", str(VENV)])
        run_quiet([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "maturin>=1.16,<2", "numpy", "scipy"])
    wheels = ROOT / "target" / "bench-wheels"
    print("compare.py: building the wheel (maturin, release) into target/bench-wheels", file=sys.stderr)
    shutil.rmtree(wheels, ignore_errors=True)
    run_quiet([str(VENV / "bin" / "maturin"), "build", "--release", "--locked", "-o", str(wheels), "-i", str(py)], cwd=ROOT)
    wheel = next(wheels.glob("muplace-*.whl"))
    run_quiet([str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps", "--force-reinstall", str(wheel)])
    os.execv(str(py), [str(py), str(Path(__file__).resolve()), *argv, "--no-bootstrap"])


# ---------------------------------------------------------------------------------------------------------------
# Measuring: wall time (best of a few runs) and peak memory.


def reset_peak_rss() -> None:
    """Reset this process's peak RSS (Linux: writing 5 to clear_refs resets VmHWM)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def peak_rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def timed(fn, repeat: int = 3):
    """(result, best seconds, peak RSS MiB of the process during the runs)."""
    reset_peak_rss()
    best, result = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t)
    return result, best, peak_rss_mib()


TIME = Path("/usr/bin/time")


def run_cli(args: list[str], repeat: int = 3):
    """(parsed JSON, best wall seconds, peak RSS MiB) of `muplace ARGS`, each run a child process.

    The peak RSS is the CLI's own: `/usr/bin/time -f %M` starts it from a small process and reports that child's
    high-water mark. (The rusage of a child of this script would not do: Linux carries the high-water mark of
    the process that forked it, this interpreter with its arrays, across the exec.) The wall time is taken
    without the wrapper."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        done = subprocess.run([str(CLI), *args], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=ROOT)
        wall = time.perf_counter() - t
        if done.returncode != 0:
            raise SystemExit(f"compare.py: muplace {' '.join(args)} failed ({done.returncode})")
        best = min(best, wall)
        out = json.loads(done.stdout)
    return out, best, own_peak_mib([str(CLI), *args])


def own_peak_mib(cmd: list[str]) -> float:
    """The peak RSS (MiB) of one run of `cmd`, measured by /usr/bin/time (NaN without it)."""
    if not TIME.exists():
        return float("nan")
    report = ROOT / "target" / "compare-time.txt"
    subprocess.run([str(TIME), "-f", "%M", "-o", str(report), *cmd], stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, cwd=ROOT, check=True)
    return int(report.read_text().split()[-1]) / 1024


def load_test(spec: Path, requests: int) -> dict:
    """scripts/load-test.py against a service it starts: 2 connections, `requests` requests (after a warm-up)."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "load-test.py"), "--spawn", f"{CLI} serve --addr 127.0.0.1:{{port}}",
         "--spec", str(spec), "--concurrency", "2", "--requests", str(requests), "--warmup", "20", "--json"],
        capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout)


def devices_rw() -> dict:
    """The Omni's RW bounding box as `muplace devices --json` reports it."""
    out = subprocess.run([str(CLI), "devices", "--json"], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout)["devices"][0]["rw_bounds_mm"]


# ---------------------------------------------------------------------------------------------------------------
# The independent numpy closed form (docs/model.md), written from the docs, not from the Rust code.

L1, L2 = 129.0, 133.0
THETA1 = (-50.0, 55.0)
T2 = [0, 15, 30, 40, 50, 60, 80, 90, 105]
T3_MIN = [-20, -15, -9, 0, 10, 20, 40, 50, 60]
T3_MAX = [65, 90, 105, 110, 112, 113, 114, 114, 110]


def numpy_mu_reachable(np, p):
    """Inverse condition σmin/σmax and reachability at points p (N, 3), kinematic frame, mm.

    σ of ∂(x,y,z)/∂θ: H, and the two singular values of the planar block, whose squares are the roots of
    s⁴ − (l1² + l2²)s² + (l1·l2·cos(θ2 − θ3))² = 0; cos(θ2 − θ3) follows from L² by the law of cosines.
    """
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    h = np.hypot(x, z)
    l_sq = h * h + y * y
    l = np.sqrt(l_sq)
    with np.errstate(invalid="ignore", divide="ignore"):
        sin_d = (l_sq - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        det = L1 * L2 * np.sqrt(np.clip(1 - sin_d * sin_d, 0, None))
        s = L1 * L1 + L2 * L2
        disc = np.sqrt(np.clip(s * s - 4 * det * det, 0, None))
        big = np.sqrt((s + disc) / 2)
        small = np.sqrt(np.clip((s - disc) / 2, 0, None))
        sv = np.stack([h, big, small])
        mu = sv.min(axis=0) / sv.max(axis=0)
        # Inverse kinematics and the limits (docs/model.md#inverse-kinematics, sign fixed).
        c = (l_sq + L1 * L1 - L2 * L2) / (2 * L1 * l)
        ok = (np.abs(c) <= 1) & (l > 0) & (np.abs(sin_d) <= 1)
        t1 = np.degrees(np.arctan2(x, z))
        t2r = np.arctan2(y, h) + np.arccos(np.clip(c, -1, 1))
        t3r = np.arctan2(h - L1 * np.cos(t2r), L1 * np.sin(t2r) - y)
        t2, t3 = np.degrees(t2r), np.degrees(t3r)
        lo, hi = np.interp(t2, T2, T3_MIN), np.interp(t2, T2, T3_MAX)
        reach = ok & (t1 >= THETA1[0]) & (t1 <= THETA1[1]) & (t2 >= T2[0]) & (t2 <= T2[-1]) & (t3 >= lo) & (t3 <= hi)
    mu = np.where(ok, mu, np.nan)
    return mu, reach


def cube_points(np, spacing: float, centre) -> "np.ndarray":
    """Cell centres of the 100 mm cube at `spacing`, x fastest (the sampler's and the Rust bench's order)."""
    n = round(100.0 / spacing)
    c = (np.arange(n) + 0.5) * spacing - 50.0
    zz, yy, xx = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([xx.ravel() + centre[0], yy.ravel() + centre[1], zz.ravel() + centre[2]], axis=1)


# ---------------------------------------------------------------------------------------------------------------
# Differential evolution on the Rust optimiser's objective.


# The sampling DE scores its candidates on (mm): issue #17 compares against DE on a sampling no finer than 5 mm,
# which gives DE the cheaper objective; its best placement is then scored at the spec's resolution (2 mm).
DE_RESOLUTION_MM = 5.0


def de_search(np, muplace, spec, bounds, maxiter: int, threads: int, seed: int = 0):
    """scipy's differential_evolution on the penalised μ_v; each evaluation is the binding's Spec.evaluate at
    DE_RESOLUTION_MM. Population members are scored on `threads` threads (the binding releases the GIL); the best
    member is evaluated again at the spec's resolution."""
    from scipy.optimize import differential_evolution
    from scipy.spatial.transform import Rotation

    evaluations = 0

    def objective_one(v):
        q = Rotation.from_rotvec(v[3:]).as_quat()  # x, y, z, w
        ev = spec.evaluate(position=[float(v[0]), float(v[1]), float(v[2])], quaternion_wxyz=[q[3], q[0], q[1], q[2]],
                           resolution=DE_RESOLUTION_MM)
        violation = max(0.0, 1.0 - ev.reachable_fraction)
        penalty = 0.05 + 2.0 * violation if violation > 0 else 0.0
        return -(ev.mu_v - penalty)

    pool = ThreadPoolExecutor(threads)

    def objective(population):
        nonlocal evaluations
        members = population.T if population.ndim == 2 else population[None, :]
        evaluations += len(members)
        return np.array(list(pool.map(objective_one, members)))

    full = [tuple(b) for b in bounds] + [(-np.pi, np.pi)] * 3
    result = differential_evolution(
        objective, full, seed=seed, maxiter=maxiter, popsize=15, tol=1e-8, polish=False,
        updating="deferred", vectorized=True,
    )
    pool.shutdown()
    q = Rotation.from_rotvec(result.x[3:]).as_quat()
    best = spec.evaluate(position=list(map(float, result.x[:3])), quaternion_wxyz=[q[3], q[0], q[1], q[2]])
    return best, evaluations, result.nit


# ---------------------------------------------------------------------------------------------------------------
# Criterion's estimates.


def criterion_estimates() -> dict[str, dict]:
    rows = {}
    for est in sorted((ROOT / "target" / "criterion").glob("**/new/estimates.json")):
        bench = json.loads((est.parent / "benchmark.json").read_text())
        median = json.loads(est.read_text())["median"]["point_estimate"]
        elements = (bench.get("throughput") or {}).get("Elements")
        rows[bench["full_id"]] = {"ns": median, "elements": elements, "mtime": est.stat().st_mtime}
    return rows


def fmt_time(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds * 1e9:.3g} ns"


# ---------------------------------------------------------------------------------------------------------------


def machine() -> dict:
    info = {"nproc": os.cpu_count(), "cpu": "?", "memory_gib": float("nan"), "flags": "", "load": os.getloadavg()}
    cpuinfo = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    for line in cpuinfo.splitlines():
        if line.startswith("model name") and info["cpu"] == "?":
            info["cpu"] = line.split(":", 1)[1].strip()
        if line.startswith("flags") and not info["flags"]:
            flags = set(line.split(":", 1)[1].split())
            info["flags"] = " ".join(f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in flags)
        if line.startswith("cpu MHz") and "mhz" not in info:
            info["mhz"] = float(line.split(":", 1)[1])
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            info["memory_gib"] = int(line.split()[1]) / 1024**2
    info["kernel"] = platform.release()
    info["rustc"] = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    info["python"] = platform.python_version()
    return info


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", type=Path, help="write the report (markdown) to this file")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and a short DE run")
    parser.add_argument("--no-criterion", action="store_true", help="do not run scripts/bench-quick.sh first")
    parser.add_argument("--python", help="run with this Python (it must have numpy, scipy and muplace)")
    parser.add_argument("--no-bootstrap", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--de-maxiter", type=int, default=None, help="DE generations (default 60, quick 15)")
    parser.add_argument("--render", type=Path, help="only render a report printed by an earlier run (its JSON)")
    args = parser.parse_args()
    if args.render:
        saved = json.loads(args.render.read_text())
        settings = saved.get("settings", {"quick": False, "de_maxiter": 60, "threads": 2})
        text = render(saved, quick=settings["quick"], de_maxiter=settings["de_maxiter"], threads=settings["threads"])
        if args.write:
            args.write.write_text(text)
        else:
            print(text)
        return
    argv = [a for a in sys.argv[1:] if a != "--no-bootstrap"]
    if args.python and Path(args.python).resolve() != Path(sys.executable).resolve():
        os.execv(args.python, [args.python, str(Path(__file__).resolve()), *[a for a in argv if a != "--python" and a != args.python], "--no-bootstrap"])
    if not have_modules():
        if args.no_bootstrap:
            raise SystemExit("compare.py: this Python lacks numpy, scipy or muplace")
        bootstrap(argv)

    import numpy as np
    import scipy

    import muplace

    started = time.time()
    repeat = 2 if args.quick else 3
    de_maxiter = args.de_maxiter or (15 if args.quick else 60)
    threads = os.cpu_count() or 1
    print("building the CLI (cargo build --release --bin muplace)", file=sys.stderr)
    run_quiet(["cargo", "build", "--release", "--locked", "--bin", "muplace"], cwd=ROOT)
    if not args.no_criterion:
        print("running scripts/bench-quick.sh (criterion, quick mode)", file=sys.stderr)
        run_quiet(["bash", str(ROOT / "scripts" / "bench-quick.sh")], cwd=ROOT)
        # The headline numbers again in criterion's normal mode (many samples: robust to a busy machine).
        for bench, pattern in FULL_RUNS:
            print(f"criterion, normal mode: {bench} {pattern}", file=sys.stderr)
            run_quiet(["cargo", "bench", "--quiet", "--bench", bench, "--", "--noplot", pattern], cwd=ROOT)
    info = machine()
    report: dict = {"machine": info, "numpy": np.__version__, "scipy": scipy.__version__}

    # 1. Per point, the same 1 M points.
    print("per point: 1 000 000 points of the A2 cube at 1 mm", file=sys.stderr)
    points = cube_points(np, 1.0, A2)
    n = len(points)
    (mu_np, reach_np), t_np, mem_np = timed(lambda: numpy_mu_reachable(np, points), repeat)
    dev = muplace.Device("phantom-omni")
    (mu_py, reach_py), t_py, mem_py = timed(lambda: dev.manipulability(points), repeat + 2)
    a2_spec_text = CUBE + "[evaluate]\nresolution = 1.0\n[placement]\nposition = [-10.0, 94.0, 151.0]\n"
    a2_path = ROOT / "target" / "compare-a2-1mm.toml"
    a2_path.write_text(a2_spec_text)
    a2 = muplace.Spec.from_toml(a2_spec_text)
    ev_py, t_ev_py, mem_ev_py = timed(lambda: a2.evaluate(), repeat)
    cli_ev, t_cli_ev, mem_cli_ev = run_cli(["evaluate", str(a2_path), "--json"], repeat)
    agree_reach = float(np.mean(reach_np == reach_py))
    both = reach_np & reach_py
    max_mu_diff = float(np.nanmax(np.abs(mu_np[both] - mu_py[both]))) if both.any() else float("nan")
    # Random points of the RW's bounding box, mixed reachable and not (the criterion bench's point set).
    rw_lo, rw_hi = np.array(devices_rw()["min"]), np.array(devices_rw()["max"])
    box = np.random.default_rng(0).uniform(rw_lo, rw_hi, size=(n, 3))
    (mu_box_np, reach_box_np), t_box_np, _ = timed(lambda: numpy_mu_reachable(np, box), repeat)
    (mu_box_py, reach_box_py), t_box_py, _ = timed(lambda: dev.manipulability(box), repeat + 2)
    box_agree = float(np.mean(reach_box_np == reach_box_py))
    mu_v_np = float(np.where(reach_np, mu_np, 0).sum() / n)
    mu_v_py = float(np.where(reach_py, mu_py, 0).sum() / n)
    crit = criterion_estimates()
    kernel = crit.get("point_cube_a2/analytic_batch_par", {}).get("ns")
    kernel_serial = crit.get("point_cube_a2/analytic_batch", {}).get("ns")
    report["per_point"] = {
        "points": n,
        "numpy_s": t_np, "binding_s": t_py, "binding_evaluate_s": t_ev_py, "cli_evaluate_s": t_cli_ev,
        "kernel_parallel_s": kernel / 1e9 if kernel else None,
        "kernel_serial_s": kernel_serial / 1e9 if kernel_serial else None,
        "mu_v": {"numpy": mu_v_np, "binding": mu_v_py, "binding_evaluate": ev_py.mu_v, "cli": cli_ev["mu_v"]},
        "reachability_agreement": agree_reach, "max_mu_difference": max_mu_diff,
        "peak_mib": {"numpy": mem_np, "binding": mem_py, "binding_evaluate": mem_ev_py, "cli": mem_cli_ev},
        "box": {"numpy_s": t_box_np, "binding_s": t_box_py, "reachable": float(np.mean(reach_box_py)),
                "reachability_agreement": box_agree,
                "kernel_parallel_s": (crit.get("point_rw_box/analytic_batch_par", {}).get("ns") or 0) / 1e9 or None},
    }

    # 2. The placement search.
    devices, _, _ = run_cli(["devices", "--json"], 1)
    rw = devices["devices"][0]["rw_bounds_mm"]
    bounds = list(zip(rw["min"], rw["max"]))
    searches = {}
    for name, text, cli_args in (
        ("cube", CUBE, None),
        ("shoulder", (ROOT / "examples" / "shoulder.toml").read_text(), []),
    ):
        print(f"optimise: {name} (muplace CLI and binding, then scipy DE)", file=sys.stderr)
        spec = muplace.Spec.from_toml(text, base_dir=str(ROOT / "examples"))
        if cli_args is None:
            path = ROOT / "target" / "compare-cube.toml"
            path.write_text(text)
            cli_args = [str(path)]
        cli_opt, t_cli_opt, mem_cli_opt = run_cli(["optimise", *cli_args, "--json"], repeat)
        best_py, t_opt_py, mem_opt_py = timed(lambda: spec.optimise(), 1 if args.quick else 2)
        (de_best, de_evals, de_iters), t_de, mem_de = timed(lambda: de_search(np, muplace, spec, bounds, de_maxiter, threads), 1)
        searches[name] = {
            "cli_s": t_cli_opt, "cli_internal_s": cli_opt["optimiser"]["seconds"], "binding_s": t_opt_py,
            "de_s": t_de, "de_evaluations": de_evals, "de_generations": de_iters,
            "muplace_evaluations": cli_opt["optimiser"]["evaluations"], "converged": cli_opt["optimiser"]["converged"],
            "mu_v": {"muplace": cli_opt["mu_v"], "binding": best_py.mu_v, "de": de_best.mu_v},
            "reachable_fraction": {"muplace": cli_opt["reachable_fraction"], "de": de_best.reachable_fraction},
            "peak_mib": {"cli": mem_cli_opt, "binding": mem_opt_py, "de": mem_de},
        }
    report["optimise"] = searches

    # 3. The service: POST /v1/evaluate on loopback, 2 connections (scripts/load-test.py starts the service).
    report["service"] = {}
    one = ROOT / "target" / "compare-one-sample.toml"
    one.write_text(ONE_SAMPLE)
    for name, spec_path, requests in (("shoulder", ROOT / "examples" / "shoulder.toml", 100 if args.quick else 400),
                                      ("one sample", one, 500 if args.quick else 2000)):
        print(f"service: POST /v1/evaluate, {name}", file=sys.stderr)
        report["service"][name] = load_test(spec_path, requests)
    report["criterion"] = {k: v for k, v in crit.items() if v["mtime"] >= started - 3600 * 24}
    report["seconds"] = time.time() - started
    report["settings"] = {"quick": args.quick, "de_maxiter": de_maxiter, "threads": threads}
    report["full_runs"] = [] if args.no_criterion else FULL_RUNS
    print(json.dumps(report, indent=1, default=str))
    if args.write:
        args.write.write_text(render(report, quick=args.quick, de_maxiter=de_maxiter, threads=threads))
        print(f"wrote {args.write}", file=sys.stderr)


# ---------------------------------------------------------------------------------------------------------------
# The document.


def render(r: dict, quick: bool, de_maxiter: int, threads: int) -> str:
    m, pp, crit = r["machine"], r["per_point"], r["criterion"]
    ns = lambda s: s * 1e9 / pp["points"]  # noqa: E731
    today = datetime.date.today().isoformat()
    out = []
    w = out.append
    w("# Performance\n")
    w(f"Generated by `python3 benches/compare.py --write docs/performance.md` on {today}"
      f"{' (quick mode)' if quick else ''}; the criterion numbers come from `scripts/bench-quick.sh` run by it. "
      "Ratios are the claims: absolute times depend on the machine and on what else runs on it.\n")
    w("## Machine\n")
    w(f"- CPU: {m['cpu']} ({m.get('mhz', 0):.0f} MHz), {m['nproc']} cores; vector extensions present: {m['flags']} "
      "(the build targets baseline x86-64, SSE2, and the batch kernel picks AVX2 or AVX-512 at run time)")
    w(f"- Memory: {m['memory_gib']:.1f} GiB; kernel {m['kernel']}; {m['rustc']}; Python {m['python']}, "
      f"numpy {r['numpy']}, scipy {r['scipy']}")
    loaded = m["load"][0] > 1.5
    w(f"- Load average when the run started: {', '.join(f'{x:.2f}' for x in m['load'])}"
      + (" — **the machine was loaded** (a load average above 1.5 on two cores: other work, or this "
         "script's own builds just before): every time below is "
         "inflated by the load, ratios against the Python baselines (measured under the same load) less so; "
         "expect parallel speed-ups below 2×\n" if loaded else " (a quiet machine)\n"))

    w("## μ + reachability per point: 1 000 000 points\n")
    w("The paper's 100 mm cube at 1 mm placed as case A2, the same points for every path (numpy builds them; the "
      "Rust bench and the CLI's sampler produce the same cell centres).\n")
    w("| path | time | ns/point | numpy ÷ path | μ_v | peak RSS |")
    w("|---|---|---|---|---|---|")
    rows = [("numpy closed form + IK (this script)", pp["numpy_s"], pp["mu_v"]["numpy"], pp["peak_mib"]["numpy"]),
            ("Python binding `Device.manipulability`", pp["binding_s"], pp["mu_v"]["binding"], pp["peak_mib"]["binding"])]
    if pp["kernel_serial_s"]:
        rows.append(("Rust batch kernel, 1 thread (criterion)", pp["kernel_serial_s"], None, None))
    if pp["kernel_parallel_s"]:
        rows.append((f"Rust batch kernel, {threads} threads (criterion)", pp["kernel_parallel_s"], None, None))
    rows.append(("binding `Spec.evaluate` at 1 mm (sampling + μ_v + report)", pp["binding_evaluate_s"], pp["mu_v"]["binding_evaluate"], pp["peak_mib"]["binding_evaluate"]))
    rows.append(("CLI `muplace evaluate` at 1 mm (whole process)", pp["cli_evaluate_s"], pp["mu_v"]["cli"], pp["peak_mib"]["cli"]))
    for name, t, mu_v, mem in rows:
        w(f"| {name} | {fmt_time(t)} | {ns(t):.1f} | {pp['numpy_s'] / t:.1f}× | "
          f"{'' if mu_v is None else f'{mu_v:.10f}'} | {'' if mem is None else f'{mem:.0f} MiB'} |")
    w("")
    w(f"numpy and the binding agree on reachability at {100 * pp['reachability_agreement']:.4f} % of the points and on "
      f"μ to {pp['max_mu_difference']:.1e} where both say reachable. The in-process peak RSS includes the 24 MB "
      "input array and the interpreter; the CLI's is its own process's (`/usr/bin/time`).\n")
    bx = pp["box"]
    w(f"The same on 1 000 000 random points of the RW's bounding box ({100 * bx['reachable']:.0f} % reachable, "
      "mixed reachable and not; numpy and the binding agree on reachability at "
      f"{100 * bx['reachability_agreement']:.4f} %):\n")
    w("| path | time | ns/point | numpy ÷ path |")
    w("|---|---|---|---|")
    box_rows = [("numpy closed form + IK", bx["numpy_s"]), ("Python binding `Device.manipulability`", bx["binding_s"])]
    if bx["kernel_parallel_s"]:
        box_rows.append((f"Rust batch kernel, {threads} threads (criterion `point_rw_box/analytic_batch_par`)",
                         bx["kernel_parallel_s"]))
    for name, t in box_rows:
        w(f"| {name} | {fmt_time(t)} | {ns(t):.1f} | {bx['numpy_s'] / t:.1f}× |")
    w("")

    w("## Placement search: muplace optimise against scipy differential evolution\n")
    w(f"Full 6 DoF, the same objective and bounds; DE (`popsize = 15`, `maxiter = {de_maxiter}`, `polish = False`, "
      f"seed 0) scores each candidate with the binding's `Spec.evaluate` on a {DE_RESOLUTION_MM:g} mm sampling (the goal's "
      f"coarsest allowed) and its best placement again at the spec's resolution (2 mm, the μ_v shown), "
      f"population members on {threads} threads. muplace: default budgets, seed 0.\n")
    w("| case | muplace CLI | binding `Spec.optimise` | scipy DE | DE ÷ CLI | μ_v muplace | μ_v DE | evaluations muplace / DE | peak RSS CLI / DE |")
    w("|---|---|---|---|---|---|---|---|---|")
    for name, s in r["optimise"].items():
        w(f"| {name} | {fmt_time(s['cli_s'])} | {fmt_time(s['binding_s'])} | {fmt_time(s['de_s'])} | "
          f"{s['de_s'] / s['cli_s']:.0f}× | {s['mu_v']['muplace']:.4f} | {s['mu_v']['de']:.4f} | "
          f"{s['muplace_evaluations']} / {s['de_evaluations']} | {s['peak_mib']['cli']:.0f} / {s['peak_mib']['de']:.0f} MiB |")
    w("")
    w("The CLI time is the whole process (parse, sample three resolutions, search, report with baseline and "
      "sensitivity). DE's evaluations are full evaluations on the 5 mm sampling (each through the binding's "
      "sampling cache, so the EW is sampled once per resolution); muplace spends most of its evaluations on a "
      "coarse sampling (about 1 000 samples), refines on a medium one and polishes at the spec's resolution. A DE "
      "run that ends below muplace's μ_v makes its ratio a lower bound.\n")

    def c(name):
        v = crit.get(name)
        return None if v is None else v["ns"]

    def cell(name, per=False):
        v = crit.get(name)
        if v is None:
            return "–"
        text = fmt_time(v["ns"] / 1e9)
        if per and v.get("elements"):
            text += f" ({v['ns'] / v['elements']:.2f} ns/pt)"
        return text

    if r.get("service"):
        w("## The service: `POST /v1/evaluate` on loopback\n")
        w("`scripts/load-test.py --spawn 'target/release/muplace serve --addr 127.0.0.1:{port}' --spec SPEC "
          "--concurrency 2 --requests N --warmup 20`: two keep-alive connections, every answer checked identical to "
          "the first. Each request parses its spec, samples the EW and evaluates it; the device (and its "
          "reachability grid) comes from the process-wide cache after the first request.\n")
        w("| spec | samples | requests | requests/s | p50 | p99 |")
        w("|---|---|---|---|---|---|")
        for name, x in r["service"].items():
            lat = x["latency_ms"]
            w(f"| {name} | {x['samples']} | {x['requests_ok']} | {x['requests_per_s']:.0f} | {lat['p50']:.2f} ms | "
              f"{lat['p99']:.2f} ms |")
        w("")

    w("## Stage costs (criterion)\n")
    if r.get("full_runs"):
        w("Quick mode (`scripts/bench-quick.sh`: two rounds per benchmark), except `point_cube_a2/analytic_batch*`, "
          "`mu_v/cube_2mm` and `mu_v/shoulder_2mm`, which compare.py re-runs in criterion's normal mode (10–100 "
          "samples): under load a quick-mode median can be twice the quiet-machine time.\n")
    else:
        w("Quick mode (`scripts/bench-quick.sh`: two rounds per benchmark): under load a quick-mode median can be "
          "twice the quiet-machine time; `cargo bench --bench NAME` gives the careful numbers.\n")
    w("| stage | benchmark | median |")
    w("|---|---|---|")
    for stage, name, per in [
        ("μ + reach, 1 M points, scalar `Device::manipulability` via `dyn`", "point_cube_a2/analytic_scalar", True),
        ("μ + reach, 1 M points, batch kernel, 1 thread", "point_cube_a2/analytic_batch", True),
        ("μ + reach, 1 M points, batch kernel, rayon", "point_cube_a2/analytic_batch_par", True),
        ("μ (interpolated) + reach, 1 M points, planar map at 1 mm", "point_cube_a2/map_lookup", True),
        ("same, 1 M random points of the RW's bounding box, batch, rayon", "point_rw_box/analytic_batch_par", True),
        ("reachability grid + device (once per process)", "map_build/reach_grid", False),
        ("μ map at 1 mm, planar (H, y)", "map_build/planar_1mm", False),
        ("μ map at 1 mm, volumetric (whole RW box, 28 M nodes)", "map_build/volumetric_1mm", False),
        ("EW sampling, cube at 2 mm", "ew_sampling/cube_2mm", False),
        ("EW sampling, cube at 2 mm with the 4 mm companion", "ew_sampling/cube_2mm_with_coarse", False),
        ("EW sampling, shoulder at 2 mm", "ew_sampling/shoulder_2mm", False),
        ("μ_v (score), cube at 2 mm, 125 000 samples", "mu_v/cube_2mm", True),
        ("μ_v (score), shoulder at 2 mm", "mu_v/shoulder_2mm", True),
        ("μ_v (score), cube at 10 mm (the optimiser's coarse stage)", "mu_v/cube_coarse_10mm", True),
        ("μ_v (score), cube at 4 mm (the medium stage)", "mu_v/cube_medium_4mm", True),
        ("full report (`evaluate`), cube at 2 mm", "mu_v/cube_2mm_evaluate", False),
        ("optimise, cube", "optimise/cube", False),
        ("optimise, shoulder", "optimise/shoulder", False),
        ("serial chain: the Omni-as-URDF voxel map at 2 mm (goal ≤ 2 s)", "serial_map/omni_urdf_2mm", False),
        ("serial chain: the UR5's voxel map at 10 mm, a solid of revolution (goal ≤ 10 s)", "serial_map/ur5_dh_10mm",
         False),
        ("serial chain: voxel lookups, μ_v sum over 1 M cell centres of case A1 (goal ≤ 5 ns/pt)",
         "serial_lookup/omni_urdf_sum_reachable", True),
    ]:
        w(f"| {stage} | `{name}` | {cell(name, per)} |")
    w("")
    w("The serial maps are built once per chain and settings and then read from the map cache; the benchmarks "
      "build them with the cache off, from the spec file, as a user's first evaluation does. Three motors (the "
      "Omni): a quarter of a Halton sample per voxel at the sparsest, Newton's method to each voxel's centre and "
      "neighbour rounds for the voxels no sample fell into. The UR5's first joint turns a full turn and its last "
      "one moves nothing, so its four middle joints are sampled into an (r, z) table swept about the base axis "
      "(docs/devices.md#the-serial-family). The field's reachability tools (Reuleaux, capability maps) report "
      "minutes to hours per map.\n")
    w("## Scaling of μ_v with EW volume and resolution\n")
    w("| EW | samples | μ_v time | ns/sample |")
    w("|---|---|---|---|")
    for key in sorted((k for k in crit if k.startswith("mu_v_scaling/")), key=lambda k: (k.split("/")[1], float(k.split("/")[2]))):
        v = crit[key]
        _, kind, value = key.split("/")
        label = f"cube {value} mm at 2 mm" if kind.startswith("side") else f"100 mm cube at {value} mm"
        w(f"| {label} | {v['elements']} | {fmt_time(v['ns'] / 1e9)} | {v['ns'] / v['elements']:.2f} |")
    w("")
    w("The cost is linear in the number of samples, V / h³: doubling the cube's side or halving the cell size "
      "costs 8×; below a few thousand samples the fixed cost of a call (the rayon split, one dyn call per "
      "4 096-sample chunk) shows.\n")

    goal = lambda ok: "met" if ok else "not met"  # noqa: E731
    by = lambda measured, target: f"{measured / target:.2f}× the goal"  # noqa: E731
    cube_s, shoulder_s = r["optimise"]["cube"], r["optimise"]["shoulder"]
    mu_v_cube = c("mu_v/cube_2mm")
    par = pp["kernel_parallel_s"]
    w("## Goals of issue #17\n")
    w("| goal | measured | |")
    w("|---|---|---|")
    kernel_ratios = [(label, set_["binding_s"] / k) for label, set_, k in (
        ("A2 cube", {"binding_s": pp["binding_s"]}, par), ("RW box", bx, bx["kernel_parallel_s"])) if k]
    if kernel_ratios:
        worst = max(v for _, v in kernel_ratios)
        text = ", ".join(f"{label} {v:.2f}×" for label, v in kernel_ratios)
        numpy_ratio = min(pp["numpy_s"] / pp["binding_s"], bx["numpy_s"] / bx["binding_s"])
        w(f"| `Device.manipulability`, 1 M points, within 1.3× of the Rust batch kernel per point, ≥ 50× numpy | "
          f"binding ÷ kernel: {text}; numpy ÷ binding ≥ {numpy_ratio:.0f}× | "
          f"{goal(worst <= 1.3 and numpy_ratio >= 50)} |")
    if par:
        w(f"| batch kernel, 1 M points, 2 threads ≤ 1.5 ns/pt (≥ 100× numpy) | {ns(par):.2f} ns/pt "
          f"({by(ns(par), 1.5)}), {pp['numpy_s'] / par:.0f}× numpy | {goal(ns(par) <= 1.5)} |")
    if mu_v_cube:
        w(f"| μ_v of the cube at 2 mm ≤ 0.2 ms | {mu_v_cube / 1e6:.3f} ms ({by(mu_v_cube / 1e6, 0.2)}) | "
          f"{goal(mu_v_cube <= 0.2e6)} |")
    for name, s_, limit, best in (("shoulder", shoulder_s, 0.10, 0.8376), ("cube", cube_s, 0.15, 0.7081)):
        ok_mu = s_["mu_v"]["muplace"] >= best - 0.001
        w(f"| `muplace optimise` {name}, whole process ≤ {limit:.2f} s, μ_v within 0.001 of {best}, converged | "
          f"{s_['cli_s']:.3f} s ({by(s_['cli_s'], limit)}), μ_v {s_['mu_v']['muplace']:.4f}, "
          f"converged: {str(s_['converged']).lower()} | "
          f"{goal(s_['cli_s'] <= limit and ok_mu and s_['converged'])} |")
    for name, s_ in (("shoulder", shoulder_s), ("cube", cube_s)):
        ratio = s_["de_s"] / s_["cli_s"]
        w(f"| optimise {name} ≥ 100× scipy DE at equal μ_v | {ratio:.0f}×, μ_v {s_['mu_v']['muplace']:.4f} vs DE "
          f"{s_['mu_v']['de']:.4f} | {goal(ratio >= 100 and s_['mu_v']['muplace'] >= s_['mu_v']['de'])} |")
    sv = r.get("service", {})
    if sv:
        sh, one = sv["shoulder"], sv["one sample"]
        w(f"| `POST /v1/evaluate`, shoulder, 2 connections ≥ 120 requests/s; one-sample spec ≥ 1 000 requests/s | "
          f"shoulder {sh['requests_per_s']:.0f} requests/s ({sh['requests_per_s'] / 120:.2f}× the goal), one sample "
          f"{one['requests_per_s']:.0f} requests/s ({one['requests_per_s'] / 1000:.2f}× the goal) | "
          f"{goal(sh['requests_per_s'] >= 120 and one['requests_per_s'] >= 1000)} |")
    w(f"| peak RSS measured per process | CLI `evaluate` at 1 mm: {pp['peak_mib']['cli']:.0f} MiB, its own process "
      "(`/usr/bin/time`) | met |")
    w("")
    w(PROFILE_NOTES)
    return "\n".join(out) + "\n"


PROFILE_NOTES = """## Issue #17: where the optimiser and the service stand

Measured on 2026-12-15 while other engineers built on the same two cores (this run's own load is under Machine):
wall times of a whole process were up to several times its CPU time, so the CPU time (`/usr/bin/time -v`, user +
sys) is the figure to compare with the goals; every ratio against scipy's DE was measured under the same load.

- **`muplace optimise`, whole process, converging stages** (`/usr/bin/time -v target/release/muplace optimise
  examples/shoulder.toml --json --seed S`, and the 100 mm cube, seeds 0–4, one run each, on a machine shared with
  other builds): every stage now ends on its own rule in cells of its sampling (docs/optimiser.md#method): the
  global runs on their spread (`TolX`, a third of a coarse cell) and the restarts once two large-population
  restarts in a row gain less than 1e-3; the medium refinement (two candidates, 8 000 samples) and the polish
  (half-cell steps) on their spread, a fifth of a coarse cell and a quarter of a fine one. Two changes made these
  rules fire at all: the PHANToM family's yaw symmetry (turning a placement about the device's Y axis changes
  nothing, so the objective was flat along that turn and no spread could shrink: the one-device search now fixes
  the CG in the plane in front of the axis and searches five coordinates), and coarse and medium samplings
  stretched to the fine EW's span, so that a coarse candidate that reaches its samples also reaches the fine
  EW's outermost ones (their cell centres lie half a coarse cell inside the boundary); the polish's penalty at the
  spec's resolution is 1 000 × the violation on top of the near-hard one, so it walks back to feasibility first.
  Result: `converged: true` on all ten default runs (main: false on all); CPU time (user + sys, two rounds at load
  averages 2–7) 0.19–0.31 s on the shoulder (main 0.36–0.44 s) and 0.27–0.62 s on the cube (main 0.60–0.78 s),
  about 0.6× main's in the same round; μ_v 0.8374–0.8375 on the shoulder and 0.7074–0.7076 on the cube (main
  0.8373–0.8375 and 0.7072–0.7076), within 0.001 of the best known 0.8376 and 0.7081 on every seed; 11 827–12 967
  and 7 315–13 355 evaluations (main 13 460–13 487). The goals of 0.10 s and 0.15 s were then **not met**: about
  2–3× and 2–4× away in CPU time (where they stand now: the goal table, and the μ_v bullet below).
- **Where the time goes**: a profile of the cube's default run (`perf record -F 2000 -g target/release/muplace
  optimise cube.toml --json`, cpu-clock sampling, 684 samples, 2026-12-15) puts 79 % of the process in the μ_v
  kernel's AVX2 loop (`pulp::x86::v3::V3::vectorize`, the runtime-dispatched batch kernel summing μ over the
  placed samples), 3 % in the reachability grid's build and flood fill, 2 % in `planar_reachable` and 1.5 % in
  libm's `sincos` (samples near the reach boundary), under 1 % in CMA-ES's sampling and under 1 % in the EW's
  sampling; so the time is the number of samples scored, at about 9–12 ns per sample. The global search still makes 6 000–12 000 coarse evaluations (about 1 000 samples each,
  0.05–0.11 s), because stopping its restarts earlier (after one stale restart, or counting BIPOP's small runs)
  left seed 2 of the cube in a lower basin (μ_v 0.694–0.701) and seed 0 of the shoulder at 0.824; the medium
  stage makes 400–1 100 evaluations of ~8 000 samples (0.04–0.1 s); the polish 100–450 of 125 000 samples on the
  cube (0.12–0.5 s: the cube's cost) and of 29 310 on the shoulder; the process's fixed part (device, samplings,
  report, sensitivity) about 0.03 s on the shoulder and 0.05 s on the cube. A polish of 50 evaluations on the cube
  would need the medium optimum to be feasible and converged at the fine resolution already; a faster μ_v
  kernel (the cube at 2 mm in 0.2 ms, the goal above) would bring the cube near the goal at the same
  evaluations.
- **μ_v's sum kept in a register (2026-12-24)**: a profile of `mu_v/cube_2mm` (`perf record` on the criterion
  binary, `perf annotate` of the kernel) put 38 % of the kernel's samples on one scalar store: the in-order sum
  lived in the sink behind a pointer, so every point's addition waited for the previous one's store and reload.
  The kernel now hands the sink a block of 256 points at once (μ and reachability), and the sum runs over the block
  in locals: the same additions in the same order, so the same bits (every pinned μ_v test passes unchanged). On
  the idle machine (full criterion runs, medians): `mu_v/cube_2mm` 570 → 433 µs, `mu_v/shoulder_2mm` 161 → 118
  µs, the medium stage's `mu_v/cube_medium_4mm` 110 → 61 µs, the coarse stage's 8.6 → 5.9 µs; the store kernel
  (`point_cube_a2/analytic_batch*`) is unchanged. A profile of the cube's default `muplace optimise` afterwards
  (`perf record -F 5000 -g`, 2 400 samples) puts 71 % of the process in the kernel (79 % before), now spent in its
  square roots and divisions, and about 10 % in the scheduler (rayon's idle workers yielding on two cores). Two
  runs of this script on the idle machine the same day, just before and just after the change: `muplace
  optimise`, whole process (wall), 161 → 121 ms on the shoulder and 193 → 144 ms on the cube, the same μ_v and
  evaluations (the same bits); the cube's 0.15 s goal was met by the second run, the shoulder's 0.10 s not.
- **What stands in the way of the goals this run does not meet** (the goal table above says by how much):
  - *The batch kernel at 1.5 ns/pt and μ_v of the cube at 0.2 ms*: the kernel runs the AVX2 (or AVX-512) loop
    chosen at run time, and its cost is the divide/square-root unit (4 square roots and 2 divisions per point,
    exact and in a fixed order so that every dispatch level gives the same bits; see point 5 below). On 1 M points
    read from memory the VM's bandwidth (about 7–10 GB/s for both cores, 33 bytes per point in and out) is a
    floor of roughly 3.3–4.7 ns/pt by itself, above the 1.5 ns/pt goal; μ_v reads its samples from cache and
    would need about 1.6 ns per sample on two cores, which only a cheaper closed form (2 square roots and 1
    division, tried on branch `kernel`; it changes the last bits of every μ_v the committed tables pin) and
    wider vectors could reach.
  - *The binding within 1.3× of the two-thread kernel*: the binding's extra instructions are the C-order rows'
    copy into columns (about 7 % over the kernel, callgrind above); in wall time it also writes fresh numpy
    output arrays every call (9 MB of new pages, touched for the first time) and reads the 24 MB input in row
    order, while criterion's kernel writes into buffers it reuses; these memory costs were not profiled further.
    ≥ 50× numpy needs the kernel goal first (the binding cannot be faster than the kernel it calls).
  - *`muplace optimise` at 0.10 s / 0.15 s (whichever the table shows not met) and ≥ 100× DE*: the profiles above (71–79 % in the μ_v kernel) make the
    process's time the number of samples scored. DE on the 5 mm sampling scores about 1 900 samples per
    candidate on the shoulder and 8 000 on the cube (the binding's sampling cache samples the EW once, so each
    candidate costs only its μ_v sum), so 100× that DE run asks for the whole muplace process in a few tens of
    milliseconds: the same barrier as the 0.10 s goal, fewer coarse evaluations (which cost quality on two
    seeds, see above) or a faster kernel.
- **The several-device search** (`examples/shoulder-bimanual.toml`, seeds 0–2): `converged: true` (main:
  false), combined μ_v 0.6957 / 0.6991 / 0.6956 (main 0.6944 / 0.6881 / 0.6952), about 0.85–0.98 s of CPU
  (main 0.85–0.99 s). A device's own yaw is flat there too (μ does not change, only its body moves), so the
  objective loses 1e-9 × the squared yaw at which each PHANToM-family device sees its parts' centroid, a
  tie-break that lets the local stages' spread shrink; its restarts spend the whole global budget (24 000
  evaluations), because stopping them early lost up to 0.03 of μ_v on this many-basined problem; the samplings are
  not stretched there (it lost 0.003 on the pipe-sector part, whose inner wall a stretch about the centroid moves
  the wrong way).
- **Earlier attempt** (branch `optim`, not merged): stopping each stage on its gain over a window of generations
  (`NoImprovement`) lost up to 0.003 of μ_v on the cube, whose optimum lies on the edge of the reachability
  constraint where each generation gains far less than the sampling error while the gains add up.
- **The service**: custom devices are now built once per distinct parameter set in a process-wide cache of 32
  devices (`crates/muplace-spec/src/device_cache.rs`), shared by every path that parses a spec (service requests
  and jobs, sweeps, Python). `scripts/load-test.py --spawn "target/release/muplace serve --addr 127.0.0.1:{port}"
  --spec SPEC --concurrency 2`: a one-sample spec with a custom PHANToM device went from 13.5 to 5 059
  requests/s; with a catalogue device (built once per process already before this change) 2 900–5 200
  requests/s. The sampled EW is kept too, in a process-wide sampling cache keyed by the parts, the resolution,
  the companion and the caps (`crates/muplace-spec/src/sample_cache.rs`: at most 16 samplings and 2 M samples;
  parts read from files are sampled every time), so a request for the shoulder no longer samples its 29 310
  samples and their companion: measured idle on 2026-12-15 with `--concurrency 2`, the shoulder 572 requests/s
  (p50 3.4 ms; goal ≥ 120, met) and a one-sample spec 3 604 requests/s (goal ≥ 1 000, met); the service table
  above is this run's.
- **The binding, `Device.manipulability`** (`crates/muplace-py/src/arrays.rs`): the rows are read from the numpy
  buffer in blocks of 4 096, never copied whole (Fortran order in place; C order, numpy's default and this script's
  points, copied block by block into three column buffers that each worker thread keeps, one exact-size pass per
  column; any other strides through ndarray's strided views), and each block goes through the device's batch
  kernel (`ManipulabilityField::at_batch`) on rayon's threads with the GIL released, into preallocated μ and
  reachability arrays; results are bit for bit the point-by-point ones. `ik`, `fk`, `jacobian` and
  `within_limits` take the same blocks, threads and preallocated outputs, with the device called per row inside
  a block (the device layer has no batched inverse or forward kinematics). Instructions per call on the 1 M A2
  points with one thread (`valgrind --tool=callgrind`, a run with two calls minus a run with one): C order 96–101 M
  before the per-column copy, 73 M after; Fortran order, i.e. the kernel on the buffer as it is plus the output
  arrays, 68 M: the C-order copy adds about 7 % to the kernel's work; a strided view (`points[::2]` of a larger
  array) costs 121 M. CPU time per call under load 5–7 (user + sys, best of 15): C order 10.6 ms and Fortran order
  8.9 ms against 8.4 ms for criterion's `point_cube_a2/analytic_batch` (one thread) at the same time, 1.26× and
  1.06×; the RW box 13.4 ms against 11.6 ms, 1.15×. The wall-time ratio to the two-thread kernel in the goals
  table is this run's.

## What the profiles showed, and what was done

Profiles with `perf record` (cpu-clock sampling: the VM exposes no hardware counters) of `muplace optimise` on the
cube and of the benches; `perf annotate` for the hot loops, LLVM's vectoriser remarks
(`-Cllvm-args=-pass-remarks-missed=loop-vectorize`) for why a loop stayed scalar.

1. **Before**: 72 % of `optimise` in `PhantomDevice::manipulability` (scalar, one dyn call and one `Option` per
   point), 12 % in `planar_reachable`, 2–3 % in libm's `atan2`/`sincos`/`acos` (points in boundary cells of the
   reachability grid taking the exact inverse kinematics). About 15 ns per point.
2. **Batch kernel** (`crates/muplace-core/src/phantom.rs`): `ManipulabilityField::at_batch`, `sum_reachable` and
   `sum_reachable_moved` (default methods; `DirectField`s of the PHANToM family, plain or in an `Arc`, dispatch
   to the kernel), and `PhantomDevice::manipulability_batch` / `par_manipulability_batch`. Points go through in
   blocks of 256 in structure-of-arrays form: pass 0 applies the placement and the user frame, pass 1 is
   straight-line arithmetic the compiler vectorises (closed form, yaw-sector cross products, grid index), pass
   2 reads the classified grid (a gather) and adds μ in point order. Bit for bit the point-by-point results
   (unit tests compare every bit on random, integer, signed-zero and non-finite points, and μ_v against the old
   loop; `muplace optimise` and `evaluate` print the same digits).
3. **Vectorisation traps** found with the remarks: LLVM's cost model for baseline x86-64 prices a `divpd`
   like two `divsd`, so it refuses a loop where a division or square root is computed *under a condition*
   (`if valid { min / max } else { NaN }`); computing everything and selecting after vectorises (8 → 6 ns/pt).
   `f64::floor` is a libm call without SSE4.1 and there is no vector float-to-integer conversion in SSE2: the
   grid index is computed in floats with the 1.5·2⁵² rounding trick, clamped onto a border of outside cells.
4. **Reachability without trigonometry**: the (H, y) grid's boundary cells (0.5 mm) got 8 × 8 sub-cells, so only
   points within about 0.1 mm of the region's boundary run the exact inverse kinematics (libm time in
   `optimise` from ~20 % of the kernel's to under 1 %); the grid is classified by flood fill (one exact test per
   connected set instead of one per cell), which cut the per-process build from ~40 ms to ~14 ms.
5. **Where the time goes now**: the divide/square-root unit. Exactness fixes the operations: 4 square roots and 2
   divisions per point, ≈ 4.5 ns/pt on one core at the measured `sqrtpd`/`divpd` throughput of this CPU (0.84
   and 0.56 ns per lane); the kernel runs at ≈ 6.8–7.2 ns/pt/core in cache, μ_v at ≈ 8.7 ns/pt/core (the
   placement and the in-order sum on top), best of many runs. Built with `-C target-cpu=native` (AVX-512 here;
   not done: the binaries and the wheel must run on any x86-64, and the flag belongs in a `.cargo/config.toml`
   the project does not have) the same kernel runs at ≈ 5.5 ns/pt: wider vectors halve the work besides the
   divider. A 1 M-point batch from memory is also bounded by this VM's memory bandwidth (≈ 7–10 GB/s for both
   cores together, 33 bytes per point in and out), which is why two threads gain less on 1 M points than on
   cached blocks.
6. **Best-of-many timings** taken while developing (minimum over 30–400 runs of the same call, which filters out
   the other builds on the machine; not regenerated by this script): batch kernel on cached 64 K-point blocks
   6.8–7.2 ns/pt on 1 thread, 3.4–3.6 ns/pt on 2; μ_v of the cube at 2 mm 1.09 ms on 1 thread, 0.58 ms on 2
   (goal 0.4 ms: not met; it would need ≈ 6.4 ns/pt per core, below what four exact square roots, two exact
   divisions, the placement and the in-order sum cost on SSE2); `muplace optimise` (whole search and report,
   library call) 0.45–0.52 s for the cube and 0.30–0.39 s for the shoulder at load 4, 0.70 s and 0.42 s of CPU
   time; before this work 1.66 s and 0.95 s of CPU time (best of 3 runs of the old binary, same load).
7. **Unchanged on purpose**: every result is bit-identical to the point-by-point code, so no reassociation of the
   in-order sums, no reciprocal instead of a division, no `f32`; the optimiser's own costs (CMA-ES, sampling,
   reports) are a few per cent of `optimise`.
"""


if __name__ == "__main__":
    main()
