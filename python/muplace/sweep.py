"""Sweeps (docs/sweeps.md): run every case of a sweep file, here or on any ``concurrent.futures``-style executor.

A sweep file is a base spec plus the keys to vary; ``muplace sweep FILE --out table.parquet`` runs it from the
command line. In Python the same cases come out of the same Rust code, so each row equals the CLI's row for that
case (only ``seconds``, the wall-clock time, differs between runs):

>>> import muplace
>>> table = muplace.sweep("examples/sweep-links.toml")                     # doctest: +SKIP
>>> from concurrent.futures import ThreadPoolExecutor
>>> with ThreadPoolExecutor(2) as pool:                                      # doctest: +SKIP
...     table = muplace.sweep("examples/sweep-links.toml", executor=pool)
>>> import pandas; frame = pandas.DataFrame(table)                           # doctest: +SKIP
>>> import polars; frame = polars.DataFrame(table)                           # doctest: +SKIP

The table is a dict of equal-length column lists (``case``, ``case_id``, the varied keys, then ``mu_v``,
``reachable_fraction``, the placement, ``feasible``, ``evaluations``, ``seconds``, ..., ``error``), which both
pandas and polars take as it is.

With ``out="study.parquet"`` (or ``.csv``) the sweep is stored and resumable exactly as ``muplace sweep``'s: the
journal, the resume and the table are the library's code (``muplace._muplace.SweepStore``), each row is
journalled the moment its case finishes (``as_completed``), and a rerun with any executor, or the CLI, runs only
the cases without a row. A case that raises is a row with its ``error``; the others run on.
``executor="ray"`` runs the cases as Ray tasks (``muplace.ray``).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, as_completed
from pathlib import Path
from typing import Any, Protocol

from muplace import _muplace

__all__ = ["Progress", "cases", "cases_from_toml", "failed_row", "open_store", "run_case", "sweep", "table"]

Case = dict[str, Any]
"""One case: ``case``, ``case_id``, ``name``, ``run``, ``values`` (the varied keys), ``spec`` (TOML), ``base_dir``,
``devices`` (its ``[[device]]`` names)."""
Row = dict[str, Any]
"""One row of the table: ``case``, ``case_id``, the varied keys, then the results and ``error``."""


class Executor(Protocol):
    """What ``sweep`` needs of an executor: ``submit(fn, *args)`` returning a ``concurrent.futures.Future``."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]: ...


def cases(path: str | os.PathLike[str]) -> list[Case]:
    """The cases of a sweep file, each a picklable dict (a ``base`` path is relative to the file's folder).

    Every case's spec is validated: a bad sweep or case raises ``muplace.SpecError`` with the CLI's message.
    """
    path = Path(path)
    return _muplace.expand_sweep(path.read_text(encoding="utf-8"), base_dir=path.parent, name=str(path))


def cases_from_toml(text: str, base_dir: str | os.PathLike[str] | None = None, name: str = "<string>") -> list[Case]:
    """The cases of sweep text; ``base_dir`` is the folder a ``base`` path is relative to (default: ``.``)."""
    return _muplace.expand_sweep(text, base_dir=None if base_dir is None else Path(base_dir), name=name)


def run_case(case: Case) -> Row:
    """Run one case (``optimise`` or ``evaluate``, as the sweep says) and return its row. Releases the GIL."""
    return _muplace.run_sweep_case(case)


def error_text(error: BaseException) -> str:
    """A failed case's ``error``: muplace's own message, or the exception's type and message."""
    if isinstance(error, _muplace.MuplaceError):
        return str(error)
    return f"{type(error).__name__}: {error}"


def failed_row(case: Case, error: BaseException | str) -> Row:
    """The row of a case that failed: its values, every result None, and ``error``."""
    row: Row = {"case": case["case"], "case_id": case["case_id"], **case["values"]}
    row.update(dict.fromkeys(_muplace.sweep_result_columns(case["run"], case.get("devices"))))
    row["error"] = error if isinstance(error, str) else error_text(error)
    return row


def table(rows: Iterable[Row]) -> dict[str, list[Any]]:
    """Rows (dicts with the same keys) as a dict of column lists, in case order: ``pandas.DataFrame(table(rows))``."""
    ordered = sorted(rows, key=lambda r: r["case"])
    if not ordered:
        return {}
    return {key: [r[key] for r in ordered] for key in ordered[0]}


class Progress:
    """A sweep's progress on stderr: cases done of all (reused, failed), the rate and the ETA; one line at most
    every ``interval`` seconds, and the last one. With ``enabled=False`` it only counts."""

    def __init__(self, total: int, reused: int = 0, enabled: bool = True, interval: float = 1.0) -> None:
        self.total, self.reused, self.enabled, self.interval = total, reused, enabled, interval
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self.last = float("-inf")

    def begin(self) -> None:
        """The first line: how many cases, how many reused, how many to run."""
        if self.enabled:
            print(
                f"muplace sweep: {self.total} cases ({self.reused} reused), {self.total - self.reused} to run",
                file=sys.stderr,
                flush=True,
            )

    def line(self) -> str:
        """The progress line now."""
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = self.total - self.reused - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        return (
            f"muplace sweep: {self.reused + self.done}/{self.total} cases ({self.reused} reused, {self.failed} failed),"
            f" {rate:.2f} cases/s, ETA {eta}"
        )

    def tick(self, row: Row) -> None:
        """One more case finished, with this row."""
        self.done += 1
        if row.get("error") is not None:
            self.failed += 1
            if self.enabled:
                print(f"muplace sweep: case {row['case']} failed: {row['error']}", file=sys.stderr, flush=True)
        now = time.perf_counter()
        if self.enabled and (now - self.last >= self.interval or self.reused + self.done == self.total):
            self.last = now
            print(self.line(), file=sys.stderr, flush=True)


