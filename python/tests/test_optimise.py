"""muplace.Spec.optimise: progress, errors in the callback, the GIL, Ctrl-C, and equality with the CLI.

No test here measures time: the concurrent ones are handshakes between threads, with the interpreter's forced
thread switches pushed out of reach (`no_forced_switches`), so that another Python thread runs only where a thread
blocks or muplace releases the GIL.
"""

from __future__ import annotations

import _thread
import sys
import threading
from collections.abc import Iterator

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
    best = a2.optimise(seed=2, progress=lambda n, mu_v: calls.append((n, mu_v)))
    assert len(calls) >= 2
    evaluations = [n for n, _ in calls]
    assert all(isinstance(n, int) for n in evaluations) and all(isinstance(m, float) for _, m in calls)
    # One call per generation at most: the counts strictly increase.
    assert all(a < b for a, b in zip(evaluations, evaluations[1:])), evaluations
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

    with pytest.raises(Stop, match="stopped at"):
        a2.optimise(seed=0, progress=progress)
    assert len(calls) == 3  # not called again after it raised


def test_progress_must_be_callable(a2: muplace.Spec) -> None:
    with pytest.raises(TypeError, match="callable"):
        a2.optimise(progress=3)  # type: ignore[arg-type]


@pytest.mark.parametrize("budget", [0, 20_000_000, 10**9])
def test_bad_budget(a2: muplace.Spec, budget: int) -> None:
    # The CLI's `--budget`, the spec key and the query parameter refuse the same values in the same words.
    with pytest.raises(ValueError, match=r"`budget` must be a number of evaluations in \[1, 10000000\]"):
        a2.optimise(budget=budget)
    with pytest.raises(ValueError, match="`budget`"):
        muplace.compare(a2, devices=["phantom-omni"], budget=budget)


@pytest.mark.parametrize("resolution", [0.0, -1.0, float("nan")])
def test_bad_resolution(a2: muplace.Spec, resolution: float) -> None:
    for call in (lambda: a2.evaluate(resolution=resolution), lambda: a2.samples(resolution=resolution)):
        with pytest.raises(ValueError, match="`resolution` must be a finite number of mm greater than 0"):
            call()


def test_policy_and_index_names_are_the_specs(a2: muplace.Spec) -> None:
    with pytest.raises(ValueError, match="expected one of: zero, exclude"):
        a2.evaluate(unreachable="ignore")
    with pytest.raises(ValueError, match="expected one of: inverse-condition, yoshikawa, min-singular-value"):
        a2.evaluate(index="speed")


@pytest.fixture
def no_forced_switches() -> Iterator[None]:
    """No forced thread switch for the test's duration: a thread then holds the GIL until it blocks or releases it."""
    old = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


def test_gil_is_released_while_optimising(a2: muplace.Spec, no_forced_switches: None) -> None:
    # The first progress call wakes another thread; it can only run once this thread lets go of the GIL, which,
    # without forced switches, happens only if the search releases it between progress calls. A later progress
    # call sees that it ran and stops the search: had the search held the GIL, it would run to its end instead.
    go = threading.Event()
    calls: list[int] = []
    seen: list[int] = []

    def other() -> None:
        go.wait()
        seen.append(len(calls))

    thread = threading.Thread(target=other, daemon=True)
    thread.start()

    def progress(n: int, mu_v: float) -> None:
        calls.append(n)
        go.set()
        if seen:
            raise Stop(f"the other thread ran after progress call {seen[0]}")

    # Progress is reported about every 50 ms: at 1 mm the search makes about 17 calls in a second, so the other
    # thread has many chances to run between two of them (at 4 mm the search ends after 2 calls).
    try:
        with pytest.raises(Stop, match="the other thread ran"):
            a2.optimise(seed=0, budget=20_000, resolution=1.0, progress=progress)
    finally:
        go.set()
        thread.join()
    assert seen[0] >= 1 and len(calls) > seen[0]


def test_gil_is_released_while_evaluating(a2: muplace.Spec, no_forced_switches: None) -> None:
    # The other thread is woken before the first evaluation and waits for the GIL, which this thread gives up
    # only inside an evaluation (or when it blocks in join, after the loop: too late).
    go = threading.Event()
    done = [0]
    seen: list[int] = []

    def other() -> None:
        go.wait()
        seen.append(done[0])

    thread = threading.Thread(target=other, daemon=True)
    thread.start()
    go.set()
    for _ in range(20):
        a2.evaluate(resolution=2.0)
        done[0] += 1
        if seen:
            break
    thread.join()
    assert seen and seen[0] < 20, f"the other thread ran only after {seen} evaluations"


def test_ctrl_c_interrupts_optimise(a2: muplace.Spec, no_forced_switches: None) -> None:
    # Another thread sends the interrupt once the search runs (after its first progress call); the search stops at
    # its next check, before any further progress call.
    started = threading.Event()
    calls: list[int] = []
    sent: list[int] = []

    def interrupt() -> None:
        started.wait()
        _thread.interrupt_main()
        sent.append(len(calls))

    thread = threading.Thread(target=interrupt, daemon=True)
    thread.start()

    def progress(n: int, mu_v: float) -> None:
        calls.append(n)
        started.set()

    # At 1 mm the search runs for about a second (progress about every 50 ms): it cannot end before the interrupt
    # arrives, which a budget alone no longer ensures (the default search converges in a fraction of a second).
    try:
        with pytest.raises(KeyboardInterrupt):
            a2.optimise(seed=0, budget=200_000, resolution=1.0, progress=progress)
    finally:
        started.set()
        thread.join()
    assert sent and len(calls) == sent[0], (sent, len(calls))
