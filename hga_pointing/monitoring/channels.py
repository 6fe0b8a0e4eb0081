"""Which topics the Foxglove bridge relays, with which schema and QoS.

The bridge discovers the graph periodically and hands what it saw to a
:class:`ChannelTable`, which answers with the channels to add, remove or
re-subscribe.  Every channel carries CDR (the bytes a raw subscription
delivers, relayed as they are) and a ``ros2msg`` schema: the message
definition with its dependencies, from
:func:`hga_pointing.bag.typestore.ros2msg_schema`, so that the Foxglove app
decodes ``hga_msgs`` with no ROS install.

Topic patterns (parameters ``allow`` and ``deny``):

- a plain pattern is a shell glob over the whole topic name
  (:func:`fnmatch.fnmatchcase`; ``*`` also matches ``/``):
  ``/ground/*``, ``/truth/*``, ``*/telemetry``;
- a pattern starting with ``re:`` is a Python regular expression that must
  match the whole name (:func:`re.fullmatch`): ``re:/ground/agc/(x|s)_band``.

A topic is relayed when it matches at least one ``allow`` pattern and no
``deny`` pattern (deny wins).  The defaults relay everything except hidden
topics, those with a name segment starting with ``_`` (action internals such
as ``/spacecraft/aps/slew/_action/feedback``), and the ground truth under
``/truth/``, which only the recorder and the scoring may see.  A pattern that
matches nothing, such as the empty string, turns a list off: ``deny: ['']``
(which serves the truth too, for a deliberate look at it).

Pure Python.
"""

from __future__ import annotations

import fnmatch
import ipaddress
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

from rosbags.typesys.base import TypesysError

from hga_pointing.bag.typestore import ros2msg_schema
from hga_pointing.errors import BagError, ConfigError

MESSAGE_ENCODING = "cdr"
"""Foxglove channel message encoding of every relayed topic."""
SCHEMA_ENCODING = "ros2msg"
"""Foxglove schema encoding: .msg text with its dependencies."""
REGEX_PREFIX = "re:"
"""Marks a topic pattern as a regular expression instead of a glob."""
DEFAULT_ALLOW: tuple[str, ...] = ("*",)
"""Relay every topic..."""
TRUTH_PATTERN = "/truth/*"
"""The emulators' ground truth (every topic under ``/truth/``): hidden from viewers unless asked for."""
DEFAULT_DENY: tuple[str, ...] = (REGEX_PREFIX + r".*/_.*", TRUTH_PATTERN)
"""...except hidden ones (a name segment starting with ``_``) and the ground truth."""
DEFAULT_DEPTH = 100
"""Keep-last depth of the bridge's subscriptions."""


def graph_schema(type_name: str) -> str:
    """The ros2msg schema of a type the graph knows (hga_msgs and ROS 2 Kilted standard types).

    Raises:
        BagError: for a type the typestore does not know (rosbags' own error
            is turned into the package's).
    """
    try:
        return ros2msg_schema(type_name)
    except TypesysError as exc:
        raise BagError(f"unknown message type {type_name!r}: {exc}") from exc


def compile_pattern(pattern: str, parameter: str = "pattern") -> re.Pattern[str]:
    """Compile one topic pattern (glob, or regular expression after ``re:``).

    Args:
        pattern: the pattern as the user wrote it.
        parameter: the parameter it came from, for the error message.

    Raises:
        ConfigError: for a regular expression that does not compile.
    """
    if pattern.startswith(REGEX_PREFIX):
        expression = pattern[len(REGEX_PREFIX):]
        try:
            return re.compile(expression)
        except re.error as exc:
            raise ConfigError(f"{parameter}: {pattern!r} is not a valid regular expression ({exc})") from exc
    return re.compile(fnmatch.translate(pattern))


