"""Type stubs of the extension module ``muplace._muplace`` (written by hand; checked by ``mypy.stubtest``).

Conventions (docs/model.md#kinematic-frame, docs/model.md#placement):

* Millimetres and degrees everywhere; the Jacobian is in mm/rad.
* Batch arguments are ``(N, 3)`` float64 numpy arrays, C- or F-ordered, any stride (views and slices are read
  without a copy). A numpy array of another shape or dtype raises ``ValueError`` naming the expected
  ``(N, 3) float64``; a non-array (e.g. a list of triples) is converted with ``numpy.asarray(x, dtype=float64)``.
* Points are in the device's *user frame*: the ``[device] origin`` of the TOML it came from (a built-in
  ``Device(name)`` has origin 0, i.e. the kinematic frame). ``Spec.device`` is in the spec's user frame.
* Errors: a bad spec raises ``SpecError`` with the CLI's message (``file:line:column: `key`: ...``); a failed
  run raises ``MuplaceError`` (the base class of ``SpecError``); an invalid argument raises ``ValueError``
  (or ``TypeError`` for a wrong type). Nothing panics into Python.
* Long calls release the GIL. ``Spec.optimise`` re-acquires it between generations to call ``progress`` and
  to check for Ctrl-C (which stops the search and raises ``KeyboardInterrupt``).

Result objects: ``Evaluation`` and ``Optimisation`` expose the keys of ``muplace evaluate --json`` /
``muplace optimise --json`` as read-only attributes. Nested objects are small frozen classes (``Placement``,
``Part``, ``Histogram``, ``OptimiserInfo``, ``Sensitivity``) whose attributes are again the JSON keys; JSON
arrays are Python lists. ``to_dict()`` returns exactly the JSON object (equal to ``json.loads`` of the CLI's
output for the same spec and arguments; a NaN would be ``None`` there, as in the CLI's JSON).
"""

from collections.abc import Callable, Sequence
from os import PathLike
from typing import Any, ClassVar, final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__version__: str
__all__ = [
    "CalibrationError",
    "Device",
    "Evaluation",
    "Histogram",
    "Mount",
    "MuplaceError",
    "Optimisation",
    "OptimiserInfo",
    "Part",
    "Placement",
    "Sensitivity",
    "Spec",
    "SpecError",
    "SweepStore",
    "__version__",
    "builtin_devices",
    "calibrate",
    "expand_sweep",
    "run_sweep_case",
    "sweep_journal_path",
    "sweep_result_columns",
]

_Float64Array = npt.NDArray[np.float64]
_BoolArray = npt.NDArray[np.bool_]
_Triples = npt.ArrayLike
"""An ``(N, 3)`` float64 array (or anything ``numpy.asarray(x, dtype=float64)`` turns into one)."""

class MuplaceError(Exception):
    """A failure of muplace: the base class of its errors (a run that failed, not the input's fault)."""

class SpecError(MuplaceError):
    """A bad spec (or spec file), with the same message as the CLI.

    ``file``, ``line`` (1-based), ``column`` (1-based, characters) and ``key`` (dotted, e.g. ``part[1].radius``)
    say where, when known; otherwise they are ``None``.
    """

    file: str | None
    line: int | None
    column: int | None
    key: str | None

class CalibrationError(MuplaceError):
    """A calibration refused for its input, with the same message as ``muplace calibrate``: arrays of different
    lengths, too many rows with a NaN, too few samples, an unknown family or parameter, parameters the recording
    cannot tell apart (the message names them), or a fit that does not converge."""

