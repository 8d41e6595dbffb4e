"""Sweeps: the same rows from ``muplace sweep`` (Parquet and CSV), from ``muplace.sweep`` run here and through a thread
executor; one store, so each resumes the other. Only ``seconds`` (wall time) may differ. Ray: test_ray_cluster.py."""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

import muplace
from conftest import EXAMPLES, OMNI_LIMIT_TABLE, cli_command, run_cli, without_seconds

# 2 × 2 quick cases: a small box optimised on a custom device of the Omni's family, two link lengths, two seeds.
SWEEP = f"""
[sweep]
budget = 300
[axes]
l1 = [129.0, 110.0]
"optimise.seed" = {{ from = 0, to = 1 }}
[base.device]
{OMNI_LIMIT_TABLE}
[base.evaluate]
resolution = 4.0
[[base.part]]
shape = "box"
size = [60.0, 60.0, 60.0]
"""

Rows = list[dict[str, Any]]


def rows_of(table: dict[str, list[Any]]) -> Rows:
    keys = list(table)
    return [dict(zip(keys, values)) for values in zip(*table.values())]


def run_sweep_cli(sweep: Path, out: Path) -> dict[str, Any]:
    return run_cli("sweep", str(sweep), "--out", str(out))


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "quick.toml"
    path.write_text(SWEEP, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def serial(sweep_file: Path) -> Rows:
    return rows_of(muplace.sweep(sweep_file))


@pytest.fixture(scope="module")
def cli_csv(sweep_file: Path) -> Rows:
    """The CLI's CSV, each field converted to the type of the Python row's value (bool, int, float, str, None)."""
    out = sweep_file.with_name("cli.csv")
    summary = run_sweep_cli(sweep_file, out)
    assert summary["computed"] == 4
    with out.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def typed(text_rows: list[dict[str, str]], like: Rows) -> Rows:
    def convert(text: str, model: Any) -> Any:
        if isinstance(model, bool):
            return text == "true"
        if isinstance(model, int):
            return int(text)
        if isinstance(model, float):
            return float(text)
        return None if model is None and text == "" else text

    return [{k: convert(r[k], m[k]) for k in m} for r, m in zip(text_rows, like, strict=True)]


def test_cases_are_validated_specs_in_product_order(sweep_file: Path) -> None:
    cases = muplace.sweep_cases(sweep_file)
    assert [c["case"] for c in cases] == [0, 1, 2, 3]
    assert [c["values"] for c in cases] == [
        {"device.l1": 129.0, "optimise.seed": 0},
        {"device.l1": 129.0, "optimise.seed": 1},
        {"device.l1": 110.0, "optimise.seed": 0},
        {"device.l1": 110.0, "optimise.seed": 1},
    ]
    assert {c["run"] for c in cases} == {"optimise"}
    assert len({c["case_id"] for c in cases}) == 4
    spec = muplace.Spec.from_toml(cases[2]["spec"])
    assert spec.device.parameters["l1"] == 110.0
    # The CLI lists the same cases.
    listed = run_cli("sweep", str(sweep_file), "--out", "unused.csv", "--dry-run")
    assert [c["case_id"] for c in listed["cases"]] == [c["case_id"] for c in cases]


def test_python_rows_are_the_cli_rows(serial: Rows, cli_csv: Rows) -> None:
    assert len(serial) == 4
    assert list(serial[0])[:4] == ["case", "case_id", "device.l1", "optimise.seed"]
    assert without_seconds(typed(cli_csv, serial)) == without_seconds(serial)
    for row in serial:
        assert 0.0 < row["mu_v"] <= 1.0 and row["reachable_fraction"] == 1.0 and row["feasible"] is True
        assert row["seed"] == row["optimise.seed"]
        assert math.isclose(sum(q * q for q in (row[f"quaternion_{a}"] for a in "wxyz")), 1.0)


def test_a_thread_executor_gives_the_same_rows(sweep_file: Path, serial: Rows) -> None:
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = rows_of(muplace.sweep(sweep_file, executor=pool))
    assert without_seconds(threaded) == without_seconds(serial)
    # A list of cases works too, and run_sweep_case is the per-case call executors make.
    cases = muplace.sweep_cases(sweep_file)
    assert without_seconds([muplace.run_sweep_case(cases[3])]) == without_seconds([serial[3]])


def test_a_process_executor_gives_the_same_rows_and_a_forking_one_is_refused(sweep_file: Path, serial: Rows) -> None:
    # forkserver: the children start from a clean process. A forked child would be a copy of this process (whose
    # muplace thread pool has run the `serial` cases) without its threads, and would hang at its first case; the
    # pool starts no process before its first submit, which is refused.
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("forkserver")) as pool:
        in_processes = rows_of(muplace.sweep(sweep_file, executor=pool))
    assert without_seconds(in_processes) == without_seconds(serial)
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as pool:
        with pytest.raises(ValueError, match="forkserver"):
            muplace.sweep(sweep_file, executor=pool)


