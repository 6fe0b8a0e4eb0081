"""Channel table, topic filter, offered-QoS matching and the loopback rule."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hga_pointing import topics
from hga_pointing.bag.typestore import ros2msg_schema
from hga_pointing.errors import BagError, ConfigError
from hga_pointing.monitoring.channels import (
    ChannelTable,
    DiscoveredTopic,
    OfferedQos,
    SubscriptionQos,
    TopicFilter,
    check_bind_host,
    compile_pattern,
    graph_schema,
    match_offered_qos,
)

RELIABLE_LATCHED = OfferedQos(reliable=True, transient_local=True)
RELIABLE_VOLATILE = OfferedQos(reliable=True, transient_local=False)
BEST_EFFORT = OfferedQos(reliable=False, transient_local=False)
AGC = "hga_msgs/msg/AgcMeasurement"

ros_names = st.lists(st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True), min_size=1, max_size=4).map(
    lambda parts: "/" + "/".join(parts))


def topic(name: str, *types: str, publishers: tuple[OfferedQos, ...] = (RELIABLE_VOLATILE,)) -> DiscoveredTopic:
    return DiscoveredTopic(name, types or (AGC,), publishers)


class FakeSchemas:
    """Schema lookup that counts calls and knows only hga_msgs."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def __call__(self, type_name: str) -> str:
        self.calls.append(type_name)
        if not type_name.startswith("hga_msgs/"):
            raise BagError(f"unknown message type {type_name!r}")
        return f"# schema of {type_name}"


# -- filter ---------------------------------------------------------------------
def test_default_filter_admits_every_documented_topic_but_the_truth_and_hides_action_internals() -> None:
    default = TopicFilter()
    truth = [t for t in topics.TOPICS if t.truth]
    assert len(truth) == 3
    assert all(default.admits(t.name) for t in topics.TOPICS if not t.truth)
    assert [default.refusal(t.name) for t in truth] == ["denied by '/truth/*'"] * len(truth)
    assert not default.admits("/truth/a/deeper/topic")
    assert default.refusal("/spacecraft/aps/slew/_action/feedback") == "denied by 're:.*/_.*'"
    assert not default.admits("/spacecraft/aps/slew/_action/status")
    assert all(TopicFilter(deny=("",)).admits(t.name) for t in truth)  # the truth only when asked for


def test_glob_deny_wins_over_allow_and_regex_allow_is_a_full_match() -> None:
    chosen = TopicFilter(allow=("re:/ground/agc/(x|s)_band", "/truth/*"), deny=("/truth/*",))
    assert chosen.admits("/ground/agc/x_band")
    assert chosen.admits("/ground/agc/s_band")
    assert not chosen.admits("/ground/agc/x_band_raw")  # fullmatch, not search
    assert chosen.refusal("/truth/aps") == "denied by '/truth/*'"
    assert chosen.refusal("/clock") == "matches no allow pattern"


def test_glob_star_crosses_slashes() -> None:
    assert TopicFilter(allow=("*/telemetry",), deny=("",)).admits("/spacecraft/aps/telemetry")


def test_empty_string_pattern_turns_the_deny_list_off() -> None:
    assert TopicFilter(deny=("",)).admits("/spacecraft/aps/slew/_action/feedback")


def test_bad_regular_expression_is_refused_naming_the_list() -> None:
    with pytest.raises(ConfigError, match=r"deny: 're:\(' is not a valid regular expression"):
        TopicFilter(deny=("re:(",))
    with pytest.raises(ConfigError, match=r"allow: 're:\[' is not a valid"):
        compile_pattern("re:[", "allow")


@given(ros_names)
def test_a_literal_name_admits_itself_only(name: str) -> None:
    only = TopicFilter(allow=(name,), deny=("",))
    assert only.admits(name)
    assert not only.admits(name + "x")
    assert not TopicFilter(deny=(name,)).admits(name)


# -- QoS ------------------------------------------------------------------------
def test_offered_qos_match_is_the_strongest_every_publisher_satisfies() -> None:
    assert match_offered_qos([RELIABLE_LATCHED], 7) == SubscriptionQos(True, True, 7)
    assert match_offered_qos([RELIABLE_LATCHED, RELIABLE_VOLATILE]) == SubscriptionQos(True, False)
    assert match_offered_qos([RELIABLE_LATCHED, BEST_EFFORT]) == SubscriptionQos(False, False)
    with pytest.raises(ValueError, match="no publisher QoS"):
        match_offered_qos([])


# -- table ----------------------------------------------------------------------
def test_table_adds_a_published_topic_once_with_its_schema_and_qos() -> None:
    schemas = FakeSchemas()
    table = ChannelTable(TopicFilter(), schemas, depth=50)
    first = table.update([topic("/ground/agc/x_band", publishers=(RELIABLE_VOLATILE, BEST_EFFORT))])
    assert [c.topic for c in first.added] == ["/ground/agc/x_band"]
    spec = first.added[0]
    assert (spec.schema_name, spec.schema_text) == (AGC, f"# schema of {AGC}")
    assert spec.qos == SubscriptionQos(reliable=False, transient_local=False, depth=50)
    again = table.update([topic("/ground/agc/x_band", publishers=(RELIABLE_VOLATILE, BEST_EFFORT))])
    assert not again
    assert schemas.calls == [AGC]


