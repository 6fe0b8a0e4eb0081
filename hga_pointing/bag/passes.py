"""Which bag a message belongs to: one bag per calibration pass, plus cruise.

The recorder splits a campaign's recording into *segments*, one rosbag2
directory each, driven by ``/ground/calibration/status``: a **pass** segment
holds one calibration (memo Table A1 number N), a **cruise** segment what
comes between passes and before the first.  ``index.yaml``
(:class:`CampaignIndex`) lists every segment in the order it was first
opened.  Pure Python.

Design notes: docs/design.md, "bag/passes.py: one bag per pass".
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from hga_pointing import topics
from hga_pointing.bag.typestore import graph_typestore
from hga_pointing.bag.yaml_text import load_yaml
from hga_pointing.constants import SECONDS_PER_DAY
from hga_pointing.errors import BagError
from hga_pointing.files import write_text_atomic

INDEX_FILE = "index.yaml"
INDEX_VERSION = 1
INDEX_ROOT_KEY = "hga_campaign_index"
STATUS_TOPIC = topics.STATUS.name
STATUS_TYPE = topics.STATUS.type_name


class SegmentKind(enum.Enum):
    """A calibration pass, or the cruise between passes."""

    PASS = "pass"
    CRUISE = "cruise"


@functools.lru_cache(maxsize=1)
def in_pass_phases() -> frozenset[int]:
    """The CalibrationStatus phases that belong to a calibration pass.

    WAITING is not one: the sequencer waits for the next calibration's window
    (and shows that calibration's number) through the cruise before it, so
    a pass bag named ``calNN_dayDDD`` begins with the set-up slews, on the
    day the pass was flown.  Taken from the message constants (hga_msgs/msg/CalibrationStatus.msg), so
    that a renumbering of the phases cannot desynchronise the split policy.
    """
    status = graph_typestore().types[STATUS_TYPE]
    return frozenset({status.PHASE_SETUP, status.PHASE_ACQUIRING, status.PHASE_PATTERN,
                      status.PHASE_REDUCING, status.PHASE_PAUSED})


@functools.lru_cache(maxsize=1)
def known_phases() -> frozenset[int]:
    """Every phase value CalibrationStatus defines."""
    status = graph_typestore().types[STATUS_TYPE]
    return frozenset(getattr(status, name) for name in dir(status) if name.startswith("PHASE_"))


def day_number(days_from_launch: float) -> int:
    """Whole day from launch used in directory names (floor; 0 before launch or if unknown)."""
    if not math.isfinite(days_from_launch) or days_from_launch < 0.0:
        return 0
    return int(math.floor(days_from_launch))


@dataclass(frozen=True)
class Segment:
    """One bag of a campaign.

    Attributes:
        kind: pass or cruise.
        calibration_number: pass: its Table A1 number; cruise: the number of
            the last pass before it (0 before the first pass).
        start_days_from_launch: sim time at which the segment began, days.
    """

    kind: SegmentKind
    calibration_number: int
    start_days_from_launch: float

    @property
    def key(self) -> tuple[SegmentKind, int]:
        """What identifies a segment (a name may not: it carries the start day)."""
        return (self.kind, self.calibration_number)

    @property
    def name(self) -> str:
        """Directory name, e.g. ``cal04_day031``, ``cruise_day033_after_cal04`` or ``cruise_start``."""
        day = day_number(self.start_days_from_launch)
        if self.kind is SegmentKind.PASS:
            return f"cal{self.calibration_number:02d}_day{day:03d}"
        if self.calibration_number == 0:
            return "cruise_start"
        return f"cruise_day{day:03d}_after_cal{self.calibration_number:02d}"


def segment_for_status(phase: int, calibration_number: int, days_from_launch: float,
                       last_pass_number: int) -> Segment:
    """The segment a CalibrationStatus places the recording in.

    Args:
        phase: ``CalibrationStatus.phase``.
        calibration_number: ``CalibrationStatus.calibration_number`` (Table A1).
        days_from_launch: sim time of the status (its header stamp), days.
        last_pass_number: the last pass seen so far (0: none), names the cruise.

    Raises:
        BagError: for a phase CalibrationStatus does not define, or a pass
            phase with calibration_number 0.
    """
    if phase not in known_phases():
        raise BagError(f"{STATUS_TOPIC}: phase {phase} is not a CalibrationStatus phase "
                       f"(known: {sorted(known_phases())})")
    if phase in in_pass_phases():
        if calibration_number <= 0:
            raise BagError(f"{STATUS_TOPIC}: phase {phase} is in a pass but calibration_number is "
                           f"{calibration_number} (Table A1 numbers start at 1)")
        return Segment(SegmentKind.PASS, calibration_number, days_from_launch)
    return Segment(SegmentKind.CRUISE, last_pass_number, days_from_launch)


@dataclass
class PassPolicy:
    """Tracks the current segment from the status stream.

    Attributes:
        current: the segment being recorded (None before the first message).
        last_pass_number: the last pass entered (names the following cruise).
    """

    current: Segment | None = None
    last_pass_number: int = 0

    def initial(self, days_from_launch: float) -> Segment:
        """The segment for messages that arrive before any status.

        Continues the restored segment if there is one (a restarted recorder),
        else opens the cruise before the first pass.
        """
        if self.current is None:
            self.current = Segment(SegmentKind.CRUISE, self.last_pass_number, days_from_launch)
        return self.current

    def on_status(self, phase: int, calibration_number: int, days_from_launch: float) -> Segment | None:
        """Feed one status; return the new segment if the recording must move.

        The status message that moves the recording is itself the first
        message of the new segment.
        """
        wanted = segment_for_status(phase, calibration_number, days_from_launch, self.last_pass_number)
        if wanted.kind is SegmentKind.PASS:
            self.last_pass_number = wanted.calibration_number
        if self.current is not None and self.current.key == wanted.key:
            return None
        self.current = wanted
        return wanted


# -- the campaign index ---------------------------------------------------------------------------

@dataclass
class SegmentEntry:
    """One line of the campaign index.

    Times: ``*_days_from_launch`` are sim time (memo Table A1 days);
    ``*_log_time_ns`` are the bag's log times (see
    :mod:`hga_pointing.bag.recorder` for the time base).
    """

    name: str
    kind: SegmentKind
    calibration_number: int
    start_days_from_launch: float
    end_days_from_launch: float
    start_log_time_ns: int = 0
    end_log_time_ns: int = 0
    message_count: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    repeated_latched: dict[str, int] = field(default_factory=dict)
    closed: bool = False
    sessions: int = 1

    @property
    def key(self) -> tuple[SegmentKind, int]:
        return (self.kind, self.calibration_number)

    @classmethod
    def opened(cls, segment: Segment, name: str | None = None) -> SegmentEntry:
        """A fresh entry for a segment that is being opened."""
        return cls(name=name or segment.name, kind=segment.kind,
                   calibration_number=segment.calibration_number,
                   start_days_from_launch=segment.start_days_from_launch,
                   end_days_from_launch=segment.start_days_from_launch)

    def to_yaml(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind.value,
            "calibration_number": self.calibration_number,
            "start_days_from_launch": float(self.start_days_from_launch),
            "end_days_from_launch": float(self.end_days_from_launch),
            "start_log_time_ns": int(self.start_log_time_ns),
            "end_log_time_ns": int(self.end_log_time_ns),
            "message_count": int(self.message_count),
            "topics": {k: int(v) for k, v in sorted(self.topics.items())},
            "repeated_latched": {k: int(v) for k, v in sorted(self.repeated_latched.items())},
            "closed": bool(self.closed),
            "sessions": int(self.sessions),
        }

    @classmethod
    def from_yaml(cls, item: Any, where: str) -> SegmentEntry:
        if not isinstance(item, dict):
            raise BagError(f"{where}: must be a mapping, got {type(item).__name__}")
        try:
            kind = SegmentKind(item["kind"])
        except KeyError as exc:
            raise BagError(f"{where}: missing key {exc}") from None
        except ValueError:
            raise BagError(f"{where}.kind: must be 'pass' or 'cruise', got {item['kind']!r}") from None
        try:
            return cls(
                name=str(item["name"]), kind=kind, calibration_number=int(item["calibration_number"]),
                start_days_from_launch=float(item["start_days_from_launch"]),
                end_days_from_launch=float(item["end_days_from_launch"]),
                start_log_time_ns=int(item.get("start_log_time_ns", 0)),
                end_log_time_ns=int(item.get("end_log_time_ns", 0)),
                message_count=int(item.get("message_count", 0)),
                topics={str(k): int(v) for k, v in (item.get("topics") or {}).items()},
                repeated_latched={str(k): int(v) for k, v in (item.get("repeated_latched") or {}).items()},
                closed=bool(item.get("closed", False)), sessions=int(item.get("sessions", 1)),
            )
        except KeyError as exc:
            raise BagError(f"{where}: missing key {exc}") from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise BagError(f"{where}: bad value ({exc})") from None


@dataclass
class CampaignIndex:
    """The campaign's index: its segments in the order they were opened."""

    campaign: str
    log_time_base: str
    segments: list[SegmentEntry] = field(default_factory=list)

    def find(self, key: tuple[SegmentKind, int]) -> SegmentEntry | None:
        """The entry with this key (the first one if, by hand, there are several)."""
        for entry in self.segments:
            if entry.key == key:
                return entry
        return None

    def by_name(self, name: str) -> SegmentEntry | None:
        for entry in self.segments:
            if entry.name == name:
                return entry
        return None

    def passes(self) -> list[SegmentEntry]:
        """The calibration passes only, in recording order."""
        return [e for e in self.segments if e.kind is SegmentKind.PASS]

    def upsert(self, entry: SegmentEntry) -> None:
        """Replace the entry with the same name, or append it."""
        for i, existing in enumerate(self.segments):
            if existing.name == entry.name:
                self.segments[i] = entry
                return
        self.segments.append(entry)

    def restored_policy(self) -> PassPolicy:
        """The pass policy of a recorder that restarts into this campaign.

        It continues the last segment of the index (a killed recorder left it
        open; a cleanly stopped one closed it, and it is reopened as a new split).
        """
        last_pass = max((e.calibration_number for e in self.passes()), default=0)
        if not self.segments:
            return PassPolicy(None, last_pass)
        last = self.segments[-1]
        current = Segment(last.kind, last.calibration_number, last.start_days_from_launch)
        if last.kind is SegmentKind.PASS:
            last_pass = last.calibration_number
        return PassPolicy(current, last_pass)

    def to_yaml(self) -> dict[str, Any]:
        return {INDEX_ROOT_KEY: {
            "version": INDEX_VERSION,
            "campaign": self.campaign,
            "log_time_base": self.log_time_base,
            "segments": [e.to_yaml() for e in self.segments],
        }}


