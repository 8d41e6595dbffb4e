"""Run a muplace sweep on Ray: every case is one Ray task that calls the muplace wheel.

Ray does the scheduling, the retries (a case whose worker dies is run again, ``max_retries``) and the transport
of cases and rows; this script only expands the sweep file, submits one task per case and collects the rows. The
rows equal those of ``muplace sweep`` for the same file (same seed, same μ_v to the last bit; only ``seconds``
differs), in case order.

On this machine (``ray.init()`` starts a local Ray instance):

    python examples/python/ray_sweep.py examples/sweep-links.toml --out study.parquet

On a running cluster (docs/sweeps.md shows how to start one), from the head node:

    python examples/python/ray_sweep.py examples/sweep-design-study.toml --address auto --cpus-per-case 4 \\
        --out study.parquet

Every node needs the same muplace wheel and Ray installed; the cases carry their whole spec text, so the nodes
need no files, except mesh or trajectory files that a spec names (give those absolute paths on shared storage).
``--out`` needs pandas (and pyarrow for ``.parquet``); without it the script prints the best case.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import ray

import muplace


@ray.remote(max_retries=3)
def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """One case of the sweep, on whichever node Ray chose: the row of ``muplace sweep``."""
    return muplace.run_sweep_case(case)


def run_sweep(path: str | os.PathLike[str], cpus_per_case: float = 1.0) -> dict[str, list[Any]]:
    """Run every case of the sweep file at ``path`` as a Ray task; the table as column lists, in case order.

    ``ray.init`` must have been called. Each task reserves ``cpus_per_case`` of Ray's CPUs.
    """
    cases = muplace.sweep_cases(path)
    refs = [run_case.options(num_cpus=cpus_per_case).remote(case) for case in cases]
    return muplace.sweep_table(ray.get(refs))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep", help="the sweep file (TOML)")
    parser.add_argument("--address", help="a running cluster: 'auto' on a node of it, or ray://HOST:10001")
    parser.add_argument("--num-cpus", type=int, help="CPUs of the local Ray instance (without --address)")
    parser.add_argument(
        "--cpus-per-case",
        type=int,
        default=1,
        help="CPUs each case reserves; also the threads its optimisation uses (RAYON_NUM_THREADS)",
    )
    parser.add_argument("--out", help="write the table: FILE.parquet or FILE.csv (needs pandas)")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    # Each task's optimisation uses as many threads as the CPUs it reserved, so that tasks do not oversubscribe.
    runtime_env = {"env_vars": {"RAYON_NUM_THREADS": str(args.cpus_per_case)}}
    init: dict[str, Any] = {"address": args.address, "runtime_env": runtime_env, "include_dashboard": False}
    if args.address is None and args.num_cpus is not None:
        init["num_cpus"] = args.num_cpus
    ray.init(**init)
    try:
        table = run_sweep(args.sweep, cpus_per_case=args.cpus_per_case)
    finally:
        ray.shutdown()
    n = len(table.get("case", []))
    print(f"{args.sweep}: {n} cases on Ray in {time.perf_counter() - start:.1f} s", file=sys.stderr)

    if args.out:
        import pandas

        frame = pandas.DataFrame(table)
        if args.out.endswith(".csv"):
            frame.to_csv(args.out, index=False)
        else:
            frame.to_parquet(args.out, index=False)
        print(f"wrote {args.out} ({n} rows, {len(table)} columns)")
    values = list(muplace.sweep_cases(args.sweep)[0]["values"])  # the varied keys
    feasible = [i for i in range(n) if table["feasible"][i]] or list(range(n))
    best = max(feasible, key=lambda i: table["mu_v"][i])
    settings = ", ".join(f"{k} = {table[k][best]}" for k in values)
    print(f"best μ_v {table['mu_v'][best]:.4f} at case {table['case'][best]}" + (f": {settings}" if settings else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
