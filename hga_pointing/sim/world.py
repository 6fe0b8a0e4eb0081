"""The emulated world, assembled from configuration: one place that turns the
config files and the campaign seed into model objects.

Used by the offline campaign loop and by every emulator node, so that the
node graph and the offline campaign build the same objects from the same
files and draw from the same random streams (:mod:`hga_pointing.sim.seeds`).

Truth conventions (see the model modules and :class:`TruthSignal`): the
attitude sensors and the gimbal pots carry the null offsets z1..z3, z7, z9 in
their telemetry; the true geometry is Eq. (6) with the true z, at the true
limit-cycle motion and the true antenna angle after both backlash stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hga_pointing import config as cfg
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.model.actuator import Aps, ApsAxis
from hga_pointing.model.agc import AgcConfig, AgcReceiver
from hga_pointing.model.attitude import AttitudeControl, LimitCycleConfig, null_offsets_rad
from hga_pointing.model.error_model import Z10, Z11, earth_direction_g
from hga_pointing.model.frames import HgaMounting, frame_chain
from hga_pointing.model.link import LinkModel
from hga_pointing.model.pattern import BandPattern
from hga_pointing.model.pointing import direction_in_n, nominal_solutions
from hga_pointing.model.trajectory import Trajectory, TrajectoryStates
from hga_pointing.records import NavRecord
from hga_pointing.sequencing.transients import TransientConfig
from hga_pointing.sim import seeds
from hga_pointing.sim.downlink import Downlink


@dataclass(frozen=True)
class WorldConfig:
    """Everything the emulation and the ground need, loaded once.

    Attributes:
        mounting: HGA clock/cone (config/mission.yaml).
        prior_mean, prior_cov: Table 3 a priori, SI (config/prior.yaml).
        truth: hidden truth (config/truth.yaml or --truth).
        schedule: Table A1 (config/schedule.yaml or --schedule).
        models: model settings (config/models.yaml).
        seed: the campaign seed.
        sources: file each part came from, for reports.
        faults: faults injected in sim time (config/faults.yaml or --faults), hidden from the ground.
    """

    mounting: HgaMounting
    prior_mean: NDArray[np.float64]
    prior_cov: NDArray[np.float64]
    truth: cfg.Truth
    schedule: cfg.Schedule
    models: cfg.Models
    seed: int
    sources: dict[str, str]
    faults: cfg.Faults = field(default_factory=cfg.Faults)

    @classmethod
    def load(
        cls,
        *,
        seed: int = 0,
        truth: Path | str | None = None,
        schedule: Path | str | None = None,
        prior: Path | str | None = None,
        models: Path | str | None = None,
        mission: Path | str | None = None,
        faults: Path | str | None = None,
    ) -> WorldConfig:
        """Load every file (defaults from config/); errors name file and key."""
        sources = {
            "truth": str(truth or cfg.default_path(cfg.TRUTH_FILE)),
            "schedule": str(schedule or cfg.default_path(cfg.SCHEDULE_FILE)),
            "prior": str(prior or cfg.default_path(cfg.PRIOR_FILE)),
            "models": str(models or cfg.default_path(cfg.MODELS_FILE)),
            "mission": str(mission or cfg.default_path(cfg.MISSION_FILE)),
            "faults": str(faults or cfg.default_path(cfg.FAULTS_FILE)),
        }
        prior_mean, prior_cov = cfg.load_prior(sources["prior"])
        return cls(
            mounting=cfg.load_mission(sources["mission"]),
            prior_mean=prior_mean,
            prior_cov=prior_cov,
            truth=cfg.load_truth(sources["truth"]),
            schedule=cfg.load_schedule(sources["schedule"]),
            models=cfg.load_models(sources["models"]),
            seed=int(seed),
            sources=sources,
            faults=cfg.load_faults(sources["faults"]),
        )

    def with_truth(self, truth: cfg.Truth) -> WorldConfig:
        """A copy with another truth (Monte Carlo draws)."""
        return replace(self, truth=truth, sources=dict(self.sources, truth="drawn"))

    def with_seed(self, seed: int) -> WorldConfig:
        return replace(self, seed=int(seed), sources=dict(self.sources))

    # --- derived settings ------------------------------------------------------
    @property
    def downlink(self) -> Downlink:
        """What the injected outages let through to the ground."""
        return Downlink.of(self.faults)

    @property
    def link(self) -> LinkModel:
        return LinkModel(self.models.link.x_band_constant_dbm, self.models.link.s_band_constant_dbm)

    @property
    def agc_config(self) -> AgcConfig:
        return agc_config(self.models)

    @property
    def transient_config(self) -> TransientConfig:
        return transient_config(self.models)

    @property
    def limit_cycle_configs(self) -> dict[str, LimitCycleConfig]:
        lc = self.models.limit_cycle
        return {
            axis: LimitCycleConfig(
                deadband_rad=lc.deadband_rad,
                disturbance_accel_rad_per_s2=getattr(lc.disturbance_rad_per_s2, axis),
                rate_after_firing_rad_per_s=getattr(lc.jet_rate_rad_per_s, axis),
            )
            for axis in ("pitch", "yaw", "roll")
        }

    @property
    def noise_sigma_db(self) -> float:
        return self.models.measurement_noise.total_db


def agc_config(models: cfg.Models) -> AgcConfig:
    """The DSS-14 AGC receiver's settings from models.yaml (the station's own, known to the ground)."""
    a = models.agc
    noise = models.measurement_noise
    return AgcConfig(
        step_s=a.step_s, averaging_s=a.averaging_s, delay_s=a.delay_s, damping_ratio=a.damping_ratio,
        overshoot_duration_s=a.overshoot_duration_s, antenna_noise_db=noise.antenna_noise_db,
        pattern_residual_db=noise.pattern_residual_db, scale_factor_ratio=a.scale_factor_ratio,
        scale_reference_dbm=a.scale_reference_dbm, quantisation_step_db=a.quantisation_step_db,
        threshold_dbm=a.threshold_dbm,
    )


def transient_config(models: cfg.Models) -> TransientConfig:
    """The transient rejection's settings from models.yaml (what the ground knows)."""
    t = models.transient_rejection
    return TransientConfig(
        averaging_s=models.agc.averaging_s, pre_margin_s=t.pre_margin_s, post_margin_s=t.post_margin_s,
        noise_sigma_db=models.measurement_noise.total_db, jump_sigmas=t.jump_sigmas,
        settle_sigmas=t.settle_sigmas, pre_samples=t.pre_samples, post_samples=t.post_samples,
    )


