"""Configuration files and their strict loaders.

The files live in ``config/`` (source tree) or ``share/hga_pointing/config``
(colcon install); :func:`default_config_dir` finds them.

================  ==========================  ===============================
file              loader                      content
================  ==========================  ===============================
prior.yaml        :func:`load_prior`          Table 3 a priori (mean, 1-sigma,
                                              optional correlation)
truth.yaml        :func:`load_truth`          simulated hidden truth
schedule.yaml     :func:`load_schedule`       Table A1 calibrations, events
models.yaml       :func:`load_models`         noise, AGC, limit cycle, ...
mission.yaml      :func:`load_mission`        HGA clock/cone (keys named in
                                              :mod:`hga_pointing.model.mission`)
faults.yaml       :func:`load_faults`         injected faults in sim time
                                              (downlink outages)
================  ==========================  ===============================

Files use the memo's units with the unit in the key (``z4_mrad``,
``deadband_deg``); the loaders return SI (rad, s, rad^-1, dBm).

Strictness: malformed YAML, duplicated mapping keys, unknown keys, missing
required keys, wrong types (a bool is not a number; an int is fine where a
float is expected), non-finite numbers, values outside physical ranges,
sigma <= 0, a correlation matrix that is not symmetric, unit-diagonal and
positive definite, duplicated calibration numbers and decreasing days all
raise :class:`~hga_pointing.errors.ConfigError`, whose message names the
file and the key path, e.g.::

    config/prior.yaml: z4_mrad.sigma: must be > 0, got -1
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from hga_pointing.constants import (
    DEG,
    MAIN_LOBE_CALIBRATION_DB,
    MRAD,
    PRIMARY_ONLY_UNTIL_DAY,
    SECONDARY_ONLY_FROM_DAY,
    SECONDS_PER_DAY,
    Z11_PRIOR_VARIANCE_DBM2,
)
from hga_pointing.errors import ConfigError
from hga_pointing.model.error_model import N_PARAMS, PARAMETER_NAMES, PARAMETERS, Z11
from hga_pointing.model.frames import HgaMounting
from hga_pointing.model.mission import CLOCK_KEY, CONE_KEY, HGA_SECTION, MISSION_YAML_NAME
from hga_pointing.model.pointing import Solution

PACKAGE_NAME = "hga_pointing"

PRIOR_FILE = "prior.yaml"
TRUTH_FILE = "truth.yaml"
SCHEDULE_FILE = "schedule.yaml"
MODELS_FILE = "models.yaml"
MISSION_FILE = MISSION_YAML_NAME
FAULTS_FILE = "faults.yaml"

_UNIT_SUFFIX = {"mrad": "mrad", "rad^-1": "per_rad", "dBm": "dbm"}
"""Table 3 unit -> key suffix."""

PRIOR_KEYS: tuple[str, ...] = tuple(f"{p.name}_{_UNIT_SUFFIX[p.table_unit]}" for p in PARAMETERS)
"""``z1_mrad`` .. ``z9_mrad``, ``z10_per_rad``, ``z11_dbm``."""

TRUTH_GEOMETRIC_KEYS: tuple[str, ...] = PRIOR_KEYS[:Z11]
"""``z1_mrad`` .. ``z10_per_rad`` (z11 is per calibration)."""

SMALL_ANGLE_LIMIT_MRAD = 100.0
"""Largest |z1..z9| and sigma accepted: the error model is small-angle (Eq. 3)."""
Z10_MAX_PER_RAD = 1000.0
"""Largest k2 accepted (k2 ~ 91 rad^-1 gives the 0.9 deg half-beamwidth)."""
Z11_LIMIT_DBM = 50.0
"""Largest |z11 deviation| and sigma accepted, dBm."""


# --- finding the files ---------------------------------------------------------


def default_config_dir() -> Path:
    """The directory of the shipped configuration files.

    The source tree's ``<repo>/config`` (next to the package) if it holds
    ``prior.yaml``; else, when ``ament_index_python`` is importable, the
    installed ``share/hga_pointing/config``.

    Raises:
        ConfigError: neither is found.
    """
    source = Path(__file__).resolve().parent.parent / "config"
    if (source / PRIOR_FILE).is_file():
        return source
    installed = installed_config_dir()
    if installed is not None:
        return installed
    raise ConfigError(
        f"{source}: configuration directory not found (no {PRIOR_FILE} there, "
        "and no installed share/hga_pointing/config)"
    )


def installed_config_dir() -> Path | None:
    """``share/hga_pointing/config`` of the colcon install, if there is one."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        share = Path(get_package_share_directory(PACKAGE_NAME))
    except Exception:  # PackageNotFoundError, or no AMENT_PREFIX_PATH
        return None
    candidate = share / "config"
    return candidate if (candidate / PRIOR_FILE).is_file() else None


def default_path(file_name: str) -> Path:
    """``default_config_dir() / file_name``, e.g. ``default_path("prior.yaml")``."""
    return default_config_dir() / file_name


# --- strict YAML reading -------------------------------------------------------



