"""hga-bag: look into, check and recover the graph's bags (no ROS needed).

    hga-bag info PATH          a bag directory, an .mcap file, or a campaign directory
    hga-bag check PATH         read and decode every message; exit 1 on any damage
    hga-bag recover PATH OUT   write a closed copy of everything readable to OUT

Exit status: 0 fine; 1 ``check`` found problems; 2 no bag there / bad use.
``info`` says NOT CLOSED loudly for a bag whose recorder was killed, and
what is readable before the damage.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
from pathlib import Path

from hga_pointing.bag import passes
from hga_pointing.bag.metadata import CUSTOM_LOG_TIME_BASE
from hga_pointing.bag.reader import BagInfo, BagReader, is_campaign_dir, list_passes, segment_dir
from hga_pointing.bag.recovery import recover_bag
from hga_pointing.errors import BagError

EXIT_OK = 0
EXIT_PROBLEMS = 1
EXIT_ERROR = 2
_WALL_EPOCH_THRESHOLD_NS = 10**17  # ~3 years of ns: below it a log time is sim time since launch


def format_time(time_ns: int, base: str) -> str:
    """A log time for people: days from launch (sim base) or UTC (wall base)."""
    if base == "wall" or (base != "sim" and time_ns >= _WALL_EPOCH_THRESHOLD_NS):
        return dt.datetime.fromtimestamp(time_ns / 1e9, tz=dt.UTC).isoformat(timespec="milliseconds")
    return f"day {passes.days_from_ns(time_ns):.5f} ({time_ns / 1e9:.3f} s)"


def describe_bag(info: BagInfo) -> list[str]:
    """The lines of ``hga-bag info`` for one bag."""
    base = info.custom_data.get(CUSTOM_LOG_TIME_BASE, "")
    state = "closed" if info.closed else "NOT CLOSED"
    lines = [f"bag:       {info.path}  [{state}]",
             f"messages:  {info.message_count}",
             f"time:      {format_time(info.start_ns, base)} .. {format_time(info.end_ns, base)}  "
             f"({info.duration_s:.3f} s, log time base {base or 'unknown'})",
             f"splits:    {len(info.splits)}"]
    for split in info.splits:
        status = ("closed" if split.intact
                  else f"NOT CLOSED: readable {split.readable_bytes} of {split.size_bytes} bytes")
        lines.append(f"  {split.path.name}: {split.message_count} messages, {status}")
    width = max((len(name) for name in info.topics), default=5)
    lines.append(f"{'topic':<{width}}  {'count':>8}  {'qos':<28}  type")
    for name, topic in sorted(info.topics.items()):
        qos = ", ".join(sorted({f"{q.reliability}/{q.durability}" for q in topic.offered_qos})) or "-"
        lines.append(f"{name:<{width}}  {topic.message_count:>8}  {qos:<28}  {topic.type_name or '(unknown)'}")
    for key, value in sorted(info.custom_data.items()):
        lines.append(f"custom_data {key}: {value}")
    if info.problems:
        lines.append("problems:")
        lines.extend(f"  - {problem}" for problem in info.problems)
    if not info.closed:
        lines.append(f"NOT CLOSED: {info.message_count} messages are readable before the damage; "
                     f"'hga-bag recover {info.path} OUT' writes a closed copy")
    return lines


def describe_campaign(campaign_dir: Path) -> list[str]:
    """The lines of ``hga-bag info`` for a campaign directory (from its index)."""
    index = passes.load_index(campaign_dir)
    lines = [f"campaign:  {index.campaign}  ({campaign_dir}, log time base {index.log_time_base})",
             f"{'segment':<28} {'kind':<6} {'cal':>3} {'days':>17} {'messages':>9}  state"]
    for entry in index.segments:
        state = "closed" if entry.closed else "NOT CLOSED"
        days = f"{entry.start_days_from_launch:7.3f}-{entry.end_days_from_launch:7.3f}"
        lines.append(f"{entry.name:<28} {entry.kind.value:<6} {entry.calibration_number:>3} {days:>17} "
                     f"{entry.message_count:>9}  {state}")
    return lines


def cmd_info(path: Path) -> int:
    if is_campaign_dir(path) and not (path / "metadata.yaml").exists():
        print("\n".join(describe_campaign(path)))
        return EXIT_OK
    info = BagReader(path, allow_unclosed=True).info
    print("\n".join(describe_bag(info)))
    if not info.closed:
        print(f"hga-bag: {path}: NOT CLOSED (see problems above)", file=sys.stderr)
    return EXIT_OK


def check_one(path: Path) -> list[str]:
    bag = BagReader(path, allow_unclosed=True)
    return bag.check()


def cmd_check(path: Path) -> int:
    if is_campaign_dir(path):
        targets = [segment_dir(path, entry) for entry in list_passes(path)]
    else:
        targets = [path]
    failed = 0
    for target in targets:
        problems = check_one(target)
        if problems:
            failed += 1
            print(f"{target}: DAMAGED or NOT CLOSED", file=sys.stderr)
            for problem in problems:
                print(f"  - {problem}", file=sys.stderr)
        else:
            info = BagReader(target).info
            print(f"{target}: ok ({info.message_count} messages, {len(info.topics)} topics decoded)")
    return EXIT_PROBLEMS if failed else EXIT_OK


def cmd_recover(path: Path, out: Path) -> int:
    report = recover_bag(path, out)
    print(f"wrote {report.destination}: {report.message_count} messages")
    for note in report.notes:
        print(f"  recovered: {note}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hga-bag", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="topics, counts, time range, closed or not").add_argument("path", type=Path)
    sub.add_parser("check", help="decode every message; exit 1 on damage").add_argument("path", type=Path)
    recover = sub.add_parser("recover", help="write a closed copy of what is readable")
    recover.add_argument("path", type=Path)
    recover.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            return cmd_info(args.path)
        if args.command == "check":
            return cmd_check(args.path)
        return cmd_recover(args.path, args.out)
    except BagError as exc:
        print(f"hga-bag: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
