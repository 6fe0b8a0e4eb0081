"""Fixtures of the bag tests (factories live in bag_factories.py)."""

from __future__ import annotations

import pytest
from bag_factories import CLOCK_QOS, LATCHED_QOS, TELEMETRY_QOS, FakeClock

from hga_pointing import topics
from hga_pointing.bag.split_file import TopicSpec


@pytest.fixture
def agc_spec() -> TopicSpec:
    return TopicSpec.create(topics.AGC_X.name, topics.AGC_X.type_name, [TELEMETRY_QOS])


@pytest.fixture
def nav_spec() -> TopicSpec:
    return TopicSpec.create(topics.NAVIGATION.name, topics.NAVIGATION.type_name, [LATCHED_QOS])


@pytest.fixture
def status_spec() -> TopicSpec:
    return TopicSpec.create(topics.STATUS.name, topics.STATUS.type_name, [LATCHED_QOS])


@pytest.fixture
def clock_spec() -> TopicSpec:
    return TopicSpec.create(topics.CLOCK.name, topics.CLOCK.type_name, [CLOCK_QOS])


@pytest.fixture
def fake_clock() -> FakeClock:
    return FakeClock()