@dataclass(frozen=True)
class TopicFilter:
    """Allow and deny lists of topic patterns (see the module docstring)."""

    allow: tuple[str, ...] = DEFAULT_ALLOW
    deny: tuple[str, ...] = DEFAULT_DENY
    _allow_re: tuple[re.Pattern[str], ...] = field(init=False, repr=False, compare=False)
    _deny_re: tuple[re.Pattern[str], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_allow_re", tuple(compile_pattern(p, "allow") for p in self.allow))
        object.__setattr__(self, "_deny_re", tuple(compile_pattern(p, "deny") for p in self.deny))

    def refusal(self, topic: str) -> str | None:
        """Why ``topic`` is not relayed, or None when it is."""
        for pattern, compiled in zip(self.deny, self._deny_re, strict=False):
            if compiled.fullmatch(topic):
                return f"denied by {pattern!r}"
        if not any(compiled.fullmatch(topic) for compiled in self._allow_re):
            return "matches no allow pattern"
        return None

    def admits(self, topic: str) -> bool:
        """True when ``topic`` is relayed."""
        return self.refusal(topic) is None


@dataclass(frozen=True)
class OfferedQos:
    """The QoS one publisher offers (what ``get_publishers_info_by_topic`` tells)."""

    reliable: bool
    transient_local: bool


@dataclass(frozen=True)
class SubscriptionQos:
    """The QoS of one bridge subscription."""

    reliable: bool
    transient_local: bool
    depth: int = DEFAULT_DEPTH


def match_offered_qos(offered: Sequence[OfferedQos], depth: int = DEFAULT_DEPTH) -> SubscriptionQos:
    """The strongest subscription QoS that still matches every publisher.

    DDS matches a reliable reader only with reliable writers and a
    transient-local reader only with transient-local writers, so the bridge
    asks for reliable (transient-local) only when every publisher offers it.
    Latched topics then reach the bridge when it starts after their
    publisher; a best-effort publisher is never shut out.

    Args:
        offered: the QoS of every publisher of the topic (at least one).
        depth: keep-last depth of the subscription.

    Raises:
        ValueError: when ``offered`` is empty (nothing to match).
    """
    if not offered:
        raise ValueError("match_offered_qos: no publisher QoS to match")
    return SubscriptionQos(reliable=all(q.reliable for q in offered),
                           transient_local=all(q.transient_local for q in offered), depth=depth)


@dataclass(frozen=True)
class DiscoveredTopic:
    """One topic as graph discovery saw it."""

    name: str
    type_names: tuple[str, ...]
    publishers: tuple[OfferedQos, ...]


@dataclass(frozen=True)
class ChannelSpec:
    """One relayed topic: a Foxglove channel plus the subscription that feeds it."""

    topic: str
    type_name: str
    schema_text: str
    qos: SubscriptionQos

    @property
    def schema_name(self) -> str:
        """Foxglove schema name: the ROS 2 type name ``pkg/msg/Name``."""
        return self.type_name


@dataclass
class ChannelChanges:
    """What one discovery round changes."""

    added: list[ChannelSpec] = field(default_factory=list)
    removed: list[ChannelSpec] = field(default_factory=list)
    resubscribed: list[ChannelSpec] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.added or self.removed or self.resubscribed)


