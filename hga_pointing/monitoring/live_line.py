"""The one-line live summary of a calibration (what ``hga-monitor`` prints).

Built from the latest ``CalibrationStatus``, ``CalibrationEstimate`` and
X-band ``AgcMeasurement`` a monitor received, read by field name (any
object with the hga_msgs fields will do)::

    cal 4 (2/9) PATTERN pt 12/40 | samples 318 used 3 rej | X -131.25 dBm | z7 +1.500+/-0.250 z9 -0.300+/-0.410 mrad

Parameters are shown in the units of the memo's Table 3 (mrad for z1..z9),
value then 1-sigma, as the estimate carries them; nothing is recomputed.
A part not received yet shows ``--``.  Pure Python.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from hga_pointing.model.error_model import PARAMETER_NAMES, PARAMETERS, Z10, Z11

DEFAULT_PARAMETERS: tuple[str, ...] = ("z7", "z8", "z9")
"""Shown by default: the antenna-side terms that the pattern calibrates."""
MISSING = "--"
PHASE_PREFIX = "PHASE_"


def phase_names(status_class: Any) -> dict[int, str]:
    """Phase number -> name, from the ``PHASE_*`` constants of a CalibrationStatus class."""
    return {int(getattr(status_class, name)): name[len(PHASE_PREFIX):]
            for name in dir(status_class) if name.startswith(PHASE_PREFIX)}


def parameter_si(parameters: Any, name: str) -> float:
    """One parameter of an ``hga_msgs/ErrorParameters``, SI.

    Raises:
        KeyError: for a name that is not z1..z11.
    """
    index = PARAMETER_NAMES.index(name) if name in PARAMETER_NAMES else None
    if index is None:
        raise KeyError(f"parameter {name!r} is not one of {', '.join(PARAMETER_NAMES)}")
    if index == Z10:
        return float(parameters.z10_per_rad)
    if index == Z11:
        return float(parameters.z11_dbm)
    return float(parameters.z1_to_z9_rad[index])


def _status_part(status: Any, estimate: Any, names: Mapping[int, str]) -> str:
    if status is None:
        number = MISSING if estimate is None else str(estimate.calibration_number)
        return f"cal {number} {MISSING}"
    phase = names.get(int(status.phase), f"phase {int(status.phase)}")
    point = f"pt {status.point_index}/{status.points_total}"
    return f"cal {status.calibration_number} ({status.calibration_index}/{status.calibrations_total}) {phase} {point}"


def _samples_part(status: Any, estimate: Any) -> str:
    if estimate is not None:
        return f"samples {estimate.samples_used} used {estimate.samples_rejected} rej"
    if status is not None:
        return f"samples {status.samples_accepted} used {status.samples_rejected} rej"
    return f"samples {MISSING}"


def _agc_part(agc: Any) -> str:
    if agc is None:
        return f"X {MISSING} dBm"
    if not agc.valid:
        return f"X invalid ({agc.invalid_reason or 'no reason given'})"
    return f"X {agc.signal_dbm:.2f} dBm"


def _parameters_part(estimate: Any, parameters: Sequence[str]) -> str:
    units = {p.name: p for p in PARAMETERS}
    groups: list[tuple[str, list[str]]] = []
    for name in parameters:
        info = units[name]
        if estimate is None:
            text = f"{name} {MISSING}"
        else:
            value = parameter_si(estimate.value, name) / info.si_per_table_unit
            sigma = parameter_si(estimate.sigma, name) / info.si_per_table_unit
            text = f"{name} {value:+.3f}+/-{sigma:.3f}"
        if groups and groups[-1][0] == info.table_unit:
            groups[-1][1].append(text)
        else:
            groups.append((info.table_unit, [text]))
    return " ".join(" ".join(texts) + f" {unit}" for unit, texts in groups)


def format_live_line(*, status: Any = None, estimate: Any = None, agc_x: Any = None,
                     names: Mapping[int, str] | None = None,
                     parameters: Sequence[str] = DEFAULT_PARAMETERS) -> str:
    """The live line from the latest messages (None for one not received yet).

    Args:
        status: latest ``CalibrationStatus``.
        estimate: latest ``CalibrationEstimate`` (Eq. 13 filter output).
        agc_x: latest X-band ``AgcMeasurement``.
        names: phase number -> name (see :func:`phase_names`).
        parameters: which of z1..z11 to show.

    Raises:
        KeyError: for a parameter name that is not z1..z11.
    """
    for name in parameters:
        if name not in PARAMETER_NAMES:
            raise KeyError(f"parameter {name!r} is not one of {', '.join(PARAMETER_NAMES)}")
    parts = [_status_part(status, estimate, names or {}), _samples_part(status, estimate), _agc_part(agc_x)]
    if parameters:
        parts.append(_parameters_part(estimate, parameters))
    line = " | ".join(parts)
    if estimate is not None and estimate.final:
        line += " | final"
    return line