class ResetPolicy(str, enum.Enum):
    """What the flip-flop throws away (Section V; ambiguous in the memo).

    NONE: nothing.
    COMPENSATION_ONLY: the filter state is untouched; the caller discards the
        gimbal compensation extrapolated from the primary solution (Fig. 9).
    COVARIANCE: chosen parameters get their a priori variances back and lose
        all correlations with the others.
    ALL: the whole covariance goes back to the a priori.
    In every case the mean is kept unless ``reset_mean`` is asked for.
    """

    NONE = "none"
    COMPENSATION_ONLY = "compensation_only"
    COVARIANCE = "covariance"
    ALL = "all"


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping key given twice (PyYAML keeps the last)."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicated key {key!r}", key_node.start_mark
            )
        seen.add(key)
    mapping: dict[Any, Any] = loader.construct_mapping(node, deep=deep)
    return mapping


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: malformed YAML: {exc}") from exc


@dataclass(frozen=True)
class _Where:
    """A file and a key path inside it, for error messages."""

    file: str
    keys: str = ""

    def child(self, key: object) -> _Where:
        return _Where(self.file, f"{self.keys}.{key}" if self.keys else str(key))

    def item(self, index: int) -> _Where:
        return _Where(self.file, f"{self.keys}[{index}]")

    def error(self, message: str) -> ConfigError:
        return ConfigError(f"{self.file}: {self.keys or '<top level>'}: {message}")


def _mapping(node: Any, where: _Where) -> Mapping[Any, Any]:
    if not isinstance(node, Mapping):
        raise where.error(f"must be a mapping, got {_describe(node)}")
    return node