def index_path(campaign_dir: Path) -> Path:
    return Path(campaign_dir) / INDEX_FILE


def load_index(campaign_dir: Path) -> CampaignIndex:
    """Read ``<campaign_dir>/index.yaml``.

    Raises:
        BagError: if it is missing, not YAML, of another version, or malformed
            (the message names the file and the key).
    """
    path = index_path(campaign_dir)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BagError(f"{path}: no campaign index here (is {campaign_dir} a campaign directory?)") from None
    try:
        document = load_yaml(text)
    except yaml.YAMLError as exc:
        raise BagError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(document, dict) or INDEX_ROOT_KEY not in document:
        raise BagError(f"{path}: missing top-level key {INDEX_ROOT_KEY!r}")
    body = document[INDEX_ROOT_KEY]
    if not isinstance(body, dict):
        raise BagError(f"{path}: {INDEX_ROOT_KEY} must be a mapping")
    if body.get("version") != INDEX_VERSION:
        raise BagError(f"{path}: {INDEX_ROOT_KEY}.version is {body.get('version')!r}, "
                       f"this tool reads version {INDEX_VERSION}")
    segments = body.get("segments") or []
    if not isinstance(segments, list):
        raise BagError(f"{path}: {INDEX_ROOT_KEY}.segments must be a list")
    return CampaignIndex(
        campaign=str(body.get("campaign", Path(campaign_dir).name)),
        log_time_base=str(body.get("log_time_base", "sim")),
        segments=[SegmentEntry.from_yaml(item, f"{path}: segments[{i}]") for i, item in enumerate(segments)],
    )


def save_index(campaign_dir: Path, index: CampaignIndex) -> Path:
    """Write the index atomically (a reader never sees a half-written file)."""
    path = index_path(campaign_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(path, yaml.safe_dump(index.to_yaml(), sort_keys=False, default_flow_style=False))


def with_closed(entry: SegmentEntry, closed: bool) -> SegmentEntry:
    """A copy of an entry with its closed flag set."""
    return replace(entry, closed=closed)


def days_from_ns(time_ns: int) -> float:
    """Sim time in ns since launch -> days from launch."""
    return time_ns * 1e-9 / SECONDS_PER_DAY
