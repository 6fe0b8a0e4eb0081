"""``models.yaml``: noise, AGC, transient rejection, limit cycle, backlash and the other model settings.

Every section and key is required; the file gives angles in deg, mrad or
microrad and :func:`load_models` returns nested frozen dataclasses in SI.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing.config.paths import MODELS_FILE, default_path
from hga_pointing.config.yaml_reading import (
    _boolean,
    _check_keys,
    _choice,
    _describe,
    _integer,
    _mapping,
    _number,
    _top_level,
    _Where,
)
from hga_pointing.constants import DEG, MAIN_LOBE_CALIBRATION_DB, MRAD
from hga_pointing.model.error_model import PARAMETER_NAMES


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
        ConfigError: see :mod:`hga_pointing.config`; also a ``covariance`` reset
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
