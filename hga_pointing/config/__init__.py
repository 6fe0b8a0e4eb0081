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
plan.yaml         :func:`load_plan_constraints`  constraints and objective
                                              of hga-plan
================  ==========================  ===============================

One module per file (:mod:`~hga_pointing.config.prior_truth`,
:mod:`~hga_pointing.config.schedule`, :mod:`~hga_pointing.config.faults`,
:mod:`~hga_pointing.config.models`, :mod:`~hga_pointing.config.mission`);
:mod:`~hga_pointing.config.yaml_reading` is the strict reading they share and
:mod:`~hga_pointing.config.paths` finds the files.  This package exports
their public names.

Files use the memo's units with the unit in the key (``z4_mrad``,
``deadband_deg``); the loaders return SI.  They are strict: anything
malformed, unknown, missing, out of range or inconsistent raises
:class:`~hga_pointing.errors.ConfigError` naming the file and the key path
(``config/prior.yaml: z4_mrad.sigma: must be > 0, got -1``).

Design notes: docs/design.md, "config: the files and their strictness".
"""

from hga_pointing.config.faults import MAX_OUTAGE_S, DownlinkOutage, Faults, load_faults
from hga_pointing.config.mission import load_mission
from hga_pointing.config.models import (
    LEVEL_RANGE_DBM,
    LINK_CONSTANT_RANGE_DBM,
    MAX_ACCEL_URAD_PER_S2,
    MAX_ANGLE_DEG,
    MAX_NOISE_DB,
    MAX_OFFSET_MRAD,
    MAX_RATE_URAD_PER_S,
    MAX_SEARCH_DEG,
    MAX_TIME_S,
    MICRORAD_PER_RAD,
    AcquisitionSettings,
    AgcSettings,
    AxisTriple,
    BacklashSettings,
    BoresightSettings,
    BudgetSettings,
    FilterSettings,
    FlipFlopReset,
    LimitCycleSettings,
    LinkSettings,
    MeasurementNoise,
    Models,
    ProfileSettings,
    ResetPolicy,
    TransientRejection,
    load_models,
)
from hga_pointing.config.paths import (
    FAULTS_FILE,
    MISSION_FILE,
    MODELS_FILE,
    PACKAGE_NAME,
    PRIOR_FILE,
    SCHEDULE_FILE,
    TRUTH_FILE,
    default_config_dir,
    default_path,
    installed_config_dir,
)
from hga_pointing.config.plan import OBJECTIVES, PlanConstraints, load_plan_constraints
from hga_pointing.config.prior_truth import (
    CORRELATION_SYMMETRY_TOLERANCE,
    PRIOR_KEYS,
    SMALL_ANGLE_LIMIT_MRAD,
    TRUTH_GEOMETRIC_KEYS,
    Z10_MAX_PER_RAD,
    Z11_LIMIT_DBM,
    Truth,
    load_prior,
    load_truth,
)
from hga_pointing.config.schedule import SCHEDULE_MAX_DAY, Calibration, MissionEvents, Pattern, Schedule, load_schedule

__all__ = [
    # finding the files
    "PACKAGE_NAME",
    "PRIOR_FILE",
    "TRUTH_FILE",
    "SCHEDULE_FILE",
    "MODELS_FILE",
    "MISSION_FILE",
    "FAULTS_FILE",
    "default_config_dir",
    "installed_config_dir",
    "default_path",
    # prior.yaml, truth.yaml
    "PRIOR_KEYS",
    "TRUTH_GEOMETRIC_KEYS",
    "SMALL_ANGLE_LIMIT_MRAD",
    "Z10_MAX_PER_RAD",
    "Z11_LIMIT_DBM",
    "CORRELATION_SYMMETRY_TOLERANCE",
    "load_prior",
    "Truth",
    "load_truth",
    # schedule.yaml
    "Pattern",
    "Calibration",
    "MissionEvents",
    "OBJECTIVES",
    "PlanConstraints",
    "load_plan_constraints",
    "Schedule",
    "SCHEDULE_MAX_DAY",
    "load_schedule",
    # faults.yaml
    "DownlinkOutage",
    "Faults",
    "MAX_OUTAGE_S",
    "load_faults",
    # models.yaml
    "ResetPolicy",
    "MeasurementNoise",
    "AgcSettings",
    "TransientRejection",
    "AxisTriple",
    "LimitCycleSettings",
    "BacklashSettings",
    "BoresightSettings",
    "LinkSettings",
    "FilterSettings",
    "AcquisitionSettings",
    "FlipFlopReset",
    "ProfileSettings",
    "BudgetSettings",
    "Models",
    "MAX_ANGLE_DEG",
    "MAX_OFFSET_MRAD",
    "MAX_RATE_URAD_PER_S",
    "MAX_ACCEL_URAD_PER_S2",
    "MAX_SEARCH_DEG",
    "MICRORAD_PER_RAD",
    "MAX_NOISE_DB",
    "MAX_TIME_S",
    "LINK_CONSTANT_RANGE_DBM",
    "LEVEL_RANGE_DBM",
    "load_models",
    # mission.yaml
    "load_mission",
]