def _check_keys(
    node: Mapping[Any, Any], where: _Where, required: Iterable[str], optional: Iterable[str] = ()
) -> None:
    required = tuple(required)
    allowed = required + tuple(optional)
    for key in node:
        if key not in allowed:
            raise where.child(key).error(f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in node:
            raise where.child(key).error("missing required key")


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _number(
    node: Any,
    where: _Where,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: bool = False,
) -> float:
    """A finite real number (int accepted, bool refused) inside the given range."""
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise where.error(f"must be a number, got {_describe(node)}")
    value = float(node)
    if not math.isfinite(value):
        raise where.error(f"must be finite, got {node!r}")
    if minimum is not None:
        if exclusive_minimum and not value > minimum:
            raise where.error(f"must be > {minimum:g}, got {node!r}")
        if not exclusive_minimum and not value >= minimum:
            raise where.error(f"must be >= {minimum:g}, got {node!r}")
    if maximum is not None and not value <= maximum:
        raise where.error(f"must be <= {maximum:g}, got {node!r}")
    return value


def _integer(node: Any, where: _Where, *, minimum: int | None = None) -> int:
    if not isinstance(node, int) or isinstance(node, bool):
        raise where.error(f"must be an integer, got {_describe(node)}")
    if minimum is not None and node < minimum:
        raise where.error(f"must be >= {minimum}, got {node!r}")
    return node


def _boolean(node: Any, where: _Where) -> bool:
    if not isinstance(node, bool):
        raise where.error(f"must be true or false, got {_describe(node)}")
    return node


def _choice(node: Any, where: _Where, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if not isinstance(node, str) or node not in choices:
        raise where.error(f"must be one of {' | '.join(choices)}, got {node!r}")
    return node


def _top_level(path: Path) -> tuple[Mapping[Any, Any], _Where]:
    where = _Where(str(path))
    return _mapping(_read_yaml(path), where), where


# --- prior.yaml ----------------------------------------------------------------


@dataclass(frozen=True)
class _Limits:
    """Physical range of a parameter value and its sigma, in the file's unit."""

    value_min: float
    value_max: float
    value_exclusive_min: bool
    sigma_max: float


def _limits(table_unit: str) -> _Limits:
    if table_unit == "mrad":
        return _Limits(-SMALL_ANGLE_LIMIT_MRAD, SMALL_ANGLE_LIMIT_MRAD, False, SMALL_ANGLE_LIMIT_MRAD)
    if table_unit == "rad^-1":
        return _Limits(0.0, Z10_MAX_PER_RAD, True, Z10_MAX_PER_RAD)
    return _Limits(-Z11_LIMIT_DBM, Z11_LIMIT_DBM, False, Z11_LIMIT_DBM)


def load_prior(path: Path | str | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read the a priori (Table 3) and convert it to SI.

    Args:
        path: the prior file; default ``config/prior.yaml``.

    Returns:
        ``(mean_si, cov_si)``: shape (11,) and (11, 11); z1..z9 in rad, z10 in
        rad^-1, z11 in dBm (a deviation from the predicted link level).
        Without a ``correlation`` key the covariance is diagonal.

    Raises:
        ConfigError: see the module docstring.
    """
    prior_path = Path(path) if path is not None else default_path(PRIOR_FILE)
    doc, where = _top_level(prior_path)
    _check_keys(doc, where, PRIOR_KEYS, ("correlation",))
    mean_table = np.empty(N_PARAMS)
    sigma_table = np.empty(N_PARAMS)
    for index, (key, info) in enumerate(zip(PRIOR_KEYS, PARAMETERS, strict=True)):
        entry_where = where.child(key)
        entry = _mapping(doc[key], entry_where)
        _check_keys(entry, entry_where, ("value", "sigma"))
        limits = _limits(info.table_unit)
        mean_table[index] = _number(
            entry["value"], entry_where.child("value"),
            minimum=limits.value_min, maximum=limits.value_max,
            exclusive_minimum=limits.value_exclusive_min,
        )
        sigma_table[index] = _number(
            entry["sigma"], entry_where.child("sigma"),
            minimum=0.0, maximum=limits.sigma_max, exclusive_minimum=True,
        )
    correlation = (
        _correlation(doc["correlation"], where.child("correlation"))
        if "correlation" in doc
        else np.eye(N_PARAMS)
    )
    scale = np.array([p.si_per_table_unit for p in PARAMETERS])
    sigma_si = sigma_table * scale
    return mean_table * scale, correlation * np.outer(sigma_si, sigma_si)


CORRELATION_SYMMETRY_TOLERANCE = 1e-9
"""Largest |rho_ij - rho_ji| accepted as symmetric."""


def _correlation(node: Any, where: _Where) -> NDArray[np.float64]:
    if not isinstance(node, list) or len(node) != N_PARAMS:
        raise where.error(f"must be a list of {N_PARAMS} rows, got {_describe(node)}")
    matrix = np.empty((N_PARAMS, N_PARAMS))
    for i, row in enumerate(node):
        row_where = where.item(i)
        if not isinstance(row, list) or len(row) != N_PARAMS:
            raise row_where.error(f"must be a list of {N_PARAMS} numbers, got {_describe(row)}")
        for j, cell in enumerate(row):
            matrix[i, j] = _number(cell, row_where.item(j), minimum=-1.0, maximum=1.0)
    for i in range(N_PARAMS):
        if matrix[i, i] != 1.0:
            raise where.item(i).item(i).error(f"diagonal must be 1, got {matrix[i, i]!r}")
        for j in range(i + 1, N_PARAMS):
            if abs(matrix[i, j] - matrix[j, i]) > CORRELATION_SYMMETRY_TOLERANCE:
                raise where.item(i).item(j).error(
                    f"not symmetric: {matrix[i, j]!r} here, {matrix[j, i]!r} at [{j}][{i}]"
                )
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        smallest = float(np.linalg.eigvalsh(matrix)[0])
        raise where.error(
            f"not positive definite (smallest eigenvalue {smallest:.3g})"
        ) from None
    return matrix


# --- truth.yaml ----------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Truth:
    """The hidden truth of a simulated campaign (``config/truth.yaml``).

    Attributes:
        z_si: (11,) SI parameter vector; ``z_si[10]`` (z11) is 0.0 here, as z11
            is a per-calibration offset: use :meth:`z_for_calibration`.
        z11_offset_dbm: calibration number -> z11 offset, dBm, a deviation from
            the predicted link level; calibrations missing here are drawn.
        z11_offset_sigma_dbm: 1-sigma of a drawn offset, dBm.
    """

    z_si: NDArray[np.float64]
    z11_offset_dbm: Mapping[int, float] = field(default_factory=dict)
    z11_offset_sigma_dbm: float = math.sqrt(Z11_PRIOR_VARIANCE_DBM2)

    def z11_offset_for(self, calibration: int, rng: np.random.Generator | None = None) -> float:
        """The z11 offset of one calibration: from the file, else drawn from ``rng``.

        Raises:
            ConfigError: the offset is not in the file and no ``rng`` was given.
        """
        if calibration in self.z11_offset_dbm:
            return float(self.z11_offset_dbm[calibration])
        if rng is None:
            raise ConfigError(
                f"truth: z11_offset_dbm.{calibration}: not in the file; pass a numpy "
                "Generator to draw it"
            )
        return float(rng.normal(0.0, self.z11_offset_sigma_dbm))

    def with_offsets_drawn(self, calibrations: Iterable[int], rng: np.random.Generator) -> Truth:
        """A copy with every missing offset of ``calibrations`` drawn, in ascending number order."""
        offsets = dict(self.z11_offset_dbm)
        for number in sorted(set(calibrations)):
            if number not in offsets:
                offsets[number] = float(rng.normal(0.0, self.z11_offset_sigma_dbm))
        return Truth(self.z_si, offsets, self.z11_offset_sigma_dbm)

    def z_for_calibration(self, calibration: int, rng: np.random.Generator | None = None) -> NDArray[np.float64]:
        """(11,) SI vector for one calibration, z11 = that calibration's offset."""
        z = np.array(self.z_si, dtype=float)
        z[Z11] = self.z11_offset_for(calibration, rng)
        return z


def load_truth(path: Path | str | None = None) -> Truth:
    """Read a truth file; keys it leaves out take the shipped ``config/truth.yaml`` values.

    Keys: ``z1_mrad`` .. ``z9_mrad``, ``z10_per_rad``, ``z11_offset_dbm``
    (mapping calibration number -> dBm) and ``z11_offset_sigma_dbm``.  The
    shipped file itself must give z1..z10.  A ``z11_offset_dbm`` given in the
    file replaces the shipped mapping as a whole.

    Raises:
        ConfigError: see the module docstring.
    """
    shipped = default_path(TRUTH_FILE)
    truth_path = Path(path) if path is not None else shipped
    base = None if _same_file(truth_path, shipped) else _parse_truth(shipped, base=None)
    return _parse_truth(truth_path, base=base)


def _same_file(first: Path, second: Path) -> bool:
    try:
        return first.resolve() == second.resolve()
    except OSError:
        return False


def _parse_truth(path: Path, base: Truth | None) -> Truth:
    doc, where = _top_level(path)
    required = TRUTH_GEOMETRIC_KEYS if base is None else ()
    optional = ("z11_offset_dbm", "z11_offset_sigma_dbm") + (() if base is None else TRUTH_GEOMETRIC_KEYS)
    _check_keys(doc, where, required, optional)
    z_si = np.zeros(N_PARAMS) if base is None else np.array(base.z_si, dtype=float)
    for index, key in enumerate(TRUTH_GEOMETRIC_KEYS):
        if key in doc:
            limits = _limits(PARAMETERS[index].table_unit)
            value = _number(
                doc[key], where.child(key), minimum=limits.value_min, maximum=limits.value_max,
                exclusive_minimum=limits.value_exclusive_min,
            )
            z_si[index] = value * PARAMETERS[index].si_per_table_unit
    z_si[Z11] = 0.0
    offsets = dict(base.z11_offset_dbm) if base is not None else {}
    if "z11_offset_dbm" in doc:
        offsets = _z11_offsets(doc["z11_offset_dbm"], where.child("z11_offset_dbm"))
    sigma = math.sqrt(Z11_PRIOR_VARIANCE_DBM2) if base is None else base.z11_offset_sigma_dbm
    if "z11_offset_sigma_dbm" in doc:
        sigma = _number(
            doc["z11_offset_sigma_dbm"], where.child("z11_offset_sigma_dbm"),
            minimum=0.0, maximum=Z11_LIMIT_DBM, exclusive_minimum=True,
        )
    z_si.setflags(write=False)
    return Truth(z_si=z_si, z11_offset_dbm=offsets, z11_offset_sigma_dbm=sigma)


def _z11_offsets(node: Any, where: _Where) -> dict[int, float]:
    mapping = _mapping(node, where)
    offsets: dict[int, float] = {}
    for key, value in mapping.items():
        key_where = where.child(key)
        number = _integer(key, key_where, minimum=1)
        offsets[number] = _number(value, key_where, minimum=-Z11_LIMIT_DBM, maximum=Z11_LIMIT_DBM)
    return offsets


# --- schedule.yaml -------------------------------------------------------------


class Pattern(enum.Enum):
    """Calibration slew pattern (Section IV)."""

    INITIAL_BOX = "initial_box"
    """Fig. 5: ten slews round a box, with set-up slews against internal backlash."""
    REVISED_BACKLASH = "revised_backlash"
    """Figs. 6-7: one-sided approach, also measures the external backlash."""


@dataclass(frozen=True)
class Calibration:
    """One row of Table A1.

    Attributes:
        number: the memo's calibration number (1, 2, 4, 5, 7, ...).
        day_from_launch: days from launch (1973 day 307).
        solution: gimbal solution used.
        pattern: slew pattern.
    """

    number: int
    day_from_launch: float
    solution: Solution
    pattern: Pattern

    @property
    def time_from_launch_s(self) -> float:
        """Seconds from launch."""
        return self.day_from_launch * SECONDS_PER_DAY


@dataclass(frozen=True)
class MissionEvents:
    """Mission events of Table A1 and Section II, days from launch."""

    launch_day: float
    venus_day: float
    flip_flop_day: float
    mercury_day: float


@dataclass(frozen=True)
class Schedule:
    """The calibration schedule (Table A1)."""

    calibrations: tuple[Calibration, ...]
    events: MissionEvents

    @property
    def numbers(self) -> tuple[int, ...]:
        """Calibration numbers in schedule order."""
        return tuple(c.number for c in self.calibrations)

    def calibration(self, number: int) -> Calibration:
        """The calibration with this number.

        Raises:
            ConfigError: no such calibration.
        """
        for calibration in self.calibrations:
            if calibration.number == number:
                return calibration
        raise ConfigError(f"schedule: calibrations: no calibration number {number} (have {self.numbers})")


SCHEDULE_MAX_DAY = 1000.0
"""Latest day accepted (the memo's mission ends at Mercury, day 147)."""
_EVENT_KEYS = ("launch", "venus", "flip_flop", "mercury")
_CALIBRATION_KEYS = ("number", "day_from_launch", "solution", "pattern")


def load_schedule(path: Path | str | None = None) -> Schedule:
    """Read the calibration schedule (Table A1).

    Raises:
        ConfigError: see the module docstring; also a solution impossible on
            its day (primary only before day 75, secondary only after day 135,
            Section II), ``launch`` not 0, or a flip-flop outside days 75..135.
    """
    schedule_path = Path(path) if path is not None else default_path(SCHEDULE_FILE)
    doc, where = _top_level(schedule_path)
    _check_keys(doc, where, ("calibrations", "events"))
    events = _events(doc["events"], where.child("events"))
    node = doc["calibrations"]
    cal_where = where.child("calibrations")
    if not isinstance(node, list) or not node:
        raise cal_where.error(f"must be a non-empty list, got {_describe(node)}")
    calibrations: list[Calibration] = []
    for index, entry in enumerate(node):
        calibration = _calibration(entry, cal_where.item(index))
        previous = calibrations[-1] if calibrations else None
        if calibration.number in {c.number for c in calibrations}:
            raise cal_where.item(index).child("number").error(
                f"duplicated calibration number {calibration.number}"
            )
        if previous is not None and calibration.day_from_launch < previous.day_from_launch:
            raise cal_where.item(index).child("day_from_launch").error(
                f"days must be non-decreasing, got {calibration.day_from_launch:g} after "
                f"{previous.day_from_launch:g} (calibration {previous.number})"
            )
        calibrations.append(calibration)
    return Schedule(calibrations=tuple(calibrations), events=events)


def _calibration(node: Any, where: _Where) -> Calibration:
    entry = _mapping(node, where)
    _check_keys(entry, where, _CALIBRATION_KEYS)
    number = _integer(entry["number"], where.child("number"), minimum=1)
    day = _number(entry["day_from_launch"], where.child("day_from_launch"), minimum=0.0, maximum=SCHEDULE_MAX_DAY)
    solution = Solution(_choice(entry["solution"], where.child("solution"), (s.value for s in Solution)))
    pattern = Pattern(_choice(entry["pattern"], where.child("pattern"), (p.value for p in Pattern)))
    if day < PRIMARY_ONLY_UNTIL_DAY and solution is not Solution.PRIMARY:
        raise where.child("solution").error(
            f"only the primary solution is possible before day {PRIMARY_ONLY_UNTIL_DAY:g}, "
            f"got {solution.value} on day {day:g}"
        )
    if day > SECONDARY_ONLY_FROM_DAY and solution is not Solution.SECONDARY:
        raise where.child("solution").error(
            f"only the secondary solution is possible after day {SECONDARY_ONLY_FROM_DAY:g}, "
            f"got {solution.value} on day {day:g}"
        )
    return Calibration(number=number, day_from_launch=day, solution=solution, pattern=pattern)


def _events(node: Any, where: _Where) -> MissionEvents:
    entry = _mapping(node, where)
    _check_keys(entry, where, _EVENT_KEYS)
    days = {
        key: _number(entry[key], where.child(key), minimum=0.0, maximum=SCHEDULE_MAX_DAY) for key in _EVENT_KEYS
    }
    if days["launch"] != 0.0:
        raise where.child("launch").error(f"must be 0 (days count from launch), got {entry['launch']!r}")
    if not PRIMARY_ONLY_UNTIL_DAY <= days["flip_flop"] <= SECONDARY_ONLY_FROM_DAY:
        raise where.child("flip_flop").error(
            f"must lie between day {PRIMARY_ONLY_UNTIL_DAY:g} and day {SECONDARY_ONLY_FROM_DAY:g} "
            f"(Section II), got {entry['flip_flop']!r}"
        )
    if not days["venus"] < days["mercury"]:
        raise where.child("mercury").error(
            f"must come after venus (day {days['venus']:g}), got {entry['mercury']!r}"
        )
    return MissionEvents(days["launch"], days["venus"], days["flip_flop"], days["mercury"])


# --- faults.yaml ---------------------------------------------------------------


@dataclass(frozen=True)
class DownlinkOutage:
    """A window of sim time in which the ground hears nothing of the spacecraft.

    The spacecraft goes on (attitude control, the APS, the truth); its
    telemetry and the station's AGC averages of the window are lost.

    Attributes:
        start_s: sim time the outage begins, s from launch.
        end_s: sim time it ends (exclusive), s from launch.
    """

    start_s: float
    end_s: float


@dataclass(frozen=True)
class Faults:
    """Faults injected in sim time (``config/faults.yaml``): hidden from the ground.

    Attributes:
        downlink_outages: non-overlapping outages, in time order.
    """

    downlink_outages: tuple[DownlinkOutage, ...] = ()


MAX_OUTAGE_S = 86400.0
"""Longest downlink outage accepted, s (a day: longer is not a calibration fault)."""


def load_faults(path: Path | str | None = None) -> Faults:
    """Read the injected faults: ``downlink_outages``, a list of
    ``{start_days_from_launch, duration_s}``, in time order and not overlapping.

    Raises:
        ConfigError: see the module docstring; also outages out of order or overlapping.
    """
    faults_path = Path(path) if path is not None else default_path(FAULTS_FILE)
    doc, where = _top_level(faults_path)
    _check_keys(doc, where, ("downlink_outages",))
    node, list_where = doc["downlink_outages"], where.child("downlink_outages")
    if not isinstance(node, list):
        raise list_where.error(f"must be a list (empty for none), got {_describe(node)}")
    outages: list[DownlinkOutage] = []
    for index, entry in enumerate(node):
        item = list_where.item(index)
        _check_keys(_mapping(entry, item), item, ("start_days_from_launch", "duration_s"))
        start_days = _number(entry["start_days_from_launch"], item.child("start_days_from_launch"),
                             minimum=0.0, maximum=SCHEDULE_MAX_DAY)
        duration_s = _number(entry["duration_s"], item.child("duration_s"), minimum=0.0, maximum=MAX_OUTAGE_S,
                             exclusive_minimum=True)
        start_s = start_days * SECONDS_PER_DAY
        if outages and start_s < outages[-1].end_s:
            raise item.child("start_days_from_launch").error(
                f"must not begin before the previous outage ends (day {outages[-1].end_s / SECONDS_PER_DAY:g}), "
                f"got {start_days:g}")
        outages.append(DownlinkOutage(start_s, start_s + duration_s))
    return Faults(tuple(outages))


# --- models.yaml ---------------------------------------------------------------


@dataclass(frozen=True)
class MeasurementNoise:
    """Signal-strength noise, dB 1-sigma (Sections II and III)."""

    antenna_noise_db: float
    pattern_residual_db: float

    @property
    def total_db(self) -> float:
        """Root-sum-square of the two."""
        return math.hypot(self.antenna_noise_db, self.pattern_residual_db)


@dataclass(frozen=True)
class AgcSettings:
    """DSS-14 AGC (Sections II and IV, Fig. 8); fields of :class:`hga_pointing.model.agc.AgcConfig`."""

    step_s: float
    averaging_s: float
    delay_s: float
    damping_ratio: float
    overshoot_duration_s: float
    scale_factor_ratio: float
    scale_reference_dbm: float
    quantisation_step_db: float
    threshold_dbm: float


@dataclass(frozen=True)
class TransientRejection:
    """Transient rejection (Section IV); fields of :class:`hga_pointing.sequencing.transients.TransientConfig`."""

    pre_margin_s: float
    post_margin_s: float
    jump_sigmas: float
    settle_sigmas: float
    pre_samples: int
    post_samples: int


@dataclass(frozen=True)
class AxisTriple:
    """A value per attitude axis."""

    pitch: float
    yaw: float
    roll: float

    def as_array(self) -> NDArray[np.float64]:
        """(pitch, yaw, roll)."""
        return np.array([self.pitch, self.yaw, self.roll])


@dataclass(frozen=True)
class LimitCycleSettings:
    """Attitude-control limit cycle (Sections II and V), SI.

    Per axis this is :class:`hga_pointing.model.attitude.LimitCycleConfig`
    (deadband_rad, disturbance_accel_rad_per_s2 = disturbance,
    rate_after_firing_rad_per_s = jet rate).
    """

    deadband_rad: float
    jet_rate_rad_per_s: AxisTriple
    disturbance_rad_per_s2: AxisTriple


@dataclass(frozen=True)
class BacklashSettings:
    """Actuator-internal and structural backlash, total width per axis (Section V), rad."""

    internal_rad: float
    structural_boom_rad: float
    structural_dish_rad: float

    @property
    def total_boom_rad(self) -> float:
        """Internal + structural, boom."""
        return self.internal_rad + self.structural_boom_rad

    @property
    def total_dish_rad(self) -> float:
        """Internal + structural, dish."""
        return self.internal_rad + self.structural_dish_rad


@dataclass(frozen=True)
class BoresightSettings:
    """S-band boresight direction relative to X in frame G: zeta_S ~ (x, y, 1), rad."""

    s_band_offset_x_rad: float
    s_band_offset_y_rad: float

    @property
    def s_band_separation_rad(self) -> float:
        """Angle between the S- and X-band boresights."""
        return math.atan(math.hypot(self.s_band_offset_x_rad, self.s_band_offset_y_rad))


@dataclass(frozen=True)
class LinkSettings:
    """Band constants of :class:`hga_pointing.model.link.LinkModel`, dBm."""

    x_band_constant_dbm: float
    s_band_constant_dbm: float


@dataclass(frozen=True)
class FilterSettings:
    """Estimator settings."""

    gate_sigma: float
    iterations: int
    backlash_allowance_boom_rad: float
    backlash_allowance_dish_rad: float


@dataclass(frozen=True)
class AcquisitionSettings:
    """Earth acquisition search (:mod:`hga_pointing.sequencing.acquisition`), SI."""

    enabled: bool
    extent_rad: float
    step_rad: float
    dwell_s: float
    settle_s: float
    level_sigmas: float
    confirm_db: float


@dataclass(frozen=True)
class FlipFlopReset:
    """Flip-flop reset policy and, for ``covariance``, the parameters re-inflated."""

    policy: ResetPolicy
    covariance_parameters: tuple[str, ...]

    @property
    def covariance_indices(self) -> tuple[int, ...]:
        """Indices into z of :attr:`covariance_parameters`."""
        return tuple(PARAMETER_NAMES.index(name) for name in self.covariance_parameters)


@dataclass(frozen=True)
class ProfileSettings:
    """HGA command profile (Section V, Fig. 12), SI."""

    s_band_fit_tolerance_rad: float
    s_band_max_step_boom_rad: float
    s_band_max_step_dish_rad: float
    x_band_updates_per_pass: int
    x_band_profile_and_update_rad: float


@dataclass(frozen=True)
class BudgetSettings:
    """Worst-case budget options (Table 4); see :mod:`hga_pointing.estimation.budget`."""

    structural_backlash_remaining_boom: float
    structural_backlash_remaining_dish: float
    map_gimbal_terms_to_geometry: bool


@dataclass(frozen=True)
class Models:
    """Everything in ``config/models.yaml``, in SI."""

    measurement_noise: MeasurementNoise
    agc: AgcSettings
    transient_rejection: TransientRejection
    limit_cycle: LimitCycleSettings
    backlash: BacklashSettings
    boresight: BoresightSettings
    link: LinkSettings
    filter: FilterSettings
    acquisition: AcquisitionSettings
    flip_flop_reset: FlipFlopReset
    profile: ProfileSettings
    budget: BudgetSettings


MAX_ANGLE_DEG = 5.0
"""Largest deadband, backlash, step or tolerance accepted, deg."""
MAX_OFFSET_MRAD = 50.0
"""Largest S-band boresight offset component accepted, mrad."""
MAX_RATE_URAD_PER_S = 1.0e4
"""Largest jet rate accepted, microrad/s (0.57 deg/s)."""
MAX_ACCEL_URAD_PER_S2 = 10.0
"""Largest disturbance acceleration accepted, microrad/s^2."""
MAX_SEARCH_DEG = 30.0
"""Largest acquisition search extent accepted, deg."""
MICRORAD_PER_RAD = 1.0e6
MAX_NOISE_DB = 10.0
MAX_TIME_S = 180.0
"""No AGC time constant or rejection window may exceed the 3-minute slew spacing."""
LINK_CONSTANT_RANGE_DBM = (0.0, 300.0)
LEVEL_RANGE_DBM = (-300.0, 0.0)
"""Received levels accepted (reference and threshold), dBm."""


def _section(
    doc: Mapping[Any, Any], where: _Where, name: str, keys: tuple[str, ...]
) -> tuple[Mapping[Any, Any], _Where]:
    section_where = where.child(name)
    section = _mapping(doc[name], section_where)
    _check_keys(section, section_where, keys)
    return section, section_where


def _fields(
    section: Mapping[Any, Any], where: _Where, specs: Mapping[str, Callable[[Any, _Where], Any]]
) -> dict[str, Any]:
    return {key: parse(section[key], where.child(key)) for key, parse in specs.items()}


def _ranged(
    scale: float, minimum: float | None, maximum: float | None, exclusive_minimum: bool = False
) -> Callable[[Any, _Where], float]:
    def parse(node: Any, where: _Where) -> float:
        return scale * _number(node, where, minimum=minimum, maximum=maximum, exclusive_minimum=exclusive_minimum)

    return parse


def _axis_triple(units_per_rad: float, limit: float, *, positive: bool) -> Callable[[Any, _Where], AxisTriple]:
    def parse(node: Any, where: _Where) -> AxisTriple:
        triple = _mapping(node, where)
        _check_keys(triple, where, ("pitch", "yaw", "roll"))
        lower = 0.0 if positive else -limit
        values = {
            axis: _number(triple[axis], where.child(axis), minimum=lower, maximum=limit,
                          exclusive_minimum=positive) / units_per_rad
            for axis in ("pitch", "yaw", "roll")
        }
        return AxisTriple(**values)

    return parse


def _parameter_list(node: Any, where: _Where) -> tuple[str, ...]:
    if not isinstance(node, list):
        raise where.error(f"must be a list of parameter names, got {_describe(node)}")
    names: list[str] = []
    for index, name in enumerate(node):
        item_where = where.item(index)
        _choice(name, item_where, PARAMETER_NAMES)
        if name in names:
            raise item_where.error(f"duplicated parameter {name}")
        names.append(name)
    return tuple(names)


_MODEL_SECTIONS: dict[str, dict[str, Callable[[Any, _Where], Any]]] = {
    "measurement_noise": {
        "antenna_noise_db": _ranged(1.0, 0.0, MAX_NOISE_DB),
        "pattern_residual_db": _ranged(1.0, 0.0, MAX_NOISE_DB),
    },
    "agc": {
        "step_s": _ranged(1.0, 0.0, MAX_TIME_S, exclusive_minimum=True),
        "averaging_s": _ranged(1.0, 0.0, MAX_TIME_S, exclusive_minimum=True),
        "delay_s": _ranged(1.0, 0.0, MAX_TIME_S),
        "damping_ratio": _ranged(1.0, 0.0, 1.0, exclusive_minimum=True),
        "overshoot_duration_s": _ranged(1.0, 0.0, MAX_TIME_S, exclusive_minimum=True),
        "scale_factor_ratio": _ranged(1.0, 0.5, 2.0),
        "scale_reference_dbm": _ranged(1.0, *LEVEL_RANGE_DBM),
        "quantisation_step_db": _ranged(1.0, 0.0, MAX_NOISE_DB),
        "threshold_dbm": _ranged(1.0, *LEVEL_RANGE_DBM),
    },
    "transient_rejection": {
        "pre_margin_s": _ranged(1.0, 0.0, MAX_TIME_S),
        "post_margin_s": _ranged(1.0, 0.0, MAX_TIME_S),
        "jump_sigmas": _ranged(1.0, 0.0, None, exclusive_minimum=True),
        "settle_sigmas": _ranged(1.0, 0.0, None, exclusive_minimum=True),
        "pre_samples": lambda node, where: _integer(node, where, minimum=0),
        "post_samples": lambda node, where: _integer(node, where, minimum=0),
    },
    "limit_cycle": {
        "deadband_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG, exclusive_minimum=True),
        "jet_rate_urad_per_s": _axis_triple(MICRORAD_PER_RAD, MAX_RATE_URAD_PER_S, positive=True),
        "disturbance_urad_per_s2": _axis_triple(MICRORAD_PER_RAD, MAX_ACCEL_URAD_PER_S2, positive=False),
    },
    "backlash": {
        "internal_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "structural_boom_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "structural_dish_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
    },
    "boresight": {
        "s_band_offset_x_mrad": _ranged(MRAD, -MAX_OFFSET_MRAD, MAX_OFFSET_MRAD),
        "s_band_offset_y_mrad": _ranged(MRAD, -MAX_OFFSET_MRAD, MAX_OFFSET_MRAD),
    },
    "link": {
        "x_band_constant_dbm": _ranged(1.0, *LINK_CONSTANT_RANGE_DBM),
        "s_band_constant_dbm": _ranged(1.0, *LINK_CONSTANT_RANGE_DBM),
    },
    "filter": {
        "gate_sigma": _ranged(1.0, 0.0, None, exclusive_minimum=True),
        "iterations": lambda node, where: _integer(node, where, minimum=1),
        "backlash_allowance_boom_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "backlash_allowance_dish_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
    },
    "acquisition": {
        "enabled": _boolean,
        "extent_deg": _ranged(DEG, 0.0, MAX_SEARCH_DEG, exclusive_minimum=True),
        "step_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG, exclusive_minimum=True),
        "dwell_s": _ranged(1.0, 0.0, MAX_TIME_S, exclusive_minimum=True),
        "settle_s": _ranged(1.0, 0.0, MAX_TIME_S),
        "level_sigmas": _ranged(1.0, 0.0, 10.0),
        "confirm_db": _ranged(1.0, 0.0, -MAIN_LOBE_CALIBRATION_DB, exclusive_minimum=True),
    },
    "flip_flop_reset": {
        "policy": lambda node, where: ResetPolicy(_choice(node, where, (p.value for p in ResetPolicy))),
        "covariance_parameters": _parameter_list,
    },
    "profile": {
        "s_band_fit_tolerance_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "s_band_max_step_boom_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "s_band_max_step_dish_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
        "x_band_updates_per_pass": lambda node, where: _integer(node, where, minimum=1),
        "x_band_profile_and_update_deg": _ranged(DEG, 0.0, MAX_ANGLE_DEG),
    },
    "budget": {
        "structural_backlash_remaining_boom": _ranged(1.0, 0.0, 1.0),
        "structural_backlash_remaining_dish": _ranged(1.0, 0.0, 1.0),
        "map_gimbal_terms_to_geometry": _boolean,
    },
}
"""Section -> key -> parser (validates in the file's unit, returns SI)."""

_SI_FIELD_NAMES = {
    "deadband_deg": "deadband_rad",
    "jet_rate_urad_per_s": "jet_rate_rad_per_s",
    "disturbance_urad_per_s2": "disturbance_rad_per_s2",
    "internal_deg": "internal_rad",
    "structural_boom_deg": "structural_boom_rad",
    "structural_dish_deg": "structural_dish_rad",
    "s_band_offset_x_mrad": "s_band_offset_x_rad",
    "s_band_offset_y_mrad": "s_band_offset_y_rad",
    "s_band_fit_tolerance_deg": "s_band_fit_tolerance_rad",
    "s_band_max_step_boom_deg": "s_band_max_step_boom_rad",
    "s_band_max_step_dish_deg": "s_band_max_step_dish_rad",
    "x_band_profile_and_update_deg": "x_band_profile_and_update_rad",
    "backlash_allowance_boom_deg": "backlash_allowance_boom_rad",
    "backlash_allowance_dish_deg": "backlash_allowance_dish_rad",
    "extent_deg": "extent_rad",
    "step_deg": "step_rad",
}
"""File key (human unit) -> dataclass field (SI) where they differ."""

_SECTION_CLASSES: dict[str, type] = {
    "measurement_noise": MeasurementNoise,
    "agc": AgcSettings,
    "transient_rejection": TransientRejection,
    "limit_cycle": LimitCycleSettings,
    "backlash": BacklashSettings,
    "boresight": BoresightSettings,
    "link": LinkSettings,
    "filter": FilterSettings,
    "acquisition": AcquisitionSettings,
    "flip_flop_reset": FlipFlopReset,
    "profile": ProfileSettings,
    "budget": BudgetSettings,
}


def load_models(path: Path | str | None = None) -> Models:
    """Read the model settings; every section and key is required.

    Returns:
        :class:`Models`, nested frozen dataclasses in SI (deg, mrad, microrad -> rad).

    Raises:
        ConfigError: see the module docstring; also a ``covariance`` reset
            policy with an empty parameter list.
    """
    models_path = Path(path) if path is not None else default_path(MODELS_FILE)
    doc, where = _top_level(models_path)
    _check_keys(doc, where, tuple(_MODEL_SECTIONS))
    sections: dict[str, Any] = {}
    for name, specs in _MODEL_SECTIONS.items():
        section, section_where = _section(doc, where, name, tuple(specs))
        values = _fields(section, section_where, specs)
        sections[name] = _SECTION_CLASSES[name](**{_SI_FIELD_NAMES.get(k, k): v for k, v in values.items()})
    reset: FlipFlopReset = sections["flip_flop_reset"]
    if reset.policy is ResetPolicy.COVARIANCE and not reset.covariance_parameters:
        raise where.child("flip_flop_reset").child("covariance_parameters").error(
            "must name at least one parameter when policy is covariance"
        )
    return Models(**sections)


# --- mission.yaml --------------------------------------------------------------


def load_mission(path: Path | str | None = None) -> HgaMounting:
    """Read the HGA mounting (``hga.clock_alpha_deg``, ``hga.cone_beta_deg``) of ``mission.yaml``.

    The one reader of the file (:mod:`hga_pointing.model.mission` names its
    keys; other sections may be added); it checks only the ``hga`` section (both keys required,
    numbers, clock in [-360, 360] deg, cone in [0, 180] deg), and refuses
    malformed YAML and duplicated keys.

    Raises:
        ConfigError: naming the file and key.
    """
    mission_path = Path(path) if path is not None else default_path(MISSION_FILE)
    doc, where = _top_level(mission_path)
    if HGA_SECTION not in doc:
        raise where.child(HGA_SECTION).error("missing required key")
    hga_where = where.child(HGA_SECTION)
    hga = _mapping(doc[HGA_SECTION], hga_where)
    for key in (CLOCK_KEY, CONE_KEY):
        if key not in hga:
            raise hga_where.child(key).error("missing required key")
    clock_deg = _number(hga[CLOCK_KEY], hga_where.child(CLOCK_KEY), minimum=-360.0, maximum=360.0)
    cone_deg = _number(hga[CONE_KEY], hga_where.child(CONE_KEY), minimum=0.0, maximum=180.0)
    return HgaMounting(clock_alpha_rad=clock_deg * DEG, cone_beta_rad=cone_deg * DEG)
