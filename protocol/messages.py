"""Wire message types: frozen dataclasses, one per concept of the paper's robot model (Sec 2).

Robots send a :class:`Command` wrapping one *action*; the oracle answers with a :class:`Reply`
wrapping one *result*. Nothing a robot receives carries world coordinates or global vertex
indices: an :class:`Observation` is local and abstract, as the paper's sensor is -- the bitangents
at the current vertex sorted by angle, the markers here, the robots here, and (for distinguishable
obstacles only) obstacle colours.

Field metadata ``{"min": x}`` / ``{"max": x}`` are range checks enforced by the codec on decode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal

#: 2: commands carry their run id and session nonce; robots join with Join / Welcome first.
SCHEMA_VERSION = 2

#: The largest ``Send.data`` the oracle accepts (bytes); a bigger one is refused (``too_large``).
#: A robot splits anything larger into fragments of this size (:mod:`circumnav.agents.robot`).
MAX_MESSAGE = 1024 * 1024
#: The most message data one :class:`Messages` reply carries (bytes; at least one message).
#: What does not fit stays in the robot's inbox and comes with its next wait, at the same
#: virtual time, so every reply stays far below the codec's payload limit however many robots
#: speak to one listener at once.
MAX_MESSAGES_DATA = 1024 * 1024

NONNEG = {"min": 0}

#: The most vertices one :class:`FollowBoundary` may pass (its reply carries each one's
#: bitangents, and must stay far below the codec's payload limit on any map).
MAX_CHAIN = 64

MarkerKind = Literal["start", "generic"]


# --------------------------------------------------------------------------------------------
# Actions: robot -> oracle
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Observe:
    """Sense the current vertex without moving. Takes no virtual time."""

    TAG: ClassVar[int] = 1


@dataclass(frozen=True, slots=True)
class FollowBoundary:
    """Follow the boundary counter-clockwise to the next vertex (Sec 3.2, 6.3 item 4).

    ``count`` > 1 follows it over that many vertices in one action, one boundary step after
    another exactly as that many single actions would (the same times, the same world), and
    stops early at the first vertex that holds a marker when ``until_marker`` is set, or where
    a target is in view. The reply is the observation where the robot stopped; its
    :attr:`Observation.passed` holds the bitangents of the vertices passed before it. A scout
    asks for nothing in between, so this saves a command and a reply per vertex
    (docs/runtime.md, "Boundary chains"). A refusal ends it there; a disc, whose moves are
    steered in between, is refused a chain (``unsupported``).
    """

    TAG: ClassVar[int] = 2
    count: int = field(default=1, metadata={"min": 1, "max": MAX_CHAIN})
    until_marker: bool = False


@dataclass(frozen=True, slots=True)
class TravelBitangent:
    """Travel the bitangent with this angular rank at the current vertex."""

    TAG: ClassVar[int] = 3
    rank: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class PlaceMarker:
    """Place a marker at the current vertex (Sec 4.1).

    ``"start"`` is the robot's unique starting marker (it has one); ``"generic"`` markers are
    unlimited and carry the placer's id.
    """

    TAG: ClassVar[int] = 4
    kind: MarkerKind


@dataclass(frozen=True, slots=True)
class PickMarker:
    """Pick up a marker at the current vertex: ``owner`` is whose marker it is."""

    TAG: ClassVar[int] = 5
    kind: MarkerKind
    owner: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Send:
    """Send ``data`` to the robots allowed to hear it now (point robots: those at this vertex).

    ``to`` restricts the addressees; ``None`` means everybody who can hear. ``data`` is opaque to
    the oracle: strategies define its content.
    """

    TAG: ClassVar[int] = 6
    data: bytes
    to: tuple[int, ...] | None = None


@dataclass(frozen=True, slots=True)
class Wait:
    """Wait until a message arrives or ``timeout`` virtual seconds pass (``None``: no timeout)."""

    TAG: ClassVar[int] = 7
    timeout: float | None = field(default=None, metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Finish:
    """The robot is done: it stays where it is and acts no more."""

    TAG: ClassVar[int] = 8


@dataclass(frozen=True, slots=True)
class Steering:
    """A disc robot's steering rule for its moves (Sec 6.3), declared once before it moves.

    While another robot is within ``attention`` of me on a free-space leg of a move, ask me for
    my velocity every control step (:class:`Steer`); otherwise my velocity is my preferred one
    -- along my path at my speed, back onto it by pure pursuit -- until that changes.
    """

    TAG: ClassVar[int] = 9
    attention: float = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Velocity:
    """A disc robot's velocity for the next control step, in its own axes (answers
    :class:`Steer`)."""

    TAG: ClassVar[int] = 10
    vx: float
    vy: float


@dataclass(frozen=True, slots=True)
class Declare:
    """Tell the oracle which targets this robot knows of (target search, docs/baselines.md).

    The oracle cannot read the robots' messages, so knowledge is declared: the ids are what the
    robot has sensed itself or heard from others. Only targets some robot has detected may be
    declared (anything else is refused as ``unknown_target``). Takes no virtual time.
    """

    TAG: ClassVar[int] = 12
    targets: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Drive:
    """A pose-aware robot (the frontier baseline) drives along waypoints, then senses.

    ``xs``/``ys`` are waypoints in the team's frame (origin at the start point, the world's
    axes: a team that started together and shares a compass), driven in straight segments at
    the robot's speed. A segment that is not clear of obstacles is not driven: the robot stops
    at the last waypoint it reached and says so (``Scan.blocked``). ``dwell`` virtual seconds
    are spent standing at the end before sensing.
    """

    TAG: ClassVar[int] = 13
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    dwell: float = field(default=0.0, metadata=NONNEG)


Action = (
    Observe
    | FollowBoundary
    | TravelBitangent
    | PlaceMarker
    | PickMarker
    | Send
    | Wait
    | Finish
    | Steering
    | Velocity
    | Declare
    | Drive
)


# --------------------------------------------------------------------------------------------
# Results: oracle -> robot
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class BitangentView:
    """One bitangent at the current vertex as the abstract sensor reports it.

    ``angle`` (radians, ``[0, 2*pi)``) is measured counter-clockwise from the outgoing boundary
    edge. ``colour`` is the far obstacle's identity, present only for distinguishable obstacles.
    """

    TAG: ClassVar[int] = 20
    rank: int = field(metadata=NONNEG)
    angle: float = field(metadata={"min": 0.0, "max": 6.3})
    colour: int | None = field(default=None, metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class MarkerView:
    """A marker lying at the current vertex."""

    TAG: ClassVar[int] = 21
    kind: MarkerKind
    owner: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class TargetView:
    """A target the robot senses where it stands, in the robot's own terms.

    ``id`` names the target (targets are recognisable); ``bearing`` (radians, ``[0, 2*pi)``) is
    measured as the bitangents' angles are, counter-clockwise from the outgoing boundary edge
    (for a pose-aware robot: from the team frame's x axis); ``distance`` is in map units.
    """

    TAG: ClassVar[int] = 30
    id: int = field(metadata=NONNEG)
    bearing: float = field(metadata={"min": 0.0, "max": 6.3})
    distance: float = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Observation:
    """What a robot senses at a vertex (Sec 2): local and abstract.

    ``arrival_rank`` is the rank of the bitangent leading back, when the robot just arrived over a
    bitangent. ``traveled`` is the odometry of the action that led here. ``convex`` tells whether
    the corner is convex as seen from the free space (Sec 5.1).
    """

    TAG: ClassVar[int] = 22
    bitangents: tuple[BitangentView, ...]
    markers: tuple[MarkerView, ...]
    robots: tuple[int, ...]
    colour: int | None = field(default=None, metadata=NONNEG)
    arrival_rank: int | None = field(default=None, metadata=NONNEG)
    traveled: float = field(default=0.0, metadata=NONNEG)
    convex: bool = True
    #: The targets in the sensor's view (line of sight, within range); see :class:`TargetView`.
    targets: tuple[TargetView, ...] = ()
    #: After a :class:`FollowBoundary` over several vertices: the bitangents seen at each
    #: vertex passed before this one, in order (none showed a target, and none held a marker
    #: if the action was to stop at one).
    passed: tuple[tuple[BitangentView, ...], ...] = ()


@dataclass(frozen=True, slots=True)
class Done:
    """An action without a sensing result (place, pick, send) was carried out."""

    TAG: ClassVar[int] = 23


@dataclass(frozen=True, slots=True)
class Delivered:
    """A robot-to-robot message as it reached its addressee."""

    TAG: ClassVar[int] = 24
    sender: int = field(metadata=NONNEG)
    data: bytes = b""


@dataclass(frozen=True, slots=True)
class Messages:
    """The answer to :class:`Wait`: what arrived (possibly nothing, if it timed out).

    At most :data:`MAX_MESSAGES_DATA` bytes of data (but always at least one message): the
    rest of what arrived comes with the next wait.
    """

    TAG: ClassVar[int] = 25
    messages: tuple[Delivered, ...]
    timed_out: bool = False


@dataclass(frozen=True, slots=True)
class Refused:
    """The action was illegal and changed nothing. ``code`` is machine-readable."""

    TAG: ClassVar[int] = 26
    code: str
    reason: str = ""


@dataclass(frozen=True, slots=True)
class Finished:
    """The robot's :class:`Finish` was accepted."""

    TAG: ClassVar[int] = 27


@dataclass(frozen=True, slots=True)
class Steer:
    """What a disc robot senses during one control step of a move, to choose its velocity.

    Every vector is relative to the robot's centre and in the robot's own axes (a rotation the
    oracle never reveals): no world coordinate. ``goal``: the point of its path it steers for;
    ``velocity``: its own velocity over the last step; ``destination``: the vertex its
    bitangent leads to (empty when there is none to keep in sight). Neighbours (robots within
    its attention and line of sight) come in columns: relative position, velocity over the
    ground, radius, whether it keeps its course (a boundary follower or a standing robot: it
    never gives way), id. Reflex vertices of the free space near it: relative position and an
    obstacle label equal for vertices of one obstacle within this message.
    """

    TAG: ClassVar[int] = 28
    goal: tuple[float, ...]
    velocity: tuple[float, ...]
    destination: tuple[float, ...]
    nx: tuple[float, ...]
    ny: tuple[float, ...]
    nvx: tuple[float, ...]
    nvy: tuple[float, ...]
    nradius: tuple[float, ...]
    nkeeps: tuple[bool, ...]
    nid: tuple[int, ...]
    rx: tuple[float, ...]
    ry: tuple[float, ...]
    rlabel: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Scan:
    """What a pose-aware robot senses after a :class:`Drive`: its pose and its view.

    ``x``/``y``: its position in the team frame. ``ring_x``/``ring_y``: the visibility region
    (the same omnidirectional sensor as the paper's robots, clipped to the sensor range) as a
    polygon relative to the robot, and ``solid[i]``: whether the edge from point ``i`` to point
    ``i + 1`` lies on an obstacle (or the area's edge) rather than opening onto unseen space.
    ``blocked``: the drive stopped short of its last waypoint. ``traveled``: odometry.
    """

    TAG: ClassVar[int] = 31
    x: float
    y: float
    ring_x: tuple[float, ...]
    ring_y: tuple[float, ...]
    solid: tuple[bool, ...]
    blocked: bool = False
    traveled: float = field(default=0.0, metadata=NONNEG)
    targets: tuple[TargetView, ...] = ()


Result = Observation | Done | Messages | Refused | Finished | Steer | Scan


# --------------------------------------------------------------------------------------------
# Top-level messages
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Command:
    """Robot -> oracle. ``(robot, seq)`` makes it idempotent: the oracle applies each seq once.

    ``run`` and ``nonce`` bind it to one run and to the robot's session in it (the nonce the
    oracle handed out in :class:`Welcome`): a command recorded in another run, or in an earlier
    session, is refused.
    """

    TAG: ClassVar[int] = 40
    robot: int = field(metadata=NONNEG)
    seq: int = field(metadata=NONNEG)
    action: Action
    run: str
    nonce: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Reply:
    """Oracle -> robot: the result of command ``seq``, at virtual ``time``."""

    TAG: ClassVar[int] = 41
    robot: int = field(metadata=NONNEG)
    seq: int = field(metadata=NONNEG)
    time: float = field(metadata=NONNEG)
    result: Result


@dataclass(frozen=True, slots=True)
class Status:
    """Oracle -> anyone watching: progress of the run, for progress bars and live views.

    This is *not* sent to robots as sensing; it is the operator's view.
    """

    TAG: ClassVar[int] = 42
    time: float = field(metadata=NONNEG)
    obstacles: int = field(metadata=NONNEG)
    obstacles_circumnavigated: int = field(metadata=NONNEG)
    coverage: float = field(metadata={"min": 0.0, "max": 1.0})
    robots: int = field(metadata=NONNEG)
    robots_finished: int = field(metadata=NONNEG)
    actions: int = field(metadata=NONNEG)
    done: bool = False


@dataclass(frozen=True, slots=True)
class Join:
    """Robot -> oracle, before its first command: let me into run ``run``.

    ``ticket`` is the joiner's own random number, echoed in the answer, so that two processes
    claiming one robot each know which answer is theirs.
    """

    TAG: ClassVar[int] = 43
    robot: int = field(metadata=NONNEG)
    run: str
    ticket: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class Welcome:
    """Oracle -> robot: joined; every command of this session carries ``nonce``."""

    TAG: ClassVar[int] = 44
    robot: int = field(metadata=NONNEG)
    ticket: int = field(metadata=NONNEG)
    nonce: int = field(metadata=NONNEG)


@dataclass(frozen=True, slots=True)
class JoinRefused:
    """Oracle -> would-be robot: not joined. ``code``: ``no_robot`` (not in this run),
    ``not_yours`` (another host owns it), ``in_session`` (it has joined already)."""

    TAG: ClassVar[int] = 45
    robot: int = field(metadata=NONNEG)
    ticket: int = field(metadata=NONNEG)
    code: str
    reason: str = ""


ACTIONS: tuple[type, ...] = (
    Observe,
    FollowBoundary,
    TravelBitangent,
    PlaceMarker,
    PickMarker,
    Send,
    Wait,
    Finish,
    Steering,
    Velocity,
    Declare,
    Drive,
)
RESULTS: tuple[type, ...] = (Observation, Done, Messages, Refused, Finished, Steer, Scan)
