"""muplace.Spec.optimise: progress, errors in the callback, the GIL, Ctrl-C, and equality with the CLI."""

from __future__ import annotations

import _thread
import threading
import time

import pytest

import muplace
from conftest import EXAMPLES, run_cli

A2 = EXAMPLES / "A2.toml"


@pytest.fixture(scope="module")
def a2() -> muplace.Spec:
    return muplace.Spec.from_file(A2)


def test_optimise_equals_cli_json(a2: muplace.Spec) -> None:
    want = run_cli("optimise", str(A2), "--seed", "1", "--budget", "300", "--resolution", "5")
    best = a2.optimise(seed=1, budget=300, resolution=5.0)
    got = best.to_dict()
    # Everything but the wall-clock time is identical, to the last digit.
    assert isinstance(got["optimiser"].pop("seconds"), float)
    want["optimiser"].pop("seconds")
    assert got == want
    assert best.optimiser.seconds > 0
    assert (best.mu_v, best.reachable_fraction, best.feasible) == (want["mu_v"], want["reachable_fraction"], want["feasible"])
    assert best.placement.to_dict() == want["placement"]
    assert best.optimiser.evaluations == want["optimiser"]["evaluations"]
    assert best.optimiser.seed == 1 and best.optimiser.method == want["optimiser"]["method"]
    assert [s.to_dict() for s in best.sensitivity] == want["sensitivity"]
    # The baseline is the evaluation of the spec's own placement.
    assert best.baseline is not None
    assert best.baseline.to_dict() == want["baseline"] == a2.evaluate(resolution=5.0).to_dict()
    assert best.mu_v >= best.baseline.mu_v
    assert isinstance(best, muplace.Evaluation)
    # The sample arrays are those of the best placement.
    assert best.sample_points.shape == (best.samples, 3)
    assert repr(best).startswith("Optimisation(mu_v=")


def test_no_placement_means_no_baseline() -> None:
    spec = muplace.Spec.from_file(EXAMPLES / "C.toml")
    best = spec.optimise(budget=200, resolution=5.0)
    assert best.baseline is None and best.to_dict()["baseline"] is None
    assert 0 < best.mu_v <= 1


def test_progress_is_called_with_increasing_evaluations(a2: muplace.Spec) -> None:
    calls: list[tuple[int, float]] = []
    start = time.perf_counter()
    best = a2.optimise(seed=2, progress=lambda n, mu_v: calls.append((n, mu_v)))
    elapsed = time.perf_counter() - start
    # After the first generation, at most one call per 50 ms.
    assert 2 <= len(calls) <= 2 + elapsed / 0.05
    evaluations = [n for n, _ in calls]
    assert all(isinstance(n, int) for n in evaluations) and all(isinstance(m, float) for _, m in calls)
    assert evaluations == sorted(evaluations) and evaluations[-1] > evaluations[0]
    assert evaluations[-1] <= best.optimiser.evaluations
    assert all(0 < m <= 1 for _, m in calls)


class Stop(Exception):
    pass


def test_raising_callback_stops_the_search_and_propagates(a2: muplace.Spec) -> None:
    calls = []

    def progress(n: int, mu_v: float) -> None:
        calls.append(n)
        if len(calls) == 3:
            raise Stop(f"stopped at {n}")

    start = time.perf_counter()
    with pytest.raises(Stop, match="stopped at"):
        a2.optimise(seed=0, progress=progress)
    assert len(calls) == 3  # not called again after it raised
    assert time.perf_counter() - start < 5


def test_progress_must_be_callable(a2: muplace.Spec) -> None:
    with pytest.raises(TypeError, match="callable"):
        a2.optimise(progress=3)  # type: ignore[arg-type]


@pytest.mark.parametrize("budget", [0, 10**9])
def test_bad_budget(a2: muplace.Spec, budget: int) -> None:
    with pytest.raises(ValueError, match="budget"):
        a2.optimise(budget=budget)


def test_gil_is_released_while_optimising(a2: muplace.Spec) -> None:
    start = time.perf_counter()
    a2.optimise(seed=0, budget=3000, resolution=4.0)
    alone = time.perf_counter() - start
    counter = [0]
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            counter[0] += 1

    thread = threading.Thread(target=count, daemon=True)
    thread.start()
    try:
        time.sleep(0.2)
        before = counter[0]
        rate = before / 0.2  # increments per second with the main thread asleep
        start = time.perf_counter()
        a2.optimise(seed=0, budget=3000, resolution=4.0, progress=lambda n, mu_v: None)
        elapsed = time.perf_counter() - start
        during = counter[0] - before
    finally:
        stop.set()
        thread.join()
    assert elapsed > 0.2, "optimise too quick to tell"
    # Holding the GIL, optimise would let the counter run only around its few Python calls.
    assert during > 0.05 * rate * elapsed, (during, rate, elapsed)
    # And the busy thread does not stall the search: it re-attaches rarely (the cores are shared, though).
    assert elapsed < 4 * alone + 1.0, (elapsed, alone)


def test_gil_is_released_while_evaluating(a2: muplace.Spec) -> None:
    counter = [0]
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            counter[0] += 1

    thread = threading.Thread(target=count, daemon=True)
    thread.start()
    try:
        time.sleep(0.1)
        before = counter[0]
        start = time.perf_counter()
        for _ in range(3):
            a2.evaluate(resolution=1.0)
        elapsed = time.perf_counter() - start
        during = counter[0] - before
    finally:
        stop.set()
        thread.join()
    assert elapsed > 0.1
    assert during > 1000, (during, elapsed)


def test_ctrl_c_interrupts_optimise(a2: muplace.Spec) -> None:
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            a2.optimise(seed=0, budget=200_000)
            time.sleep(5)  # pragma: no cover - only reached if the interrupt was lost
    finally:
        timer.cancel()
    assert time.perf_counter() - start < 5
