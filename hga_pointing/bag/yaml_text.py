"""YAML of the bags (rosbag2 ``metadata.yaml``, the campaign ``index.yaml``)."""

from __future__ import annotations

from typing import Any

import yaml


def load_yaml(text: str) -> Any:
    """``yaml.safe_load`` with libyaml's C parser when PyYAML has it.

    The bags' metadata and the campaign index are machine-written and grow
    with the campaign; the pure-Python parser took an eighth of a reduction.
    Errors are ``yaml.YAMLError`` either way.
    """
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # noqa: S506 - a safe loader
