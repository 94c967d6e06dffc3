"""Keys: every per-host key parses back to its host, and nothing else parses as one."""

from __future__ import annotations

import pytest
import zenoh
from hypothesis import given
from hypothesis import strategies as st

from circumnav.protocol import keys

RUN = "r1"
PARSERS = [
    (keys.host_cmd, keys.host_of_command_key),
    (keys.host_obs, keys.host_of_reply_key),
    (keys.host_faults, keys.host_of_faults_key),
    (keys.host_alive, keys.host_of_alive_key),
]


@pytest.mark.parametrize("build, parse", PARSERS)
@given(host=st.integers(0, 999_999_999))
def test_host_keys_round_trip(build, parse, host: int) -> None:  # type: ignore[no-untyped-def]
    key = build(RUN, host)
    assert parse(RUN, key) == host
    assert parse("r2", key) is None  # another run's key is not this run's
    for _build, other_parse in PARSERS:
        if other_parse is not parse:
            assert other_parse(RUN, key) is None
    assert keys.robot_of_key(key) is None  # a host key names no robot


@pytest.mark.parametrize(
    "key",
    [
        "circumnav/r1/host/*/cmd",
        "circumnav/r1/host//cmd",
        "circumnav/r1/host/1/2/cmd",
        "circumnav/r1/host/-1/cmd",
        "circumnav/r1/host/01x/cmd",
        "circumnav/r1/host/007/cmd",
        "circumnav/r1/host/1234567890/cmd",
        "circumnav/r1/host/1/cmdx",
        "circumnav/r1/robot/1/cmd",
    ],
)
def test_near_misses_are_not_host_keys(key: str) -> None:
    assert keys.host_of_command_key(RUN, key) is None


@given(st.text(max_size=40))
def test_random_text_is_no_host_key(text: str) -> None:
    key = f"circumnav/{RUN}/host/{text}/cmd"
    host = keys.host_of_command_key(RUN, key)
    assert host is None or keys.host_cmd(RUN, host) == key


def test_the_wildcards_match_exactly_their_keys() -> None:
    for wildcard, build in (
        (keys.all_host_cmds(RUN), keys.host_cmd),
        (keys.all_host_faults(RUN), keys.host_faults),
        (keys.all_hosts_alive(RUN), keys.host_alive),
    ):
        w = zenoh.KeyExpr(wildcard)
        assert w.includes(zenoh.KeyExpr(build(RUN, 7)))
        assert not w.includes(zenoh.KeyExpr(build("r2", 7)))
    ops = zenoh.KeyExpr(keys.all_operator_keys(RUN))
    assert ops.includes(zenoh.KeyExpr(keys.operator_status(RUN)))
    assert ops.includes(zenoh.KeyExpr(keys.operator_faults(RUN)))
    assert not ops.includes(zenoh.KeyExpr(keys.host_obs(RUN, 0)))


def test_fault_report_sources() -> None:
    assert keys.fault_report_source(RUN, keys.operator_faults(RUN)) == "operator"
    assert keys.fault_report_source(RUN, keys.host_faults(RUN, 3)) == "host/3"
    assert keys.fault_report_source(RUN, keys.host_cmd(RUN, 3)) is None
