"""``prior.yaml`` and ``truth.yaml``: values of the error-model parameters z1..z11.

:func:`load_prior` reads the a priori of Table 3 (mean, 1-sigma, optional
correlation); :func:`load_truth` the hidden truth of a simulated campaign.
Both files give z1..z9 in mrad and z10 in rad^-1 and are returned in SI.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config.paths import PRIOR_FILE, TRUTH_FILE, default_path
from hga_pointing.config.yaml_reading import _check_keys, _describe, _integer, _mapping, _number, _top_level, _Where
from hga_pointing.constants import Z11_PRIOR_VARIANCE_DBM2
from hga_pointing.errors import ConfigError
from hga_pointing.model.error_model import N_PARAMS, PARAMETERS, Z11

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
        ConfigError: see :mod:`hga_pointing.config`.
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
        ConfigError: see :mod:`hga_pointing.config`.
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
