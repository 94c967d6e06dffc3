"""Faults the oracle injects: the radio's (loss, duplication, delay, reordering), crashes at a
virtual time, stall detection, and fault plans parsed from YAML and flags."""

from __future__ import annotations

import msgpack
import pytest

from circumnav.deploy.faults import merge_faults, parse_fault_plan
from circumnav.deploy.sim import simulate
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import UserError
from circumnav.world.faults import FaultPlan
from circumnav.world.maps.generators import generate
from circumnav.world.maps.model import Map
from circumnav.world.session import RunSettings, WorldSession
from tests.helpers.recording import ListRecorder

TWO_SQUARES = Map(obstacles=(((0, 0), (1, 0), (1, 1), (0, 1)), ((3, 0), (4, 0), (4, 1), (3, 1))))
RUN = "t"


class Driver:
    """Feeds commands to an oracle with a fault plan; collects replies and fault records."""

    def __init__(self, robots: int, plan: FaultPlan, clock: str = "virtual"):
        self.sent: dict[int, list[m.Reply]] = {i: [] for i in range(robots)}
        self.faults: list[dict] = []
        self.session = WorldSession(
            TWO_SQUARES,
            RunSettings(robots=robots, run_id=RUN, clock=clock, seed=5),
            send=lambda rid, p: self.sent[rid].append(codec.decode(p, m.Reply)),
            recorder=self,
            faults=plan,
        )
        self.oracle = self.session.oracle
        self.seq = dict.fromkeys(range(robots), -1)

    def record(self, kind: str, key: str, payload: bytes, vtime: float, wall=None) -> None:
        if kind == "fault":
            self.faults.append(msgpack.unpackb(payload))

    def cmd(self, rid: int, action: m.Action) -> None:
        self.seq[rid] += 1
        payload = codec.encode(m.Command(rid, self.seq[rid], action))
        self.oracle.on_command(keys.robot_cmd(RUN, rid), payload)

    def last(self, rid: int) -> m.Reply:
        return self.sent[rid][-1]


def _meet(d: Driver) -> None:
    for rid in d.sent:
        d.cmd(rid, m.Observe())


def test_radio_loss_drops_and_counts() -> None:
    d = Driver(2, FaultPlan(radio_loss=1.0))
    _meet(d)
    d.cmd(0, m.Send(b"hi"))
    d.cmd(1, m.Wait(5.0))
    d.cmd(0, m.Wait(10.0))
    assert d.last(1).result == m.Messages((), timed_out=True)
    radio = d.session.fault_log.radio.counts  # type: ignore[union-attr]
    assert (radio.transmissions, radio.lost, radio.delivered) == (1, 1, 0)
    assert d.session.core.counters.dropped == 1
    assert d.faults == [{"fault": "radio-loss", "sender": 0, "to": 1}]


def test_radio_duplicate_delivers_twice() -> None:
    d = Driver(2, FaultPlan(radio_duplicate=1.0))
    _meet(d)
    d.cmd(0, m.Send(b"hi"))
    d.cmd(1, m.Wait(5.0))
    d.cmd(0, m.Wait(10.0))
    assert d.last(1).result == m.Messages((m.Delivered(0, b"hi"),) * 2)
    assert d.session.metrics()["faults"]["radio"]["duplicated"] == 1


def test_delayed_message_arrives_later_in_virtual_time() -> None:
    d = Driver(2, FaultPlan(radio_delay=2.5, delay_distribution="fixed"))
    _meet(d)
    d.cmd(1, m.Wait(10.0))
    d.cmd(0, m.Send(b"hi"))
    d.cmd(0, m.Wait(20.0))
    reply = d.last(1)
    assert reply.time == pytest.approx(2.5)
    assert reply.result == m.Messages((m.Delivered(0, b"hi"),))
    assert d.session.metrics()["faults"]["radio"]["delayed"] == 1


def test_delayed_message_is_lost_if_the_addressee_left() -> None:
    d = Driver(2, FaultPlan(radio_delay=2.5, delay_distribution="fixed"))
    _meet(d)
    d.cmd(0, m.Send(b"hi"))  # robot 1 still here, but it leaves before the message arrives
    d.cmd(1, m.FollowBoundary())
    d.cmd(0, m.Wait(1.0))
    d.cmd(1, m.Wait(10.0))
    d.cmd(0, m.Wait(5.0))
    counts = d.session.fault_log.radio.counts  # type: ignore[union-attr]
    assert counts.late == 1 and counts.delivered == 0
    assert any(f["fault"] == "radio-late" for f in d.faults)


