"""Rewrite the build-machine paths that the ROS 2 PyPI wheels hard-code.

The CMake export files under ``<venv>/share/*/cmake/*.cmake`` name
``/opt/python/cp3XY-cp3XY/include/python3.XY`` and
``/opt/python/cp3XY-cp3XY/lib/python3.XY/site-packages/numpy/_core/include``
(the paths of the machine the wheels were built on).  colcon then fails with "Imported
target ... includes non-existent path".  This rewrites both to the running
interpreter's include directory and numpy's, and is idempotent.

Usage: python scripts/fix_cmake_paths.py <venv>
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

PY_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?")
NUMPY_INCLUDE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include"
)


def fix(venv: Path) -> int:
    """Rewrite every matching file under venv/share; return how many changed."""
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in sorted((venv / "share").glob("*/cmake/*.cmake")):
        text = path.read_text(encoding="utf-8")
        new = NUMPY_INCLUDE.sub(np_include, text)
        new = PY_INCLUDE.sub(py_include, new)
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed += 1
    return changed


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: fix_cmake_paths.py <venv>", file=sys.stderr)
        return 2
    venv = Path(sys.argv[1])
    if not (venv / "share").is_dir():
        print(f"fix_cmake_paths: {venv}/share does not exist: is {venv} the ROS venv?", file=sys.stderr)
        return 1
    changed = fix(venv)
    print(f"fix_cmake_paths: rewrote build-machine paths in {changed} CMake file(s) under {venv}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main())
