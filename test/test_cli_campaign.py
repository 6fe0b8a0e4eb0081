"""Tests of the hga-campaign command line (hga_pointing/cli/campaign.py), offline mode only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hga_pointing.cli.campaign import build_parser, main, sequencer_config
from hga_pointing.sequencing.actions import SequencerConfig

CALIBRATION_KEYS = {"number", "day", "estimate", "sigma", "truth", "nees", "ellipse_3sigma_semimajor_arcmin",
                    "boresight_error_deg", "worst_case_pointing_deg"}
PARAMETERS = {f"z{k}" for k in range(1, 12)}


def test_parser_defaults_and_short_patterns() -> None:
    args = build_parser().parse_args(["--offline"])
    assert (args.seed, args.short, args.max_calibrations, args.monte_carlo) == (0, None, None, 0)
    assert sequencer_config(args) == SequencerConfig()
    short = build_parser().parse_args(["--offline", "--short", "6", "--short-dwell", "150"])
    assert sequencer_config(short) == SequencerConfig(shortened_points=6, shortened_dwell_s=150.0)


def test_offline_run_writes_the_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results" / "campaign.json"
    code = main(["--offline", "--quiet", "--max-calibrations", "1", "--short", "6", "--short-dwell", "150",
                 "--json", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed
    assert "3-sigma error-ellipse semi-major axis (arcmin)" in printed
    payload = json.loads(out.read_text())
    assert payload["mode"] == "offline" and payload["seed"] == 0
    assert set(payload["sources"]) == {"truth", "schedule", "prior", "models", "mission", "faults"}
    assert len(payload["calibrations"]) == 1
    cal = payload["calibrations"][0]
    assert CALIBRATION_KEYS <= set(cal)
    assert (cal["number"], cal["day"]) == (1, 19.0)
    for key in ("estimate", "sigma", "truth"):
        assert set(cal[key]) == PARAMETERS
    assert set(cal["worst_case_pointing_deg"]) == {"x", "s"}
    assert cal["samples_used"] > 0
    assert {"a_priori", "encounters", "final", "memo"} <= set(payload["summary"])
    assert not list(out.parent.glob("*.tmp"))  # written atomically


def test_broken_truth_file_exits_2_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken_truth.yaml"
    broken.write_text("z4_mrad: [1,\n")
    out = tmp_path / "never.json"
    code = main(["--offline", "--quiet", "--truth", str(broken), "--json", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("hga-campaign: ")
    assert f"{broken}: malformed YAML" in err
    assert not out.exists()


def test_bad_value_in_truth_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "truth.yaml"
    bad.write_text("z4_mrad: 1000.0\n")
    assert main(["--offline", "--quiet", "--truth", str(bad)]) == 2
    assert f"{bad}: z4_mrad: must be <= 100" in capsys.readouterr().err


def test_overlapping_outages_in_faults_name_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "faults.yaml"
    bad.write_text("downlink_outages:\n  - {start_days_from_launch: 19.0, duration_s: 600}\n"
                   "  - {start_days_from_launch: 19.005, duration_s: 60}\n")
    assert main(["--offline", "--quiet", "--faults", str(bad)]) == 2
    assert (f"{bad}: downlink_outages[1].start_days_from_launch: must not begin before the previous outage ends"
            in capsys.readouterr().err)


def test_a_calibration_that_used_no_samples_is_not_a_result(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A 20-s point loses all its samples to the slew and transient rejection: the
    campaign still writes what it did, but exits 3 naming the calibration and why."""
    from hga_pointing.cli.campaign import EXIT_NOT_MEASURED

    out = tmp_path / "empty.json"
    code = main(["--offline", "--quiet", "--max-calibrations", "1", "--short", "1", "--short-dwell", "20",
                 "--seed", "3", "--json", str(out)])
    assert code == EXIT_NOT_MEASURED == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["hga-campaign: not a result: calibration 1: used no samples "
                   "(16 rejected: not in a pattern point 1, slew 12, transient 3)"]
    payload = json.loads(out.read_text())
    assert payload["calibrations"][0]["samples_used"] == 0


def test_log_tail_gives_the_last_non_empty_lines(tmp_path: Path) -> None:
    from hga_pointing.cli.orchestrator import last_log_line, log_tail

    log = tmp_path / "calibration.log"
    log.write_text("[INFO] waiting\n\nFatal Python error: Segmentation fault\n  File \"x.py\", line 3 in f\n\n")
    assert log_tail(log, 2) == ["Fatal Python error: Segmentation fault", '  File "x.py", line 3 in f']
    assert log_tail(log, 25)[0] == "[INFO] waiting"
    assert last_log_line(log) == 'File "x.py", line 3 in f'
    assert log_tail(tmp_path / "missing.log", 5) == [] and last_log_line(tmp_path / "missing.log") == ""


