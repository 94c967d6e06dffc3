"""What the live view shows, taken from the oracle's state: the scene and one frame at time *t*.

The oracle holds the truth (robots' real vertices, their moves, the markers), so the picture of a
run is the oracle's to give. This module turns that state into plain data (lists, numbers,
strings: msgpack on Zenoh, JSON in the browser), and it is the one place that does it: the live
publisher (:mod:`circumnav.world.service.view`) and the replay of a recording
(:mod:`circumnav.deploy.view_replay`) both call :func:`snapshot`, so a replayed run looks
exactly as it looked live.

* :func:`scene` is what never changes: vertex positions, polygons, the start, the robot radius.
* :func:`snapshot` is one frame at virtual time ``t``: each robot's position (at a vertex, or
  interpolated along its current move), state and team, the markers lying, the obstacles
  circumnavigated, the messages sent since the previous frame and the path entries new since
  the previous frame (:class:`PathCursor`).
* :class:`MessageLog` is a :class:`~circumnav.world.radio.base.Radio` decorator that notes who spoke
  to whom. The oracle does not read the strategies' messages (they are opaque bytes), so a
  robot's *team* here is what an onlooker sees: the group it last stood with at a rendezvous
  (sender and audience of the last message it took part in), labelled by that group's lowest
  id. Under both of the paper's strategies the scout is its team's lowest id and tells its
  team mates, so the label is the current team's scout.

The frame layout is documented in ``docs/view.md``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable, Mapping
from typing import Any

from circumnav.protocol import messages as m
from circumnav.world.environment import BOUNDARY
from circumnav.world.robots import Phase, RobotState

FORMAT = 1

#: Robot states as the page shows them; a frame carries the index.
STATES = (
    "joining",  # has not sent its first command yet
    "computing",  # has its reply and is computing the next command
    "acting",  # an instantaneous action is being answered (observe, marker, send)
    "waiting",  # waiting for a message (Wait)
    "boundary",  # following the boundary to the next vertex
    "bitangent",  # travelling a bitangent
    "finished",
    "crashed",
)
_S = {name: i for i, name in enumerate(STATES)}
MARKER_KINDS = ("start", "generic")
#: Messages kept between two frames (older ones of a burst are dropped: the view is a sketch).
MESSAGES_PER_FRAME = 256


class MessageLog:
    """A :class:`~circumnav.world.radio.base.Radio` decorator: ``inner`` decides and carries
    every message, and this notes who spoke to whom.

    It changes nothing: the audience, the delivery, the order and the lookahead bound are
    ``inner``'s. ``team`` maps each robot to the lowest id of the group it last spoke with;
    ``entries`` holds the latest messages as ``[time, sender, vertex, [audience]]`` and
    ``count`` how many were ever noted.
    """

    def __init__(self, inner: Any, keep: int = 4 * MESSAGES_PER_FRAME):
        self.inner = inner
        self.team: dict[int, int] = {}
        self.entries: deque[list[Any]] = deque(maxlen=keep)
        self.count = 0

    def audience(
        self, sender: RobotState, world: Any, among: Collection[int] | None = None
    ) -> Iterable[int]:
        """``inner``'s audience, noted."""
        heard = list(self.inner.audience(sender, world, among))
        label = min(heard, default=sender.id)
        label = min(label, sender.id)
        team = self.team
        team[sender.id] = label
        for rid in heard:
            team[rid] = label
        self.entries.append([sender.local_time, sender.id, sender.vertex, heard])
        self.count += 1
        return heard

    def place(self, sender: RobotState) -> Any:
        return self.inner.place(sender)

    def hears(self, world: Any, place: Any, rid: int, t: float) -> bool:
        return bool(self.inner.hears(world, place, rid, t))

    def transmit(
        self, world: Any, sender: RobotState, rid: int, message: m.Delivered, t: float
    ) -> None:
        self.inner.transmit(world, sender, rid, message, t)

    def arrange(self, world: Any, rid: int, inbox: list[m.Delivered], t: float) -> Any:
        return self.inner.arrange(world, rid, inbox, t)

    def influence_bound(self, motion: Any) -> Any:
        return self.inner.influence_bound(motion)

    def since(self, count: int) -> list[list[Any]]:
        """The entries noted after the first ``count`` (at most :data:`MESSAGES_PER_FRAME`)."""
        new = min(self.count - count, len(self.entries), MESSAGES_PER_FRAME)
        if new <= 0:
            return []
        return list(self.entries)[-new:]


def install_message_log(core: Any) -> MessageLog:
    """Put a :class:`MessageLog` in front of ``core``'s radio (once) and return it."""
    radio = core.radio
    if isinstance(radio, MessageLog):
        return radio
    log = MessageLog(radio)
    core.radio = log
    return log


def scene(env: Any, robots: int, *, radius: float | None = None, title: str = "") -> dict[str, Any]:
    """The static part of the picture: vertex positions (flat ``[x0, y0, x1, y1, ...]``), the
    polygons as ``[obstacle, [vertex ids in walking order]]`` (obstacle ``-1``: the outer
    boundary), the start vertex, the bounding box and the robots' radius (``None``: points)."""
    xy: list[float] = []
    for v in range(env.n_vertices):
        x, y = env.position(v)
        xy += [round(float(x), 6), round(float(y), 6)]
    polygons = [[o, [int(v) for v in env.obstacle_vertices(o)]] for o in range(env.n_obstacles)]
    boundary = list(env.obstacle_vertices(BOUNDARY)) if _has_boundary(env) else []
    if boundary:
        polygons.append([BOUNDARY, [int(v) for v in boundary]])
    xs, ys = xy[0::2], xy[1::2]
    return {
        "type": "scene",
        "format": FORMAT,
        "title": title,
        "vertices": xy,
        "polygons": polygons,
        "start": int(env.start_vertex),
        "obstacles": int(env.n_obstacles),
        "robots": int(robots),
        "radius": radius,
        "bounds": [
            min(xs, default=0.0),
            min(ys, default=0.0),
            max(xs, default=1.0),
            max(ys, default=1.0),
        ],
        "states": list(STATES),
        "marker_kinds": list(MARKER_KINDS),
    }


