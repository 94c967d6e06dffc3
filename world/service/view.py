"""The oracle's live-view plug-in (:mod:`.plugin`): world-state frames on the operator's view key.

At most ``rate`` times per wall second the publisher takes a :func:`~.view_state.snapshot` of
the world and publishes it, msgpack-encoded, on :func:`~circumnav.protocol.keys.operator_view`.
The run never waits for the view:

* a frame is built between two messages on the oracle's own loop (the state cannot change
  while it is taken) and costs a few milliseconds at 576 robots, at most ``rate`` times a
  second;
* it is published as *droppable* (Zenoh's DROP congestion control): a watcher that does not
  keep up loses frames, the oracle never blocks on it;
* frames carry only what changed in the paths since the previous frame; a watcher that missed
  one (it joined late, a frame was dropped) asks for a *keyframe* on
  :func:`~circumnav.protocol.keys.operator_view_sync`, which carries the scene and whole paths.

Nothing here is sent to robots: the view key is the operator's (issue 13 will restrict it to
the operator's subject).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable
from typing import Any

import msgpack

from circumnav.protocol import keys
from circumnav.world.service.plugin import RunContext
from circumnav.world.view_state import (
    PathCursor,
    install_message_log,
    robot_radius,
    scene,
    snapshot,
)

log = logging.getLogger(__name__)

#: Frames per wall second when the caller does not say.
DEFAULT_RATE = 10.0


class ViewPublisher:
    """Publishes ``session``'s frames through ``put(key, payload)`` (droppable puts).

    As a plug-in (:func:`view_plugin`) it publishes from its own task on the oracle's loop, so
    that frames come at their own rate whatever the runtime loop's period; :meth:`tick` only
    refreshes the coverage figure and :meth:`close` sends the last frame.
    """

    def __init__(
        self,
        session: Any,
        run_id: str,
        put: Callable[[str, bytes], None],
        *,
        rate: float = DEFAULT_RATE,
        title: str = "",
    ):
        if not rate > 0:
            raise ValueError(f"the view rate must be positive, got {rate}")
        self.session = session
        self.key = keys.operator_view(run_id)
        self._put = put
        self.period = 1.0 / rate
        self.messages = install_message_log(session.core)
        self._messages_seen = 0
        self._paths = PathCursor()
        self._scene = scene(
            session.env,
            len(session.core.robots),
            radius=robot_radius(session),
            title=title,
        )
        self._keyframe = True
        self.seq = 0
        #: Coverage to show (the oracle's latest progress figure: frames never compute it).
        self.coverage = 0.0
        self.published = 0
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        """Start publishing from a task on the running loop."""
        self._task = asyncio.get_running_loop().create_task(self.run())

    def tick(self, _now: float) -> None:
        """Take the latest coverage figure (without computing any: budget 0)."""
        self.coverage = min(1.0, max(0.0, self.session.coverage_now(budget=0.0)))

    def close(self) -> None:
        """Stop the task and publish the last frame, marked ``done``. Never raises."""
        if self._task is not None:
            self._task.cancel()
            self._task = None
        with contextlib.suppress(Exception):
            self.coverage = min(1.0, max(0.0, self.session.coverage_now(budget=0.0)))
            self.final()

    def request_keyframe(self, _key: str = "", _payload: bytes = b"") -> None:
        """A watcher missed a frame: the next one carries the scene and whole paths."""
        self._keyframe = True

    def frame(self, t: float) -> dict[str, Any]:
        """The next frame (a keyframe if one was asked for)."""
        key = self._keyframe
        if key:
            self._keyframe = False
            self._paths.reset()
        frame = snapshot(
            self.session,
            t,
            seq=self.seq,
            coverage=self.coverage,
            messages=self.messages,
            messages_seen=self._messages_seen,
            paths=self._paths,
        )
        self._messages_seen = self.messages.count
        self.seq += 1
        frame["key"] = key
        if key:
            frame["scene"] = self._scene
        return frame

    def publish(self) -> None:
        """Take a frame now and publish it."""
        frame = self.frame(self.session.clock.now())
        self._put(self.key, msgpack.packb(frame, use_bin_type=True))
        self.published += 1

    async def run(self) -> None:
        """Publish every :attr:`period` wall seconds until cancelled."""
        loop = asyncio.get_running_loop()
        while True:
            started = loop.time()
            try:
                self.publish()
            except Exception:  # the view must never take the run down
                log.exception("view: could not publish a frame")
            await asyncio.sleep(max(0.0, self.period - (loop.time() - started)))

    def final(self) -> None:
        """Publish the last frame, marked ``done``."""
        frame = self.frame(self.session.oracle.execution_time())
        frame["done"] = True
        with contextlib.suppress(Exception):
            self._put(self.key, msgpack.packb(frame, use_bin_type=True))


def view_plugin(ctx: RunContext) -> ViewPublisher:
    """The live-view plug-in of a run whose options ask for it (``options.view_rate``)."""
    rate = ctx.options.view_rate
    view = ViewPublisher(
        ctx.session, ctx.run_id, ctx.transport.put_droppable, rate=rate or DEFAULT_RATE
    )
    ctx.subscribe(keys.operator_view_sync(ctx.run_id), view.request_keyframe)
    view.start()
    return view