def test_node_problems_name_the_node_and_what_it_missed() -> None:
    from hga_pointing.cli.orchestrator import NodeHealth, node_problems, required_outputs
    from hga_pointing.estimation.summary import unmeasured_calibrations

    assert required_outputs("attitude_control") == ("/spacecraft/attitude/telemetry", "/truth/attitude")
    assert required_outputs("recorder") == ()
    assert set(required_outputs("calibration")) == {"/ground/calibration/estimate", "/ground/calibration/status",
                                                     "/ground/calibration/correction"}
    healthy = {"running": "true", "/spacecraft/attitude/telemetry.published": "60", "/truth/attitude.published": "60"}
    health = {
        "attitude_control": NodeHealth("limit cycling", healthy, 1.0),
        "navigation": NodeHealth("waiting for /clock", {"running": "false"}, 1.0),
        "aps_emulator": NodeHealth("idle", {"running": "true", "/spacecraft/aps/telemetry.published": "3",
                                            "/truth/aps.published": "0"}, 1.0),
    }
    assert node_problems(["attitude_control"], health) == []
    assert node_problems(["attitude_control", "navigation", "aps_emulator", "dss14_agc"], health) == [
        "navigation: never reached its running state (last status: 'waiting for /clock')",
        "aps_emulator: published nothing on /truth/aps",
        "dss14_agc: no /diagnostics received: the node never came up",
    ]
    assert unmeasured_calibrations([{"number": 1, "samples_used": 30, "samples_rejected": 2},
                                    {"number": 2, "samples_used": 0, "samples_rejected": 4,
                                     "rejections": {"transient": 1, "slew": 3}}]) == [
        "calibration 2: used no samples (4 rejected: slew 3, transient 1)"]


@pytest.mark.parametrize("text, expected", [
    ("attitude_control:period_s:=2.0", ("attitude_control", "period_s", 2.0)),
    ("calibration:resume:=true", ("calibration", "resume", True)),
    ("dss14_agc:models_file:=/x/y.yaml", ("dss14_agc", "models_file", "/x/y.yaml")),
])
def test_node_param_parses_like_ros_args(text: str, expected: tuple) -> None:
    from hga_pointing.cli.orchestrator import parse_node_param

    assert parse_node_param(text) == expected


@pytest.mark.parametrize("text", ["period_s:=2.0", "attitude_control:period_s=2.0", ":x:=1", "a:b:=[1,"])
def test_node_param_refuses_a_malformed_setting_naming_it(text: str) -> None:
    from hga_pointing.cli.orchestrator import parse_node_param
    from hga_pointing.errors import ConfigError

    with pytest.raises(ConfigError, match=r"--node-param"):
        parse_node_param(text)


def test_the_launch_file_names_every_process_and_finds_its_parameters_beside_itself(tmp_path: Path) -> None:
    import ast

    from hga_pointing.cli.orchestrator import Process, launch_file_text

    processes = [Process("recorder"), Process("mission_clock"), Process("calibration")]
    text = launch_file_text(processes, "params.yaml")
    tree = ast.parse(text)  # valid Python
    nodes = [call for call in ast.walk(tree) if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node"]
    executables = [next(k.value.value for k in call.keywords if k.arg == "executable") for call in nodes]
    assert executables == ["recorder", "mission_clock", "calibration"]
    assert all(ast.unparse(next(k.value for k in call.keywords if k.arg == "parameters")) == "[PARAMS]"
               for call in nodes)
    assert "os.path.dirname(os.path.abspath(__file__)), 'params.yaml'" in text
    assert str(tmp_path) not in text and "/tmp" not in text


def test_the_clock_waits_until_each_writer_has_matched_its_readers() -> None:
    """A subscription in the ROS graph is not a match: until the publisher node reports (on its
    /diagnostics) that its writer has matched every required reader, the pair is still missing."""
    from types import SimpleNamespace

    from hga_pointing.cli.orchestrator import GraphWatcher, NodeHealth

    class Graph:
        def get_subscriptions_info_by_topic(self, topic: str) -> list[SimpleNamespace]:
            return [SimpleNamespace(node_name="dss14_agc"), SimpleNamespace(node_name="recorder")]

        def get_publishers_info_by_topic(self, topic: str) -> list[SimpleNamespace]:
            return [SimpleNamespace(node_name="aps_emulator"), SimpleNamespace(node_name="ros2_cli")]

    required = {"dss14_agc": ("/truth/aps",), "recorder": ("/truth/aps",)}
    publishers = frozenset({"aps_emulator", "dss14_agc", "recorder"})
    watcher = SimpleNamespace(node=Graph(), health={})
    assert GraphWatcher.missing_matches(watcher, required, publishers) == [  # type: ignore[arg-type]
        "aps_emulator's writer of /truth/aps (0 of 2 readers matched)"]
    watcher.health["aps_emulator"] = NodeHealth("idle", {"/truth/aps.subscribers": "1"}, 1.0)
    assert GraphWatcher.missing_matches(watcher, required, publishers) == [  # type: ignore[arg-type]
        "aps_emulator's writer of /truth/aps (1 of 2 readers matched)"]
    watcher.health["aps_emulator"] = NodeHealth("idle", {"/truth/aps.subscribers": "2"}, 2.0)
    assert GraphWatcher.missing_matches(watcher, required, publishers) == []  # type: ignore[arg-type]
    assert GraphWatcher.missing_matches(watcher, {"calibration": ("/truth/aps",)}, publishers) == [  # type: ignore[arg-type]
        "calibration <- /truth/aps"]
