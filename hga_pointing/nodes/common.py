"""What every node shares: QoS profiles, parameters with descriptors,
diagnostics at ~1 Hz wall time (the process's start and stop are in
:mod:`hga_pointing.nodes.process`).

Diagnostics helpers: ``note_sample(key)`` (or ``track_input(key,
stale_after_s=...)``) adds ``<key>.rate_wall_hz``, ``.last_sample_age_s``
and ``.count`` to the node's status, and turns OK into WARN when a tracked
input goes stale; ``watch_stream(monitor)`` adds a
:class:`~hga_pointing.sequencing.streams.StreamMonitor`'s gap counters and
last problem; ``health.reject(reason)`` counts a refused command or sample
(``rejected``, ``last_rejection``).  Every publisher and subscription a node
creates reports its matched endpoints (the rmw "matched" event):
``<topic>.subscribers`` / ``.subscribers_matched_total`` for an output,
``<topic>.publishers`` / ``.publishers_matched_total`` for an input.  The
totals only grow, so a restarted peer shows as a new match even while DDS
still counts the dead one (until its lease runs out).  Every output also
reports ``<topic>.published`` (messages published so far), and every node
``running`` ("true" once it has done its job for the first time, see
:meth:`HgaNode.mark_running`) and ``executor`` (the rclpy executor it runs
on): a launcher tells from these alone a node that came up but never ran,
or never published an output.

Nodes are thin shells: they declare parameters, wire topics and timers, and
call into the pure core.  Nothing in this module computes physics.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hga_pointing import topics
from hga_pointing.monitoring.health import SampleRate, stream_values
from hga_pointing.records import seconds_of, stamp_ns, stamp_parts
from hga_pointing.sequencing.streams import StreamMonitor
from hga_pointing.sim.lockstep import COUNTED, SETTLING, Step, StepGate, channel_state, heard_since_match

SUBSCRIBER_DEPTH = 50000
"""Reader-side depth of the ground's sample subscriptions: DDS threads fill it
while a busy Python executor catches up, so no sample is lost to a slow
callback (the writer keeps 1000 for retransmission)."""


def qos_profile(role: topics.Qos, depth: int | None = None) -> QoSProfile:
    """The rclpy profile of a QoS role (documented in :class:`hga_pointing.topics.Qos`).

    ``depth`` overrides the keep-last depth (subscribers that must not lose
    samples while their executor is busy use :data:`SUBSCRIBER_DEPTH`).
    """
    if role is topics.Qos.TELEMETRY:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth or 1000,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    if role is topics.Qos.LATCHED:
        # A reader that must see every value (not only the latest) asks for a deeper queue.
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth or 1,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    if role is topics.Qos.CLOCK:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class ParamSpec:
    """A declared parameter: default, meaning with unit, and allowed range."""

    name: str
    default: Any
    description: str
    min_value: float | int | None = None
    max_value: float | int | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.min_value is not None and self.max_value is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                descriptor.integer_range = [IntegerRange(from_value=int(self.min_value),
                                                         to_value=int(self.max_value), step=0)]
            elif isinstance(self.default, float):
                descriptor.floating_point_range = [FloatingPointRange(from_value=float(self.min_value),
                                                                      to_value=float(self.max_value), step=0.0)]
        return descriptor


MATCH_SETTLE_S = 0.5
"""Wall seconds a publisher of a consumed topic must have been matched before a lockstep step
waits for its messages (with a message heard since: :func:`hga_pointing.sim.lockstep.channel_state`)."""
WRITER_SETTLE_S = 1.0
"""Wall seconds after which a publisher matched on this side has matched this node too, heard
from or not (:func:`hga_pointing.sim.lockstep.channel_state`); until then a step that is not the
node's first waits for it.  On a quiet host both sides of a match come within milliseconds; a
writer that lags by more is found by :meth:`HgaNode._forgive_writers_behind`."""
LOST_MESSAGE_WAIT_S = 30.0
"""Wall seconds a lockstep step waits for a message announced as sent before it runs without it."""
RESEND_DEPTH = 256
"""Messages a lockstep participant keeps of each topic it publishes, to resend them to a ground
node that restarted (``~/resend``, ``hga_msgs/srv/Resend``).  With the clock held by the dead
node, what it lost is at most the messages of two steps (a few per topic)."""
LOCKSTEP_PARAM = ParamSpec("lockstep", True, "take part in lockstep sim time: run each step of the mission "
                                              "clock's /lockstep/step and answer it (false: follow /clock as it runs)",
                           read_only=True)


@dataclass
class Health:
    """What a node reports on /diagnostics (the orchestrator and the monitor read it)."""

    level: bytes = DiagnosticStatus.OK  # OK, WARN, ERROR or STALE (bytes in Kilted)
    message: str = "starting"
    values: dict[str, str] = field(default_factory=dict)
    rejected: int = 0
    last_rejection: str = ""

    def reject(self, reason: str) -> None:
        """Count a refused input and keep its reason."""
        self.rejected += 1
        self.last_rejection = reason


@dataclass
class MatchCount:
    """Matched endpoints of one publisher or subscription, from the rmw "matched" event.

    ``current`` is the number matched now; ``total`` counts every match ever
    made (it never decreases, so a reconnect shows even when the peer it
    replaces has not yet been declared gone).
    """

    current: int = 0
    total: int = 0
    matched_since: float | None = None
    """Monotonic wall time since which at least one endpoint has been matched (None: none now)."""

    def update(self, info: Any) -> None:
        """Take a ``QoSPublisherMatchedInfo`` / ``QoSSubscriptionMatchedInfo``."""
        self.current, self.total = int(info.current_count), int(info.total_count)
        if self.current == 0:
            self.matched_since = None
        elif self.matched_since is None:
            self.matched_since = time.monotonic()


class HgaNode(Node):
    """Base of every node of the graph: sim time, parameters, diagnostics.

    Args:
        name: node name.
        segment: "spacecraft", "ground" or "infrastructure" (diagnostics hardware id).
        params: parameters to declare (a bad value at start raises with the
            parameter named; a bad runtime set is refused with the reason).
        use_sim_time: every node but the mission clock runs on /clock.
    """

    def __init__(self, name: str, segment: str, params: Sequence[ParamSpec] = (), *,
                 use_sim_time: bool = True, **kwargs: Any) -> None:
        overrides = list(kwargs.pop("parameter_overrides", []))
        overrides.append(Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time))
        self._matches: dict[str, list[MatchCount]] = {}  # before super(): rclpy may create endpoints
        self._published: dict[str, list[int]] = {}
        self._resend: dict[str, deque[Any]] = {}
        """In lockstep, the last :data:`RESEND_DEPTH` messages published on each data topic."""
        self.lockstep_hold: str | None = None
        """Why a lockstep node does not run a step yet although it may (None: it runs it)."""
        self.lockstep: StepGate | None = None
        """This node's side of lockstep time, once it has joined (:meth:`join_lockstep`)."""
        self.events_executor_ok = False
        """The node can run on rclpy's EventsExecutor, which ``--executor auto`` then picks: no
        sim-time timer, no callback taking the message info.  A lockstep participant steps on
        /lockstep/step and keeps wall-time timers only."""
        super().__init__(name, parameter_overrides=overrides, **kwargs)
        self.segment = segment
        self.health = Health()
        self._specs = {spec.name: spec for spec in params}
        for spec in params:
            self.declare_parameter(spec.name, spec.default, spec.descriptor())
        self.add_on_set_parameters_callback(self._check_runtime_set)
        self._diag_inputs: dict[str, SampleRate] = {}
        self._diag_streams: dict[str, StreamMonitor] = {}
        self.running = False
        """True once the node has done its job for the first time (:meth:`mark_running`)."""
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                               qos_profile(topics.DIAGNOSTICS.qos))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=self._wall)

    # -- parameters -------------------------------------------------------------
    def param(self, name: str) -> Any:
        """Current value of a declared parameter."""
        return self.get_parameter(name).value

    def _check_runtime_set(self, params: list[Parameter]) -> SetParametersResult:
        """Refuse non-finite values and values out of range, naming the parameter."""
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = p.value
            if isinstance(value, float) and not math.isfinite(value):
                return SetParametersResult(successful=False, reason=f"{p.name}: must be finite, got {value}")
            if spec.min_value is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
                if not spec.min_value <= value <= spec.max_value:  # type: ignore[operator]
                    return SetParametersResult(
                        successful=False,
                        reason=f"{p.name}: {value} outside [{spec.min_value}, {spec.max_value}]")
        return SetParametersResult(successful=True)

    # -- running state ----------------------------------------------------------
    def mark_running(self, what: str) -> None:
        """The node has done its job for the first time: log it once, report ``running`` = "true"."""
        if not self.running:
            self.running = True
            self.get_logger().info(f"running: {what}")

    # -- endpoints --------------------------------------------------------------
    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        """rclpy's ``create_publisher``; the matched subscriptions and the messages
        published go on /diagnostics."""
        callbacks = kwargs.pop("event_callbacks", None) or PublisherEventCallbacks()
        self._count_matches(callbacks, topic, "subscribers")
        publisher = super().create_publisher(msg_type, topic, qos_profile, event_callbacks=callbacks, **kwargs)
        if topic not in (topics.DIAGNOSTICS.name, "/parameter_events"):
            count = self._published.setdefault(topic, [0])
            publish = publisher.publish
            kept = self._resend

            def counted_publish(msg: Any) -> None:
                try:
                    publish(msg)
                except RuntimeError:
                    if self.context.ok():
                        raise
                    # A stop signal shut the context down under a callback still running (the
                    # EventsExecutor logs what a callback raises as FATAL): the node is stopping.
                    return
                count[0] += 1
                ring = kept.get(topic)
                if ring is not None:
                    ring.append(msg)

            publisher.publish = counted_publish  # the instance's own publish, counted
        return publisher

    def create_subscription(self, msg_type: Any, topic: str, callback: Any, qos_profile: Any,  # type: ignore[override]
                            **kwargs: Any) -> Any:
        """rclpy's ``create_subscription``; the matched publishers go on /diagnostics."""
        callbacks = kwargs.pop("event_callbacks", None) or SubscriptionEventCallbacks()
        self._count_matches(callbacks, topic, "publishers")
        return super().create_subscription(msg_type, topic, callback, qos_profile, event_callbacks=callbacks,
                                           **kwargs)

    def _count_matches(self, callbacks: Any, topic: str, peers: str) -> None:
        if topic in (topics.DIAGNOSTICS.name, "/parameter_events") or callbacks.matched is not None:
            return  # not the node's data; a caller's own matched callback is left alone
        match = MatchCount()
        callbacks.matched = match.update
        self._matches.setdefault(f"{topic}.{peers}", []).append(match)

    # -- diagnostics ------------------------------------------------------------
    def fill_diagnostics(self, health: Health) -> None:
        """Subclasses update ``health.values``/``level``/``message`` here."""

    def track_input(self, key: str, *, window_s: float = 10.0, stale_after_s: float | None = None) -> SampleRate:
        """Report the rate and last-sample age of one input (or output) on /diagnostics.

        Args:
            key: the name shown (a topic name, usually).
            window_s: rate window, s of wall time.
            stale_after_s: when set, no sample for longer than this (wall
                time) turns an OK status into WARN, with the reason.

        Returns:
            The tracker (call :meth:`note_sample` with ``key``, or its ``note``).
        """
        tracker = SampleRate(window_s=window_s, stale_after_s=stale_after_s)
        self._diag_inputs[key] = tracker
        return tracker

    def note_sample(self, key: str) -> None:
        """Count one sample of ``key`` now (tracked from the first call on)."""
        tracker = self._diag_inputs.get(key) or self.track_input(key)
        tracker.note(self._diag_wall_now_s())

    def watch_stream(self, monitor: StreamMonitor, key: str | None = None) -> StreamMonitor:
        """Report a sequence-gap monitor's counts and last problem on /diagnostics."""
        self._diag_streams[key or monitor.name] = monitor
        return monitor

    def _diag_wall_now_s(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    def _publish_diagnostics(self) -> None:
        self.fill_diagnostics(self.health)
        now_s = self._diag_wall_now_s()
        level, message = self.health.level, self.health.message
        values = dict(self.health.values)
        stale: list[str] = []
        for key, tracker in self._diag_inputs.items():
            values.update(tracker.values(key, now_s))
            reason = tracker.staleness(key, now_s)
            if reason:
                stale.append(reason)
        for key, monitor in self._diag_streams.items():
            values.update(stream_values(key, monitor))
        for key, matches in self._matches.items():
            values[key] = str(sum(m.current for m in matches))
            values[f"{key}_matched_total"] = str(sum(m.total for m in matches))
        for topic, count in self._published.items():
            values[f"{topic}.published"] = str(count[0])
        values["running"] = "true" if self.running else "false"
        values["executor"] = type(self.executor).__name__ if self.executor is not None else ""
        if self.lockstep is not None:
            values.update(self.lockstep_values())
        if stale and level == DiagnosticStatus.OK:
            level, message = DiagnosticStatus.WARN, "; ".join([message, *stale])
        status = DiagnosticStatus(
            level=level,
            name=self.get_fully_qualified_name(),
            message=message,
            hardware_id=self.segment,
        )
        values["rejected"] = str(self.health.rejected)
        if self.health.last_rejection:
            values["last_rejection"] = self.health.last_rejection
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    # -- lockstep ---------------------------------------------------------------
    def join_lockstep(self, consumes: Sequence[str] = (), on_step: Callable[[float], None] | None = None) -> None:
        """Take part in lockstep time (:mod:`hga_pointing.sim.lockstep`).

        ``on_step(t)`` runs once per step of the mission clock, at its exact sim
        time, once every message sent before the step on the ``consumes``
        channels has arrived (count them with :meth:`lockstep_received`); the
        node then answers the step.  A node without ``on_step`` answers by
        itself when it has done a step (:meth:`lockstep_answer`).
        """
        from hga_msgs.msg import LockstepAck, LockstepStep

        self.lockstep = StepGate(consumes)
        self.events_executor_ok = True
        self._on_lockstep_step = on_step
        self._lockstep_sent: dict[str, int] = {}
        self._lockstep_instance = f"{os.getpid()}-{time.monotonic_ns()}"
        self._lockstep_stamps: dict[int, Any] = {}
        self._lockstep_answered_ns = -1
        """Stamp of the latest step answered, ns (-1: none)."""
        self._lockstep_heard_s: dict[str, float] = {}
        """Per consumed channel, the monotonic wall time its last message arrived."""
        self.lockstep_jump_to_s = math.nan
        """A jump the answers ask the clock for, s since launch (NaN: none).  Every answer repeats it
        until a step at or past it arrives: the clock keeps only each participant's latest answer
        (the topic is latched), so the answer of a node that joins late may reach it only after a
        later one has replaced it."""
        self._ack_type = LockstepAck
        self._step_time_source()
        self._keep_for_resend()
        self._ack_pub = self.create_publisher(LockstepAck, topics.LOCKSTEP_ACK.name,
                                              qos_profile(topics.LOCKSTEP_ACK.qos))
        self.create_subscription(LockstepStep, topics.LOCKSTEP_STEP.name, self._on_lockstep,
                                 qos_profile(topics.LOCKSTEP_STEP.qos, 10))
        self._step_since_wall_s = 0.0
        self._writer_behind: set[str] = set()
        """Consumed topics whose writer has not matched this node yet (:meth:`_check_lockstep_wait`)."""
        self._lockstep_deferred: list[Any] = []
        """Steps received while a consumed topic's publisher was settling, in order."""
        self._lockstep_retry: Any = None
        self.create_timer(1.0, self._check_lockstep_wait, clock=self._wall)

    def _keep_for_resend(self) -> None:
        """Keep the last :data:`RESEND_DEPTH` messages of every data topic this node publishes
        (not the truth, not lockstep's own) and answer ``~/resend`` from them."""
        from hga_msgs.srv import Resend

        for topic in self._published:
            if not topic.startswith("/truth/") and not topic.startswith("/lockstep/"):
                self._resend[topic] = deque(maxlen=RESEND_DEPTH)
        self.create_service(Resend, "~/resend", self._on_resend)

    def _on_resend(self, request: Any, response: Any) -> Any:
        """``hga_msgs/srv/Resend``: the messages kept of ``request.topic`` stamped after ``request.after``."""
        from rclpy.serialization import serialize_message

        ring = self._resend.get(request.topic)
        if ring is None:
            response.complete = False
            response.reason = f"{self.get_fully_qualified_name()} keeps no messages of {request.topic}"
            return response
        after_ns = stamp_ns(request.after)
        newer = [m for m in ring if stamp_ns(m.header.stamp) > after_ns]
        # Complete if nothing was dropped from the ring, or the oldest kept is not newer than asked.
        response.complete = len(newer) < len(ring) or self._published[request.topic][0] <= len(ring)
        response.reason = "" if response.complete else (
            f"{request.topic}: more than the {RESEND_DEPTH} messages kept were published after the time asked")
        blobs = [serialize_message(m) for m in newer]
        response.sizes = [len(b) for b in blobs]
        response.data = b"".join(blobs)
        return response

    def _matched_since(self, channel: str) -> tuple[bool, float | None]:
        """Whether ``channel`` is a topic of this node, and since when a writer of it has been
        matched here (None: none now)."""
        matches = self._matches.get(f"{channel}.publishers")
        if matches is None:
            return False, None  # a Slew goal or result
        since = [m.matched_since for m in matches if m.matched_since is not None]
        return True, min(since) if since else None

    def _input_states(self) -> dict[str, str]:
        """Per consumed topic, whether a step may wait for its messages
        (:func:`~hga_pointing.sim.lockstep.channel_state`); Slew goals and results are always counted."""
        assert self.lockstep is not None
        now = time.monotonic()
        states = {}
        for channel in self.lockstep.received:
            topic, since = self._matched_since(channel)
            if topic:
                states[channel] = channel_state(since, self._lockstep_heard_s.get(channel), now, MATCH_SETTLE_S,
                                                WRITER_SETTLE_S, writer_behind=channel in self._writer_behind)
        return states

    def _step_time_source(self) -> None:
        """A participant's sim time comes from the steps, not from /clock: each step sets the
        node's ROS clock to its stamp (the stamp the mission clock also puts on /clock with it),
        through the node's own rclpy ``TimeSource``, detached from the node so that it no
        longer subscribes to /clock.  Taking /clock too cost each participant one more message
        a step, for a time the step carries already; and its sim time is now the step's
        exactly, where a /clock message could come just before or just after the step's.
        ``use_sim_time`` stays true (the clock is on ROS time)."""
        from rosgraph_msgs.msg import Clock as ClockMsg

        self._clock_msg_type = ClockMsg
        source = getattr(self, "_time_source", None)
        if source is not None and source.ros_time_is_active:
            source.detach_node()  # destroys its /clock subscription; the node's clocks stay on ROS time
            self._matches.pop(f"{topics.CLOCK.name}.publishers", None)  # nor on /diagnostics
            self._steps_set_time = source
        else:
            self._steps_set_time = None

    def _on_lockstep(self, msg: Any) -> None:
        assert self.lockstep is not None
        if self._steps_set_time is not None:
            self._steps_set_time.clock_callback(self._clock_msg_type(clock=msg.stamp))
        states = self._input_states()
        settling = sorted(c for c, state in states.items() if state == SETTLING)
        if settling and self.lockstep.last_index is not None:
            # Not the node's first step: the telemetry of the step before may be on its way from a
            # publisher that has just matched (this node restarted, or it did): wait for it.
            if not self._lockstep_deferred:
                self.get_logger().info(f"lockstep step at {float(msg.time_s):.1f} s: waits up to "
                                       f"{WRITER_SETTLE_S:g} s (wall) for the publisher(s) of "
                                       f"{', '.join(settling)} to match this node")
                self._lockstep_retry = self.create_timer(0.05, self._retry_deferred_steps, clock=self._wall)
            self._lockstep_deferred.append(msg)
            return
        step = Step(int(msg.index), float(msg.time_s), dict(zip(msg.channels, (int(n) for n in msg.sent),
                                                                strict=True)))
        if self.lockstep.announce(step, uncounted=[c for c, state in states.items() if state != COUNTED]):
            if step.time_s >= self.lockstep_jump_to_s:
                self.lockstep_jump_to_s = math.nan  # the clock has jumped
            if self._on_lockstep_step is not None:
                self._lockstep_stamps[step.index] = msg.stamp
            else:
                self._lockstep_stamps = {step.index: msg.stamp}  # a node answering by itself: the latest step only
            self._step_since_wall_s = time.monotonic()
            self._run_lockstep()

    def _retry_deferred_steps(self) -> None:
        """Announce the steps held back while a publisher settled, once none is settling."""
        if any(state == SETTLING for state in self._input_states().values()):
            return
        deferred, self._lockstep_deferred = self._lockstep_deferred, []
        if self._lockstep_retry is not None:
            self.destroy_timer(self._lockstep_retry)
            self._lockstep_retry = None
        for msg in deferred:
            self._on_lockstep(msg)

    def _check_lockstep_wait(self) -> None:
        """A message that never comes (its sender died before it left) must not hold
        the graph for ever: after :data:`LOST_MESSAGE_WAIT_S` the step runs without it."""
        gate = self.lockstep
        assert gate is not None
        if gate.pending is None or self.lockstep_hold is not None:
            return
        if time.monotonic() - self._step_since_wall_s < LOST_MESSAGE_WAIT_S:
            if (self._on_lockstep_step is not None and not gate.ready()
                    and time.monotonic() - self._step_since_wall_s >= WRITER_SETTLE_S):
                self._forgive_writers_behind()
                if gate.ready():
                    self._run_lockstep()
            return
        if self._on_lockstep_step is None:
            self._answer_overdue_step(gate.pending)
            return
        if gate.ready():
            return
        self._forgive_writers_behind()
        if gate.ready():
            self._run_lockstep()
            return
        lost = gate.forgive()
        self.get_logger().warning(
            f"lockstep step at {gate.pending.time_s:.1f} s: gave up after {LOST_MESSAGE_WAIT_S:g} s (wall) on "
            + ", ".join(f"{n} message(s) on {c}" for c, n in lost.items()) + " that never arrived")
        self._run_lockstep()

    def _forgive_writers_behind(self) -> None:
        """Stop waiting on topics counted without a message heard since their writer matched
        here: a step has waited :data:`WRITER_SETTLE_S` for such a topic's messages, so its writer
        has not matched this node yet (DDS matches the two sides apart; on a loaded host the
        writer's side can lag by seconds) and nothing it sent has reached it.  The topic is not
        waited for until a message of it arrives."""
        gate = self.lockstep
        assert gate is not None and gate.pending is not None
        behind = {}
        for channel, n in gate.missing().items():
            topic, since = self._matched_since(channel)
            if topic and since is not None and not heard_since_match(since, self._lockstep_heard_s.get(channel)):
                behind[channel] = n
        if not behind:
            return
        gate.forgive(list(behind))
        self._writer_behind.update(behind)
        self.get_logger().info(
            f"lockstep step at {gate.pending.time_s:.1f} s: nothing heard from the writer(s) of "
            f"{', '.join(sorted(behind))} since they matched this node; they have not matched it yet "
            f"on their side, so {sum(behind.values())} message(s) sent before that are not waited for")

    def lockstep_received(self, channel: str, stamp_s: float | None = None) -> None:
        """One message arrived on ``channel``, stamped with the sim time ``stamp_s`` of the step
        that sent it (None for a Slew goal or result); a step waiting for it may now run."""
        gate = self.lockstep
        if gate is not None:
            self._lockstep_heard_s[channel] = time.monotonic()
            self._writer_behind.discard(channel)
            gate.receive(channel, stamp_s=stamp_s)
            if gate.pending is not None:
                self._run_lockstep()

    def lockstep_sent(self, channel: str) -> None:
        """One message sent on a channel that is not a topic (a goal, a request)."""
        if self.lockstep is not None:
            self._lockstep_sent[channel] = self._lockstep_sent.get(channel, 0) + 1

    def lockstep_state(self) -> dict[str, Any]:
        """This node's side of lockstep as a restarted process continues it (JSON): its gate,
        what it has sent (the counts its answers carry) and its instance."""
        assert self.lockstep is not None
        jump = self.lockstep_jump_to_s
        return {"gate": self.lockstep.to_state(), "counts": self.lockstep_counts(), "instance": self._lockstep_instance,
                "jump_to_s": None if math.isnan(jump) else jump}

    def lockstep_counts(self) -> dict[str, dict[str, int]]:
        """The messages published per topic and sent per other channel so far."""
        return {"published": {t: c[0] for t, c in self._published.items()}, "sent": dict(self._lockstep_sent)}

    def restore_lockstep_counts(self, counts: dict[str, Any]) -> None:
        """Count on from :meth:`lockstep_counts` of the process this one replaces."""
        for topic, n in counts["published"].items():
            if topic in self._published:
                self._published[topic][0] = int(n)
        self._lockstep_sent = {str(c): int(n) for c, n in counts["sent"].items()}

    def restore_lockstep(self, state: dict[str, Any]) -> None:
        """Continue the lockstep of a process that died (:meth:`lockstep_state`).

        The node answers with its predecessor's instance and counts: the clock then adds only
        what this process sends beyond them, as if no process had died between (a node that
        starts afresh answers with a new instance, and the clock counts it from zero)."""
        assert self.lockstep is not None
        self.lockstep.restore(state["gate"])
        self.restore_lockstep_counts(state["counts"])
        self._lockstep_instance = str(state["instance"])
        jump = state.get("jump_to_s")
        self.lockstep_jump_to_s = math.nan if jump is None else float(jump)

    def release_lockstep_hold(self) -> None:
        """Run the steps that :attr:`lockstep_hold` held back (the waits for lost messages
        count from now)."""
        self.lockstep_hold = None
        if self.lockstep is not None:
            self._step_since_wall_s = time.monotonic()
            self._run_lockstep()

    def _run_lockstep(self) -> None:
        gate = self.lockstep
        assert gate is not None
        while gate.ready() and self._on_lockstep_step is not None and self.lockstep_hold is None:
            step = gate.take()
            self._on_lockstep_step(step.time_s)
            self.lockstep_answer(self._lockstep_stamps.pop(step.index))

    def lockstep_answer(self, stamp: Any, leaving: bool = False) -> None:
        """Answer the step stamped ``stamp``: done, with everything sent so far."""
        sent = {topic: count[0] for topic, count in self._published.items()
                if topic not in (topics.LOCKSTEP_ACK.name, topics.LOCKSTEP_STEP.name)}
        sent.update(self._lockstep_sent)
        msg = self._ack_type(node=self.get_fully_qualified_name(), instance=self._lockstep_instance,
                             leaving=leaving, channels=list(sent), sent=[int(n) for n in sent.values()],
                             jump_to_s=float(self.lockstep_jump_to_s))
        msg.stamp = stamp
        self._lockstep_answered_ns = max(self._lockstep_answered_ns, stamp_ns(stamp))
        self._ack_pub.publish(msg)

    def _answer_overdue_step(self, step: Step) -> None:
        """A node that answers by itself once a step's data are in (the station, once the truth
        of ``t`` has come) answers a step whose data never came (sent before its writer had
        matched this node, or by a sender that died) after :data:`LOST_MESSAGE_WAIT_S`, with a
        warning, instead of holding the graph for ever."""
        stamp = self._lockstep_stamps.get(step.index)
        if stamp is None or self._lockstep_answered_ns >= stamp_ns(stamp):
            return
        self.get_logger().warning(
            f"lockstep step at {step.time_s:.1f} s: gave up after {LOST_MESSAGE_WAIT_S:g} s (wall) on its data, "
            "which never arrived; answered without them")
        self.health.reject(f"lockstep step at {step.time_s:.1f} s answered without its data")
        self.lockstep_answer(stamp)

    def leave_lockstep(self) -> None:
        """A clean stop: the clock stops waiting for this node."""
        if self.lockstep is not None and rclpy.ok():
            from builtin_interfaces.msg import Time

            self.lockstep_answer(Time(), leaving=True)

    def lockstep_values(self) -> dict[str, str]:
        """The participant's side on /diagnostics."""
        gate = self.lockstep
        if gate is None:
            return {"lockstep": "false"}
        missing = gate.missing()
        states = self._input_states()
        return {"lockstep": "true", "lockstep.steps": str(gate.steps),
                "lockstep.waiting_for": ", ".join(f"{n} on {c}" for c, n in missing.items()),
                "lockstep.uncounted": ", ".join(c for c, state in states.items() if state != COUNTED),
                "lockstep.settling": ", ".join(c for c, state in states.items() if state == SETTLING),
                "lockstep.given_up": ", ".join(f"{n} on {c}" for c, n in sorted(gate.forgiven.items()))}

    # -- helpers ----------------------------------------------------------------
    def sim_now_s(self) -> float:
        """Current sim time, seconds since the mission epoch (launch)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def create_sim_ticker(self, period_s: float, callback: Callable[[float], None],
                          max_catch_up_s: float = 120.0) -> SimTicker:
        """Call ``callback(t)`` at every multiple ``t`` of ``period_s`` of sim time, none skipped.

        An rclpy timer on sim time fires at most once per /clock update and
        never catches up (checked with rclpy 9.1.2), so a node that lags
        behind a fast clock, or a clock that steps by more than the period,
        would silently skip samples.  The ticker runs on a sim-time timer and
        calls back once for every period boundary passed since the last call,
        in order.  A jump longer than ``max_catch_up_s`` (the clock jumping
        over the cruise) is not filled in: the ticker restarts at the new time.
        """
        ticker = SimTicker(period_s, callback, max_catch_up_s)
        self.create_timer(period_s, lambda: ticker.advance(self.sim_now_s()))
        return ticker


class SimTicker:
    """Period boundaries of sim time, each delivered once (see :meth:`HgaNode.create_sim_ticker`)."""

    def __init__(self, period_s: float, callback: Callable[[float], None], max_catch_up_s: float) -> None:
        self.period_s = float(period_s)
        self.callback = callback
        self.max_catch_up_s = float(max_catch_up_s)
        self.last_s: float | None = None
        self.ticks = 0
        self.restarts = 0

    def advance(self, now_s: float) -> None:
        if now_s <= 0.0:
            return
        boundary = math.floor(now_s / self.period_s + 1e-9) * self.period_s
        if self.last_s is None or boundary - self.last_s > self.max_catch_up_s or boundary < self.last_s:
            if self.last_s is not None:
                self.restarts += 1
            self.last_s = boundary
            self.ticks += 1
            self.callback(boundary)
            return
        steps = int(round((boundary - self.last_s) / self.period_s))
        for k in range(1, steps + 1):
            t = self.last_s + k * self.period_s
            self.ticks += 1
            self.callback(t)
        self.last_s = boundary


def stamp_from_s(time_s: float) -> Any:
    """builtin_interfaces/Time for a sim time in seconds (:func:`~hga_pointing.records.stamp_parts`)."""
    from builtin_interfaces.msg import Time

    sec, nanosec = stamp_parts(time_s)
    return Time(sec=sec, nanosec=nanosec)


def stamp_to_s(stamp: Any) -> float:
    """Seconds from a builtin_interfaces/Time."""
    return seconds_of(stamp.sec, stamp.nanosec)
