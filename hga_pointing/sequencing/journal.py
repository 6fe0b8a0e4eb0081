"""The ground node's journal: what happened since its last saved state, line by line (pure).

The calibration node saves its whole state now and then (it costs milliseconds); in lockstep
it also appends, as it goes, every input it took, every Slew goal before it is sent, every
Slew result and every step it has run.  A node killed at any moment restarts from its state
and replays the journal after it: it then holds exactly what the killed one had taken, and
runs the step the clock holds as the killed one would have.

Each entry is one JSON line with a serial number ``n``; a state names the last serial it
includes, and the journal is emptied after each state is saved.  Lines are written with one
``write`` each, straight to the kernel, so a killed process loses none it wrote (a power cut
is not the fault this covers).  A last line cut off by the kill is the one entry that did not
happen; a bad line before it is a damaged file, and refused with its line number.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from hga_pointing.errors import HgaError


class Journal:
    """An append-only file of JSON entries, numbered from ``serial + 1``.

    Args:
        path: the journal file (created if missing; kept as it is otherwise).
        serial: the serial of the last entry already written or replayed.
    """

    def __init__(self, path: Path, serial: int = 0) -> None:
        self.path = Path(path)
        self.serial = int(serial)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)

    def append(self, entry: dict[str, Any]) -> int:
        """Write ``entry`` as the next line; returns its serial."""
        self.serial += 1
        os.write(self._fd, (json.dumps({"n": self.serial, **entry}, separators=(",", ":")) + "\n").encode())
        return self.serial

    def clear(self) -> None:
        """Empty the file: a state including every entry so far has been saved."""
        os.ftruncate(self._fd, 0)

    def close(self) -> None:
        os.close(self._fd)


def read_journal(path: Path, after: int) -> tuple[list[dict[str, Any]], int, str]:
    """The entries of ``path`` with a serial above ``after``, in order; the highest serial in the
    file (``after`` if none); and a note on a last line cut off by a kill ('' if none).

    Raises:
        HgaError: a line before the last is not a journal entry (the file is damaged).
    """
    path = Path(path)
    if not path.is_file():
        return [], after, ""
    lines = path.read_bytes().split(b"\n")
    tail = lines.pop()  # after the last newline: b"" unless the last write was cut off
    entries: list[dict[str, Any]] = []
    last = after
    for number, line in enumerate(lines, start=1):
        try:
            entry = json.loads(line)
            serial = int(entry["n"])
        except (ValueError, KeyError, TypeError) as exc:
            raise HgaError(f"journal {path}, line {number}: not a journal entry ({type(exc).__name__}: {exc}); "
                           "move it and the state file aside to start afresh") from None
        last = max(last, serial)
        if serial > after:
            entries.append(entry)
    note = f"journal {path}: its last line ({len(tail)} bytes) was cut off by the stop; left out" if tail else ""
    return entries, last, note
