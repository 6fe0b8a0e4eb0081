"""Earth acquisition: find the main lobe before the pattern is flown (memo Sections II and IV).

The memo's patterns are boxes of +-0.72 deg (Fig. 5) and +-0.75 deg (Figs. 6-7) around the expected Earth
direction, and the calibration uses only the main lobe, 0 to -10 dB (Section II); an expected direction
more than about 1.4 deg off measures nothing.  :func:`in_main_lobe` judges the set-up point from the AGC
samples of the pattern's *acquire* slot against the pass's prior boresight level z11 (Table 3);
:class:`AcquisitionSearch` otherwise probes a square lattice around it within the actuator ranges
(Section II, Fig. 3), climbs at the half step at the first main-lobe probe and re-centres the pattern on
a parabola vertex, guarding against the first side lobe of Eq. (1) (:data:`SIDE_LOBE_MARGIN_DB`).  Fewer
than :data:`MIN_SAMPLES` samples is no judgement; if no probe is in the main lobe the pattern is flown at
the expected direction, and the ground says so.

Design notes: docs/design.md, "sequencing/acquisition.py: Earth acquisition".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hga_pointing.config import AcquisitionSettings
from hga_pointing.constants import MAIN_LOBE_CALIBRATION_DB, POSITION_MODE_RESOLUTION_RAD
from hga_pointing.errors import ConfigError
from hga_pointing.model.pointing import in_range

MIN_SAMPLES = 2
"""Finite AGC samples needed to judge a point."""
MAX_CLIMBS = 6
"""Moves of the re-centring climb before it settles on the best probe so far."""
SIDE_LOBE_MARGIN_DB = 3.0
"""After a side lobe, a lattice probe must beat its best by this much to be climbed, dB."""
_GRID_TOL = 1.0e-9


def check_settings(settings: AcquisitionSettings) -> AcquisitionSettings:
    """``settings`` if the search can be flown with them.

    Raises:
        ConfigError: the step is not a positive multiple of 0.25 deg, the
            extent is smaller than the step, or the dwell leaves no sample after
            the settling time.
    """
    half = 0.5 * settings.step_rad / POSITION_MODE_RESOLUTION_RAD
    if settings.step_rad <= 0.0 or abs(half - round(half)) > _GRID_TOL or round(half) < 1:
        raise ConfigError(f"acquisition: step_deg must be a positive multiple of 0.25 deg (its half on the "
                          f"0.125 deg Position Mode grid), got {math.degrees(settings.step_rad):g}")
    if settings.extent_rad < settings.step_rad:
        raise ConfigError(f"acquisition: extent_deg ({math.degrees(settings.extent_rad):g}) must be at least "
                          f"step_deg ({math.degrees(settings.step_rad):g})")
    if settings.dwell_s <= settings.settle_s:
        raise ConfigError(f"acquisition: dwell_s ({settings.dwell_s:g}) must exceed settle_s "
                          f"({settings.settle_s:g}), or no sample is judged")
    return settings


def main_lobe_threshold_dbm(settings: AcquisitionSettings, level_dbm: float, level_sigma_db: float) -> float:
    """The lowest level judged in the main lobe: z11 - 10 dB (Section II) - k sigma(z11), dBm."""
    return level_dbm + MAIN_LOBE_CALIBRATION_DB - settings.level_sigmas * level_sigma_db


def confirm_threshold_dbm(settings: AcquisitionSettings, level_dbm: float, level_sigma_db: float) -> float:
    """The best re-centring level a main lobe reaches (a side lobe stays below), dBm."""
    return level_dbm - settings.confirm_db - settings.level_sigmas * level_sigma_db


def mean_level_dbm(levels_dbm: list[float]) -> float:
    """The mean of the finite levels; NaN with fewer than :data:`MIN_SAMPLES`."""
    finite = [v for v in levels_dbm if math.isfinite(v)]
    return math.fsum(finite) / len(finite) if len(finite) >= MIN_SAMPLES else math.nan


def in_main_lobe(settings: AcquisitionSettings, levels_dbm: list[float], level_dbm: float,
                 level_sigma_db: float) -> bool | None:
    """Whether samples taken at one point show the main lobe (None: too few to say)."""
    mean = mean_level_dbm(levels_dbm)
    if not math.isfinite(mean):
        return None
    return mean >= main_lobe_threshold_dbm(settings, level_dbm, level_sigma_db)


def on_position_grid(angle_rad: float) -> float:
    """The nearest Position Mode command angle, on the 0.125 deg grid (Section II)."""
    return round(angle_rad / POSITION_MODE_RESOLUTION_RAD) * POSITION_MODE_RESOLUTION_RAD


def search_offsets(settings: AcquisitionSettings) -> list[tuple[int, int]]:
    """Lattice offsets (boom, dish) in steps, in search order, the centre left out.

    Rings of growing Chebyshev radius; within a ring, nearest first, then by
    the angle from +boom counter-clockwise (a fixed, deterministic order).
    """
    n = int(math.floor(settings.extent_rad / settings.step_rad + _GRID_TOL))
    cells = [(i, j) for i in range(-n, n + 1) for j in range(-n, n + 1) if (i, j) != (0, 0)]
    return sorted(cells, key=lambda c: (max(abs(c[0]), abs(c[1])), c[0] ** 2 + c[1] ** 2,
                                        math.atan2(c[1], c[0]) % (2.0 * math.pi)))


def parabola_vertex(minus: float, centre: float, plus: float, half_step: float) -> float:
    """Offset of the peak of the parabola through (-h, minus), (0, centre), (+h, plus), within +-h.

    Without a finite level on both sides or without a peak (curvature >= 0),
    the better side's probe (or 0 when the centre is best).
    """
    if not all(math.isfinite(v) for v in (minus, centre, plus)):
        best = max(((centre, 0.0), (minus, -half_step), (plus, half_step)),
                   key=lambda p: p[0] if math.isfinite(p[0]) else -math.inf)
        return best[1]
    curvature = minus - 2.0 * centre + plus
    if curvature >= 0.0:
        return 0.0 if centre >= max(minus, plus) else (half_step if plus > minus else -half_step)
    vertex = 0.5 * half_step * (minus - plus) / curvature
    return max(-half_step, min(half_step, vertex))


@dataclass(frozen=True)
class Probe:
    """One judged probe: where (pot frame), its mean level, and what it was for."""

    boom_rad: float
    dish_rad: float
    level_dbm: float
    samples: int
    stage: str
    """``"setup"`` (the set-up point), ``"search"`` or ``"refine"``."""
    in_main_lobe: bool

    def to_json(self) -> dict[str, Any]:
        return {"boom_deg": math.degrees(self.boom_rad), "dish_deg": math.degrees(self.dish_rad),
                "level_dbm": self.level_dbm if math.isfinite(self.level_dbm) else None,
                "samples": self.samples, "stage": self.stage, "in_main_lobe": self.in_main_lobe}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Probe:
        level = d["level_dbm"]
        return cls(math.radians(d["boom_deg"]), math.radians(d["dish_deg"]),
                   math.nan if level is None else float(level), int(d["samples"]), str(d["stage"]),
                   bool(d["in_main_lobe"]))


@dataclass(frozen=True)
class AcquisitionResult:
    """What the search did for one calibration.

    Attributes:
        found: a main lobe was found and confirmed.
        centre_boom_rad, centre_dish_rad: where the pattern is flown (pot frame):
            the re-centred direction, else the expected one.
        probes: every probe judged, the set-up point first, in order.
    """

    calibration_number: int
    expected_boom_rad: float
    expected_dish_rad: float
    predicted_level_dbm: float
    threshold_dbm: float
    found: bool
    centre_boom_rad: float
    centre_dish_rad: float
    started_s: float
    ended_s: float
    probes: tuple[Probe, ...]

    @property
    def offset_deg(self) -> tuple[float, float]:
        """The re-centring, boom and dish, deg."""
        return (math.degrees(self.centre_boom_rad - self.expected_boom_rad),
                math.degrees(self.centre_dish_rad - self.expected_dish_rad))

    def summary(self) -> str:
        searched = sum(1 for p in self.probes if p.stage != "setup")
        if self.found:
            db, dd = self.offset_deg
            best = max((p.level_dbm for p in self.probes if math.isfinite(p.level_dbm)), default=math.nan)
            return (f"calibration {self.calibration_number}: Earth acquired after {searched} probes in "
                    f"{self.ended_s - self.started_s:.0f} s; pattern re-centred by boom {db:+.3f} deg, "
                    f"dish {dd:+.3f} deg (best {best:.2f} dBm against predicted {self.predicted_level_dbm:.2f})")
        return (f"calibration {self.calibration_number}: no main lobe in {searched} probes "
                f"({self.ended_s - self.started_s:.0f} s, threshold {self.threshold_dbm:.2f} dBm): the pattern "
                f"is flown at the expected direction")

    def to_json(self) -> dict[str, Any]:
        return {
            "calibration": self.calibration_number, "found": self.found,
            "expected_boom_deg": math.degrees(self.expected_boom_rad),
            "expected_dish_deg": math.degrees(self.expected_dish_rad),
            "centre_boom_deg": math.degrees(self.centre_boom_rad),
            "centre_dish_deg": math.degrees(self.centre_dish_rad),
            "predicted_level_dbm": self.predicted_level_dbm, "threshold_dbm": self.threshold_dbm,
            "started_s": self.started_s, "ended_s": self.ended_s,
            "probes": [p.to_json() for p in self.probes],
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> AcquisitionResult:
        return cls(int(d["calibration"]), math.radians(d["expected_boom_deg"]), math.radians(d["expected_dish_deg"]),
                   float(d["predicted_level_dbm"]), float(d["threshold_dbm"]), bool(d["found"]),
                   math.radians(d["centre_boom_deg"]), math.radians(d["centre_dish_deg"]), float(d["started_s"]),
                   float(d["ended_s"]), tuple(Probe.from_json(p) for p in d["probes"]))


@dataclass
class AcquisitionSearch:
    """The search state machine of one calibration (see the module docstring).

    The sequencer flies :meth:`next_target`, calls :meth:`arrive` when the
    antenna is still there, feeds :meth:`note` every X-band level and calls
    :meth:`conclude` once :meth:`ready`.
    """

    settings: AcquisitionSettings
    calibration_number: int
    expected_boom_rad: float
    expected_dish_rad: float
    level_dbm: float
    level_sigma_db: float
    started_s: float
    setup_probe: Probe
    probes: list[Probe] = field(default_factory=list)
    target: tuple[float, float, str] | None = None
    arrived_s: float | None = None
    levels: list[float] = field(default_factory=list)
    _lattice: list[tuple[float, float]] = field(default_factory=list)
    _next: int = 0
    _refine_queue: list[tuple[float, float]] = field(default_factory=list)
    _refine_centre: Probe | None = None
    _refined: dict[tuple[int, int], Probe] = field(default_factory=dict)
    _climbs: int = 0
    _floor_dbm: float = -math.inf
    result: AcquisitionResult | None = None
    _last_time_s: float | None = None

    def __post_init__(self) -> None:
        check_settings(self.settings)
        b0, d0 = on_position_grid(self.expected_boom_rad), on_position_grid(self.expected_dish_rad)
        step = self.settings.step_rad
        self._lattice = [(on_position_grid(b0 + i * step), on_position_grid(d0 + j * step))
                         for i, j in search_offsets(self.settings) if in_range(b0 + i * step, d0 + j * step)]

    @property
    def threshold_dbm(self) -> float:
        return main_lobe_threshold_dbm(self.settings, self.level_dbm, self.level_sigma_db)

    @property
    def lattice_size(self) -> int:
        return len(self._lattice)

    @property
    def done(self) -> bool:
        return self.result is not None

    def describe(self) -> str:
        """The status line while searching."""
        if self.target is None:
            return "acquisition search"
        boom, dish, stage = self.target
        where = f"boom {math.degrees(boom):.3f} deg, dish {math.degrees(dish):.3f} deg"
        if stage == "refine":
            return f"acquisition: re-centring (climb {self._climbs}) at {where}"
        return f"acquisition: probe {self._next} of {len(self._lattice)} at {where}"

    def next_target(self) -> tuple[float, float] | None:
        """Where to fly next (None: the search is over; see :attr:`result`)."""
        if self.result is not None:
            return None
        if self._refine_queue:
            boom, dish = self._refine_queue.pop(0)
            self.target = (boom, dish, "refine")
        elif self._next < len(self._lattice):
            boom, dish = self._lattice[self._next]
            self._next += 1
            self.target = (boom, dish, "search")
        else:
            self._finish(False, self.expected_boom_rad, self.expected_dish_rad)
            return None
        self.arrived_s = None
        self.levels = []
        return self.target[0], self.target[1]

    def arrive(self, time_s: float) -> None:
        """The antenna is still at the target (telemetry at ``time_s``)."""
        self.arrived_s = float(time_s)
        self.levels = []

    def again(self) -> None:  # noqa: D401
        """The probe in progress was spoiled (link outage, APS restart): fly it again."""
        if self.target is not None:
            boom, dish, stage = self.target
            if stage == "refine":
                self._refine_queue.insert(0, (boom, dish))
            else:
                self._next -= 1
        self.target = None
        self.arrived_s = None
        self.levels = []

    def note(self, time_s: float, level_dbm: float) -> None:
        """An X-band AGC level stamped ``time_s``: kept if it belongs to the probe's dwell."""
        if self.arrived_s is None:
            return
        if self.arrived_s + self.settings.settle_s < time_s <= self.arrived_s + self.settings.dwell_s:
            self.levels.append(float(level_dbm))

    def ready(self, time_s: float) -> bool:
        """Every sample of the dwell is in (they are fed before a later tick)."""
        return self.arrived_s is not None and time_s > self.arrived_s + self.settings.dwell_s

    def conclude(self, time_s: float) -> Probe:
        """Judge the probe just dwelt at and decide what comes next."""
        assert self.target is not None
        boom, dish, stage = self.target
        level = mean_level_dbm(self.levels)
        lobe = math.isfinite(level) and level >= self.threshold_dbm
        climb = lobe and level > self._floor_dbm
        probe = Probe(boom, dish, level, sum(1 for v in self.levels if math.isfinite(v)), stage, lobe)
        self.probes.append(probe)
        self.target = None
        self.arrived_s = None
        self.levels = []
        self._last_time_s = time_s
        if stage == "search" and climb:
            self._refined = {}
            self._climbs = 0
            self._climb_to(probe)
        elif stage == "refine":
            self._refined[self._cell(probe)] = probe
        if self._refine_centre is not None and not self._refine_queue:
            self._recentre(time_s)
        elif self._next >= len(self._lattice) and not self._refine_queue and self._refine_centre is None:
            self._finish(False, self.expected_boom_rad, self.expected_dish_rad, time_s)
        return probe

    def _cell(self, probe: Probe) -> tuple[int, int]:
        """A refinement probe's place on the half-step grid."""
        half = 0.5 * self.settings.step_rad
        return round(probe.boom_rad / half), round(probe.dish_rad / half)

    def _climb_to(self, centre: Probe) -> None:
        """Centre the climb on ``centre`` and queue its neighbours not probed yet."""
        half = 0.5 * self.settings.step_rad
        self._refine_centre = centre
        self._refined[self._cell(centre)] = centre
        self._refine_queue = [(on_position_grid(centre.boom_rad + db), on_position_grid(centre.dish_rad + dd))
                              for db, dd in ((-half, 0.0), (half, 0.0), (0.0, -half), (0.0, half))
                              if in_range(centre.boom_rad + db, centre.dish_rad + dd)
                              and (round((centre.boom_rad + db) / half), round((centre.dish_rad + dd) / half))
                              not in self._refined]

    def _recentre(self, time_s: float) -> None:
        centre = self._refine_centre
        assert centre is not None
        cb, cd = self._cell(centre)

        def level(p: Probe) -> float:
            return p.level_dbm if math.isfinite(p.level_dbm) else -math.inf

        around = [p for (i, j), p in self._refined.items() if abs(i - cb) + abs(j - cd) == 1]
        best = max([centre, *around], key=level)
        if best is not centre and self._climbs < MAX_CLIMBS:
            self._climbs += 1
            self._climb_to(best)
            if self._refine_queue:
                return
            centre, cb, cd = best, *self._cell(best)
        self._refine_centre = None
        if not level(best) >= confirm_threshold_dbm(self.settings, self.level_dbm, self.level_sigma_db):
            # A side lobe: the lattice search goes on past it, and past the rest of its ring.
            self._floor_dbm = max(self._floor_dbm, level(best) + SIDE_LOBE_MARGIN_DB)
            self._refined = {}
            return
        half = 0.5 * self.settings.step_rad
        near = {(i - cb, j - cd): p.level_dbm for (i, j), p in self._refined.items()}
        nan = math.nan
        vb = parabola_vertex(near.get((-1, 0), nan), centre.level_dbm, near.get((1, 0), nan), half)
        vd = parabola_vertex(near.get((0, -1), nan), centre.level_dbm, near.get((0, 1), nan), half)
        self._refined = {}
        self._finish(True, on_position_grid(centre.boom_rad + vb), on_position_grid(centre.dish_rad + vd), time_s)

    def _finish(self, found: bool, boom_rad: float, dish_rad: float, time_s: float | None = None) -> None:
        last = self.started_s if self._last_time_s is None else self._last_time_s
        ended = last if time_s is None else time_s
        self.result = AcquisitionResult(
            calibration_number=self.calibration_number, expected_boom_rad=self.expected_boom_rad,
            expected_dish_rad=self.expected_dish_rad, predicted_level_dbm=self.level_dbm,
            threshold_dbm=self.threshold_dbm, found=found, centre_boom_rad=boom_rad, centre_dish_rad=dish_rad,
            started_s=self.started_s, ended_s=float(ended), probes=(self.setup_probe, *self.probes))
        self.target = None


