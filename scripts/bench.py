#!/usr/bin/env python3
"""Benchmarks: speed and scale of the campaign, the filter, the graph and the bags.

Usage: python scripts/bench.py [--quick] [--out bench/results.json] [--only SECTION ...]

Run it through the project's environment (``make bench`` or
``scripts/with-env python scripts/bench.py``).  Every section runs in its
own try block: a failing section records its error in the JSON and the
others still run.  Every figure has its repeat count, median, min and max;
where a ratio is the point, both sides are measured in the same invocation.
The JSON is rewritten after each section.  What is measured and how:
bench/README.md.  Targets are reported, never asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
EXE_DIR = ROOT / "install" / "hga_pointing" / "lib" / "hga_pointing"
PEERS = ROOT / "test" / "integration" / "peers"
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

TARGETS = {
    "graph_campaign_wall_s": 60.0,
    "graph_real_time_factor": 360.0,
    "offline_reduction_total_s": 2.0,
    "filter_updates_per_s": 10000.0,
    "replay_to_raw_ratio": 0.5,
    "recorder_lossless_msgs_per_s": 2000.0,
}
"""The issue's targets; missing one is a finding, not a failure."""

RECORDER_CAMPAIGN = "bench"


# --- configuration ---------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class BenchConfig:
    """Sizes of every section (the quick one runs in minutes, the full one measures the issue's figures)."""

    mode: str
    filter_repeats: int
    offline_repeats: int
    offline_short: bool
    offline_max_calibrations: int | None
    mc_runs: tuple[int, ...]
    mc_workers: tuple[int, ...]
    mc_max_calibrations: int
    mc_repeats: int
    mc_repeat_max_runs: int
    graph_repeats: int
    graph_short: int | None
    graph_max_calibrations: int | None
    graph_timeout_s: float
    events_timeout_s: float
    executor_ticks: int
    executor_repeats: int
    recorder_rates_hz: tuple[float, ...]
    recorder_seconds: float
    recorder_repeats: int
    replay_repeats: int
    raw_repeats: int
    reduction_repeats: int
    pooled_seeds: tuple[int, ...]
    pooled_runs_per_seed: int


QUICK = BenchConfig(
    mode="quick", filter_repeats=3, offline_repeats=2, offline_short=True, offline_max_calibrations=2,
    mc_runs=(2, 6), mc_workers=(1, 2), mc_max_calibrations=1, mc_repeats=2, mc_repeat_max_runs=2,
    graph_repeats=1, graph_short=6, graph_max_calibrations=2, graph_timeout_s=300.0, events_timeout_s=20.0,
    executor_ticks=1500, executor_repeats=1,
    recorder_rates_hz=(100.0, 250.0, 500.0, 1000.0), recorder_seconds=2.0, recorder_repeats=1,
    replay_repeats=2, raw_repeats=3, reduction_repeats=1, pooled_seeds=(0, 1), pooled_runs_per_seed=2,
)
FULL = BenchConfig(
    mode="full", filter_repeats=7, offline_repeats=3, offline_short=False, offline_max_calibrations=None,
    mc_runs=(10, 100), mc_workers=(1, 2), mc_max_calibrations=2, mc_repeats=3, mc_repeat_max_runs=10,
    graph_repeats=3, graph_short=None, graph_max_calibrations=None, graph_timeout_s=900.0, events_timeout_s=60.0,
    executor_ticks=5000, executor_repeats=3,
    recorder_rates_hz=(100.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0), recorder_seconds=5.0, recorder_repeats=3,
    replay_repeats=5, raw_repeats=5, reduction_repeats=3, pooled_seeds=(0, 1, 2, 3), pooled_runs_per_seed=50,
)
SHORT_POINTS, SHORT_DWELL_S = 6, 150.0
"""The shortened schedule of the offline (quick) and Monte Carlo measurements."""


# --- helpers ---------------------------------------------------------------------------------------

def spread(values: Sequence[float]) -> dict[str, Any]:
    """Repeat count, median, min, max and the values themselves."""
    vals = [float(v) for v in values]
    if not vals:
        return {"repeats": 0, "median": None, "min": None, "max": None, "values": []}
    return {"repeats": len(vals), "median": statistics.median(vals), "min": min(vals), "max": max(vals),
            "values": vals}


def exe(name: str) -> Path:
    path = EXE_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run 'make setup'")
    return path


def machine() -> dict[str, Any]:
    """CPU model, cores, memory, OS and Python of the measuring machine."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info: dict[str, Any] = {"cpu_model": model, "logical_cores": os.cpu_count(),
                            "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
                            "platform": platform.platform(), "python": platform.python_version(),
                            "load_average_at_start": list(os.getloadavg())}
    try:
        import psutil

        info["physical_cores"] = psutil.cpu_count(logical=False)
        info["memory_gib"] = round(psutil.virtual_memory().total / 2**30, 2)
    except ImportError:
        pass
    return info


PROBE_ITERATIONS = 10_000_000
PROBE_REPEATS = 3


def speed_probe() -> dict[str, Any]:
    """Seconds of a fixed pure-Python loop (``PROBE_ITERATIONS`` additions), ``PROBE_REPEATS``
    times: the machine's speed of the moment.  On this shared machine it has changed by a factor
    of two within an hour, so each section is probed before and after it, and a figure is read
    against the probe of its own section."""
    seconds = []
    for _ in range(PROBE_REPEATS):
        t0 = time.perf_counter()
        total = 0
        for k in range(PROBE_ITERATIONS):
            total += k
        seconds.append(time.perf_counter() - t0)
    return spread(seconds)


def stop_process(proc: subprocess.Popen, timeout_s: float = 20.0) -> int:
    """SIGINT a node started by this script (its own session), then wait; SIGKILL as a last resort."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode


def start_node(name: str, args: Sequence[str], log_path: Path) -> subprocess.Popen:
    with log_path.open("w") as log:
        return subprocess.Popen([str(exe(name)), *args], stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ), start_new_session=True)


# --- filter ----------------------------------------------------------------------------------------

BOX = [(0, 0), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]


def synthetic_observations(rng: np.random.Generator,
                           samples_per_point: int = 30) -> tuple[Any, np.ndarray, np.ndarray, list]:
    """A box calibration about the nominal Earth direction, as in test/estimation/test_filter.py."""
    from hga_pointing.constants import MRAD
    from hga_pointing.estimation.measurement import (
        MEASUREMENT_NOISE_SIGMA_DB,
        Observation,
        geometry_batch,
        signal_from_geometry,
    )
    from hga_pointing.model.frames import HgaMounting
    from hga_pointing.model.pointing import a_to_n, boresight_in_n

    mounting = HgaMounting(clock_alpha_rad=math.radians(30.0), cone_beta_rad=math.radians(100.0))
    prior_mean = np.array([0.0] * 9 + [90.899, -130.0])
    prior_cov = np.diag(np.array([0.5 * MRAD] * 9 + [0.010, 1.0]) ** 2)
    z_true = prior_mean + rng.normal(0.0, 1.0, 11) * np.sqrt(np.diag(prior_cov))
    boom0, dish0 = math.radians(120.0), math.radians(40.0)
    earth_a = tuple(a_to_n(mounting).T @ boresight_in_n(boom0, dish0))
    step = math.radians(0.72)
    template, time_s = [], 0.0
    for d_boom, d_dish in BOX:
        for _ in range(samples_per_point):
            pitch, yaw, roll = rng.uniform(-1.0, 1.0, 3) * math.radians(0.05)
            template.append(Observation(time_s, 0.0, boom0 + step * d_boom, dish0 + step * d_dish, pitch, yaw, roll,
                                        earth_a, math.radians(95.0)))
            time_s += 5.0
    signals = signal_from_geometry(z_true, geometry_batch(template, mounting))
    signals = signals + rng.normal(0.0, MEASUREMENT_NOISE_SIGMA_DB, len(template))
    observations = [dataclasses.replace(o, signal_dbm=float(s)) for o, s in zip(template, signals, strict=True)]
    return mounting, prior_mean, prior_cov, observations


