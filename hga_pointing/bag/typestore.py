"""The graph's message types for tools that work without rclpy.

A rosbags :class:`~rosbags.typesys.store.Typestore` (ROS 2 Kilted standard
types) with every ``hga_msgs`` message registered from the ``.msg`` files
themselves, so that the recorder, the bag readers, the offline reduction and
the Foxglove bridge all use one definition: the ros2msg schema text written
into bags and advertised to Foxglove, and the RIHS01 type hash, which equals
what rclpy reports for the live topic.

The ``.msg`` files are found in the source tree (``hga_msgs/msg``) or in the
colcon install (``share/hga_msgs/msg``).  Pure Python.
"""

from __future__ import annotations

import functools
from pathlib import Path

from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hga_pointing.errors import BagError

PACKAGE = "hga_msgs"


def _msg_dirs() -> list[Path]:
    here = Path(__file__).resolve()
    dirs = [here.parents[2] / PACKAGE / "msg"]
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(PACKAGE)) / "msg")
    except Exception:  # noqa: BLE001 - not installed: the source tree is enough
        pass
    return dirs


def msg_definitions() -> dict[str, str]:
    """``hga_msgs/msg/<Name>`` -> .msg text, for every message of the package.

    Raises:
        BagError: if no hga_msgs/msg directory can be found.
    """
    for directory in _msg_dirs():
        files = sorted(directory.glob("*.msg"))
        if files:
            return {f"{PACKAGE}/msg/{f.stem}": f.read_text(encoding="utf-8") for f in files}
    raise BagError(f"cannot find the hga_msgs .msg files (looked in {', '.join(map(str, _msg_dirs()))})")


@functools.lru_cache(maxsize=1)
def graph_typestore() -> Typestore:
    """Kilted standard types plus hga_msgs (cached)."""
    store = get_typestore(Stores.ROS2_KILTED)
    types: dict = {}
    for name, text in msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def ros2msg_schema(type_name: str) -> str:
    """The ros2msg schema text (definition plus dependencies) of a type.

    Args:
        type_name: ``pkg/msg/Name``.

    Raises:
        BagError: for a type the store does not know.
    """
    try:
        return graph_typestore().generate_msgdef(type_name, ros_version=2)[0]
    except (KeyError, TypesysError) as exc:
        raise BagError(f"unknown message type {type_name!r}") from exc


def rihs01_hash(type_name: str) -> str:
    """The RIHS01 type-description hash of a type (as rclpy reports it)."""
    try:
        return graph_typestore().hash_rihs01(type_name)
    except (KeyError, TypesysError) as exc:
        raise BagError(f"unknown message type {type_name!r}") from exc
