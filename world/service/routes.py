"""Where the oracle's replies go, and how agent processes' envelopes of commands come in.

An agent process sends its robots' commands in envelopes to the oracle's inbox, naming its own
inbox as the reply address (:mod:`circumnav.protocol.envelope`). Replies go back in envelopes to
the process a robot's commands came from, or on the robot's own reply key if it sent its
commands alone.
"""

from __future__ import annotations

from collections.abc import Callable, Container

from circumnav.protocol import keys
from circumnav.protocol.envelope import Batcher, decode_envelope
from circumnav.protocol.errors import DecodeError
from circumnav.protocol.transport import Transport


class ReplyRoutes:
    """Learns each robot's reply address from the envelopes; sends replies along it."""

    def __init__(self, out: Transport, run_id: str):
        self._out = out
        self._run = run_id
        self._routes: dict[int, str] = {}
        self._batcher = Batcher(out.put, keys.oracle_inbox(run_id))

    def send(self, rid: int, payload: bytes) -> None:
        """Send one reply payload to robot ``rid``."""
        dest = self._routes.get(rid)
        if dest is None:
            self._out.put(keys.robot_obs(self._run, rid), payload)
        else:
            self._batcher.add(dest, keys.robot_obs(self._run, rid), payload)

    def on_envelope(
        self,
        key: str,
        payload: bytes,
        on_command: Callable[[str, bytes], None],
        on_bad: Callable[[str, bytes, str], None],
        robots: Container[int],
    ) -> None:
        """Unpack an envelope of commands: learn the routes, hand each command on."""
        try:
            reply_to, pairs = decode_envelope(payload)
        except DecodeError as exc:
            on_bad(key, payload, str(exc))
            return
        if not keys.is_host_inbox(self._run, reply_to):
            on_bad(key, payload, f"reply address {reply_to!r} is not a host inbox")
            return
        for inner_key, inner in pairs:
            rid = keys.robot_of_command_key(self._run, inner_key)
            if rid is not None and rid in robots:
                self._routes[rid] = reply_to
            on_command(inner_key, inner)
