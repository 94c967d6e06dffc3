"""A recording kept in memory, for tests that read what the oracle recorded."""

from __future__ import annotations

from collections import defaultdict

from circumnav.deploy.replay import unbound
from circumnav.protocol import codec
from circumnav.protocol import messages as m


class ListRecorder:
    """A recording kept in memory: ``(kind, key, payload, vtime)`` of everything the oracle
    records (the same calls a :class:`circumnav.protocol.recording.Recorder` gets)."""

    def __init__(self) -> None:
        self.records: list[tuple[str, str, bytes, float]] = []

    def record(
        self, kind: str, key: str, payload: bytes, vtime: float, wall: float | None = None
    ) -> None:
        self.records.append((kind, key, bytes(payload), vtime))

    def exchanges(self) -> dict[int, list[tuple[m.Action, m.Reply]]]:
        """Every applied command of each robot with its reply, in seq order (from rx and tx)."""
        commands: dict[int, dict[int, m.Action]] = defaultdict(dict)
        replies: dict[int, dict[int, m.Reply]] = defaultdict(dict)
        for kind, _key, payload, _t in self.records:
            if kind == "rx":
                cmd = codec.decode(payload, m.Command)
                commands[cmd.robot][cmd.seq] = cmd.action
            elif kind == "tx":
                reply = codec.decode(payload, m.Reply)
                replies[reply.robot].setdefault(reply.seq, reply)
        return {
            rid: [(cmds[s], replies[rid][s]) for s in sorted(cmds) if s in replies[rid]]
            for rid, cmds in commands.items()
        }

    def sent(self) -> list[m.Send]:
        """Every applied Send command, in recording order."""
        out = []
        for kind, _key, payload, _t in self.records:
            if kind == "rx":
                action = codec.decode(payload, m.Command).action
                if isinstance(action, m.Send):
                    out.append(action)
        return out


class Collect:
    """A recorder that keeps, per key, each command (without its per-run session nonce) and
    reply with its virtual time: what two runs of one scenario must share exactly."""

    def __init__(self) -> None:
        self.by_robot: dict[str, list[tuple[float, bytes]]] = {}

    def record(
        self, kind: str, key: str, payload: bytes, vtime: float, wall: float | None = None
    ) -> None:
        if kind in ("rx", "tx"):
            # A command carries its session's nonce, which differs from run to run by design.
            body = unbound(payload) if kind == "rx" else payload
            self.by_robot.setdefault(key, []).append((vtime, body))
