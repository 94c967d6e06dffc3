"""ZenohTransport between real processes on loopback (multicast scouting off, no router).

The child process is a tiny echo peer: it connects to the test's listening endpoint, echoes every
``.../ping`` sample back on ``.../pong`` and holds a liveliness token, which is how the oracle will
notice dead agents.
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from circumnav.protocol.errors import UserError
from circumnav.protocol.transport import Transport, TransportConfig, open_transport

pytestmark = pytest.mark.integration

CHILD = r"""
import asyncio, sys
from circumnav.protocol.transport import TransportConfig, open_transport

async def main(endpoint, prefix, lease_ms):
    t = open_transport(TransportConfig(connect=(endpoint,), lease_ms=lease_ms))
    t.subscribe(prefix + "/ping", lambda key, payload: t.put(prefix + "/pong", payload))
    t.declare_token(prefix + "/alive/child")
    await asyncio.Event().wait()  # until killed

asyncio.run(main(sys.argv[1], sys.argv[2], int(sys.argv[3])))
"""


def zenoh_default_lease() -> float:
    """Zenoh's own lease, in seconds (what a peer gets when ``lease_ms`` is not applied)."""
    import zenoh

    return float(zenoh.Config().get_json("transport/link/tx/lease")) / 1000.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def wait_until(predicate, timeout: float, what: str) -> float:  # type: ignore[no-untyped-def]
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        await asyncio.sleep(0.002)
    return time.monotonic() - start


class Peer:
    """The parent side: a listening transport and one echo child process."""

    def __init__(self, lease_ms: int = 3000) -> None:
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.prefix = f"it/{os.getpid()}/{time.monotonic_ns()}"
        self.lease_ms = lease_ms
        self.transport: Transport | None = None
        self.child: subprocess.Popen[bytes] | None = None
        self.alive: list[tuple[str, bool, float]] = []
        self.pongs: list[bytes] = []

    async def __aenter__(self) -> Peer:
        cfg = TransportConfig(listen=(self.endpoint,), lease_ms=self.lease_ms)
        self.transport = open_transport(cfg)
        self.transport.subscribe(self.prefix + "/pong", lambda k, p: self.pongs.append(p))
        self.transport.watch_liveliness(
            self.prefix + "/alive/*", lambda k, v: self.alive.append((k, v, time.monotonic()))
        )
        self.child = subprocess.Popen(
            [sys.executable, "-c", CHILD, self.endpoint, self.prefix, str(self.lease_ms)]
        )
        await wait_until(lambda: any(v for _, v, _ in self.alive), 20, "the child's token")
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self.child is not None and self.child.poll() is None:
            self.child.kill()
            self.child.wait()
        if self.transport is not None:
            await self.transport.close()


async def test_messages_flow_both_ways_in_order() -> None:
    async with Peer() as peer:
        assert peer.transport is not None
        n = 5000
        for i in range(n):
            peer.transport.put(peer.prefix + "/ping", i.to_bytes(4, "big"))
        await wait_until(lambda: len(peer.pongs) == n, 20, f"{n} echoes")
        assert [int.from_bytes(p, "big") for p in peer.pongs] == list(range(n))


async def test_liveliness_token_vanishes_when_the_child_is_killed() -> None:
    # The OS closes a killed process's sockets, so Zenoh notices without waiting for the lease:
    # with a 120 s lease, seeing the token go within the 60 s wait can only be that.
    async with Peer(lease_ms=120_000) as peer:
        assert peer.child is not None
        assert peer.alive == [(peer.prefix + "/alive/child", True, peer.alive[0][2])]
        killed = time.monotonic()
        peer.child.send_signal(signal.SIGKILL)
        await wait_until(lambda: len(peer.alive) == 2, 60, "the token to disappear")
        key, alive, seen = peer.alive[1]
        assert (key, alive) == (peer.prefix + "/alive/child", False)
        print(f"\nliveliness lost {(seen - killed) * 1000:.1f} ms after SIGKILL (lease 120 s)")


async def test_a_hung_child_is_declared_dead_after_the_lease() -> None:
    async with Peer(lease_ms=1000) as peer:
        assert peer.child is not None
        stopped = time.monotonic()
        peer.child.send_signal(signal.SIGSTOP)  # sockets stay open; only the lease can tell
        try:
            await wait_until(lambda: len(peer.alive) == 2, 60, "the lease to expire")
        finally:
            peer.child.send_signal(signal.SIGCONT)
        key, alive, seen = peer.alive[1]
        print(f"\nliveliness lost {(seen - stopped) * 1000:.0f} ms after SIGSTOP (lease 1000 ms)")
        assert (key, alive) == (peer.prefix + "/alive/child", False)
        # Not before the lease could have run out (load only makes it later): the lease told,
        # not a closed socket. And the 1 s lease, not Zenoh's default of 10 s: this bound is 8
        # times the lease, room for a loaded machine, yet below the default.
        assert 0.5 < seen - stopped < 0.8 * zenoh_default_lease()


async def test_bad_endpoint_and_taken_port_are_user_errors() -> None:
    with pytest.raises(UserError, match="host:port"):
        open_transport(TransportConfig(listen=("tcp/127.0.0.1:notaport",)))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    first = open_transport(TransportConfig(listen=(endpoint,)))
    try:
        with pytest.raises(UserError) as info:
            open_transport(TransportConfig(listen=(endpoint,)))
        assert "\n" not in str(info.value)
    finally:
        await first.close()
