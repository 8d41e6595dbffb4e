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
``reachable_fraction``, the placement, ``feasible``, ``evaluations``, ``seconds``, ...), which both pandas and
polars take as it is. For a cluster, see ``examples/python/ray_sweep.py``: each case is one Ray task calling
``run_case``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any, Protocol

from muplace import _muplace

__all__ = ["cases", "cases_from_toml", "run_case", "sweep", "table"]

Case = dict[str, Any]
"""One case: ``case``, ``case_id``, ``name``, ``run``, ``values`` (the varied keys), ``spec`` (TOML), ``base_dir``."""
Row = dict[str, Any]
"""One row of the table: ``case``, ``case_id``, the varied keys, then the results."""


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


def table(rows: Iterable[Row]) -> dict[str, list[Any]]:
    """Rows (dicts with the same keys) as a dict of column lists, in case order: ``pandas.DataFrame(table(rows))``."""
    ordered = sorted(rows, key=lambda r: r["case"])
    if not ordered:
        return {}
    return {key: [r[key] for r in ordered] for key in ordered[0]}


def sweep(
    sweep: str | os.PathLike[str] | Sequence[Case],
    executor: Executor | None = None,
) -> dict[str, list[Any]]:
    """Run every case of a sweep file (or of a list from ``cases``) and return the table as column lists.

    With ``executor=None`` the cases run one after the other here (each optimisation already uses every core).
    Otherwise each case is ``executor.submit(run_case, case)``: a ``ThreadPoolExecutor`` (the GIL is released
    while a case runs), a ``ProcessPoolExecutor``, or any executor with the same ``submit``. Scheduling, retries
    and transport are the executor's.
    """
    todo = list(sweep) if isinstance(sweep, Sequence) and not isinstance(sweep, str) else cases(sweep)
    if executor is None:
        rows = [run_case(c) for c in todo]
    else:
        futures = [executor.submit(run_case, c) for c in todo]
        rows = [f.result() for f in futures]
    return table(rows)