def true_z11_offset_dbm(world: WorldConfig, calibration: int) -> float:
    """The hidden z11 deviation of one calibration: from the truth file, else
    drawn from the truth stream keyed by the calibration number."""
    return world.truth.z11_offset_for(calibration, seeds.generator(world.seed, "truth", calibration))


def make_attitude(world: WorldConfig, start_time_s: float = 0.0) -> AttitudeControl:
    """The attitude-control emulator with the true sensor nulls."""
    return AttitudeControl(seeds.generator(world.seed, "attitude"), world.truth.z_si,
                           world.limit_cycle_configs, start_time_s)


def make_aps(world: WorldConfig, initial_boom_rad: float, initial_dish_rad: float,
             start_time_s: float = 0.0) -> Aps:
    """Both APS axes with the true pot nulls (z7, z9) and seeded initial backlash states."""
    b = world.models.backlash
    axes = {}
    for axis, null, shaft, structural in (
        ("boom", world.truth.z_si[6], initial_boom_rad, b.structural_boom_rad),
        ("dish", world.truth.z_si[8], initial_dish_rad, b.structural_dish_rad),
    ):
        axes[axis] = ApsAxis.with_random_backlash(
            axis, seeds.generator(world.seed, f"aps_{axis}"),
            pot_null_offset_rad=float(null), initial_shaft_rad=float(shaft),
            internal_backlash_rad=b.internal_rad, structural_backlash_rad=structural,
            start_time_s=start_time_s,
        )
    return Aps(axes["boom"], axes["dish"])


def make_agc_receivers(world: WorldConfig, start_time_s: float, restart: int) -> dict[str, AgcReceiver]:
    """X- and S-band receivers starting at ``start_time_s``.

    A receiver restarts after every gap in the truth stream (a jump of the
    clock over the cruise); ``restart`` numbers the restarts so each one
    draws its own noise stream, identically in the graph and offline.
    """
    conf = world.agc_config
    return {
        band: AgcReceiver(band, seeds.generator(world.seed, f"agc_{band.lower()}", restart), conf, start_time_s)
        for band in ("X", "S")
    }