def result_from(fields: Any) -> AcquisitionResult:
    """The :class:`AcquisitionResult` an ``hga_msgs/AcquisitionSearch`` carries (rclpy's message or a
    bag decoder's: anything with its fields)."""
    probes = tuple(Probe(float(b), float(d), float(v), int(n), str(stage), bool(lobe)) for b, d, v, n, stage, lobe
                   in zip(fields.probe_boom_rad, fields.probe_dish_rad, fields.probe_level_dbm, fields.probe_samples,
                          fields.probe_stage, fields.probe_in_main_lobe, strict=True))
    return AcquisitionResult(int(fields.calibration_number), float(fields.expected_boom_rad),
                             float(fields.expected_dish_rad), float(fields.predicted_level_dbm),
                             float(fields.threshold_dbm), bool(fields.found), float(fields.centre_boom_rad),
                             float(fields.centre_dish_rad), float(fields.started_s), float(fields.ended_s), probes)


__all__ = [
    "AcquisitionResult",
    "AcquisitionSearch",
    "MIN_SAMPLES",
    "Probe",
    "check_settings",
    "confirm_threshold_dbm",
    "in_main_lobe",
    "main_lobe_threshold_dbm",
    "mean_level_dbm",
    "on_position_grid",
    "parabola_vertex",
    "result_from",
    "search_offsets",
]