def calibrate(
    joints: _Triples,
    positions: _Triples,
    *,
    family: str = "phantom",
    fit: Sequence[str] | None = None,
    model: str | None = None,
    angle_unit: str = "deg",
    length_unit: str = "mm",
    huber_mm: float | None = None,
    start: dict[str, float] | None = None,
    max_skipped_share: float = 0.1,
    catalogue_name: str | None = None,
) -> dict[str, Any]:
    """Fit a device family's kinematic parameters to a recording (docs/calibration.md).

    ``family`` is ``"phantom"`` or ``"delta"``. ``joints`` are the recorded joint angles ``(N, 3)`` (the delta's
    three motor angles; ``angle_unit`` ``"deg"`` or ``"rad"``), in muplace's convention for the family;
    ``positions`` the measured tip positions ``(N, 3)`` (``length_unit`` ``"mm"`` or ``"m"``). ``fit`` lists
    parameter keys or groups (PHANToM: ``links``, delta: ``lengths``, ``legs``; both: ``offsets``, ``scales``,
    ``base_offset``, ``base_rotation``, ``all``; default: the family's identifiable selection); ``model`` the
    starting device (default ``phantom-omni``, ``novint-falcon``);
    ``start`` starting values other than the model's (interface units); ``huber_mm`` a robust Huber loss.
    Rows with a NaN are skipped up to ``max_skipped_share``.

    Returns the object of ``muplace calibrate --json``: ``parameters`` (each with ``key``, ``unit``, ``fitted``,
    ``start``, ``value``, ``std_error``), ``before``/``after`` residuals (``rms_mm``, ``max_mm``, ``median_mm``),
    ``sigma_mm``, ``condition``, ``warnings``, …; and ``catalogue_entry`` (the fitted device as catalogue TOML)
    when ``catalogue_name`` is given. Releases the GIL. Raises ``CalibrationError`` for bad input and
    ``ValueError`` for arrays of the wrong shape or an unknown unit.
    """

def builtin_devices() -> list[dict[str, Any]]:
    """The catalogue, one dict a device as ``muplace devices --json`` lists it: ``family``, ``name`` (what
    ``Device(name)`` and a spec's ``[device] model`` accept), ``title``, ``parameters``, ``joint_count``,
    ``symmetry``, ``up_axis``, ``frame``, ``sources``, ``assumed``, ``rw_bounds_mm``, ``rw_volume_mm3``,
    ``mu_max``, ``mu_max_at_mm``."""

def expand_sweep(text: str, base_dir: str | PathLike[str] | None = None, name: str = "<string>") -> list[dict[str, Any]]:
    """The cases of a sweep file's text (docs/sweeps.md), every case's spec validated.

    Each case is a dict: ``case`` (int, from 0), ``case_id`` (str), ``name`` (str), ``run`` (``"optimise"`` or
    ``"evaluate"``), ``values`` (dict of the varied keys in column order, None where a case sets none), ``spec``
    (the case's spec TOML), ``base_dir`` (str) and ``devices`` (the names of its ``[[device]]`` entries, which
    decide its result columns; empty for one device). ``base_dir`` is the folder that a ``base`` path is relative
    to (default: the current folder). A bad sweep or case raises ``SpecError``.
    """

def run_sweep_case(case: dict[str, Any]) -> dict[str, Any]:
    """Run one case of ``expand_sweep``: its row (``case``, ``case_id``, the values, then the results), the row
    ``muplace sweep`` writes for it (``error`` None). Releases the GIL; Ctrl-C stops it with
    ``KeyboardInterrupt``."""

def sweep_result_columns(run: str, devices: list[str] | None = None) -> list[str]:
    """The result columns of a case of ``run`` (``"optimise"`` or ``"evaluate"``) whose spec places ``devices``
    (its ``[[device]]`` names; none for one device), then ``error``."""

def sweep_journal_path(out: str | PathLike[str]) -> str:
    """The journal beside the table ``out``: ``out`` + ``.journal.jsonl``."""

