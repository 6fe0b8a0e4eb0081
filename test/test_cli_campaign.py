"""Tests of the hga-campaign command line (hga_pointing/cli/campaign.py), offline mode only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hga_pointing.cli.campaign import build_parser, main, sequencer_config
from hga_pointing.sequencing.sequencer import SequencerConfig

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
    assert set(payload["sources"]) == {"truth", "schedule", "prior", "models", "mission"}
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