def robot_radius(session: Any) -> float | None:
    """The robots' radius if they are discs (the motion model's or the environment's
    ``radius``), else ``None``: point robots."""
    for owner in (getattr(session.core, "motion", None), session.env, session.settings):
        r = getattr(owner, "radius", None) or getattr(owner, "robot_radius", None)
        if isinstance(r, (int, float)) and r > 0:
            return float(r)
    return None


def _has_boundary(env: Any) -> bool:
    try:
        return len(env.obstacle_vertices(BOUNDARY)) > 0
    except (KeyError, IndexError, ValueError):
        return False


def _state(robot: RobotState) -> int:
    phase = robot.phase
    if phase is Phase.FINISHED:
        return _S["finished"]
    if phase is Phase.CRASHED:
        return _S["crashed"]
    if not robot.joined:
        return _S["joining"]
    p = robot.pending
    if robot.moving and p is not None:
        return _S["bitangent"] if p.bitangent_target else _S["boundary"]
    if p is None:
        return _S["computing"]
    return _S["waiting"] if isinstance(p.action, m.Wait) else _S["acting"]


def robot_position(core: Any, robot: RobotState, t: float) -> tuple[float, float, bool]:
    """Where ``robot`` is at virtual time ``t``: ``(x, y, moving)``.

    On its current move the motion model says (``core.motion.position``: point robots are
    interpolated along their edge or bitangent; disc robots will answer from their own model).
    A robot whose latest arrival is later than ``t`` (released early by the virtual clock's
    lookahead) is put back along that last move.
    """
    if robot.moving and robot.pending is not None:
        x, y = core.motion.position(robot, t)
        return float(x), float(y), True
    path = robot.path
    env = core.env
    if len(path) >= 2 and path[-1][0] > t and robot.moves:
        dep, arr, _length = robot.moves[-1]
        return (*_along(env, path[-2][1], path[-1][1], dep, arr, t), True)
    x, y = env.position(robot.vertex)
    return float(x), float(y), False


def _along(env: Any, a: int, b: int, dep: float, arr: float, t: float) -> tuple[float, float]:
    ax, ay = env.position(a)
    bx, by = env.position(b)
    f = (t - dep) / (arr - dep) if arr > dep else 1.0
    f = 0.0 if f < 0.0 else 1.0 if f > 1.0 else f
    return float(ax + (bx - ax) * f), float(ay + (by - ay) * f)


class PathCursor:
    """How much of each robot's path (``RobotState.path``) was already put in a frame."""

    def __init__(self) -> None:
        self.sent: dict[int, int] = {}

    def reset(self) -> None:
        """Start again from the beginning (the next frame carries whole paths)."""
        self.sent.clear()

    def take(self, robots: Mapping[int, RobotState], t: float) -> list[list[Any]]:
        """``[robot, first index, [t0, v0, t1, v1, ...]]`` of the arrivals at or before ``t``
        not yet taken."""
        out: list[list[Any]] = []
        sent = self.sent
        for rid, robot in robots.items():
            path = robot.path
            k = sent.get(rid, 0)
            n = len(path)
            while n > k and path[n - 1][0] > t:
                n -= 1
            if n > k:
                flat: list[Any] = []
                for when, v in path[k:n]:
                    flat += [when, v]
                out.append([rid, k, flat])
                sent[rid] = n
        return out


def snapshot(
    session: Any,
    t: float,
    *,
    seq: int = 0,
    coverage: float = 0.0,
    messages: MessageLog | None = None,
    messages_seen: int = 0,
    paths: PathCursor | None = None,
) -> dict[str, Any]:
    """One frame of ``session`` (a :class:`~circumnav.world.session.WorldSession`) at ``t``.

    ``robots`` is ``[x, y, state, team, vertex, distance]`` per robot id (``state`` indexes
    :data:`STATES`; ``vertex`` is where it stands, or the one it left). ``messages`` (if given) adds
    the messages noted after the first ``messages_seen``; ``paths`` (if given) adds the path
    entries it has not handed out yet.
    """
    core = session.core
    team = messages.team if messages is not None else {}
    robots: list[list[Any]] = []
    moving = finished = 0
    for rid, robot in core.robots.items():
        x, y, is_moving = robot_position(core, robot, t)
        state = _state(robot)
        if is_moving and state < _S["boundary"]:
            state = _S["bitangent"] if robot.arrival_rank is not None else _S["boundary"]
        moving += is_moving
        finished += state == _S["finished"]
        robots.append(
            [
                round(x, 4),
                round(y, 4),
                state,
                team.get(rid, rid),
                robot.vertex,
                round(robot.distance, 3),
            ]
        )
    markers = [
        [v, 0 if mk.kind == "start" else 1, mk.owner]
        for v, lying in core.markers.items()
        for mk in lying
    ]
    circumnavigated = sorted(o for o, when in core.circumnavigated_at.items() if when <= t)
    frame: dict[str, Any] = {
        "type": "frame",
        "seq": seq,
        "t": t,
        "robots": robots,
        "moving": moving,
        "finished": finished,
        "markers": markers,
        "circumnavigated": circumnavigated,
        "coverage": coverage,
        "actions": core.counters.actions,
        "messages": messages.since(messages_seen) if messages is not None else [],
        "paths": paths.take(core.robots, t) if paths is not None else [],
    }
    return frame