def test_table_ignores_topics_without_publishers_and_records_denied_ones() -> None:
    table = ChannelTable(TopicFilter(deny=("/truth/*",)), FakeSchemas())
    changes = table.update([topic("/ground/agc/s_band", publishers=()), topic("/truth/aps")])
    assert not changes
    assert table.denied == {"/truth/aps": "denied by '/truth/*'"}
    assert table.skipped == {}


def test_table_skips_unknown_schemas_and_mixed_types_with_the_reason() -> None:
    schemas = FakeSchemas()
    table = ChannelTable(TopicFilter(), schemas)
    changes = table.update([topic("/weird", "other_msgs/msg/Thing"), topic("/mixed", AGC, "std_msgs/msg/String")])
    assert not changes
    assert table.skipped["/weird"].startswith("no schema for other_msgs/msg/Thing: unknown message type")
    assert table.skipped["/mixed"] == f"2 types on one topic: {AGC}, std_msgs/msg/String"
    table.update([topic("/weird", "other_msgs/msg/Thing")])
    assert schemas.calls.count("other_msgs/msg/Thing") == 1  # failures are cached too


def test_table_resubscribes_on_qos_change_and_replaces_on_type_change() -> None:
    table = ChannelTable(TopicFilter(), FakeSchemas())
    table.update([topic("/a", publishers=(RELIABLE_LATCHED,))])
    qos_change = table.update([topic("/a", publishers=(RELIABLE_LATCHED, RELIABLE_VOLATILE))])
    assert [c.qos.transient_local for c in qos_change.resubscribed] == [False]
    assert not qos_change.added and not qos_change.removed
    type_change = table.update([topic("/a", "hga_msgs/msg/GimbalTelemetry")])
    assert [c.type_name for c in type_change.removed] == [AGC]
    assert [c.type_name for c in type_change.added] == ["hga_msgs/msg/GimbalTelemetry"]


def test_table_removes_a_topic_that_lost_its_publishers_or_vanished() -> None:
    table = ChannelTable(TopicFilter(), FakeSchemas())
    table.update([topic("/a"), topic("/b")])
    changes = table.update([topic("/a", publishers=())])
    assert sorted(c.topic for c in changes.removed) == ["/a", "/b"]
    assert table.channels == {}


def test_refused_channel_stays_skipped_until_its_type_changes() -> None:
    table = ChannelTable(TopicFilter(), FakeSchemas())
    table.update([topic("/a")])
    assert table.refuse("/a", "cannot subscribe to hga_msgs/msg/AgcMeasurement: no module") is not None
    assert not table.update([topic("/a")])
    assert table.skipped == {"/a": "cannot subscribe to hga_msgs/msg/AgcMeasurement: no module"}
    assert [c.topic for c in table.update([topic("/a", "hga_msgs/msg/GimbalTelemetry")]).added] == ["/a"]
    assert table.refuse("/never-there", "x") is None


def test_real_schema_is_the_ros2msg_text_with_dependencies() -> None:
    table = ChannelTable(TopicFilter())
    spec = table.update([topic(topics.ESTIMATE.name, topics.ESTIMATE.type_name)]).added[0]
    assert spec.schema_text == ros2msg_schema(topics.ESTIMATE.type_name)
    assert spec.schema_text.startswith("std_msgs/Header header\nuint64 sequence\n")
    assert "\nMSG: hga_msgs/ErrorParameters\n" in spec.schema_text
    assert "\nMSG: builtin_interfaces/Time\n" in spec.schema_text


# -- bind host --------------------------------------------------------------------
@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.2", "::1", "localhost"])
def test_loopback_hosts_are_served(host: str) -> None:
    assert check_bind_host(host) == host


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.5", "::"])
def test_non_loopback_hosts_are_refused_unless_allowed(host: str) -> None:
    with pytest.raises(ConfigError, match=rf"host: {host} is not a loopback address.*allow_non_loopback:=true"):
        check_bind_host(host)
    assert check_bind_host(host, allow_non_loopback=True) == host


def test_host_names_other_than_localhost_need_the_allow_flag() -> None:
    with pytest.raises(ConfigError, match=r"host: 'example\.invalid' is not an IP address or 'localhost'"):
        check_bind_host("example.invalid")
    assert check_bind_host("example.invalid", allow_non_loopback=True) == "example.invalid"
    with pytest.raises(ConfigError, match="host: '' is not an IP address"):
        check_bind_host("", allow_non_loopback=True)


def test_real_table_skips_a_type_the_graph_does_not_know() -> None:
    with pytest.raises(BagError, match="unknown message type 'other_msgs/msg/Thing'"):
        graph_schema("other_msgs/msg/Thing")
    table = ChannelTable(TopicFilter())
    assert not table.update([topic("/elsewhere", "other_msgs/msg/Thing")])
    assert table.skipped["/elsewhere"].startswith("no schema for other_msgs/msg/Thing: unknown message type")