def test_reorder_shuffles_waiting_messages() -> None:
    d = Driver(2, FaultPlan(radio_reorder=1.0))
    _meet(d)
    for i in range(6):
        d.cmd(0, m.Send(bytes([i])))
        d.cmd(1, m.PlaceMarker("generic"))
    d.cmd(1, m.Wait(1.0))
    d.cmd(0, m.Wait(1.0))
    got = [x.data for x in d.last(1).result.messages]  # type: ignore[union-attr]
    assert sorted(got) == [bytes([i]) for i in range(6)] and got != sorted(got)
    assert d.session.fault_log.radio.counts.reordered == 1  # type: ignore[union-attr]


def test_crash_at_virtual_time_refuses_the_pending_command() -> None:
    d = Driver(2, FaultPlan(crashes=((0, 2.5),)))
    _meet(d)
    d.cmd(1, m.Wait(100.0))
    for _ in range(3):  # each edge of the unit square takes 1 virtual second
        d.cmd(0, m.FollowBoundary())
    reply = d.last(0)
    assert isinstance(reply.result, m.Refused) and reply.result.code == "crashed"
    assert reply.time == pytest.approx(2.5) and reply.seq == 3
    d.cmd(0, m.Observe())  # it must stop acting: anything more is refused
    assert isinstance(d.last(0).result, m.Refused)
    metrics = d.session.metrics()
    assert metrics["robots_crashed"] == [0]
    assert metrics["faults"]["crashed"] == [{"robot": 0, "at": 2.5}]
    assert {"fault": "crash", "robot": 0, "at": 2.5} in d.faults


@pytest.mark.parametrize("clock", ["virtual", "realtime"])
def test_survivors_waiting_forever_are_a_stall(clock: str) -> None:
    d = Driver(2, FaultPlan(), clock=clock)
    _meet(d)
    d.cmd(0, m.Wait(None))
    assert not d.oracle.done
    d.cmd(1, m.Wait(None))
    assert d.oracle.stalled and d.oracle.done
    assert d.session.metrics()["stalled"] is True


def test_seeded_faults_are_deterministic() -> None:
    mp = generate("grid", obstacles=9, seed=0)
    plan = FaultPlan(radio_loss=0.3, radio_duplicate=0.3, radio_delay=0.5, radio_reorder=0.5)

    def run(p: FaultPlan) -> tuple[dict, list[tuple[float, dict]]]:
        rec = ListRecorder()
        metrics = simulate(
            mp, "indistinguishable", 5, seed=4, faults=p, wait_timeout=40, recorder=rec
        )
        metrics.pop("wall_seconds")
        faults = [(t, msgpack.unpackb(pl)) for kind, _, pl, t in rec.records if kind == "fault"]
        return metrics, faults

    (a, fa), (b, fb) = run(plan), run(plan)
    assert a == b and fa == fb  # the same seed: the same draws, fault for fault
    radio = a["faults"]["radio"]
    assert radio["transmissions"] > 0 and len(fa) > 10
    # Another fault seed (the run seed unchanged): other draws, so other faults on the wire.
    other, fo = run(FaultPlan(**{**plan.__dict__, "seed": 99}))
    assert other["faults"]["plan"]["seed"] == 99
    assert other["faults"]["radio"]["transmissions"] > 0
    assert fo != fa
    assert other["faults"]["radio"] != radio


def test_plan_from_yaml_mapping_and_flags() -> None:
    plan = parse_fault_plan(
        {
            "radio_loss": 0.05,
            "duplicate": 0.5,
            "radio_delay": 1.5,
            "delay_distribution": "uniform",
            "crash": ["3@12.5", {"robot": 1, "at": 4}],
            "kill_process": [{"process": 1, "after_wall": 2.0}],
        }
    )
    assert plan.radio_duplicate == plan.link_duplicate == 0.5
    assert plan.crashes == ((1, 4.0), (3, 12.5))
    assert plan.kill == ((1, 2.0),)
    assert parse_fault_plan(plan.as_dict()) == plan  # faults.yaml reads back to the same plan
    merged = merge_faults({"radio_loss": 0.1}, link_loss=0.2, crash=["0@1"], kill_process=None)
    assert merged == {"radio_loss": 0.1, "link_loss": 0.2, "crash": ["0@1"]}


@pytest.mark.parametrize(
    "data, needle",
    [
        ({"radio_loss": 1.5}, "radio_loss"),
        ({"link_loss": -0.1}, "link_loss"),
        ({"crash": ["x@1"]}, "crash"),
        ({"crash": ["1@-3"]}, "at"),
        ({"delay_distribution": "gamma"}, "delay_distribution"),
        ({"radio_los": 0.1}, "radio_los"),
        ({"kill_process": "1"}, "kill_process"),
    ],
)
def test_bad_plans_are_user_errors(data: dict, needle: str) -> None:
    with pytest.raises(UserError, match=needle):
        parse_fault_plan(data)
