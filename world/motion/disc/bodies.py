"""The oracle's truth about one disc body: where it is, how it moves, what it is doing."""

from __future__ import annotations

from dataclasses import dataclass, field

from circumnav.world.motion.disc.legs import Leg

Point = tuple[float, float]


@dataclass
class Body:
    """A disc robot's body. Positions and velocities are world coordinates (never sent)."""

    rid: int
    x: float
    y: float
    #: Velocity over the last control step.
    vx: float = 0.0
    vy: float = 0.0
    #: The legs of what the body is doing now: its robot's move, or its walk to a slot.
    legs: list[Leg] = field(default_factory=list)
    leg: int = 0
    #: Arc length along ``legs[leg]`` (meaningful while ``on_path``).
    s: float = 0.0
    on_path: bool = True
    #: Executing its robot's move action.
    moving: bool = False
    #: Walking to its slot while its robot waits (not steered: declared motion).
    aside: bool = False
    #: First control step at which the current motion may start.
    start_k: int = 0
    #: The velocity its robot commanded for the current step (world axes), if steered.
    steer: Point | None = None
    #: Its robot was sent a :class:`~circumnav.protocol.messages.Steer` and owes a velocity.
    owes: bool = False
    #: The robot's declared attention (``Steering``); 0 until declared.
    attention: float = 0.0
    #: The slot it stands at (or walks to) and the walk there from the station.
    slot: Point | None = None
    walk: list[Point] = field(default_factory=list)
    #: Walk points reached so far (for the way back).
    reached: int = 0
    #: The current move's first legs that walk back to the station (from a slot or from
    #: where a given-up move left the body): while on them the body queues for the station.
    returning: int = 0
    #: Waiting its turn for the station this step (it is not steered meanwhile).
    held: bool = False
    #: The current move: where from, where to, its kind, when it began, how far it went.
    origin: int = -1
    target: int = -1
    bitangent: bool = False
    depart_time: float = 0.0
    travelled: float = 0.0
    nominal: float = 0.0
    #: Virtual time of the last step with progress along the legs, and the best progress
    #: (for the jam rule).
    progress_time: float = 0.0
    best: float = -1.0
    #: It should walk to a slot but none was free yet.
    wants_rest: bool = False
    #: Since when (virtual s) it has looked for a slot.
    rest_since: float = 0.0
    #: Times the current walk to a slot was planned again.
    replans: int = 0
    #: The direction of its last sidestep for a mover (kept while it gives way: give_way.py).
    give_dir: Point | None = None
    #: (time, x, y) where it started and at every step it moved, for pictures and replays.
    trace: list[tuple[float, float, float]] = field(default_factory=list)

    @property
    def pos(self) -> Point:
        return (self.x, self.y)

    def current_free(self) -> bool:
        """On a free-space leg of its robot's move (where it is steered)."""
        return self.moving and bool(self.legs) and self.legs[self.leg].free
