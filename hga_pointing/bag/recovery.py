"""Making whole the bags a killed recorder left unclosed.

:func:`repair_split` rewrites the readable part of a torn split in place
(atomically: a crash during repair loses nothing), :func:`finish_bag` closes
an unclosed bag in place, :func:`recover_bag` writes a closed copy of
everything readable to a new directory.  Pure Python (no rclpy).

Design notes: docs/design.md, "bag/writer.py, bag/recovery.py, bag/recorder.py: crash-safe bags".
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from hga_pointing.bag import format as fmt
from hga_pointing.bag import reader
from hga_pointing.bag.metadata import CUSTOM_RECOVERED_FROM, CUSTOM_REPAIRED, bag_document, write_metadata
from hga_pointing.bag.split_file import DEFAULT_CHUNK_SIZE_BYTES, TopicSpec, _SplitFile
from hga_pointing.errors import BagError


def rewrite_split(scan: reader.SplitScan, destination: Path, custom_data: Mapping[str, str],
                  name: str | None = None, compression: str = "none") -> int:
    """Write the readable part of a scanned split as a closed MCAP file; return its message count.

    Its ``rosbag2`` record describes the rewritten split as a bag of its own
    (file ``name``, default the destination's), with ``custom_data``.
    """
    split = _SplitFile(destination, DEFAULT_CHUNK_SIZE_BYTES, compression)
    try:
        by_topic = {c.topic: c for c in scan.channels.values()}
        for channel in by_topic.values():
            split.add_topic(TopicSpec(channel.topic, channel.type_name, channel.offered_qos, channel.type_hash,
                                      channel.schema_text))
        for message in scan.messages:
            split.write(message.topic, message.log_time_ns, message.data, message.publish_time_ns)
        split.close(bag_document([split.facts(name)], custom_data), fsync=True)
    except BaseException:
        split.abandon()
        destination.unlink(missing_ok=True)
        raise
    return split.message_count


def repair_split(path: Path) -> str:
    """Make an unclosed or torn split whole, in place; return a note ("" if it was whole).

    The readable records are rewritten to ``<split>.recovering`` and that
    file atomically replaces the split, so a crash during repair loses
    nothing: the torn file stays until the repaired one is complete.
    """
    path = Path(path)
    if reader.split_summary(path) is not None:
        return ""
    scan = reader.scan_split(path)
    if scan.closed:
        return ""
    tmp = path.with_name(f"{path.name}.recovering")
    tmp.unlink(missing_ok=True)
    count = rewrite_split(scan, tmp, {CUSTOM_REPAIRED: f"{path.name}: {scan.damage}"}, name=path.name)
    os.replace(tmp, path)
    return f"{count} messages kept; {scan.damage}"


def finish_bag(directory: Path | str) -> list[str]:
    """Close a bag its recorder left unclosed, in place: repair the splits, write metadata.yaml.

    Returns the repair notes (empty if every split was whole).  A bag that
    already has metadata.yaml and whole splits is left as it is.
    """
    directory = Path(directory)
    notes = [note for note in (repair_split(p) for p in fmt.split_files(directory)) if note]
    metadata_path = directory / fmt.METADATA_FILE
    if notes or not metadata_path.is_file():
        custom = reader.load_metadata(directory).custom_data if metadata_path.is_file() else {}
        if notes:
            custom[CUSTOM_REPAIRED] = "; ".join(filter(None, [custom.get(CUSTOM_REPAIRED, ""), *notes]))
        write_metadata(directory, custom)
    return notes


@dataclass
class RecoveryReport:
    """What :func:`recover_bag` wrote."""

    destination: Path
    message_count: int
    notes: list[str]


def recover_bag(source: Path | str, destination: Path | str) -> RecoveryReport:
    """Write a closed copy of everything readable in a bag (dir or .mcap) to a new directory.

    Raises:
        BagError: if ``destination`` exists, or ``source`` is not a bag.
    """
    source, destination = Path(source), Path(destination)
    if destination.exists():
        raise BagError(f"{destination}: exists already; recover writes a new bag directory")
    bag = reader.BagReader(source, allow_unclosed=True)
    destination.mkdir(parents=True)
    notes: list[str] = []
    total = 0
    for number, split in enumerate(bag.info.splits):
        target = destination / f"{destination.name}_{number}{fmt.MCAP_SUFFIX}"
        if split.intact:
            shutil.copyfile(split.path, target)
            total += split.message_count
            continue
        scan = reader.scan_split(split.path)
        count = rewrite_split(scan, target, {CUSTOM_RECOVERED_FROM: f"{split.path}: {scan.damage}"})
        total += count
        notes.append(f"{count} messages kept; {scan.damage}")
    custom = dict(bag.info.custom_data)
    custom[CUSTOM_RECOVERED_FROM] = f"{source}: " + ("; ".join(notes) or "all splits were whole")
    write_metadata(destination, custom)
    return RecoveryReport(destination, total, notes)
