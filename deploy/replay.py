"""Protocol-level replay of a recorded run (``circumnav replay RUN_DIR``).

The recording holds every command the oracle applied (``rx``, in the order it applied them),
every reply (``tx``) and every robot taken out (``event``). Under the virtual clock the oracle
is a deterministic function of that input, so feeding the ``rx`` payloads and the crash events,
in file order, to a fresh :class:`~circumnav.world.session.WorldSession` built from the run
folder's ``map.json`` and the recorded settings and fault plan replays the run exactly: each
barrier completes at the same command, the same batches are released, the seeded radio faults
draw the same numbers. The metrics are then recomputed from that replayed world and compared
with ``metrics.json``.

:func:`check_agent` replays one robot instead: a fresh agent running the recorded strategy is
served the recorded replies and must send exactly the recorded commands.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import msgpack

from circumnav.deploy.run_config import FILE_NAME as RUN_FILE
from circumnav.deploy.run_config import read_run_config, strategy_config
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError, UserError
from circumnav.protocol.recording import Record, read_metadata, read_recording
from circumnav.world import chains
from circumnav.world.faults import FaultPlan
from circumnav.world.robots import Phase
from circumnav.world.session import RunSettings, WorldSession

#: Measures that depend on the wall clock or the wire, not on what happened in the world.
NOT_REPLAYED = ("wall_seconds", "wire", "run_id", "interrupted")


@dataclass
class RecordedRun:
    """A run folder, read: settings, fault plan, map and the records in file order."""

    folder: Path
    settings: RunSettings
    faults: FaultPlan | None
    map: Any
    records: list[Record]
    #: Why the recording ends early (a crashed oracle), or ``None`` if it is complete.
    damage: str | None = None
    metrics: dict[str, Any] | None = field(default=None, repr=False)


def load_run(folder: str | Path) -> RecordedRun:
    """Read ``recording.mcap``, ``map.json``, ``run.yaml`` and ``metrics.json`` (if any)."""
    from circumnav.deploy.faults import parse_fault_plan
    from circumnav.world.maps.io import load_map

    root = Path(folder)
    if not root.is_dir():
        raise UserError(f"{root}: not a run folder")
    path = root / "recording.mcap"
    if not path.exists():
        raise UserError(f"{root}: no recording.mcap in this run folder")
    meta = read_metadata(path)
    version = meta.get("schema_version")
    if version is not None and version != str(m.SCHEMA_VERSION):
        raise UserError(
            f"{path}: recorded in wire schema version {version}; this circumnav replays "
            f"version {m.SCHEMA_VERSION} (rerun the scenario to record it again)"
        )
    try:
        settings = RunSettings(**json.loads(meta["settings"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise UserError(f"{path}: no usable run settings in the recording ({exc})") from None
    raw_faults = json.loads(meta["faults"]) if meta.get("faults") else None
    if raw_faults is None and (root / RUN_FILE).exists():
        raw_faults = read_run_config(root / RUN_FILE).faults
    faults = parse_fault_plan(raw_faults, f"{path}: faults") if raw_faults is not None else None
    if not (root / "map.json").exists():
        raise UserError(f"{root}: no map.json in this run folder")
    map_ = load_map(root / "map.json")
    damage: list[str] = []
    records = list(read_recording(path, on_damage=damage.append))
    metrics = None
    if (root / "metrics.json").exists():
        metrics = json.loads((root / "metrics.json").read_text())
    return RecordedRun(
        root, settings, faults, map_, records, damage[0] if damage else None, metrics
    )


def _event(record: Record) -> dict[str, Any] | None:
    try:
        data = msgpack.unpackb(record.payload, raw=False)
    except Exception:
        return None
    return data if isinstance(data, dict) else None


class ReplayWatcher(Protocol):
    """Looks at a replay as it goes (the live view's frames are taken this way)."""

    def start(self, session: WorldSession) -> None:
        """The fresh session, before any record is fed to it."""

    def before(self, record: Record) -> None:
        """``record`` is next: the session holds the state of every record before it."""


def replay_world(
    run: RecordedRun,
    on_reply: Callable[[int, bytes], None] | None = None,
    watcher: ReplayWatcher | None = None,
) -> WorldSession:
    """A fresh session that has been fed the recorded commands and crashes, in file order."""
    if run.settings.clock == "realtime":
        return _replay_realtime(run, on_reply, watcher)
    if run.settings.clock != "virtual":
        raise UserError(f"{run.folder}: cannot replay a run of clock {run.settings.clock!r}")
    session = WorldSession(
        run.map, run.settings, send=on_reply or (lambda _rid, _p: None), faults=run.faults
    )
    oracle = session.oracle
    if watcher is not None:
        watcher.start(session)
    for record in run.records:
        if watcher is not None:
            watcher.before(record)
        if record.kind == "rx":
            oracle.on_command(record.key, record.payload)
        elif record.kind == "event":
            data = _event(record)
            if data is None:
                continue
            if data.get("event") == "crashed":
                oracle.robot_lost(int(data["robot"]))
            elif data.get("event") == "joined":
                # The session the robot's recorded commands carry the nonce of.
                oracle.admit(int(data["robot"]), int(data["nonce"]), host=data.get("host"))
    return session


def _replay_realtime(
    run: RecordedRun,
    on_reply: Callable[[int, bytes], None] | None,
    watcher: ReplayWatcher | None = None,
) -> WorldSession:
    """Replay a realtime-clock run: the recording says when each command was applied and which
    events were released together, so the world's rules are re-run in exactly that order.

    Under the realtime clock the oracle applies a command when it arrives, at the wall-clock
    "now" (on a nanosecond grid, so that the recorded time is exact) or the robot's own time if
    that is later, and releases every event that has come due at each pump. Neither can be
    recomputed, but both are in the file: ``rx`` records in application order with their time,
    ``tx`` records of one release batch next to each other with the batch's time. Timed world
    events (delayed messages, crashes at a virtual time) run at pumps the file does not mark, so
    runs with them are refused.
    """
    plan = run.faults
    if plan is not None and (plan.radio_delay > 0 or plan.crashes):
        raise UserError(
            f"{run.folder}: a realtime run with delayed messages or scheduled crashes does not "
            "replay exactly (their moments are not in the recording)"
        )
    session = WorldSession(
        run.map, run.settings, send=on_reply or (lambda _rid, _p: None), faults=run.faults
    )
    core = session.core
    batch: list[int] = []
    batch_time: float | None = None
    if watcher is not None:
        watcher.start(session)

    def release() -> None:
        nonlocal batch_time
        if batch:
            # A boundary chain's next step was buffered by the clock and applied at once
            # after the release, in (time, robot) order, unrecorded (world/chains.py).
            steps: list[tuple[float, int, int]] = []
            for reply in core.complete(batch):
                robot = core.robots[reply.robot]
                answer = reply if robot.chain is None else chains.advance(robot, reply)
                if answer is None:
                    robot.phase = Phase.BLOCKED
                    steps.append((robot.local_time, robot.id, reply.seq))
                elif on_reply is not None:
                    on_reply(answer.robot, codec.encode(answer))
            batch.clear()
            for _, rid, seq in sorted(steps):
                core.apply(rid, seq, chains.STEP)
        batch_time = None

    for record in run.records:
        if watcher is not None:
            watcher.before(record)
        if record.kind in ("tx", "tx-chain"):  # tx-chain: a boundary chain's step released
            try:
                reply = codec.decode(record.payload, m.Reply)
            except DecodeError:
                continue
            if batch and batch_time != reply.time:
                release()  # (before looking: a chain's next step is applied there)
            robot = core.robots.get(reply.robot)
            pending = robot.pending if robot is not None else None
            if pending is not None and pending.seq == reply.seq and pending.due is not None:
                batch.append(reply.robot)
                batch_time = reply.time
            else:  # answered without an event: refused at once (finished, stalled, ...)
                release()
                if isinstance(reply.result, m.Refused) and reply.result.code == "stalled":
                    session.oracle.stalled = True
        elif record.kind == "rx":
            release()
            try:
                cmd = codec.decode(record.payload, m.Command)
            except DecodeError:
                continue
            robot = core.robots[cmd.robot]
            # The recorded time is whole nanoseconds: the wall-clock "now" exactly (it was taken
            # on that grid), or the robot's own time rounded, which this replay has exactly.
            if abs(record.vtime - robot.local_time) > 1e-9:
                robot.local_time = record.vtime
            robot.last_seq = cmd.seq
            robot.joined = True
            chains.start(robot, cmd.seq, cmd.action)
            core.apply(cmd.robot, cmd.seq, cmd.action)
        elif record.kind == "event":
            release()
            data = _event(record)
            if data is not None and data.get("event") == "crashed":
                at = data.get("at")
                core.crash(int(data["robot"]), float(at) if at is not None else record.vtime)
    release()
    return session


def _link_faults(records: Iterable[Record], run_id: str) -> dict[str, Any]:
    """The ``faults.link`` and ``killed_processes`` counts, from the ``fault`` records."""
    link = {"replies": {"drop": 0, "duplicate": 0}, "commands": {"drop": 0, "duplicate": 0}}
    killed: list[dict[str, Any]] = []
    for r in records:
        if r.kind != "fault":
            continue
        data = _event(r)
        if data is None:
            continue
        kind = data.get("fault")
        if kind == "kill":
            if not any(k["process"] == data["process"] for k in killed):
                killed.append({"process": data["process"], "robots": list(data["robots"])})
        elif kind in ("drop", "duplicate"):
            side = "replies" if keys.is_reply_key(run_id, r.key) else "commands"
            link[side][kind] += 1
    return {"link": link, "killed_processes": killed}


def replay_metrics(run: RecordedRun) -> dict[str, Any]:
    """The run's metrics, recomputed from the recording alone."""
    session = replay_world(run)
    metrics = session.metrics(wall_seconds=0.0)
    if "faults" in metrics:
        metrics["faults"].update(_link_faults(run.records, session.oracle.run_id))
    return metrics


@dataclass(frozen=True)
class Check:
    """One measure compared: the recorded value, the replayed one, and whether they agree."""

    key: str
    recorded: Any
    replayed: Any
    ok: bool


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def compare_metrics(recorded: dict[str, Any], replayed: dict[str, Any]) -> list[Check]:
    """Every measure of ``replayed`` (but :data:`NOT_REPLAYED`) against ``recorded``."""
    # Round-trip through JSON so tuples and lists, ints and floats compare as metrics.json has them.
    replayed = json.loads(json.dumps(replayed))
    out = []
    for key in sorted(set(recorded) | set(replayed)):
        if key in NOT_REPLAYED:
            continue
        a, b = recorded.get(key), replayed.get(key)
        out.append(Check(key, a, b, _same(a, b)))
    return out


# ---------------------------------------------------------------------- one agent


@dataclass(frozen=True)
class Divergence:
    """The first command a fresh agent sent that differs from the recording."""

    robot: int
    seq: int
    expected: m.Action | None
    got: m.Action | None


@dataclass(frozen=True)
class AgentCheck:
    """The outcome of :func:`check_agent`."""

    robot: int
    commands: int
    matched: int
    divergence: Divergence | None


class _EndOfRecording(Exception):
    pass


class _Diverged(Exception):
    def __init__(self, d: Divergence):
        self.divergence = d
        super().__init__(f"seq {d.seq}: expected {d.expected!r}, got {d.got!r}")


class RecordedLink:
    """A :class:`~circumnav.agents.robot.Link` that serves one robot's recorded replies, after
    checking that each command is the recorded one."""

    def __init__(self, robot: int, commands: list[m.Command], replies: dict[int, m.Reply]):
        self.robot = robot
        self.commands = commands
        self.replies = replies
        self.sent = 0

    async def request(self, action: m.Action) -> m.Reply:
        seq = self.sent
        if seq >= len(self.commands):
            reply = self.replies.get(seq)
            if reply is not None and isinstance(reply.result, m.Refused):
                # Refused because the robot was already out of the run: never applied, so
                # never recorded as a command; only the refusal is on record.
                self.sent += 1
                return reply
            last = self.replies.get(seq - 1)
            if last is not None and isinstance(last.result, m.Finished):
                raise _Diverged(Divergence(self.robot, seq, None, action))
            raise _EndOfRecording  # the robot was taken out (or the recording ends) here
        expected = self.commands[seq].action
        if expected != action:
            raise _Diverged(Divergence(self.robot, seq, expected, action))
        self.sent += 1
        reply = self.replies.get(seq)
        if reply is None:
            raise _EndOfRecording
        return reply


def robot_trace(run: RecordedRun, robot: int) -> tuple[list[m.Command], dict[int, m.Reply]]:
    """Robot ``robot``'s applied commands in seq order and its first reply to each seq."""
    commands: list[m.Command] = []
    replies: dict[int, m.Reply] = {}
    for r in run.records:
        if r.kind not in ("rx", "tx") or keys.robot_of_key(r.key) != robot:
            continue
        try:
            if r.kind == "rx":
                commands.append(codec.decode(r.payload, m.Command))
            else:
                reply = codec.decode(r.payload, m.Reply)
                replies.setdefault(reply.seq, reply)
        except DecodeError as exc:
            raise UserError(f"{run.folder}: a recorded message does not decode: {exc}") from None
    commands.sort(key=lambda c: c.seq)
    return commands, replies


async def _drive(robot: Any, fn: Any, config: Any) -> None:
    from circumnav.agents.robot import ActionRefused

    # The same shape as circumnav.agents.runtime.run_robot, minus its catch-all: a divergence
    # or the end of the recording must come out.
    try:
        await fn(robot, config)
    except ActionRefused:
        pass
    if not robot.finished:
        try:
            await robot.finish()
        except ActionRefused:
            pass


def check_agent(run: RecordedRun, robot: int) -> AgentCheck:
    """Feed ``robot``'s recorded replies to a fresh agent and compare what it sends."""
    import asyncio
    import logging

    from circumnav.agents.robot import Robot
    from circumnav.agents.strategies import StrategyConfig, get_strategy
    from circumnav.agents.strategies.registry import parse_wait_timeout

    if robot not in range(run.settings.robots):
        raise UserError(f"--agent: no robot {robot} in this run (0..{run.settings.robots - 1})")
    commands, replies = robot_trace(run, robot)
    link = RecordedLink(robot, commands, replies)
    fn = get_strategy(run.settings.strategy)
    if (run.folder / RUN_FILE).exists():
        config = strategy_config(read_run_config(run.folder / RUN_FILE))
    else:  # a run started by hand (`circumnav oracle`): the recorded settings
        wait = run.settings.wait_timeout  # None: waiting forever (also in older recordings)
        config = StrategyConfig(
            backtrack=run.settings.backtrack,
            wait_timeout=None if wait in (None, "none") else parse_wait_timeout(wait),
            tolerant=run.settings.tolerant,
        )
    divergence = None
    quiet = logging.getLogger("circumnav.agents")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # the replayed strategy's own complaints are not news
    try:
        from circumnav.deploy.run_config import body_spec

        asyncio.run(_drive(Robot(robot, link, body_spec(run.settings)), fn, config))
    except _Diverged as exc:
        divergence = exc.divergence
    except _EndOfRecording:
        pass
    finally:
        quiet.setLevel(level)
    if divergence is None and link.sent < len(commands):
        divergence = Divergence(robot, link.sent, commands[link.sent].action, None)
    return AgentCheck(robot, len(commands), link.sent, divergence)


# ---------------------------------------------------------------------- whole-run rerun


def unbound(payload: bytes) -> bytes:
    """A recorded command without its run id and session nonce (both differ from run to run by
    design), for comparing two runs' commands; anything else unchanged."""
    try:
        cmd = codec.decode(payload, m.Command)
    except DecodeError:
        return payload
    return codec.encode(dataclasses.replace(cmd, run="", nonce=0))


def wire_trace(records: Iterable[Record]) -> list[tuple[str, float, str, bytes]]:
    """(kind, virtual time, key without the run id, payload) of applied commands and replies;
    commands without their run id and nonce (:func:`unbound`).

    Refusals of commands that were never applied (sent by a robot already out of the run) are
    left out: when they come depends on that robot's process, not on the world.
    """
    out = []
    applied: set[tuple[int, int]] = set()
    for r in records:
        if r.kind not in ("rx", "tx"):
            continue
        if r.kind == "rx":
            with contextlib.suppress(DecodeError):
                cmd = codec.decode(r.payload, m.Command)
                applied.add((cmd.robot, cmd.seq))
            out.append((r.kind, r.vtime, keys.run_relative(r.key), unbound(r.payload)))
            continue
        with contextlib.suppress(DecodeError):
            reply = codec.decode(r.payload, m.Reply)
            if (reply.robot, reply.seq) not in applied:
                continue
        out.append((r.kind, r.vtime, keys.run_relative(r.key), r.payload))
    return out


@dataclass(frozen=True)
class VerifyResult:
    """The outcome of :func:`verify_run`."""

    messages: int
    rerun_messages: int
    first_difference: int | None
    recorded: tuple[str, float, str, bytes] | None
    rerun: tuple[str, float, str, bytes] | None
    rerun_dir: Path


def verify_run(run: RecordedRun, out_dir: Path, timeout: float | None = 600) -> VerifyResult:
    """Rerun the whole run (real processes, real Zenoh) from its recorded seed and configuration
    and compare the new recording with the old one, message for message."""
    import asyncio

    from circumnav.deploy.launch import free_port, launch_config

    if run.settings.clock != "virtual":
        raise UserError(
            f"{run.folder}: --verify reruns a run to compare it message for message, and a "
            f"{run.settings.clock}-clock run is not reproducible by design; replay its metrics"
        )
    spec_path = run.folder / RUN_FILE
    if not spec_path.exists():
        raise UserError(f"{run.folder}: no {RUN_FILE} to rerun")
    config = read_run_config(spec_path)
    port = free_port()
    config = dataclasses.replace(
        config,
        run_id=f"verify{port}",
        out=str(out_dir),
        map=str((run.folder / "map.json").resolve()),
        world=dataclasses.replace(config.world, run_id=f"verify{port}"),
        transport=dataclasses.replace(config.transport, endpoint=f"tcp/127.0.0.1:{port}"),
    )
    asyncio.run(launch_config(config, out_dir, timeout=timeout))
    old = wire_trace(run.records)
    new = wire_trace(read_recording(out_dir / "recording.mcap"))
    first = None
    for i, (a, b) in enumerate(zip(old, new, strict=False)):
        if a != b:
            first = i
            break
    if first is None and len(old) != len(new):
        first = min(len(old), len(new))
    return VerifyResult(
        len(old),
        len(new),
        first,
        old[first] if first is not None and first < len(old) else None,
        new[first] if first is not None and first < len(new) else None,
        out_dir,
    )
