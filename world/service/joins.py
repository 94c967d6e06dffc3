"""Robots joining and leaving: liveliness tokens, and robots that never showed up.

A robot whose process dies loses its liveliness token; the oracle then takes it out of the run,
so that a dead process never holds the virtual clock's barrier. A robot that has not sent its
first command within the join timeout is taken out too.
"""

from __future__ import annotations

import logging

from circumnav.protocol import keys
from circumnav.world.service.plugin import RunContext

log = logging.getLogger(__name__)


class Joins:
    """Watches the robots' liveliness tokens and the join deadline."""

    def __init__(self, ctx: RunContext):
        self._ctx = ctx
        self._watch = ctx.transport.watch_liveliness(
            keys.all_robots_alive(ctx.run_id), self.on_alive, history=True
        )
        self._checked = False

    def on_alive(self, key: str, alive: bool) -> None:
        """A robot's token appeared or went away."""
        session = self._ctx.session
        rid = keys.robot_of_key(key)
        if rid is None or rid not in session.core.robots or alive:
            return
        session.oracle.robot_lost(rid)
        self._ctx.wake.set()

    def tick(self, now: float) -> None:
        """After the join timeout, start without the robots that never sent a command."""
        ctx = self._ctx
        if now - ctx.started <= ctx.options.join_timeout:
            return
        oracle = ctx.session.oracle
        for rid, robot in ctx.session.core.robots.items():
            if not robot.joined and robot.live:
                log.warning("oracle: robot %d never joined; starting without it", rid)
                oracle.robot_lost(rid)

    def close(self) -> None:
        """Stop watching the tokens."""
        self._watch.undeclare()