def test_the_cli_parquet_reads_in_pandas_and_polars_with_the_same_rows(sweep_file: Path, serial: Rows) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    out = sweep_file.with_name("cli.parquet")
    run_sweep_cli(sweep_file, out)
    assert without_seconds(pq.read_table(out).to_pylist()) == without_seconds(serial)
    pandas = pytest.importorskip("pandas")
    frame = pandas.read_parquet(out)
    assert frame["mu_v"].tolist() == [r["mu_v"] for r in serial]
    assert str(frame["case"].dtype) == "int64" and str(frame["feasible"].dtype) == "bool"
    assert pandas.DataFrame(muplace.sweep_table(serial))["mu_v"].tolist() == frame["mu_v"].tolist()
    polars = pytest.importorskip("polars")
    assert polars.read_parquet(out)["mu_v"].to_list() == [r["mu_v"] for r in serial]
    assert polars.DataFrame(muplace.sweep_table(serial)).columns == list(serial[0])


def test_a_python_run_and_the_cli_resume_each_other(sweep_file: Path, serial: Rows, tmp_path: Path) -> None:
    """The same store: a CLI run resumes a Python run's journal, Python resumes the CLI's journal and table."""
    pq = pytest.importorskip("pyarrow.parquet")
    cases = muplace.sweep_cases(sweep_file)
    out = tmp_path / "shared.parquet"
    # Python, interrupted after two cases (its per-case function raises KeyboardInterrupt on the third).
    def stop_at_third(case: dict[str, Any]) -> dict[str, Any]:
        if case["case"] == 2:
            raise KeyboardInterrupt
        return muplace.run_sweep_case(case)

    with pytest.raises(KeyboardInterrupt):
        muplace.sweep(sweep_file, out=out, run=stop_at_third)
    journal = Path(muplace.sweep_journal_path(out))
    kept = [json.loads(line) for line in journal.read_text(encoding="utf-8").splitlines()]
    assert [r["case"] for r in kept] == [0, 1] and not out.exists()
    # The CLI runs only the rest, and reuses the rows (their `seconds` are those of the Python run).
    summary = run_sweep_cli(sweep_file, out)
    assert (summary["reused"], summary["computed"]) == (2, 2)
    table = pq.read_table(out)
    rows = table.to_pylist()
    assert [r["seconds"] for r in rows[:2]] == [r["seconds"] for r in kept]
    assert without_seconds(rows) == without_seconds(serial)
    # Python reuses the CLI's table: nothing runs, the same table.
    ran: list[int] = []

    def counted(case: dict[str, Any]) -> dict[str, Any]:
        ran.append(case["case"])
        return muplace.run_sweep_case(case)

    with ThreadPoolExecutor(max_workers=2) as pool:
        again = muplace.sweep(sweep_file, executor=pool, out=out, run=counted)
    assert ran == [] and rows_of(again) == rows
    # The other way round: a CLI journal of two rows (as a killed CLI leaves it), resumed by Python.
    csv_out = tmp_path / "shared.csv"
    lines = journal_rows(out, cases[:2])
    Path(muplace.sweep_journal_path(csv_out)).write_text(lines, encoding="utf-8")
    with ThreadPoolExecutor(max_workers=2) as pool:
        resumed = muplace.sweep(sweep_file, executor=pool, out=csv_out, run=counted)
    assert sorted(ran) == [2, 3]
    assert without_seconds(rows_of(resumed)) == without_seconds(serial)
    assert [r["seconds"] for r in rows_of(resumed)[:2]] == [r["seconds"] for r in rows[:2]]
    assert not Path(muplace.sweep_journal_path(csv_out)).exists()