@final
class SweepStore:
    """A sweep's stored rows (docs/sweeps.md#resuming): the table ``out`` (``.parquet``, ``.pq`` or ``.csv``) and
    its journal, the same code as ``muplace sweep``. Opening reads both and keeps the finished rows of the sweep's
    cases (matched by ``case_id``; failed rows are not kept, so their cases run again); ``record`` appends a row
    to the journal at once; ``finish`` writes the table atomically and removes the journal."""

    def __new__(
        cls, text: str, out: str | PathLike[str], base_dir: str | PathLike[str] | None = None, name: str = "<string>"
    ) -> SweepStore: ...
    @property
    def out(self) -> str: ...
    @property
    def journal(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def columns(self) -> list[str]: ...
    @property
    def total(self) -> int: ...
    @property
    def reused(self) -> int: ...
    @property
    def retried(self) -> int: ...
    @property
    def torn(self) -> int: ...
    @property
    def stale(self) -> int: ...
    @property
    def computed(self) -> int: ...
    @property
    def failed(self) -> int: ...
    def has(self, case_id: str) -> bool:
        """Whether the case has a row (finished, or failed since the store was opened)."""
    def record(self, row: dict[str, Any]) -> None:
        """Record a row of ``run_sweep_case`` in the journal at once (a row whose ``error`` is text: a failure)."""
    def record_error(self, case_id: str, message: str) -> dict[str, Any]:
        """Record a case as failed with ``message``; its row (results None, ``error`` set)."""
    def rows(self) -> dict[str, list[Any]]:
        """The rows recorded so far, as column lists in case order."""
    def finish(self) -> dict[str, list[Any]]:
        """Write the table (every case must have a row), remove the journal; the table as column lists."""

@final
class Device:
    """A device of any family: one of the catalogue (``builtin_devices()``) or a custom one from a ``[device]``
    table.

    Two devices are equal when their family, name, parameters and user frames are.
    """

    def __new__(cls, name: str = "phantom-omni") -> Device:
        """A catalogue device by name (``"phantom-omni"``, ``"touch"``, ``"novint-falcon"``, ...);
        ``ValueError`` listing the catalogue for an unknown name."""

    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> Device:
        """The device of a TOML text with a ``[device]`` table, validated as in a spec file.

        The text may be a whole spec (its other tables are validated too) or just the ``[device]`` table.
        ``name`` names the text in error messages. Raises ``SpecError`` for a bad table or no ``[device]``.
        """

    @property
    def name(self) -> str:
        """The model name (``"phantom"`` for a custom device)."""
    @property
    def family(self) -> str:
        """The device's family: ``"phantom"``, ``"delta"`` or ``"serial"``."""
    @property
    def title(self) -> str:
        """The catalogue's title (``"custom <family> device"`` for a custom one)."""
    @property
    def parameters(self) -> dict[str, float | list[float]]:
        """The family's parameters under its spec keys (mm, degrees), e.g. ``l1``, ``theta1`` for the PHANToM
        family; a new dict on every access."""
    @property
    def joint_count(self) -> int:
        """The number of joints."""
    def describe(self) -> dict[str, Any]:
        """The device's listing entry without the μ facts: family, name, title, parameters, frame, sources,
        assumptions, symmetry, up axis, RW box and volume."""
    @property
    def joint_ranges(self) -> list[tuple[float, float]]:
        """The range (min, max) of each joint, degrees; for θ3 the envelope over θ2."""
    @property
    def origin(self) -> tuple[float, float, float]:
        """Where the user frame's origin lies in the kinematic frame, mm."""

    def manipulability(self, points: _Triples, index: str = "inverse-condition") -> tuple[_Float64Array, _BoolArray]:
        """μ and reachability at ``points`` (N, 3), mm.

        Returns ``(mu, reachable)``, both ``(N,)``. ``mu`` is the index at the inverse-kinematics solution (also
        where it breaks a joint limit) and NaN where the chain cannot reach the point at all; ``reachable`` says
        whether the point lies in the real workspace. ``index``: ``"inverse-condition"`` (σmin/σmax),
        ``"yoshikawa"`` (σ1σ2σ3, mm³) or ``"min-singular-value"`` (σmin, mm/rad).
        """

    def ik(self, points: _Triples) -> tuple[_Float64Array, _BoolArray]:
        """Inverse kinematics (docs/model.md#inverse-kinematics, sign fixed) at ``points`` (N, 3), mm.

        Returns ``(joints_deg, ok)``: ``(N, 3)`` degrees, NaN where ``ok`` is false (out of the chain's reach).
        Joint limits are not applied: ``ok & within_limits(joints_deg)`` is the reachability.
        """

    def fk(self, joints_deg: _Triples) -> _Float64Array:
        """Forward kinematics: the ``(N, 3)`` points (mm) of joint angles ``joints_deg`` (N, 3), degrees."""

    def jacobian(self, joints_deg: _Triples) -> _Float64Array:
        """The translational Jacobian ∂(x, y, z)/∂θ at ``joints_deg`` (N, 3), degrees: ``(N, 3, 3)``, mm/rad."""

    def within_limits(self, joints_deg: _Triples) -> _BoolArray:
        """Whether each row of ``joints_deg`` (N, 3), degrees, respects every joint limit: ``(N,)`` bool."""

    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Placement:
    """Where the EW sits: ``p_device = R·(p_ew − CG) + position`` (user frame, mm)."""

    @property
    def position_mm(self) -> list[float]:
        """CG position ``[x, y, z]``, user frame, mm."""
    @property
    def quaternion_wxyz(self) -> list[float]:
        """Rotation as a unit quaternion ``[w, x, y, z]``, w ≥ 0."""
    @property
    def rotation_matrix(self) -> list[list[float]]:
        """Rotation matrix, list of rows."""
    def to_toml(self) -> str:
        """The placement as a ``[placement]`` table to paste into a spec."""
    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``{position_mm, quaternion_wxyz, rotation_matrix}``."""
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Mount:
    """The placement seen from the EW (docs/model.md#mount): where the device goes and how it is turned."""

    @property
    def origin_mm(self) -> list[float]:
        """Where the device's kinematic origin lies in the EW frame, ``[x, y, z]`` mm."""
    @property
    def rotate_xyz_deg(self) -> list[float]:
        """The device's turn, ``[x, y, z]`` degrees about the EW's fixed x, then y, then z axis (extrinsic)."""
    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``{origin_mm, rotate_xyz_deg}``."""
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Part:
    """One named sub-workspace of the EW."""

    @property
    def name(self) -> str: ...
    @property
    def mu_v(self) -> float: ...
    @property
    def reachable_fraction(self) -> float: ...
    @property
    def volume_mm3(self) -> float: ...
    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``{name, mu_v, reachable_fraction, volume_mm3}``."""
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Histogram:
    """Volume fractions of V_T by μ band: ``volume_fraction[k]`` lies in ``[edges[k], edges[k + 1])``."""

    @property
    def edges(self) -> list[float]: ...
    @property
    def volume_fraction(self) -> list[float]: ...
    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``{edges, volume_fraction}``."""
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@disjoint_base
class Evaluation:
    """The evaluation of one placement: the attributes are the keys of ``muplace evaluate --json``.

    ``sample_points``, ``sample_mu`` and ``sample_reachable`` are the per-sample arrays behind μ_v, for plotting:
    computed on first access (with the GIL released), cached, read-only. With ``unreachable = "zero"``,
    ``mu_v ≈ mean(where(sample_reachable, sample_mu, 0))`` (the report sums in a fixed chunked order).
    """

    @property
    def device(self) -> str: ...
    @property
    def index(self) -> str: ...
    @property
    def unreachable(self) -> str: ...
    @property
    def resolution_mm(self) -> float: ...
    @property
    def placement(self) -> Placement: ...
    @property
    def mount(self) -> Mount:
        """The placement seen from the EW: the device's mount."""
    @property
    def mu_v(self) -> float:
        """Volumetric average manipulability (docs/model.md#volumetric-average-manipulability)."""
    @property
    def mu_v_error(self) -> float:
        """Estimated discretisation error of μ_v (difference to the sampling at twice the cell size)."""
    @property
    def map_boundary_fraction(self) -> float:
        """The fraction of V_T in voxels on the reach boundary of the device's sampled map (serial chains; 0 for a
        device in closed form): a bound on the error the map adds to `reachable_fraction`."""
    @property
    def reachable_fraction(self) -> float: ...
    @property
    def volume_mm3(self) -> float: ...
    @property
    def samples(self) -> int:
        """The number of samples (the length of the sample arrays)."""
    @property
    def mu_min(self) -> float: ...
    @property
    def mu_p05(self) -> float: ...
    @property
    def mu_p50(self) -> float: ...
    @property
    def parts(self) -> list[Part]: ...
    @property
    def histogram(self) -> Histogram: ...
    @property
    def sample_points(self) -> _Float64Array:
        """The sample points at this placement, user frame, mm: ``(samples, 3)``."""
    @property
    def sample_mu(self) -> _Float64Array:
        """μ at each sample (banded when the spec sets ``bands``), NaN where the chain cannot reach: ``(samples,)``."""
    @property
    def sample_reachable(self) -> _BoolArray:
        """Whether each sample lies in the real workspace: ``(samples,)`` bool."""
    def to_dict(self) -> dict[str, Any]:
        """Exactly the JSON object of ``muplace evaluate --json``."""

@final
class OptimiserInfo:
    """How the optimiser ran (the ``optimiser`` object of ``optimise --json``)."""

    @property
    def method(self) -> str: ...
    @property
    def evaluations(self) -> int: ...
    @property
    def seconds(self) -> float: ...
    @property
    def restarts(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def converged(self) -> bool:
        """Whether the search ended on its own convergence (False when stopped by budget, deadline or Ctrl-C)."""
    def to_dict(self) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Sensitivity:
    """μ_v after a small move of the optimum along one axis (±5 mm, ±5°)."""

    @property
    def axis(self) -> str: ...
    @property
    def step(self) -> float: ...
    @property
    def unit(self) -> str: ...
    @property
    def mu_v(self) -> float: ...
    @property
    def drop(self) -> float:
        """μ_v(optimum) − μ_v(after the step)."""
    def to_dict(self) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class Optimisation(Evaluation):
    """The best placement found: an ``Evaluation`` of it plus the keys that ``optimise --json`` adds."""

    @property
    def feasible(self) -> bool:
        """Whether the best placement meets ``min_reachable`` (and the tilt limit)."""
    @property
    def baseline(self) -> Evaluation | None:
        """The evaluation of the spec's own ``[placement]``, or None."""
    @property
    def optimiser(self) -> OptimiserInfo: ...
    @property
    def sensitivity(self) -> list[Sensitivity]: ...
    def to_dict(self) -> dict[str, Any]:
        """Exactly the JSON object of ``muplace optimise --json`` (``optimiser.seconds`` is this run's time)."""

@final
class Spec:
    """A spec file (docs/spec-format.md), parsed and validated."""

    @staticmethod
    def from_file(path: str | PathLike[str]) -> Spec:
        """Read and validate a spec file; mesh paths are relative to its folder. ``SpecError`` when bad."""
    @staticmethod
    def from_toml(text: str, base_dir: str | PathLike[str] | None = None, name: str = "<string>") -> Spec:
        """Parse and validate spec text; ``base_dir`` (default ``"."``) anchors mesh paths, ``name`` names the
        text in messages. ``SpecError`` when bad."""

    @property
    def file(self) -> str:
        """The file's name as used in messages."""
    @property
    def device(self) -> Device:
        """The spec's device, in the spec's user frame."""
    @property
    def placement(self) -> Placement | None:
        """The spec's own ``[placement]``, or None."""
    @property
    def index(self) -> str: ...
    @property
    def resolution_mm(self) -> float: ...
    @property
    def unreachable(self) -> str: ...
    @property
    def bands(self) -> int: ...
    @property
    def source(self) -> str:
        """The spec's TOML text."""

    def evaluate(
        self,
        position: Sequence[float] | None = None,
        quaternion_wxyz: Sequence[float] | None = None,
        resolution: float | None = None,
        unreachable: str | None = None,
        index: str | None = None,
    ) -> Evaluation:
        """Evaluate a placement, as ``muplace evaluate`` does.

        ``position`` (CG, user frame, mm) and ``quaternion_wxyz`` (normalised; zero refused) override the spec's
        ``[placement]``; the part not given is taken from it (identity rotation when it has none). A spec without
        ``[placement]`` needs ``position``. ``resolution`` (mm), ``unreachable`` (``"zero"`` | ``"exclude"``) and
        ``index`` override ``[evaluate]``, as the CLI's flags do.
        """

    def optimise(
        self,
        seed: int | None = None,
        budget: int | None = None,
        resolution: float | None = None,
        progress: Callable[[int, float], object] | None = None,
        unreachable: str | None = None,
        index: str | None = None,
    ) -> Optimisation:
        """Optimise the placement, as ``muplace optimise`` does (``seed``, ``budget``: the CLI's flags).

        ``progress(evaluations, best_mu_v)`` is called between generations — after the first one, at most every
        50 ms — with the evaluations so far (increasing) and the best objective of the current stage (μ_v,
        penalised while infeasible; it can step down when the search moves from the coarse sampling to a finer
        one). Its return value is ignored. If it raises, the search stops and the exception propagates. Ctrl-C
        (checked as often) stops the search with ``KeyboardInterrupt``. The GIL is released in between.
        """

    def evaluate_devices(
        self,
        resolution: float | None = None,
        unreachable: str | None = None,
        index: str | None = None,
    ) -> dict[str, Any]:
        """Evaluate a spec with several devices (``[[device]]`` entries) at its own mounts, as ``muplace
        evaluate`` does: the object of its ``--json`` (``objective``, ``value``, ``feasible``, ``message``,
        ``clearance``, ``devices``: one evaluation object per device with its ``name``, ``weight`` and
        ``min_reachable``). ``clearance`` is ``{"smallest_mm", "between", "required_mm", "intersecting"}``
        (``smallest_mm`` negative when bodies overlap), or None without two bodies to check. A one-device spec
        raises ``SpecError``. Releases the GIL."""

    def optimise_devices(
        self,
        seed: int | None = None,
        budget: int | None = None,
        resolution: float | None = None,
        progress: Callable[[int, float], object] | None = None,
        unreachable: str | None = None,
        index: str | None = None,
    ) -> dict[str, Any]:
        """Optimise every device's mount of a spec with several devices together, as ``muplace optimise`` does:
        the object of its ``--json`` (the keys of ``evaluate_devices`` for the best mounts, plus ``baseline``,
        ``optimiser`` and ``sensitivity`` per device). An infeasible setup is a report with ``feasible: False``
        and a ``message``, not an error. ``progress`` and Ctrl-C as for ``optimise``."""

    def compare(
        self,
        devices: Sequence[str] | None = None,
        seed: int | None = None,
        budget: int | None = None,
        resolution: float | None = None,
    ) -> dict[str, Any]:
        """Optimise the EW on each of ``devices`` (catalogue names; every catalogue device when None), in
        parallel, ranked by μ_v: the object of ``muplace compare --json`` (``spec``, ``index``, ``devices``: rows
        with ``rank``, ``device``, ``family``, ``title``, ``mu_v``, ``reachable_fraction``, ``feasible``,
        ``placement`` in that device's frame, ``evaluations``, ``seconds``). Releases the GIL."""

    def samples(self, resolution: float | None = None) -> _Float64Array:
        """The EW's sample points at ``resolution`` (default: the spec's), relative to the CG, EW axes, mm:
        ``(N, 3)``. ``Evaluation.sample_points`` are these, placed."""