def bench_filter(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Measurement updates per second, filterpy-based vs plain-numpy backend, same samples, same numbers."""
    from hga_pointing.estimation.filter import CalibrationFilter
    from hga_pointing.sim.world import WorldConfig

    mounting, prior_mean, prior_cov, observations = synthetic_observations(np.random.default_rng(7))
    shipped = WorldConfig.load(seed=0)
    settings = {"noise_sigma_db": shipped.noise_sigma_db, "gate_sigma": shipped.models.filter.gate_sigma}
    rates: dict[str, list[float]] = {"filterpy": [], "numpy": []}
    finals: dict[str, tuple[np.ndarray, np.ndarray, int]] = {}
    for backend in ("filterpy", "numpy"):  # one untimed pass each: first-call costs are not the steady rate
        CalibrationFilter(mounting, prior_mean, prior_cov, backend=backend, **settings).process(observations)
    for _ in range(cfg.filter_repeats):
        for backend in ("filterpy", "numpy"):  # interleaved: both sides under the same load
            kf = CalibrationFilter(mounting, prior_mean, prior_cov, backend=backend, **settings)
            t0 = time.perf_counter()
            kf.process(observations)
            rates[backend].append(len(observations) / (time.perf_counter() - t0))
            finals[backend] = (kf.x, kf.P, kf.n_accepted)
    (x_f, p_f, n_f), (x_n, p_n, n_n) = finals["filterpy"], finals["numpy"]
    scale_x = np.sqrt(np.diag(prior_cov))
    max_dx = float(np.max(np.abs(x_f - x_n) / scale_x))
    max_dp = float(np.max(np.abs(p_f - p_n)) / np.max(np.abs(p_f)))
    same = bool(n_f == n_n and max_dx < 1e-9 and max_dp < 1e-9)
    out = {
        "what": "CalibrationFilter.process() of one synthetic 9-point box calibration (as test/estimation/"
                "test_filter.py), geometry batch included, after one untimed warm-up pass per backend; updates = "
                "samples processed",
        "samples": len(observations),
        "filterpy_updates_per_s": spread(rates["filterpy"]),
        "numpy_updates_per_s": spread(rates["numpy"]),
        "numpy_to_filterpy_ratio": statistics.median(rates["numpy"]) / statistics.median(rates["filterpy"]),
        "same_numbers": {"equal": same, "accepted": [n_f, n_n], "max_state_diff_in_prior_sigma": max_dx,
                         "max_covariance_rel_diff": max_dp, "tolerance": 1e-9},
        "target_updates_per_s": TARGETS["filter_updates_per_s"],
    }
    out["target_met"] = min(out["filterpy_updates_per_s"]["median"],
                            out["numpy_updates_per_s"]["median"]) >= TARGETS["filter_updates_per_s"]
    return out


# --- offline campaign and Monte Carlo -------------------------------------------------------------

def truncated_world(world: Any, calibrations: int) -> Any:
    schedule = dataclasses.replace(world.schedule, calibrations=world.schedule.calibrations[:calibrations])
    return dataclasses.replace(world, schedule=schedule)


def bench_offline(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Wall time of the offline campaign (pure core, one process)."""
    from hga_pointing.estimation.campaign import run_offline
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    world = WorldConfig.load(seed=0)
    seq = SequencerConfig(shortened_points=SHORT_POINTS, shortened_dwell_s=SHORT_DWELL_S) if cfg.offline_short \
        else SequencerConfig()
    walls, sims = [], []
    calibrations = 0
    for _ in range(cfg.offline_repeats):
        t0 = time.perf_counter()
        run = run_offline(world, seq, None, cfg.offline_max_calibrations)
        walls.append(time.perf_counter() - t0)
        sims.append(run.sim_time_s)
        calibrations = len(run.calibrations)
    samples_used = [c["samples_used"] for c in run.calibrations]
    ctx["offline_samples_used"] = samples_used
    ctx["offline_wall_time_s"] = spread(walls)
    ctx["offline_calibrations"] = run.calibrations
    return {
        "configuration": {"seed": 0, "calibrations": calibrations,
                          "max_calibrations": cfg.offline_max_calibrations,
                          "sequencer": dataclasses.asdict(seq) if dataclasses.is_dataclass(seq) else str(seq)},
        "wall_time_s": spread(walls), "sim_time_s": sims[-1],
        "samples_used": samples_used,
        "real_time_factor": spread([s / w for s, w in zip(sims, walls, strict=True)]),
    }


def bench_monte_carlo(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Campaigns per second at increasing run counts and worker counts (scaling in runs and in cores)."""
    from hga_pointing.estimation.monte_carlo import run_monte_carlo
    from hga_pointing.sequencing.actions import SequencerConfig
    from hga_pointing.sim.world import WorldConfig

    world = truncated_world(WorldConfig.load(seed=0), cfg.mc_max_calibrations)
    seq = SequencerConfig(shortened_points=SHORT_POINTS, shortened_dwell_s=SHORT_DWELL_S)
    points = []
    for runs in cfg.mc_runs:
        repeats = cfg.mc_repeats if runs <= cfg.mc_repeat_max_runs else 1
        for workers in cfg.mc_workers:
            walls, per_campaign = [], []
            for _ in range(repeats):
                mc = run_monte_carlo(world, runs, seq, draw_from_prior=True, workers=workers, progress=False)
                walls.append(mc["timing"]["wall_time_s"])
                per_campaign += mc["timing"]["campaign_wall_time_s"]
            points.append({"runs": runs, "workers": workers, "engine": mc["engine"]["kind"],
                           "wall_time_s": spread(walls),
                           "campaigns_per_s": spread([runs / w for w in walls]),
                           "wall_s_per_campaign": statistics.median(walls) / runs,
                           "one_campaign_cpu_wall_s": spread(per_campaign)})
    by = {(p["runs"], p["workers"]): p["campaigns_per_s"]["median"] for p in points}
    lo, hi = min(cfg.mc_runs), max(cfg.mc_runs)
    w1, wn = min(cfg.mc_workers), max(cfg.mc_workers)
    scaling = {
        "core_speedup_at_max_runs": by[(hi, wn)] / by[(hi, w1)],
        "ideal_core_speedup": wn / w1,
        "core_efficiency": by[(hi, wn)] / by[(hi, w1)] / (wn / w1),
        "throughput_ratio_max_to_min_runs_all_workers": by[(hi, wn)] / by[(lo, wn)],
        "note": "1 worker: a loop in this process; more: a Dask LocalCluster of that many single-threaded "
                "worker processes, its start-up (about a second per worker) inside the timed span. Linear in "
                "runs = throughput independent of the run count (ratio 1); linear in cores = efficiency 1; the "
                "client's work shares the cores, so efficiency < 1 partly measures that",
    }
    return {
        "configuration": {"seed": 0, "draw_from_prior": True, "calibrations_per_campaign": cfg.mc_max_calibrations,
                          "schedule": f"first {cfg.mc_max_calibrations} calibration(s) of Table A1 "
                                      "(world.schedule truncated; run_monte_carlo has no max_calibrations)",
                          "sequencer": f"SequencerConfig(shortened_points={SHORT_POINTS}, "
                                       f"shortened_dwell_s={SHORT_DWELL_S})",
                          "runs": list(cfg.mc_runs), "workers": list(cfg.mc_workers)},
        "repeats": {"runs_up_to": cfg.mc_repeat_max_runs, "repeats": cfg.mc_repeats, "larger_run_counts": 1,
                    "note": "one_campaign_cpu_wall_s: the wall time of each campaign inside its worker (every "
                            "campaign of every repeat), the spread of the larger run counts"},
        "points": points, "scaling": scaling,
    }


def bench_monte_carlo_pooled(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Filter consistency over several seeds: full campaigns, truth drawn from the Table 3 prior."""
    from hga_pointing.estimation.consistency import pooled_consistency
    from hga_pointing.estimation.monte_carlo import run_monte_carlo
    from hga_pointing.sim.world import WorldConfig

    t0 = time.perf_counter()
    per_seed = [run_monte_carlo(WorldConfig.load(seed=seed), cfg.pooled_runs_per_seed) for seed in cfg.pooled_seeds]
    pooled = pooled_consistency(per_seed)
    return {"configuration": {"seeds": list(cfg.pooled_seeds), "runs_per_seed": cfg.pooled_runs_per_seed,
                              "schedule": "Table A1, full patterns", "draw_from_prior": True},
            "wall_time_s": time.perf_counter() - t0, "pooled": pooled,
            "per_seed_mean_nees": {str(mc["seed"]): [round(c["mean_nees"], 3) for c in mc["calibrations"]]
                                   for mc in per_seed},
            "per_seed_max_nees": {str(mc["seed"]): [round(max(r["nees"][k] for r in mc["nees_per_run"]), 2)
                                                    for k in range(len(mc["calibrations"]))] for mc in per_seed},
            "final_boresight_error_deg": {str(mc["seed"]): mc["final_boresight_error_deg"] for mc in per_seed},
            "acquisition_searches": {str(mc["seed"]): {
                "searches": mc["searches"], "found": mc["searches_found"], "runs_that_searched": mc["runs_searched"],
                "by_calibration": {str(c["number"]): sum(r["searched"][k] for r in mc["nees_per_run"])
                                   for k, c in enumerate(mc["calibrations"])}} for mc in per_seed},
            "what": "run_monte_carlo per seed (run i's truth from seed and i), pooled: mean NEES per calibration "
                    "against the chi-square band of all runs, every run against the 1e-6 tail, and the mean and "
                    "variance of (estimate - truth) / sigma per parameter"}


def bench_planning(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """hga-plan: the prediction of Table A1 (a fresh predictor each time), and (full mode) the
    optimisation with config/plan.yaml in this process and on a 2-worker LocalCluster."""
    from hga_pointing.config import load_plan_constraints
    from hga_pointing.engine import Engine, Session
    from hga_pointing.planning.optimise import Planner
    from hga_pointing.planning.predict import SchedulePredictor
    from hga_pointing.sim.world import WorldConfig

    world = WorldConfig.load(seed=0)
    walls = []
    for _ in range(cfg.offline_repeats):
        t0 = time.perf_counter()
        prediction = SchedulePredictor(world).predict(world.schedule.calibrations)
        walls.append(time.perf_counter() - t0)
    out: dict[str, Any] = {
        "predict_table_a1": {"wall_time_s": spread(walls), "calibrations": len(prediction.calibrations),
                             "ellipse_3sigma_semimajor_arcmin": {
                                 name: prediction.semimajor_3sigma_arcmin(name) for name in ("venus", "mercury")}}}
    if cfg.mode == "full":
        constraints = load_plan_constraints()
        for label, engine in (("in_process", Engine(None, 1)), ("local_cluster_2", Engine(None, 2))):
            t0 = time.perf_counter()
            with Session(engine) as session:
                result = Planner(world, constraints, session=session).optimise()
            wall = time.perf_counter() - t0
            out[f"optimise_{label}"] = {
                "wall_time_s": wall, "schedules_scored": result.schedules_evaluated,
                "passes_predicted": result.passes_predicted, "schedules_per_s": result.schedules_evaluated / wall,
                "objective_arcmin": result.objective_arcmin, "calibrations": len(result.schedule.calibrations)}
    return out


# --- graph campaign --------------------------------------------------------------------------------

def node_of(proc: Any) -> str | None:
    """The graph executable a process runs (its command line names a file in the install space)."""
    try:
        for arg in proc.cmdline():
            if arg.startswith(str(EXE_DIR) + "/"):
                return Path(arg).name
    except Exception:  # noqa: BLE001 - a process that ended between listing and reading
        return None
    return None


def run_graph_campaign(cfg: BenchConfig, work: Path, name: str, executor: str, timeout_s: float,
                       record: bool = True, extra: Sequence[str] = ()) -> dict[str, Any]:
    """One hga-campaign through the graph, sampling every node's CPU time and RSS with psutil."""
    import psutil

    out_json = work / f"{name}.json"
    cmd = [str(exe("hga-campaign")), "--seed", "0", "--name", name, "--bags", str(work), "--json", str(out_json),
           "--executor", executor, "--quiet", "--timeout-s", str(timeout_s)]
    if cfg.graph_short:
        cmd += ["--short", str(cfg.graph_short)]
    if cfg.graph_max_calibrations:
        cmd += ["--max-calibrations", str(cfg.graph_max_calibrations)]
    if not record:
        cmd.append("--no-record")
    cmd += list(extra)
    log_path = work / f"{name}.stdout.log"
    nodes: dict[str, dict[str, float]] = {}
    t0 = time.perf_counter()
    with log_path.open("w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ),
                                start_new_session=True)
        parent = psutil.Process(proc.pid)
        while proc.poll() is None:
            if time.perf_counter() - t0 > timeout_s + 60.0:
                stop_process(proc)
                break
            try:
                children = parent.children(recursive=True)
            except psutil.Error:
                children = []
            for child in [parent, *children]:
                node = "hga-campaign (orchestrator)" if child.pid == proc.pid else node_of(child)
                if node is None or node == "hga-campaign":  # a forked child not yet exec'd
                    continue
                try:
                    with child.oneshot():
                        cpu = child.cpu_times()
                        rss = child.memory_info().rss
                except psutil.Error:
                    continue
                entry = nodes.setdefault(node, {"cpu_s": 0.0, "peak_rss_mib": 0.0})
                entry["cpu_s"] = max(entry["cpu_s"], cpu.user + cpu.system)
                entry["peak_rss_mib"] = max(entry["peak_rss_mib"], rss / 2**20)
            time.sleep(0.25)
    wall = time.perf_counter() - t0
    result: dict[str, Any] = {"command": " ".join(cmd[1:]), "returncode": proc.returncode,
                              "process_wall_time_s": wall, "nodes": nodes, "bag": str(work / name)}
    if out_json.is_file():
        payload = json.loads(out_json.read_text())
        result.update({k: payload.get(k) for k in ("wall_time_s", "sim_time_s", "real_time_factor",
                                                    "wall_breakdown_s", "clock_running_real_time_factor")})
        calibrations = payload.get("calibrations", [])
        result["calibrations"] = len(calibrations)
        # Fidelity beside speed: a fast graph that loses samples is not faster, it is wrong.
        result["per_calibration"] = [{k: c.get(k) for k in ("number", "samples_used", "samples_rejected", "nees",
                                                            "residual_calibration_error_deg", "estimate",
                                                            "covariance_table_units")}
                                     for c in calibrations]
    else:
        result["log_tail"] = log_path.read_text()[-1500:]
    for entry in nodes.values():
        entry["cpu_fraction_of_wall"] = entry["cpu_s"] / wall if wall > 0 else math.nan
    return result


def bench_graph_campaign(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """The campaign through the live graph: real-time factor, per-node CPU and peak RSS, ``graph_repeats`` times."""
    runs = []
    for k in range(cfg.graph_repeats):
        run = run_graph_campaign(cfg, ctx["work"], f"bench_{cfg.mode}_{k}", "auto", cfg.graph_timeout_s)
        if run.get("real_time_factor") is None:
            raise RuntimeError(f"graph campaign {k} failed (rc {run['returncode']}): {run.get('log_tail', '')}")
        runs.append(run)
    ctx.setdefault("campaign_bag", Path(runs[0]["bag"]))  # --campaign-bag, when given, wins
    node_names = sorted({name for run in runs for name in run["nodes"]})
    nodes = {name: {"cpu_s": spread([r["nodes"][name]["cpu_s"] for r in runs if name in r["nodes"]]),
                    "peak_rss_mib": spread([r["nodes"][name]["peak_rss_mib"] for r in runs if name in r["nodes"]]),
                    "cpu_fraction_of_wall": spread([r["nodes"][name]["cpu_fraction_of_wall"]
                                                    for r in runs if name in r["nodes"]])}
             for name in node_names}
    breakdown = [r.get("wall_breakdown_s") or {} for r in runs]
    wall = spread([r["wall_time_s"] for r in runs])
    rtf = spread([r["real_time_factor"] for r in runs])
    offline = ctx.get("offline_calibrations") if not (cfg.graph_short or cfg.graph_max_calibrations) else None

    out = {"configuration": {"executor": "auto (events for the lockstep nodes, single for the recorder)",
                             "short_points": cfg.graph_short,
                             "max_calibrations": cfg.graph_max_calibrations, "lockstep": True,
                             "speedup_requested": "as fast as the graph runs", "seed": 0, "recorder": True},
           "offline_wall_time_s": ctx.get("offline_wall_time_s"),
           "estimate_vs_offline_max_relative_difference": [differs_from_offline(r, offline)["estimate"] for r in runs],
           "repeats": len(runs), "calibrations": runs[0].get("calibrations"), "sim_time_s": runs[0]["sim_time_s"],
           "wall_time": wall, "real_time_factor_spread": rtf,
           "startup_wall_s": spread([b["startup"] for b in breakdown if "startup" in b]),
           "clock_running_wall_s": spread([b["clock_running"] for b in breakdown if "clock_running" in b]),
           "stopping_wall_s": spread([b["stopping"] for b in breakdown if "stopping" in b]),
           "clock_running_real_time_factor": spread([r["clock_running_real_time_factor"] for r in runs
                                                     if r.get("clock_running_real_time_factor")]),
           "samples_used_total": spread([sum(c["samples_used"] or 0 for c in r["per_calibration"]) for r in runs]),
           "offline_samples_used_total": (sum(ctx["offline_samples_used"]) if ctx.get("offline_samples_used")
                                          and not cfg.graph_short else None),
           "nees_max": spread([max((c["nees"] for c in r["per_calibration"] if c["nees"] is not None),
                                   default=math.nan) for r in runs]),
           "nodes": nodes, "graph_cpu_s": spread([sum(n["cpu_s"] for n in r["nodes"].values()) for r in runs]),
           "runs": runs,
           "what": "hga-campaign in lockstep as fast as the graph runs (every node its own process, recorder on) "
                   "as a child process, beside the offline campaign of the same run; real-time factor = "
                   "calibration sim time / process wall time (start-up and stop included); clock_running = from "
                   "starting mission_clock to the last final estimate",
           "targets": {"wall_time_s": TARGETS["graph_campaign_wall_s"],
                       "real_time_factor": TARGETS["graph_real_time_factor"],
                       "applies_to": "the full nine-calibration campaign"}}
    out["target_met"] = (None if cfg.graph_short or cfg.graph_max_calibrations else
                         wall["median"] < TARGETS["graph_campaign_wall_s"]
                         and rtf["median"] >= TARGETS["graph_real_time_factor"])
    return out


def differs_from_offline(run: dict[str, Any], offline: list[dict[str, Any]] | None) -> dict[str, Any]:
    """Largest relative difference of the estimate and of the covariance from the offline campaign's,
    and whether every calibration used the same samples (None: nothing to compare)."""
    if not offline or len(run.get("per_calibration", [])) != len(offline):
        return {"estimate": None, "covariance": None, "same_samples_used": None}

    def worst(pairs: Any) -> float:
        return max((abs(a - b) / max(abs(b), 1e-300) for a, b in pairs), default=0.0)

    pairs = list(zip(run["per_calibration"], offline, strict=True))
    return {"estimate": worst((c["estimate"][k], o["estimate"][k]) for c, o in pairs for k in o["estimate"]),
            "covariance": worst((a, b) for c, o in pairs
                                for row_c, row_o in zip(c["covariance_table_units"], o["covariance_table_units"],
                                                        strict=True)
                                for a, b in zip(row_c, row_o, strict=True)),
            "same_samples_used": all(c["samples_used"] == o["samples_used"] for c, o in pairs)}


def bench_graph_speeds(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """The campaign in lockstep capped at 60x and at 360x, and as fast as it runs with every core kept
    busy by a CPU hog; each run against the offline campaign of the same seed (``offline_campaign``)."""
    offline = ctx.get("offline_calibrations") if not (cfg.graph_short or cfg.graph_max_calibrations) else None
    variants = {"capped_60x": (["--speedup", "60"], False), "capped_360x": (["--speedup", "360"], False),
                "as_fast_as_it_runs_with_a_cpu_hog": ([], True)}
    out: dict[str, Any] = {}
    for name, (extra, hog) in variants.items():
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                for _ in range(len(os.sched_getaffinity(0)))] if hog else []
        try:
            timeout_s = cfg.graph_timeout_s + (20400.0 / 60.0 if "60x" in name else 0.0)
            run = run_graph_campaign(cfg, ctx["work"], f"bench_speed_{name}_{cfg.mode}", "auto", timeout_s,
                                     extra=extra)
        finally:
            for process in hogs:
                process.kill()
                process.wait()
        out[name] = {"arguments": extra, "cpu_hogs": len(hogs), "returncode": run["returncode"],
                     "wall_time_s": run.get("wall_time_s"),
                     "clock_running_real_time_factor": run.get("clock_running_real_time_factor"),
                     "samples_used": [c["samples_used"] for c in run.get("per_calibration", [])],
                     "relative_difference_from_offline": differs_from_offline(run, offline)}
    differences = [v["relative_difference_from_offline"] for v in out.values()]
    out["all_equal_to_offline"] = (None if offline is None else
                                   all(d["estimate"] is not None and d["estimate"] <= 1e-9 and d["covariance"] <= 1e-9
                                       and d["same_samples_used"] for d in differences))
    out["what"] = ("hga-campaign in lockstep (recorder on) at each speed; relative differences of every estimate and "
                   "covariance element from the offline campaign's, and the samples used per calibration")
    return out


# --- recorder trials (executors, sustained rate) ---------------------------------------------------

def recorded_counts(campaign_dir: Path, wanted: set[str] | None = None) -> tuple[dict[str, int], list[int]]:
    """Messages per topic over every segment (latched repeats taken out), and every log time."""
    from hga_pointing.bag import passes
    from hga_pointing.bag.reader import BagReader

    totals: dict[str, int] = {}
    times: list[int] = []
    for entry in passes.load_index(campaign_dir).segments:
        bag = BagReader(campaign_dir / entry.name)
        for topic, count in bag.info.counts().items():
            if wanted is None or topic in wanted:
                totals[topic] = totals.get(topic, 0) + count - entry.repeated_latched.get(topic, 0)
        if wanted is not None:
            times += [m.log_time_ns for m in bag.messages(sorted(t for t in bag.info.counts() if t in wanted))]
    return totals, times


def recorder_trial(work: Path, tag: str, executor: str, ticks: int, rate_hz: float,
                   extra: Sequence[str] = ()) -> dict[str, Any]:
    """graph_publisher.py -> recorder: published vs recorded per topic."""
    out_dir = work / tag
    out_dir.mkdir(parents=True, exist_ok=True)
    recorder = start_node("recorder", ["--executor", executor, "--ros-args", "-p", f"output_dir:={out_dir}",
                                       "-p", f"campaign:={RECORDER_CAMPAIGN}", "-p", "discovery_period_s:=0.2",
                                       "-p", "flush_period_s:=0.2", "-p", "index_period_s:=0.5", *extra],
                          out_dir / "recorder.log")
    try:
        peer = subprocess.Popen([sys.executable, str(PEERS / "graph_publisher.py"), str(ticks), str(rate_hz)],
                                env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, err = peer.communicate(timeout=120 + ticks / rate_hz * 3)
        if peer.returncode != 0:
            raise RuntimeError(f"graph_publisher failed: {err[-800:]}")
        published = json.loads(out.strip().splitlines()[-1])
    finally:
        code = stop_process(recorder)
    try:
        recorded, _ = recorded_counts(out_dir / RECORDER_CAMPAIGN)
    except Exception as exc:  # noqa: BLE001 - the recorder's own words say why it recorded nothing
        log_tail = (out_dir / "recorder.log").read_text(errors="replace").strip().splitlines()[-3:]
        raise RuntimeError(f"{exc}; recorder exit code {code}; its log ends: {' | '.join(log_tail)}") from None
    total_pub = sum(published["counts"].values())
    total_rec = sum(recorded.get(t, 0) for t in published["counts"])
    ticks_wall = published["tick_wall_s"]
    span = ticks_wall[-1] - ticks_wall[0] if len(ticks_wall) > 1 else math.nan
    lost = {t: n - recorded.get(t, 0) for t, n in published["counts"].items() if recorded.get(t, 0) != n}
    failure = {} if code in (0, -signal.SIGINT) else {
        "recorder_log_tail": (out_dir / "recorder.log").read_text(errors="replace")[-600:]}
    return {**failure, "executor": executor, "ticks": ticks, "requested_tick_rate_hz": rate_hz, "published": total_pub,
            "recorded": total_rec, "lost_by_topic": lost, "lossless": not lost, "publish_span_s": span,
            "published_msgs_per_s": (total_pub * (len(ticks_wall) - 1) / len(ticks_wall) / span
                                     if span > 0 else math.nan),
            "recorder_exit_code": code}


def bench_executors(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Message throughput of the recorder (the node with the highest message rate) per rclpy executor."""
    per: dict[str, Any] = {}
    for executor in ("single", "multi", "events"):
        trials = []
        for k in range(cfg.executor_repeats):
            try:
                trials.append(recorder_trial(ctx["work"], f"exec_{executor}_{k}", executor, cfg.executor_ticks, 1.0e5))
            except Exception as exc:  # noqa: BLE001 - recorded per executor
                trials.append({"error": f"{type(exc).__name__}: {exc}"})
        good = [t for t in trials if "error" not in t]
        per[executor] = {
            "trials": trials,
            "delivered_msgs_per_s": spread([t["recorded"] / t["publish_span_s"] for t in good]),
            "lossless_all": all(t["lossless"] for t in good) if good else None,
        }
    events = run_graph_campaign(dataclasses.replace(cfg, graph_short=6, graph_max_calibrations=1), ctx["work"],
                                f"bench_events_{cfg.mode}", "events", cfg.events_timeout_s, record=False)
    best = max((e for e in per if per[e]["delivered_msgs_per_s"]["median"]),
               key=lambda e: per[e]["delivered_msgs_per_s"]["median"], default=None)
    lossless = [e for e in per if per[e]["lossless_all"]]
    fastest_lossless = max(lossless, key=lambda e: per[e]["delivered_msgs_per_s"]["median"], default=None)
    return {
        "fastest_lossless": fastest_lossless,
        "what": "graph_publisher.py (test peer, as fast as it can: requested 1e5 ticks/s, ~4.4 messages/tick on "
                "7 topics) -> recorder --executor X; delivered = recorded messages / publishing wall span",
        "ticks": cfg.executor_ticks, "per_executor": per, "fastest": best,
        "events_graph_campaign": {
            "configuration": "--executor events --short 6 --max-calibrations 1 --no-record",
            "timeout_s": cfg.events_timeout_s, "returncode": events["returncode"],
            "finished": events.get("real_time_factor") is not None,
            "real_time_factor": events.get("real_time_factor"),
            "finding": "EventsExecutor does not fire sim-time (/clock) timers in rclpy 9.1.2: the graph campaign "
                       "does not progress with it" if events.get("real_time_factor") is None else "finished",
        },
    }


def bench_recorder(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Sustained recorder throughput without loss at increasing publish rates, until drops."""
    levels = []
    best_lossless = 0.0
    for rate in cfg.recorder_rates_hz:
        ticks = int(rate * cfg.recorder_seconds)
        trials = [recorder_trial(ctx["work"], f"rec_{int(rate)}_{k}", "single", ticks, rate)
                  for k in range(cfg.recorder_repeats)]
        achieved = [t["published_msgs_per_s"] for t in trials]
        lossless = all(t["lossless"] for t in trials)
        levels.append({"requested_tick_rate_hz": rate, "ticks": ticks, "published_msgs_per_s": spread(achieved),
                       "lossless": lossless, "lost": [sum(t["lost_by_topic"].values()) for t in trials],
                       "lost_by_topic": [t["lost_by_topic"] for t in trials]})
        ctx.setdefault("recorder_bag", ctx["work"] / f"rec_{int(rate)}_0" / RECORDER_CAMPAIGN)
        if not lossless:
            break
        best_lossless = max(best_lossless, statistics.median(achieved))
    return {"what": "graph_publisher.py at increasing tick rates -> recorder (single executor); lossless = every "
                    "published message in the bag", "levels": levels,
            "max_lossless_msgs_per_s": best_lossless, "drops_reached": not levels[-1]["lossless"],
            "target_msgs_per_s": TARGETS["recorder_lossless_msgs_per_s"],
            "target_met": best_lossless >= TARGETS["recorder_lossless_msgs_per_s"]}


# --- replay vs raw read ----------------------------------------------------------------------------

PUBLISHED_LINE = re.compile(r"published (?P<n>\d+) messages in (?P<s>[0-9.]+) s of wall time")
"""The replay node's last log line (hga_pointing/nodes/replay.py)."""
PAIRED_RAW_REPEATS = 3
"""Raw reads before and after each replay trial (a read of the bag takes about 0.1 s)."""
LIVE_TOPICS = ("/clock", "/rosout", "/parameter_events", "/diagnostics")
"""Topics the replay node and the receiving recorder also publish themselves (or, /clock, never replay)."""


def largest_segment(campaign_dir: Path) -> Path:
    from hga_pointing.bag.format import split_files

    segments = [d for d in campaign_dir.iterdir() if d.is_dir() and split_files(d)]
    if not segments:
        raise FileNotFoundError(f"no bag segment under {campaign_dir}")
    return max(segments, key=lambda d: sum(p.stat().st_size for p in split_files(d)))


def raw_read(bag_dir: Path, repeats: int, how: str) -> tuple[dict[str, Any], int, dict[str, Any]]:
    """(msgs/s spread, messages, seconds spread) of reading every message of every split of a bag
    with no decoding: ``library`` = ``mcap.reader.make_reader(...).iter_messages(log_time_order=True)``,
    ``indexed`` = :func:`hga_pointing.bag.indexed.indexed_messages` (what the bag tools read with)."""
    from mcap.reader import make_reader

    from hga_pointing.bag.format import split_files
    from hga_pointing.bag.indexed import indexed_messages

    rates, seconds, count = [], [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        count = 0
        for split in split_files(bag_dir):
            if how == "library":
                with split.open("rb") as stream:
                    for _record in make_reader(stream, validate_crcs=True).iter_messages(log_time_order=True):
                        count += 1
            else:
                for _record in indexed_messages(split, None, None, None):
                    count += 1
        seconds.append(time.perf_counter() - t0)
        rates.append(count / seconds[-1])
    return spread(rates), count, spread(seconds)


def campaign_raw_read(campaign_dir: Path, repeats: int, how: str) -> tuple[dict[str, Any], int]:
    """(seconds spread, messages) of a raw read of every segment of a campaign (see :func:`raw_read`)."""
    from hga_pointing.bag.format import split_files

    segments = [d for d in sorted(campaign_dir.iterdir()) if d.is_dir() and split_files(d)]
    totals, count = [0.0] * repeats, 0
    for segment in segments:
        _rate, n, seconds = raw_read(segment, repeats, how)
        count += n
        for k, value in enumerate(seconds["values"]):
            totals[k] += value
    return spread(totals), count


def replay_recorder(out_dir: Path) -> subprocess.Popen:
    """The recorder a replay trial delivers to (wall log times)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return start_node("recorder", ["--ros-args", "-p", f"output_dir:={out_dir}", "-p",
                                   f"campaign:={RECORDER_CAMPAIGN}", "-p", "discovery_period_s:=0.2",
                                   "-p", "log_time:=wall", "-p", "flush_period_s:=0.2"], out_dir / "recorder.log")


def replay_run(out_dir: Path, bag_dir: Path, wait_for: set[str]) -> tuple[int, int, float]:
    """One as-fast-as-possible replay of a bag (waiting for subscribers on ``wait_for``):
    its exit code, and the messages published and the publishing span from its last log line."""
    out_dir.mkdir(parents=True, exist_ok=True)
    waits = ["-p", f"wait_for_topics:={','.join(sorted(wait_for))}", "-p", "wait_timeout_s:=20.0"] if wait_for else []
    replay = start_node("replay", ["--ros-args", "-p", f"bag:={bag_dir}", "-p", "rate:=1000000.0",
                                   "-p", "start_delay_s:=1.0", "-p", "linger_s:=1.0", *waits,
                                   "-p", f"exclude:={','.join(LIVE_TOPICS)}"], out_dir / "replay.log")
    try:
        replay.wait(timeout=300)
    finally:
        stop_process(replay)
    published = PUBLISHED_LINE.search((out_dir / "replay.log").read_text(errors="replace"))
    if published is None:
        raise RuntimeError(f"replay: no 'published ...' line in {out_dir / 'replay.log'}")
    return replay.returncode, int(published["n"]), float(published["s"])


def publish_ceiling_trial(out_dir: Path, bag_dir: Path, wanted: set[str], recorder: bool = True) -> dict[str, Any]:
    """One run of the publish-only peer (into a recorder, unless not ``recorder``): published, span,
    received (None without a recorder)."""
    receiver = replay_recorder(out_dir) if recorder else None
    try:
        done = subprocess.run([sys.executable, str(PEERS / "publish_ceiling.py"), str(bag_dir),
                               ",".join(sorted(wanted)), ",".join(LIVE_TOPICS)],
                              capture_output=True, text=True, timeout=300, env=dict(os.environ))
    finally:
        if receiver is not None:
            stop_process(receiver)
    if done.returncode != 0:
        raise RuntimeError(f"publish_ceiling.py exit code {done.returncode}: {done.stderr[-600:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if receiver is None:
        return {**result, "received": None}
    counts, _ = recorded_counts(out_dir / RECORDER_CAMPAIGN, wanted)
    return {**result, "received": sum(counts.values())}


def bench_replay(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """Replay as fast as possible (delivered to a recorder) vs a raw mcap read of the same bag."""
    from hga_pointing.bag.reader import BagReader

    source = ctx.get("campaign_bag") or ctx.get("recorder_bag")
    if source is None:
        raise RuntimeError("no recorded bag (graph campaign and recorder sections both failed)")
    bag_dir = largest_segment(Path(source))
    info = BagReader(bag_dir).info
    wanted = {t for t, n in info.counts().items() if n > 0 and t not in LIVE_TOPICS}
    expected = sum(n for t, n in info.counts().items() if t in wanted)
    raw, raw_count, _ = raw_read(bag_dir, cfg.raw_repeats, "library")
    indexed_raw, _, _ = raw_read(bag_dir, cfg.raw_repeats, "indexed")
    trials, rates, publish_rates, ceiling, paired = [], [], [], [], []
    lost_by_topic: dict[str, int] = {}
    """Messages a trial's recorder lacks, per topic, summed over the trials."""
    for k in range(cfg.replay_repeats):
        # Paired: the machine's speed changes by 2x within minutes here, so each trial's replay
        # and publish-only peer are read against raw reads of the same minute.
        raw_before = raw_read(bag_dir, PAIRED_RAW_REPEATS, "library")[0]["median"]
        out_dir = ctx["work"] / f"replay_{k}"
        recorder = replay_recorder(out_dir)
        try:
            exit_code, n_published, publish_span_s = replay_run(out_dir, bag_dir, wanted)
        finally:
            stop_process(recorder)
        counts, times = recorded_counts(out_dir / RECORDER_CAMPAIGN, wanted)
        received = sum(counts.values())
        for topic in wanted:
            short = info.counts()[topic] - counts.get(topic, 0)
            if short > 0:
                lost_by_topic[topic] = lost_by_topic.get(topic, 0) + short
        span_s = (max(times) - min(times)) / 1e9 if len(times) > 1 else math.nan
        rate = received / span_s if span_s > 0 else math.nan
        rates.append(rate)
        publish_rate = n_published / publish_span_s
        publish_rates.append(publish_rate)
        trials.append({"received": received, "expected": expected, "complete": received >= expected,
                       "receive_span_s": span_s, "msgs_per_s": rate, "published": n_published,
                       "publish_span_s": publish_span_s, "publish_msgs_per_s": publish_rate,
                       "replay_exit_code": exit_code})
        ceiling.append(publish_ceiling_trial(ctx["work"] / f"ceiling_{k}", bag_dir, wanted))
        # The same two with no subscriber: what publishing costs before any delivery.
        _, alone_n, alone_span_s = replay_run(ctx["work"] / f"replay_alone_{k}", bag_dir, set())
        ceiling_alone = publish_ceiling_trial(ctx["work"] / f"ceiling_alone_{k}", bag_dir, set(), recorder=False)
        raw_after = raw_read(bag_dir, PAIRED_RAW_REPEATS, "library")[0]["median"]
        raw_k = statistics.mean([raw_before, raw_after])
        paired.append({"raw_read_msgs_per_s_before": raw_before, "raw_read_msgs_per_s_after": raw_after,
                       "replay_to_raw_ratio": publish_rate / raw_k,
                       "publish_ceiling_to_raw_ratio": ceiling[-1]["published"] / ceiling[-1]["span_s"] / raw_k,
                       "replay_to_publish_ceiling_ratio": publish_rate * ceiling[-1]["span_s"]
                       / ceiling[-1]["published"],
                       "unsubscribed_replay_to_raw_ratio": alone_n / alone_span_s / raw_k,
                       "unsubscribed_publish_ceiling_to_raw_ratio":
                           ceiling_alone["published"] / ceiling_alone["span_s"] / raw_k,
                       "unsubscribed_publish_ceiling_cpu_us_per_msg":
                           ceiling_alone["cpu_s"] / ceiling_alone["published"] * 1e6})
    ceiling_rate = spread([c["published"] / c["span_s"] for c in ceiling])
    replay_rate = spread(rates)
    publish_rate_spread = spread(publish_rates)
    ratio = statistics.median(t["replay_to_raw_ratio"] for t in paired)
    return {"bag": str(bag_dir), "bag_messages": info.message_count, "replayed_topics": sorted(wanted),
            "all_trials_complete": all(t["complete"] for t in trials),
            "note_on_loss": "every reliable writer of the replay keeps 10,000 samples (resend_depth, "
                            "latched_depth), so a sample the transport drops as fast as possible can be resent; "
                            "with latched_depth 1 the latched topics (status, navigation) lost some that way",
            "lost_by_topic": lost_by_topic,
            "publish_ceiling_msgs_per_s": ceiling_rate,
            "publish_ceiling_to_raw_ratio": statistics.median(t["publish_ceiling_to_raw_ratio"] for t in paired),
            "replay_to_publish_ceiling_ratio": statistics.median(t["replay_to_publish_ceiling_ratio"] for t in paired),
            "paired_trials": paired,
            "unsubscribed_replay_to_raw_ratio": statistics.median(t["unsubscribed_replay_to_raw_ratio"]
                                                                  for t in paired),
            "unsubscribed_publish_ceiling_to_raw_ratio": statistics.median(
                t["unsubscribed_publish_ceiling_to_raw_ratio"] for t in paired),
            "publish_ceiling_thread_cpu_us_per_msg": spread([c["cpu_s"] / c["published"] * 1e6 for c in ceiling]),
            "publish_ceiling_thread_wall_us_per_msg": spread([c["span_s"] / c["published"] * 1e6 for c in ceiling]),
            "unsubscribed_publish_ceiling_thread_cpu_us_per_msg": spread(
                [t["unsubscribed_publish_ceiling_cpu_us_per_msg"] for t in paired]),
            "paired_what": "trial k: raw read (3 repeats), replay trial, publish-only trial, both again with no "
                           "subscriber (unsubscribed_*: no recorder, no delivery), raw read (3 repeats); "
                           "its ratios are against the mean of its two raw reads, and the section's ratios are "
                           "the medians of the trials' (raw_read_msgs_per_s is the section's own raw read, before "
                           "the trials)",
            "publish_ceiling_trials": ceiling,
            "publish_ceiling_what": "the bag's messages read into memory first, then published one after the other "
                                    "with the replay's QoS to the same recorder (test/integration/peers/"
                                    "publish_ceiling.py): rclpy publish() into Fast DDS alone, the most any "
                                    "Python replay reaches here",
            "raw_read_messages": raw_count,
            "raw_read_msgs_per_s": raw, "indexed_raw_read_msgs_per_s": indexed_raw,
            "replay_to_indexed_raw_ratio": publish_rate_spread["median"] / indexed_raw["median"],
            "replay_publish_msgs_per_s": publish_rate_spread,
            "replay_msgs_per_s": replay_rate, "trials": trials,
            "replay_to_raw_ratio": ratio, "delivered_to_raw_ratio": replay_rate["median"] / raw["median"],
            "what": "replay node rate:=1e6 -> recorder log_time:=wall. Replay throughput (against the target: the "
                    "median of the trials' paired ratios) = messages the replay published / its publishing wall "
                    "span (its own log line: schedule and rclpy publish; the bag is read ahead, before the first "
                    "message); delivered = messages the recorder received "
                    "/ span of their wall receive times (topics except /clock, /rosout), so it includes DDS and "
                    "the recorder; raw = mcap make_reader().iter_messages() over the same bag's split files (the "
                    "issue's baseline); indexed raw = the bag tools' own reader (hga_pointing.bag.indexed), no "
                    "decoding either",
            "target_ratio": TARGETS["replay_to_raw_ratio"], "target_met": ratio >= TARGETS["replay_to_raw_ratio"]}


# --- offline reduction of a recorded bag -----------------------------------------------------------

def bench_reduction(cfg: BenchConfig, ctx: dict[str, Any]) -> dict[str, Any]:
    """hga-reduce on the recorded campaign bag beside a raw read of the same bag, in the same run."""
    source = ctx.get("campaign_bag")
    if source is None:
        raise RuntimeError("no recorded campaign bag (the graph campaign section failed; or pass --campaign-bag)")
    source = Path(source)
    total_messages = sum(recorded_counts(source)[0].values())
    raw_library, raw_count = campaign_raw_read(source, cfg.raw_repeats, "library")
    raw_indexed, _ = campaign_raw_read(source, cfg.raw_repeats, "indexed")
    walls, inside, codes, tail, calibrations = [], [], [], "", None
    for k in range(cfg.reduction_repeats):
        out = ctx["work"] / f"reduce_{k}.json"
        t0 = time.perf_counter()
        done = subprocess.run([str(exe("hga-reduce")), str(source), "--check", "--json", str(out)],
                              capture_output=True, text=True, timeout=600)
        walls.append(time.perf_counter() - t0)
        codes.append(done.returncode)
        tail = (done.stdout + done.stderr)[-800:]
        if out.is_file():
            report = json.loads(out.read_text())
            inside.append(report["wall_time_s"])
            calibrations = [{"number": c["number"], "samples_used": c["samples_used"],
                             "recorded_samples_used": c["recorded_samples_used"],
                             "max_relative_difference": c["max_relative_difference"]}
                            for c in report["calibrations"]]
    if any(code not in (0, 1) for code in codes) or len(inside) != len(walls):
        raise RuntimeError(f"hga-reduce exit codes {codes}: {tail}")
    wall = spread(walls)
    return {"bag": str(source), "messages": total_messages, "raw_read_messages": raw_count,
            "total_time_s": wall, "reduction_time_s": spread(inside),
            "startup_and_exit_s": spread([w - i for w, i in zip(walls, inside, strict=True)]),
            "raw_library_read_s": raw_library, "raw_indexed_read_s": raw_indexed,
            "msgs_per_s": spread([total_messages / w for w in walls]), "calibrations": calibrations,
            "equal_to_live": all(code == 0 for code in codes),
            "jobs": len(os.sched_getaffinity(0)),
            "note": "total = process wall time of 'hga-reduce --check' (its default --jobs: the usable cores; Python "
                    "start-up and imports included); "
                    "reduction = its own figure, from opening the bags to the last estimate; raw reads are of "
                    "every message of every segment of the same campaign, no decoding, in the same run",
            "target_total_s": TARGETS["offline_reduction_total_s"],
            "target_met": (wall["median"] <= TARGETS["offline_reduction_total_s"]) if cfg.mode == "full" else None}


# --- driver ----------------------------------------------------------------------------------------

SECTIONS: dict[str, Callable[[BenchConfig, dict[str, Any]], dict[str, Any]]] = {
    "filter": bench_filter,
    "offline_campaign": bench_offline,
    "monte_carlo": bench_monte_carlo,
    "monte_carlo_pooled": bench_monte_carlo_pooled,
    "planning": bench_planning,
    "graph_campaign": bench_graph_campaign,
    "graph_speeds": bench_graph_speeds,
    "executors": bench_executors,
    "recorder": bench_recorder,
    "replay": bench_replay,
    "offline_reduction": bench_reduction,
}


def fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}g}" if abs(value) < 1000 else f"{value:,.0f}"
    return str(value)


def table_rows(results: dict[str, Any]) -> list[tuple[str, str, Any, Any, Any, Any, str]]:
    """(section, figure, median, min, max, repeats, target) for the printed table."""
    rows: list[tuple[str, str, Any, Any, Any, Any, str]] = []
    sec = results["sections"]

    def add(section: str, figure: str, stats: dict[str, Any] | None, target: str = "") -> None:
        if stats:
            rows.append((section, figure, stats["median"], stats["min"], stats["max"], stats["repeats"], target))

    def met(entry: dict[str, Any]) -> str:
        return {True: "met", False: "MISSED", None: "n/a (quick)"}[entry.get("target_met")]

    for name, entry in sec.items():
        if "error" in entry:
            rows.append((name, "ERROR: " + entry["error"].splitlines()[0][:70], None, None, None, None, ""))
    if "result" in sec.get("filter", {}):
        f = sec["filter"]["result"]
        add("filter", "filterpy updates/s", f["filterpy_updates_per_s"], f">= 10,000 {met(f)}")
        add("filter", "numpy updates/s", f["numpy_updates_per_s"],
            f"same numbers: {fmt(f['same_numbers']['equal'])}")
    if "result" in sec.get("offline_campaign", {}):
        o = sec["offline_campaign"]["result"]
        add("offline", f"campaign wall s ({o['configuration']['calibrations']} cal)", o["wall_time_s"])
        add("offline", "real-time factor", o["real_time_factor"])
    if "result" in sec.get("monte_carlo", {}):
        m = sec["monte_carlo"]["result"]
        for p in m["points"]:
            add("monte carlo", f"{p['runs']} runs, {p['workers']} worker(s): campaigns/s", p["campaigns_per_s"])
        rows.append(("monte carlo", "core efficiency (1 = linear)", m["scaling"]["core_efficiency"], None, None, 1,
                     "close to 1"))
    if "result" in sec.get("graph_campaign", {}):
        g = sec["graph_campaign"]["result"]
        target = "< 60 s, >= 360x " + met(g)
        add("graph", f"campaign wall s ({g.get('calibrations')} cal)", g["wall_time"], target)
        add("graph", "real-time factor", g["real_time_factor_spread"])
        add("graph", "start-up wall s (nodes up and matched)", g["startup_wall_s"])
        add("graph", "real-time factor while the clock runs", g["clock_running_real_time_factor"])
        add("graph", "CPU s, all graph processes", g["graph_cpu_s"])
        offline = g.get("offline_samples_used_total")
        add("graph", "samples used, all calibrations", g.get("samples_used_total"),
            f"offline: {offline}" if offline else "")
        add("graph", "largest NEES of a calibration", g.get("nees_max"), "chi2(11): 95 % below 19.7")
        for node, n in sorted(g["nodes"].items()):
            add("graph node", f"{node}: CPU s", n["cpu_s"])
            add("graph node", f"{node}: peak RSS MiB", n["peak_rss_mib"])
    if "result" in sec.get("graph_speeds", {}):
        gs = sec["graph_speeds"]["result"]
        for name, v in gs.items():
            if isinstance(v, dict) and "wall_time_s" in v:
                d = v["relative_difference_from_offline"]
                rows.append(("graph speed", f"{name}: wall s (estimate, covariance vs offline)", v["wall_time_s"],
                             None, None, 1, f"{fmt(d['estimate'])}, {fmt(d['covariance'])}; same samples "
                                            f"{fmt(d['same_samples_used'])}"))
        rows.append(("graph speed", "every speed equal to offline (1e-9)", gs["all_equal_to_offline"], None, None, 1,
                     ""))
    if "result" in sec.get("executors", {}):
        e = sec["executors"]["result"]
        for name, per in e["per_executor"].items():
            add("executor", f"{name}: recorder msgs/s", per["delivered_msgs_per_s"],
                f"lossless {fmt(per['lossless_all'])}")
        ev = e["events_graph_campaign"]
        rows.append(("executor", "events: graph campaign finishes", ev["finished"], None, None, 1, ""))
    if "result" in sec.get("recorder", {}):
        r = sec["recorder"]["result"]
        for level in r["levels"]:
            add("recorder", f"{level['requested_tick_rate_hz']:g} ticks/s: msgs/s (lossless {fmt(level['lossless'])})",
                level["published_msgs_per_s"])
        rows.append(("recorder", "max lossless msgs/s", r["max_lossless_msgs_per_s"], None, None, None,
                     f">= 2,000 {met(r)}"))
    if "result" in sec.get("replay", {}):
        p = sec["replay"]["result"]
        add("replay", "raw mcap read msgs/s", p["raw_read_msgs_per_s"])
        add("replay", "raw indexed read msgs/s", p["indexed_raw_read_msgs_per_s"])
        add("replay", "replay published msgs/s", p["replay_publish_msgs_per_s"])
        add("replay", "delivered to a recorder msgs/s", p["replay_msgs_per_s"])
        rows.append(("replay", "replay / raw (paired)", p["replay_to_raw_ratio"], None, None, None,
                     f">= 0.5 {met(p)}"))
        rows.append(("replay", "delivered / raw", p["delivered_to_raw_ratio"], None, None, None, ""))
        rows.append(("replay", "replay / indexed raw", p["replay_to_indexed_raw_ratio"], None, None, None, ""))
        if "publish_ceiling_msgs_per_s" in p:
            add("replay", "publish only (ceiling) msgs/s", p["publish_ceiling_msgs_per_s"])
            rows.append(("replay", "publish only / raw (paired)", p["publish_ceiling_to_raw_ratio"], None, None,
                         None, ""))
        if "unsubscribed_replay_to_raw_ratio" in p:
            rows.append(("replay", "no subscriber: replay / raw", p["unsubscribed_replay_to_raw_ratio"], None, None,
                         None, ""))
            rows.append(("replay", "no subscriber: publish only / raw", p["unsubscribed_publish_ceiling_to_raw_ratio"],
                         None, None, None, ""))
        if "publish_ceiling_thread_cpu_us_per_msg" in p:
            add("replay", "publish only: thread CPU us/msg", p["publish_ceiling_thread_cpu_us_per_msg"])
            add("replay", "publish only: wall us/msg", p["publish_ceiling_thread_wall_us_per_msg"])
            add("replay", "no subscriber: thread CPU us/msg", p["unsubscribed_publish_ceiling_thread_cpu_us_per_msg"])
        if "replay_to_publish_ceiling_ratio" in p:
            rows.append(("replay", "replay / publish only (paired)", p["replay_to_publish_ceiling_ratio"], None, None,
                         None, ""))
        rows.append(("replay", "every replay trial complete", p["all_trials_complete"], None, None,
                     len(p["trials"]), ""))
    if "result" in sec.get("planning", {}):
        p = sec["planning"]["result"]
        w = p["predict_table_a1"]["wall_time_s"]
        rows.append(("planning", "predict Table A1 s", w["median"], w["min"], w["max"], w["repeats"], ""))
        for label in ("in_process", "local_cluster_2"):
            if f"optimise_{label}" in p:
                o = p[f"optimise_{label}"]
                rows.append(("planning", f"optimise, {label}: s", o["wall_time_s"], None, None, 1, ""))
                rows.append(("planning", f"optimise, {label}: schedules/s", o["schedules_per_s"], None, None, 1, ""))
    if "result" in sec.get("offline_reduction", {}):
        d = sec["offline_reduction"]["result"]
        add("reduction", "total s", d["total_time_s"], f"<= 2 s {met(d)}")
        add("reduction", "of which reduction s", d["reduction_time_s"])
        add("reduction", "raw mcap read s", d["raw_library_read_s"])
        add("reduction", "raw indexed read s", d["raw_indexed_read_s"])
        add("reduction", "msgs/s", d["msgs_per_s"])
        rows.append(("reduction", "equal to the live estimates", d["equal_to_live"], None, None, None, ""))
    return rows


def print_table(results: dict[str, Any]) -> None:
    rows = table_rows(results)
    for name, entry in results["sections"].items():
        probe = entry.get("speed_probe_s")
        if probe:
            rows.append((name, "speed probe before / after, s", probe["before"]["median"], None, None,
                         probe["before"]["repeats"], f"after {fmt(probe['after']['median'])} s"))
    header = ("section", "figure", "median", "min", "max", "n", "target")
    cells = [header] + [(a, b, fmt(c), fmt(d), fmt(e), fmt(f), g) for a, b, c, d, e, f, g in rows]
    widths = [max(len(str(row[i])) for row in cells) for i in range(len(header))]
    m = results["machine"]
    print(f"\nbench ({results['mode']}) on {m['cpu_model']}, {m['logical_cores']} cores, "
          f"load at start {m['load_average_at_start'][0]:.1f}")
    for k, row in enumerate(cells):
        print("  ".join(str(c).ljust(w) if i < 2 or i == 6 else str(c).rjust(w)
                        for i, (c, w) in enumerate(zip(row, widths, strict=True))))
        if k == 0:
            print("  ".join("-" * w for w in widths))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="minutes-long configuration")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "results.json")
    parser.add_argument("--only", nargs="*", choices=sorted(SECTIONS), help="run only these sections")
    parser.add_argument("--keep-work", action="store_true", help="keep the bags and logs (path printed)")
    parser.add_argument("--campaign-bag", type=Path, default=None,
                        help="a recorded campaign directory for the replay and reduction sections (default: "
                             "the graph_campaign section's first bag)")
    args = parser.parse_args(argv)
    cfg = QUICK if args.quick else FULL
    os.environ.setdefault("ROS_DOMAIN_ID", "217")
    work = Path(tempfile.mkdtemp(prefix="hga_bench_"))
    ctx: dict[str, Any] = {"work": work}
    if args.campaign_bag is not None:
        if not (args.campaign_bag / "index.yaml").is_file():
            parser.error(f"--campaign-bag {args.campaign_bag}: not a campaign directory (no index.yaml)")
        ctx["campaign_bag"] = args.campaign_bag.resolve()
    results: dict[str, Any] = {
        "mode": cfg.mode, "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": machine(), "configuration": dataclasses.asdict(cfg), "targets": TARGETS,
        "ros_domain_id": os.environ["ROS_DOMAIN_ID"], "sections": {},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    for name, section in SECTIONS.items():
        if args.only and name not in args.only:
            continue
        print(f"[bench] {name} ...", flush=True)
        probe_before = speed_probe()
        t0 = time.perf_counter()
        try:
            entry: dict[str, Any] = {"result": section(cfg, ctx)}
        except Exception as exc:  # noqa: BLE001 - one failing section must not stop the others
            entry = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()[-3000:]}
        entry["section_wall_s"] = time.perf_counter() - t0
        entry["speed_probe_s"] = {"before": probe_before, "after": speed_probe(),
                                  "what": f"{PROBE_ITERATIONS:,} additions in a pure-Python loop, "
                                          f"{PROBE_REPEATS} times (lower is a faster machine)"}
        results["sections"][name] = entry
        print(f"[bench] {name}: {'ERROR ' + entry['error'] if 'error' in entry else 'ok'} "
              f"({entry['section_wall_s']:.1f} s)", flush=True)
        args.out.write_text(json.dumps(results, indent=1, default=str))
    results["total_wall_s"] = time.perf_counter() - t_all
    results["load_average_at_end"] = list(os.getloadavg())
    results["work_dir"] = str(work) if args.keep_work else None
    args.out.write_text(json.dumps(results, indent=1, default=str))
    print_table(results)
    print(f"\nwrote {args.out}")
    if args.keep_work:
        print(f"bags and logs kept in {work}")
    else:
        import shutil

        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