def journal_rows(table_path: Path, cases: list[dict[str, Any]]) -> str:
    """The journal lines of `cases` from a finished table, as the CLI writes them."""
    pq = pytest.importorskip("pyarrow.parquet")
    ids = {c["case_id"] for c in cases}
    return "".join(json.dumps(r) + "\n" for r in pq.read_table(table_path).to_pylist() if r["case_id"] in ids)


def test_one_table_format_zstd_and_string_columns(sweep_file: Path, serial: Rows, tmp_path: Path) -> None:
    """The CLI's and Python's Parquet are one format (zstd, `string` columns); a pandas zstd file resumes too."""
    pq = pytest.importorskip("pyarrow.parquet")
    pa = pytest.importorskip("pyarrow")
    pandas = pytest.importorskip("pandas")
    cli_out, py_out = tmp_path / "cli.parquet", tmp_path / "py.parquet"
    run_sweep_cli(sweep_file, cli_out)
    muplace.sweep(sweep_file, out=py_out)
    cli_schema, py_schema = pq.read_schema(cli_out), pq.read_schema(py_out)
    assert cli_schema.equals(py_schema)
    assert cli_schema.field("case_id").type == pa.string() and cli_schema.field("error").type == pa.string()
    assert pq.ParquetFile(cli_out).metadata.row_group(0).column(0).compression == "ZSTD"
    # A table pandas wrote with zstd (large_string columns and all) is resumed by the CLI: nothing runs.
    frame = pandas.read_parquet(py_out)
    frame.to_parquet(tmp_path / "pandas.parquet", index=False, compression="zstd")
    summary = run_sweep_cli(sweep_file, tmp_path / "pandas.parquet")
    assert (summary["reused"], summary["computed"]) == (4, 0)
    # Snappy (pandas' default) is refused with what to do instead.
    frame.to_parquet(tmp_path / "snappy.parquet", index=False)
    done = subprocess.run(
        [*cli_command(), "sweep", str(sweep_file), "--out", str(tmp_path / "snappy.parquet")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2 and 'compression="zstd"' in done.stderr, done.stderr


def test_a_failing_case_is_a_row_and_the_others_complete(sweep_file: Path, serial: Rows, tmp_path: Path) -> None:
    def fails_on_one(case: dict[str, Any]) -> dict[str, Any]:
        if case["case"] == 1:
            raise ValueError("no good")
        return muplace.run_sweep_case(case)

    out = tmp_path / "failing.csv"
    with ThreadPoolExecutor(max_workers=2) as pool:
        table = muplace.sweep(sweep_file, executor=pool, out=out, run=fails_on_one)
    assert table["error"] == [None, "ValueError: no good", None, None]
    assert table["mu_v"][1] is None and table["mu_v"][0] == serial[0]["mu_v"]
    # A rerun retries the failed case only.
    summary = run_sweep_cli(sweep_file, out)
    assert (summary["reused"], summary["computed"], summary["failed"]) == (3, 1, 0)


def test_an_evaluate_sweep_and_explicit_cases(tmp_path: Path) -> None:
    text = f"""
base = {json.dumps(str(EXAMPLES / "A2.toml"))}
[sweep]
run = "evaluate"
[axes]
resolution = [5.0, 10.0]
[[case]]
unreachable = "zero"
[[case]]
unreachable = "exclude"
"part[1].size" = [80.0, 80.0, 80.0]
"""
    from muplace.sweep import cases_from_toml

    table = muplace.sweep(cases_from_toml(text))
    assert table["evaluate.resolution"] == [5.0, 10.0, 5.0, 10.0]
    assert table["evaluate.unreachable"] == ["zero", "zero", "exclude", "exclude"]
    assert table["part[1].size"] == [None, None, "[80.0,80.0,80.0]", "[80.0,80.0,80.0]"]
    assert table["evaluations"] == [1, 1, 1, 1]
    assert "seed" not in table and "converged" not in table
    a2 = muplace.Spec.from_file(EXAMPLES / "A2.toml").evaluate(resolution=5.0)
    assert table["mu_v"][0] == a2.mu_v
    assert table["resolution_mm"] == [5.0, 10.0, 5.0, 10.0]


def test_a_sweep_of_two_devices_has_columns_per_device_in_every_row() -> None:
    text = f"""
base = {json.dumps(str(EXAMPLES / "shoulder-bimanual.toml"))}
[sweep]
run = "evaluate"
[axes]
"device.instrument.mount.position" = [[95.0, -65.0, -105.0], [135.0, -65.0, -115.0]]
"""
    from muplace.sweep import cases_from_toml

    cases = cases_from_toml(text)
    assert [c["devices"] for c in cases] == [["scope", "instrument"]] * 2

    def fails_on_one(case: dict[str, Any]) -> dict[str, Any]:
        if case["case"] == 1:
            raise ValueError("no good")
        return muplace.run_sweep_case(case)

    table = muplace.sweep(cases, run=fails_on_one)
    assert table["error"] == [None, "ValueError: no good"]
    assert "mu_v" not in table and table["instrument.mu_v"][1] is None
    # The first row is the evaluation of the example itself, per device and combined.
    report = muplace.Spec.from_file(EXAMPLES / "shoulder-bimanual.toml").evaluate_devices()
    assert table["value"][0] == report["value"] and table["feasible"][0] is report["feasible"]
    for device in report["devices"]:
        assert table[f"{device['name']}.mu_v"][0] == device["mu_v"]
        assert table[f"{device['name']}.mount_x_mm"][0] == device["mount"]["origin_mm"][0]
    assert table["clearance_mm"][0] == report["clearance"]["smallest_mm"]
    assert math.isnan(table["arm_clearance_mm"][0])


def test_a_bad_sweep_raises_spec_error_with_its_location(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP.replace('l1 = [129.0, 110.0]', 'l1 = [129.0, -110.0]'), encoding="utf-8")
    with pytest.raises(muplace.SpecError, match="case 2.*device.l1.*greater than 0"):
        muplace.sweep_cases(bad)
    bad.write_text(SWEEP.replace('l1 = [129.0, 110.0]', 'l1 = 129.0'), encoding="utf-8")
    with pytest.raises(muplace.SpecError, match="a list of values") as err:
        muplace.sweep_cases(bad)
    assert err.value.file == str(bad) and err.value.line == 5 and err.value.key == "axes.device.l1"


def test_a_shipped_wheel_is_named_by_its_content(tmp_path: Path) -> None:
    """Ray keeps a node's install of a shipped wheel by the wheel's file name, so the copy that muplace.ray ships
    carries a hash of the content as its build tag: a rebuilt wheel of the same version is a new name."""
    import hashlib

    import muplace.ray

    name = "muplace-0.1.0-cp39-abi3-manylinux_2_35_x86_64.whl"
    first, second = tmp_path / "a" / name, tmp_path / "b" / name
    for path, content in ((first, b"one build"), (second, b"another build")):
        path.parent.mkdir()
        path.write_bytes(content)
    shipped = muplace.ray.shipped_wheel(first)
    digest = hashlib.sha256(b"one build").hexdigest()[:16]
    assert shipped.name == f"muplace-0.1.0-0{digest}-cp39-abi3-manylinux_2_35_x86_64.whl"
    assert shipped.read_bytes() == b"one build"
    assert muplace.ray.shipped_wheel(first) == shipped  # the same content: the same name
    assert muplace.ray.shipped_wheel(second).name != shipped.name
    assert muplace.ray.runtime_env(first) == {"py_modules": [str(shipped)]}
    with pytest.raises(FileNotFoundError, match="not a .whl file"):
        muplace.ray.shipped_wheel(tmp_path / "missing.whl")