def open_store(path: str | os.PathLike[str], out: str | os.PathLike[str]) -> tuple[list[Case], _muplace.SweepStore]:
    """The cases of the sweep file ``path`` and the store of its output ``out`` (``_muplace.SweepStore``)."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    store = _muplace.SweepStore(text, out, base_dir=path.parent, name=str(path))
    return _muplace.expand_sweep(text, base_dir=path.parent, name=str(path)), store


def _refuse_fork(executor: object) -> None:
    """A process pool that forks copies this process without the threads of muplace's thread pool, and a child
    that runs a case then waits for them for ever: refuse it with what to use instead."""
    context = getattr(executor, "_mp_context", None)  # concurrent.futures.ProcessPoolExecutor's
    start_method = getattr(context, "get_start_method", None)
    if callable(start_method) and start_method() == "fork":
        raise ValueError(
            "a ProcessPoolExecutor that forks (Linux's default before Python 3.14) hangs: its children are copies "
            "of this process without muplace's worker threads; use "
            "ProcessPoolExecutor(mp_context=multiprocessing.get_context('forkserver')) (or 'spawn'), or a "
            "ThreadPoolExecutor (a case releases the GIL)"
        )


def _is_case_list(sweep: object) -> bool:
    return isinstance(sweep, Sequence) and not isinstance(sweep, str)


def sweep(
    sweep: str | os.PathLike[str] | Sequence[Case],
    executor: Executor | str | None = None,
    *,
    out: str | os.PathLike[str] | None = None,
    progress: bool = False,
    run: Callable[[Case], Row] = run_case,
    **ray_options: Any,
) -> dict[str, list[Any]]:
    """Run every case of a sweep file (or of a list from ``cases``) and return the table as column lists.

    With ``executor=None`` the cases run one after the other here (each optimisation already uses every core).
    Otherwise each case is ``executor.submit(run, case)``: a ``ThreadPoolExecutor`` (the GIL is released while a
    case runs), a ``ProcessPoolExecutor``, or any executor with the same ``submit``; rows are taken as they
    finish. ``executor="ray"`` runs each case as a Ray task: ``muplace.ray.sweep``, which takes ``ray_options``.

    ``out`` (a ``.parquet``, ``.pq`` or ``.csv`` path; needs a sweep file, not a list of cases) stores the table
    as ``muplace sweep --out`` does and resumes it: cases already in it or in its journal do not run again, and
    each finished row is journalled at once. A case that raises becomes a row with its ``error`` (the others run
    on); ``KeyboardInterrupt`` stops the sweep and keeps every finished row. ``progress`` prints cases done, rate
    and ETA on stderr. ``run`` is the per-case function (picklable, for process executors).
    """
    if executor == "ray":
        from muplace import ray as muplace_ray

        if _is_case_list(sweep):
            raise TypeError("executor='ray' takes a sweep file's path")
        return muplace_ray.sweep(sweep, out=out, progress=progress, run=run, **ray_options)  # type: ignore[arg-type]
    if isinstance(executor, str):
        raise ValueError(f"executor={executor!r}: use None, 'ray' or a concurrent.futures-style executor")
    if ray_options:
        raise TypeError(f"unexpected arguments {sorted(ray_options)} (they are options of executor='ray')")
    _refuse_fork(executor)
    store = None
    if out is not None:
        if _is_case_list(sweep):
            raise TypeError("out= needs the sweep file's path (to match stored rows to its cases), not a list of cases")
        todo, store = open_store(sweep, out)  # type: ignore[arg-type]
    else:
        todo = list(sweep) if _is_case_list(sweep) else cases(sweep)  # type: ignore[arg-type]
    total = len(todo)
    if store is not None:
        todo = [c for c in todo if not store.has(c["case_id"])]
    meter = Progress(total, total - len(todo), enabled=progress)
    meter.begin()
    rows: list[Row] = []

    def finished(row: Row) -> None:
        if store is not None:
            store.record(row)
        rows.append(row)
        meter.tick(row)

    if executor is None:
        for case in todo:
            try:
                row = run(case)
            except Exception as e:  # a failed case is a row, not the end of the sweep
                row = failed_row(case, e)
            finished(row)
    else:
        futures = {executor.submit(run, case): case for case in todo}
        try:
            for future in as_completed(futures):
                try:
                    row = future.result()
                except Exception as e:  # as above
                    row = failed_row(futures[future], e)
                finished(row)
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    return store.finish() if store is not None else table(rows)
