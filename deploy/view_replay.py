"""``circumnav view RUN_DIR``: a finished run, replayed from its recording, in the live view.

Positions are not in the recording; they are the oracle's to compute. The recording is fed to a
fresh oracle (:func:`circumnav.deploy.replay.replay_world`) and, on a grid of virtual times, the
replayed world is photographed with the very function the live oracle uses
(:func:`circumnav.world.view_state.snapshot`), so a replay shows what the live view showed.
The frames are computed once, up front; each page then gets its own player (play, pause, speed,
seek by virtual time) that sends the frame of the moment.
"""

from __future__ import annotations

import asyncio
import bisect
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from circumnav.deploy.replay import RecordedRun, replay_world
from circumnav.deploy.view_server import Page
from circumnav.protocol.errors import UserError
from circumnav.protocol.recording import Record
from circumnav.world.view_state import (
    MessageLog,
    install_message_log,
    robot_radius,
    scene,
    snapshot,
)

#: Frames computed over the run unless the caller says.
DEFAULT_FRAMES = 600
#: Wall seconds the whole run takes to play at speed 1.
PLAY_SECONDS = 30.0
#: Player ticks per wall second.
TICKS = 30.0


def _dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"))


@dataclass
class ReplayView:
    """The frames of a recorded run, ready to play."""

    scene: dict[str, Any]
    #: ``[robot, 0, [t0, v0, t1, v1, ...]]``: each robot's whole path (the page draws the part
    #: before the frame's time).
    paths: list[list[Any]]
    times: list[float]
    #: Each frame as JSON text (encoded once: every page and every seek reuses it).
    frames: list[str]
    coverage: list[list[float]]
    title: str = ""
    _hello: str | None = field(default=None, repr=False)

    @property
    def t_end(self) -> float:
        return self.times[-1] if self.times else 0.0

    def frame_at(self, t: float) -> int:
        """Index of the frame shown at virtual time ``t`` (the latest at or before it)."""
        return max(0, bisect.bisect_right(self.times, t) - 1)

    def hello(self) -> str:
        """The first message to a page: the scene, the paths, the coverage curve, the times."""
        if self._hello is None:
            self._hello = _dumps(
                {
                    "type": "hello",
                    "mode": "replay",
                    "title": self.title,
                    "scene": self.scene,
                    "paths": self.paths,
                    "coverage_curve": self.coverage,
                    "t_end": self.t_end,
                    "frames": len(self.frames),
                    "play_seconds": PLAY_SECONDS,
                }
            )
        return self._hello

    async def serve(self, page: Page) -> None:
        """One page's player: runs until the page goes."""
        await page.send(self.hello())
        player = Player(self)
        await page.send(player.state())
        shown = -1
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            changed = False
            while not page.commands.empty():
                changed |= player.command(page.commands.get_nowait())
            now = loop.time()
            player.advance(now - last)
            last = now
            if changed:
                await page.send(player.state())
            i = self.frame_at(player.t)
            if i != shown:
                shown = i
                await page.send(self.frames[i])  # waits while the page is slow
            await asyncio.sleep(1.0 / TICKS)


class Player:
    """Play/pause, speed and seek over a :class:`ReplayView` (one per page)."""

    SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)

    def __init__(self, view: ReplayView):
        self.view = view
        self.t = 0.0
        self.playing = True
        self.speed = 1.0
        #: Virtual seconds per wall second at speed 1: the whole run in PLAY_SECONDS.
        self.base = max(view.t_end, 1e-9) / PLAY_SECONDS

    def command(self, cmd: dict[str, Any]) -> bool:
        """Apply a page's command; True if the player's state changed. Bad ones are ignored."""
        what = cmd.get("cmd")
        try:
            if what == "play":
                if self.t >= self.view.t_end:
                    self.t = 0.0
                self.playing = True
            elif what == "pause":
                self.playing = False
            elif what == "speed":
                speed = float(cmd["value"])
                if not 0 < speed <= 1000:
                    return False
                self.speed = speed
            elif what == "seek":
                t = float(cmd["t"])
                if t != t:  # NaN
                    return False
                self.t = min(max(t, 0.0), self.view.t_end)
            else:
                return False
        except (KeyError, TypeError, ValueError):
            return False
        return True

    def advance(self, wall: float) -> None:
        """Move on by ``wall`` seconds of wall time (if playing)."""
        if not self.playing:
            return
        self.t += wall * self.speed * self.base
        if self.t >= self.view.t_end:
            self.t = self.view.t_end
            self.playing = False

    def state(self) -> dict[str, Any]:
        """The player's state, for the page's controls."""
        return {"type": "player", "t": self.t, "playing": self.playing, "speed": self.speed}


class _FrameTaker:
    """A :class:`~circumnav.deploy.replay.ReplayWatcher` that takes a frame whenever the replay
    passes the next time of the grid."""

    def __init__(self, times: list[float], on_frame: Callable[[], None] | None):
        self.times = times
        self.frames: list[str] = []
        self.coverage: list[list[float]] = []
        self._latest = 0.0
        self._on_frame = on_frame
        self.session: Any = None
        self.log: MessageLog | None = None
        self._seen = 0

    def start(self, session: Any) -> None:
        self.session = session
        self.log = install_message_log(session.core)

    def before(self, record: Record) -> None:
        if record.vtime > self._latest:
            self._latest = record.vtime
            times = self.times
            while len(self.frames) < len(times) and times[len(self.frames)] < self._latest:
                self.take(times[len(self.frames)])

    def take(self, t: float, done: bool = False) -> None:
        session = self.session
        coverage = session.coverage_now()
        frame = snapshot(
            session,
            t,
            seq=len(self.frames),
            coverage=coverage,
            messages=self.log,
            messages_seen=self._seen,
        )
        if self.log is not None:
            self._seen = self.log.count
        frame["done"] = done
        self.frames.append(_dumps(frame))
        self.coverage.append([t, round(coverage, 6)])
        if self._on_frame is not None:
            self._on_frame()


def build_replay(
    run: RecordedRun,
    *,
    frames: int = DEFAULT_FRAMES,
    on_frame: Callable[[], None] | None = None,
) -> ReplayView:
    """Replay ``run`` and take ``frames`` frames evenly over its virtual time."""
    if run.damage is not None:
        raise UserError(f"{run.damage}; it cannot be viewed (`circumnav replay` reads up to there)")
    if frames < 2:
        raise UserError(f"--frames must be at least 2, got {frames}")
    t_end = max((r.vtime for r in run.records), default=0.0)
    times = [t_end * i / (frames - 1) for i in range(frames)]
    taker = _FrameTaker(times, on_frame)
    session = replay_world(run, watcher=taker)
    while len(taker.frames) < len(times):
        t = times[len(taker.frames)]
        taker.take(t, done=len(taker.frames) == len(times) - 1)
    paths = []
    for rid, robot in session.core.robots.items():
        flat: list[Any] = []
        for when, v in robot.path:
            flat += [when, v]
        paths.append([rid, 0, flat])
    m = run.metrics or {}
    title = (
        f"{run.folder.name}: {run.settings.strategy}, {run.settings.robots} robots"
        + (f", h={run.settings.backtrack}" if run.settings.backtrack else "")
        + (f", {m['obstacles']} obstacles" if "obstacles" in m else "")
    )
    sc = scene(
        session.env,
        len(session.core.robots),
        radius=robot_radius(session),
        title=title,
    )
    session.close()
    return ReplayView(sc, paths, times, taker.frames, taker.coverage, title=title)
