"""Every report object has one attribute per key of its `to_dict()`, with the same value: a field added to a Rust
report (muplace-spec, muplace-geometry) is in Python as an attribute, and no attribute is left that the report
does not have."""

from __future__ import annotations

import inspect
from typing import Any

import pytest

import muplace
from conftest import EXAMPLES

# Attributes that are not keys of the report: the per-sample arrays of an evaluation.
SAMPLE_ARRAYS = {"sample_points", "sample_mu", "sample_reachable"}


def attributes(obj: object) -> set[str]:
    """The public data attributes of `obj`'s class (getters and properties, inherited ones too; not methods)."""
    cls = type(obj)
    names = {n for n in dir(cls) if not n.startswith("_")}
    return {n for n in names if inspect.isdatadescriptor(inspect.getattr_static(cls, n))}


def assert_mirrors(obj: object, want: dict[str, Any], path: str) -> None:
    """`obj`'s attributes are exactly the keys of `want` (its `to_dict()`), each with the same value; nested
    report objects (and lists of them) are checked the same way."""
    have = attributes(obj) - SAMPLE_ARRAYS
    assert have == set(want), f"{path}: attributes without a key {sorted(have - set(want))}, keys without an attribute {sorted(set(want) - have)}"
    for key, value in want.items():
        got = getattr(obj, key)
        where = f"{path}.{key}"
        if isinstance(got, list) and got and hasattr(got[0], "to_dict"):
            assert len(got) == len(value), where
            for k, (item, item_want) in enumerate(zip(got, value)):
                assert item.to_dict() == item_want, f"{where}[{k}]"
                assert_mirrors(item, item_want, f"{where}[{k}]")
        elif hasattr(got, "to_dict"):
            assert got.to_dict() == value, where
            assert_mirrors(got, value, where)
        else:
            assert got == value and type(got) is type(value), f"{where}: {got!r} != {value!r}"


@pytest.fixture(scope="module")
def a2() -> muplace.Spec:
    return muplace.Spec.from_file(EXAMPLES / "A2.toml")


def test_evaluation_attributes_are_its_report_keys(a2: muplace.Spec) -> None:
    ev = a2.evaluate(resolution=5.0)
    assert_mirrors(ev, ev.to_dict(), "Evaluation")


def test_optimisation_attributes_are_its_report_keys(a2: muplace.Spec) -> None:
    best = a2.optimise(seed=1, budget=200, resolution=8.0)
    want = best.to_dict()
    assert best.baseline is not None and want["baseline"] is not None
    assert_mirrors(best, want, "Optimisation")
    assert best.sensitivity and best.parts, "the report must have nested objects for the check to mean something"


def test_spec_placement_mirrors_its_report(a2: muplace.Spec) -> None:
    placement = a2.placement
    assert placement is not None
    assert_mirrors(placement, placement.to_dict(), "Spec.placement")
    assert placement == a2.evaluate(resolution=5.0).placement


def test_report_attributes_are_read_only(a2: muplace.Spec) -> None:
    ev = a2.evaluate(resolution=5.0)
    for obj, key in ((ev, "mu_v"), (ev, "device"), (ev.placement, "position_mm"), (ev.histogram, "edges")):
        with pytest.raises(AttributeError):
            setattr(obj, key, None)


def test_every_report_attribute_has_a_docstring(a2: muplace.Spec) -> None:
    ev = a2.evaluate(resolution=5.0)
    optimisation_keys = [*ev.to_dict(), "feasible", "baseline", "optimiser", "sensitivity"]
    for cls, keys in ((muplace.Evaluation, list(ev.to_dict())), (muplace.Optimisation, optimisation_keys)):
        for key in keys:
            doc = getattr(cls, key).__doc__
            assert doc and doc.strip(), f"{cls.__name__}.{key} has no docstring"
    assert "μ_v" in (muplace.Evaluation.mu_v.__doc__ or "")