class ChannelTable:
    """The bridge's channels, kept in step with graph discovery.

    Args:
        topic_filter: allow/deny lists.
        schema_lookup: type name -> ros2msg schema text; raises
            :class:`~hga_pointing.errors.BagError` for a type it does not know
            (default :func:`graph_schema`).
        depth: keep-last depth of the subscriptions.
    """

    def __init__(self, topic_filter: TopicFilter, schema_lookup: Callable[[str], str] = graph_schema,
                 depth: int = DEFAULT_DEPTH) -> None:
        self.topic_filter = topic_filter
        self.depth = depth
        self.channels: dict[str, ChannelSpec] = {}
        self.skipped: dict[str, str] = {}
        """Topics admitted by the filter but not relayed, with the reason."""
        self.denied: dict[str, str] = {}
        """Topics the filter refuses, with the pattern."""
        self._lookup = schema_lookup
        self._schemas: dict[str, str | BagError] = {}
        self._refused: dict[tuple[str, str], str] = {}

    def _schema(self, type_name: str) -> str:
        if type_name not in self._schemas:
            try:
                self._schemas[type_name] = self._lookup(type_name)
            except BagError as exc:
                self._schemas[type_name] = exc
        schema = self._schemas[type_name]
        if isinstance(schema, BagError):
            raise schema
        return schema

    def update(self, discovered: Iterable[DiscoveredTopic]) -> ChannelChanges:
        """Bring the table in step with one discovery round.

        A topic becomes a channel when the filter admits it, it has at least
        one publisher, exactly one type, and a known schema.  A channel goes
        away when its topic loses its last publisher or changes type; it is
        re-subscribed when the offered QoS changes.
        """
        changes = ChannelChanges()
        self.skipped = {}
        self.denied = {}
        seen: set[str] = set()
        for topic in discovered:
            refusal = self.topic_filter.refusal(topic.name)
            if refusal is not None:
                self.denied[topic.name] = refusal
                continue
            if not topic.publishers:
                continue
            if len(topic.type_names) != 1:
                self.skipped[topic.name] = f"{len(topic.type_names)} types on one topic: {', '.join(topic.type_names)}"
                continue
            type_name = topic.type_names[0]
            if (topic.name, type_name) in self._refused:
                self.skipped[topic.name] = self._refused[(topic.name, type_name)]
                continue
            try:
                schema_text = self._schema(type_name)
            except BagError as exc:
                self.skipped[topic.name] = f"no schema for {type_name}: {exc}"
                continue
            seen.add(topic.name)
            spec = ChannelSpec(topic.name, type_name, schema_text, match_offered_qos(topic.publishers, self.depth))
            current = self.channels.get(topic.name)
            if current is None:
                changes.added.append(spec)
            elif current.type_name != type_name:
                changes.removed.append(current)
                changes.added.append(spec)
            elif current.qos != spec.qos:
                changes.resubscribed.append(spec)
            else:
                continue
            self.channels[topic.name] = spec
        for name in sorted(set(self.channels) - seen):
            changes.removed.append(self.channels.pop(name))
        return changes

    def refuse(self, topic: str, reason: str) -> ChannelSpec | None:
        """Drop a channel the bridge could not set up, and skip it from now on.

        The refusal holds for that topic with that type (a new type is tried
        again).

        Returns:
            The channel dropped, if it was in the table.
        """
        spec = self.channels.pop(topic, None)
        if spec is not None:
            self._refused[(topic, spec.type_name)] = reason
            self.skipped[topic] = reason
        return spec


LOCALHOST_NAMES = frozenset({"localhost"})


def check_bind_host(host: str, allow_non_loopback: bool = False) -> str:
    """Refuse to serve beyond this machine unless the user asked for it.

    The bridge has no authentication: anyone who reaches the port sees the
    whole graph.  So it binds only to a loopback address (``127.0.0.0/8``,
    ``::1``, ``localhost``) unless ``allow_non_loopback`` is set.

    Args:
        host: the ``host`` parameter.
        allow_non_loopback: the ``allow_non_loopback`` parameter.

    Returns:
        ``host`` unchanged, when allowed.

    Raises:
        ConfigError: naming the parameter and the value refused.
    """
    if host in LOCALHOST_NAMES:
        return host
    try:
        address = ipaddress.ip_address(host)
    except ValueError as exc:
        if allow_non_loopback and host:
            return host
        raise ConfigError(f"host: {host!r} is not an IP address or 'localhost'") from exc
    if address.is_loopback or allow_non_loopback:
        return host
    raise ConfigError(f"host: {host} is not a loopback address; the bridge has no authentication, "
                      "so set allow_non_loopback:=true to serve beyond this machine")