class TruthSignal:
    """The true received level at DSS-14 (Eqs. 1-2, 6), from the true state.

    "Truth uses the same model with hidden true z values": the Earth direction
    in G is Eq. (6) with the true z1..z9, evaluated at the angles the sensors
    would read without quantisation -- the attitude the sensors sense (true
    attitude minus the sensor nulls) and the antenna angle in the pot frame
    (true antenna angle minus the pot null, so the structural backlash between
    shaft and antenna is in it).  The telemetry itself carries the nulls and
    the quantisation; what the estimator cannot model is quantisation,
    backlash it does not know of, AGC dynamics and noise.

    Args:
        world: configuration (truth, mounting, link, S-band offset).
    """

    def __init__(self, world: WorldConfig) -> None:
        self._mounting = world.mounting
        self._z = np.array(world.truth.z_si, dtype=float)
        self._z[Z11] = 0.0
        k2 = float(world.truth.z_si[Z10])
        bore = world.models.boresight
        self.x_band = BandPattern.x_band(k2)
        self.s_band = BandPattern.s_band(k2, bore.s_band_offset_x_rad, bore.s_band_offset_y_rad)
        self._link = world.link

    def sensed_attitude(self, true_attitude: tuple[float, float, float], beta_s_rad: float) -> NDArray[np.float64]:
        """What the attitude sensors sense: true attitude minus the nulls e1 (Eq. 7)."""
        return np.asarray(true_attitude, dtype=np.float64) - null_offsets_rad(self._z, beta_s_rad)

    def antenna_in_pot_frame(self, boom_antenna_rad: float, dish_antenna_rad: float) -> tuple[float, float]:
        """True antenna angles minus the pot nulls z7, z9."""
        return boom_antenna_rad - float(self._z[6]), dish_antenna_rad - float(self._z[8])

    def earth_in_g(self, nav: NavRecord, true_attitude: tuple[float, float, float],
                   boom_antenna_rad: float, dish_antenna_rad: float) -> NDArray[np.float64]:
        """The true Earth direction in frame G."""
        pitch, yaw, roll = self.sensed_attitude(true_attitude, nav.beta_s_rad)
        boom, dish = self.antenna_in_pot_frame(boom_antenna_rad, dish_antenna_rad)
        chain = frame_chain(self._mounting, boom, dish, float(pitch), float(yaw), float(roll))
        return earth_direction_g(chain, self._z, nav.beta_s_rad, nav.earth_unit_a_array)

    def levels_dbm(self, nav: NavRecord, z11_offset_dbm: float, true_attitude: tuple[float, float, float],
                   boom_antenna_rad: float, dish_antenna_rad: float) -> dict[str, float]:
        """Instantaneous true X and S levels, dBm."""
        xi = self.earth_in_g(nav, true_attitude, boom_antenna_rad, dish_antenna_rad)
        x_level = float(self._link.predicted_x_dbm(nav.earth_range_m)) + z11_offset_dbm
        s_level = float(self._link.predicted_s_dbm(nav.earth_range_m)) + z11_offset_dbm
        return {"X": float(self.x_band.signal_dbm(xi, x_level)), "S": float(self.s_band.signal_dbm(xi, s_level))}


NAVIGATION_PERIOD_S = 10.0
"""The navigation product is made once per 10-s bin of sim time (the navigation
node's ``period_s``); the emulators that need the geometry refresh it on the same bins."""


class Navigation:
    """Ground orbit determination: the trajectory sampled at sim times."""

    def __init__(self, world: WorldConfig, trajectory: Trajectory | None = None) -> None:
        self._trajectory = trajectory or Trajectory.default()
        self._link = world.link
        self._sequence = 0

    def geometry(self, times_s: Any) -> TrajectoryStates:
        """The trajectory's geometry at many sim times at once (no navigation product is made)."""
        return self._trajectory.states(np.asarray(times_s, dtype=float) / SECONDS_PER_DAY)

    def record(self, time_s: float) -> NavRecord:
        """Navigation at ``time_s`` (s since launch); sequence increments per call."""
        state = self._trajectory.state(time_s / SECONDS_PER_DAY)
        self._sequence += 1
        return NavRecord(
            time_s=float(time_s), sequence=self._sequence, days_from_launch=float(state.day),
            earth_unit_a=tuple(float(v) for v in state.earth_unit_a),  # type: ignore[arg-type]
            beta_s_rad=float(state.beta_s_rad), earth_range_m=float(state.earth_range_m),
            sun_distance_m=float(state.sun_distance_m), earth_cone_rad=float(state.earth_cone_rad),
            earth_clock_rad=float(state.earth_clock_rad),
            predicted_x_level_dbm=float(self._link.predicted_x_dbm(state.earth_range_m)),
        )


Z11_PASS_MARGIN_S = 3600.0
"""A station pass's signal-level offset holds from an hour before its calibration day."""


def z11_calibration_at(schedule: cfg.Schedule, time_s: float) -> int | None:
    """Which calibration's hidden z11 offset the DSS-14 signal carries at ``time_s``.

    z11 (AGC bias drift, averaging error, space-loss discrepancy) changes from
    pass to pass: it is that of the latest scheduled calibration whose day
    has begun (within :data:`Z11_PASS_MARGIN_S`).  Two calibrations on the
    same day (7 and 8) share the pass and its offset (the first one's).
    None before the first calibration.
    """
    chosen: cfg.Calibration | None = None
    for cal in schedule.calibrations:
        if cal.time_from_launch_s <= time_s + Z11_PASS_MARGIN_S:
            if chosen is None or cal.day_from_launch != chosen.day_from_launch:
                chosen = cal
    return None if chosen is None else chosen.number


def initial_gimbal_angles(world: WorldConfig, nav: NavRecord) -> tuple[float, float]:
    """Where the antenna is at launch: the nominal primary angles (after boom deployment)."""
    primary, _ = nominal_solutions(direction_in_n(world.mounting, nav.earth_unit_a_array))
    return primary.boom_rad, primary.dish_rad


def z11_pass_number(schedule: cfg.Schedule, calibration: int) -> int:
    """The calibration whose z11 offset calibration ``calibration`` sees (same-day calibrations share a pass)."""
    day = schedule.calibration(calibration).day_from_launch
    return next(c.number for c in schedule.calibrations if c.day_from_launch == day)
