"""A message larger than one Send may carry goes as fragments and arrives whole."""

from __future__ import annotations

import msgpack
import pytest

from circumnav.agents.robot import Fragments, Robot
from circumnav.agents.strategies import StrategyConfig
from circumnav.deploy.sim import simulate
from circumnav.protocol import messages as m
from circumnav.world.maps.generators import generate

HEARD: dict[int, list[object]] = {}


def _blob(size: int) -> bytes:
    return bytes(i % 251 for i in range(size))


async def _talk(robot: Robot, config: StrategyConfig) -> None:
    size = int(config.params["size"])
    await robot.observe()
    if robot.id == 0:
        await robot.wait(1e-3)  # the listener is waiting by then
        await robot.send(["blob", _blob(size)], to=[1])
    else:
        HEARD[size] = [data for _, data in await robot.wait(1.0)]
    await robot.finish()


@pytest.mark.parametrize("overhead", [0, 1])
def test_a_message_at_the_cap_goes_whole_and_one_byte_more_in_fragments(overhead: int) -> None:
    # msgpack of ["blob", b"..."]: 1 (array) + 5 ("blob") + 5 (bin32 header) bytes around it.
    size = m.MAX_MESSAGE - 11 + overhead
    assert len(msgpack.packb(["blob", _blob(size)])) == m.MAX_MESSAGE + overhead
    metrics = simulate(generate("grid", obstacles=4, seed=0), _talk, 2, params={"size": size})
    assert HEARD[size] == [["blob", _blob(size)]]
    assert metrics["messages"]["sent"] == 1 + overhead  # one Send, or two fragments


def test_a_large_message_arrives_whole() -> None:
    size = 3 * m.MAX_MESSAGE + 12345
    metrics = simulate(generate("grid", obstacles=4, seed=0), _talk, 2, params={"size": size})
    assert HEARD[size] == [["blob", _blob(size)]]
    assert metrics["messages"]["sent"] == 4


def test_fragments_put_together_in_any_order_and_bad_ones_are_refused() -> None:
    payload = _blob(2 * m.MAX_MESSAGE + 5)
    pieces = [msgpack.unpackb(p) for p in Fragments().split(payload)]
    f = Fragments()
    assert f.add(3, pieces[2]) is None and f.add(3, pieces[0]) is None
    assert f.add(3, pieces[1]) == payload
    with pytest.raises(ValueError):
        f.add(3, msgpack.ExtType(17, msgpack.packb([1, 5, 2, b"x"])))  # index past the count
    with pytest.raises(ValueError):
        f.add(3, msgpack.ExtType(99, b""))
