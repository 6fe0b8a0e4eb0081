"""hga-reduce on recorded campaigns gives the live estimates (README, "Bags, replay and offline reduction").

Run the way a user runs it, through ``scripts/with-env hga-reduce BAG --json``:

- on the shipped ``bags/example`` (whole campaign, and one pass bag alone)
  every parameter, every covariance entry and the sample counts equal the
  final estimates the live calibration node recorded in the bag;
- on a freshly recorded shortened campaign (two calibrations through the
  whole multi-process graph with the recorder, about 45 s on a quiet
  machine) likewise, and equal to what the campaign's own monitor received.

Tolerance: :data:`RELATIVE` of the larger of |value| and its 1-sigma (a
mean), or of sqrt(P_ii P_jj) (a covariance entry).  The live node and the
reduction run the same code on the same records, so they agree to the last
bit; the tolerance only allows for the JSON round trip.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[2]
WITH_ENV = REPO / "scripts" / "with-env"
EXAMPLE = REPO / "bags" / "example"
RELATIVE = 1.0e-9
FRESH_ARGS = ["--short", "4", "--short-dwell", "120", "--max-calibrations", "2", "--speedup", "60", "--seed", "3"]


def hga_reduce(bag: Path, out: Path) -> tuple[subprocess.CompletedProcess[str], dict[str, Any]]:
    proc = subprocess.run([str(WITH_ENV), "hga-reduce", str(bag), "--json", str(out), "--check"],
                          capture_output=True, text=True, timeout=180, env=dict(os.environ))
    payload = json.loads(out.read_text()) if out.is_file() else {}
    return proc, payload


def assert_close(value: float, expected: float, sigma: float, what: str) -> None:
    scale = max(abs(expected), abs(sigma))
    assert abs(value - expected) <= RELATIVE * scale, (what, value, expected, sigma)


def assert_equals_recorded(calibration: dict[str, Any]) -> None:
    number = calibration["number"]
    assert calibration["recorded_estimate"] is not None, f"calibration {number}: no final estimate in the bag"
    for name, value in calibration["estimate"].items():
        assert_close(value, calibration["recorded_estimate"][name], calibration["sigma"][name],
                     f"calibration {number} {name}")
    assert calibration["max_relative_difference"] <= RELATIVE, calibration  # covariance entries too
    assert calibration["samples_used"] == calibration["recorded_samples_used"]
    assert calibration["complete"]


def test_reduce_the_shipped_example_campaign(tmp_path: Path) -> None:
    proc, payload = hga_reduce(EXAMPLE, tmp_path / "reduced.json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    cals = payload["calibrations"]
    assert [c["number"] for c in cals] == [1, 2]
    for calibration in cals:
        assert_equals_recorded(calibration)
        assert calibration["samples_used"] > 30
        assert calibration["samples_rejected"] == calibration["recorded_samples_rejected"]
        # Neither the recorder nor the live node lost a message of the pass, and the
        # recorder was recording from its start.
        assert calibration["bag_lost"] == {} and calibration["live_lost"] == {}
        assert calibration["late_start_s"] == 0.0
    assert "reduced 2 pass(es)" in proc.stdout


def test_reduce_one_pass_bag_of_the_example(tmp_path: Path) -> None:
    """A pass bag alone (hga-reduce reads the segments beside it too) gives the same."""
    whole, whole_payload = hga_reduce(EXAMPLE, tmp_path / "whole.json")
    proc, payload = hga_reduce(EXAMPLE / "cal02_day035", tmp_path / "cal02.json")
    assert proc.returncode == 0 and whole.returncode == 0, proc.stdout + proc.stderr
    [calibration] = payload["calibrations"]
    assert calibration["number"] == 2
    assert_equals_recorded(calibration)
    assert calibration["estimate"] == whole_payload["calibrations"][1]["estimate"]


@pytest.fixture(scope="module")
def fresh_campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("fresh_campaign")
    result = out / "graph.json"
    cmd = [str(WITH_ENV), "hga-campaign", *FRESH_ARGS, "--bags", str(out), "--name", "fresh", "--json", str(result),
           "--quiet", "--timeout-s", "300"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=360, env=dict(os.environ))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / "fresh", json.loads(result.read_text())


def test_reduce_a_freshly_recorded_campaign(fresh_campaign: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    campaign_dir, live = fresh_campaign
    proc, payload = hga_reduce(campaign_dir, tmp_path / "reduced.json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    cals = payload["calibrations"]
    assert [c["number"] for c in cals] == [c["number"] for c in live["calibrations"]] == [1, 2]
    for calibration, seen_live in zip(cals, live["calibrations"], strict=True):
        assert_equals_recorded(calibration)
        assert calibration["samples_used"] == seen_live["samples_used"] and calibration["samples_used"] > 10
        for name in ("z4", "z5", "z6", "z7", "z8", "z9", "z10", "z11"):
            # What the campaign's monitor got from the node over DDS.
            assert_close(calibration["estimate"][name], seen_live["estimate"][name], seen_live["sigma"][name],
                         f"calibration {calibration['number']} {name} (live)")
            assert math.isclose(calibration["sigma"][name], seen_live["sigma"][name], rel_tol=RELATIVE)
