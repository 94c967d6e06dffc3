"""The oracle's watchdog: end a run that makes no progress, within a bounded wall time.

A run that is *stalled* in the clock's sense (every live robot waits for a message that nobody
can send) is seen at once by :meth:`~circumnav.world.clock.base.Clock.stalled`. The watchdog
catches the rest: a run in which nothing happens although robots are live -- no command applied,
no reply released, virtual time standing still -- because a robot's process hangs, or a reply
never gets through and is re-sent without effect (an agent that cannot decode it retransmits its
command, the oracle answers with the same reply, for ever). After ``options.watchdog`` wall
seconds of that it records why in ``oracle.ended`` (``metrics.ended``), which ends the run with
what was measured, so ``circumnav run`` exits with status 3 instead of hanging.

It never fires while robots are still joining (the join timeout covers that), nor while the
clock has an event due at a later wall time (waiting for the wall clock is progress).
"""

from __future__ import annotations

from typing import Any

from circumnav.world.service.plugin import RunContext


class Watchdog:
    """A plug-in that ends the run after ``options.watchdog`` wall seconds without progress."""

    def __init__(self, ctx: RunContext):
        self._ctx = ctx
        self.limit = ctx.options.watchdog
        self._mark: tuple[Any, ...] | None = None
        self._since = 0.0

    def tick(self, now: float) -> None:
        """Look at the run's progress; end the run if there has been none for too long."""
        verdict = self.check(now)
        if verdict is not None:
            oracle = self._ctx.session.oracle
            oracle.ended = verdict
            self._ctx.wake.set()

    def check(self, now: float) -> dict[str, Any] | None:
        """Why the run must end now (``{"how": "no_progress", "why": ...}``), or ``None``."""
        if self.limit is None:
            return None
        session = self._ctx.session
        oracle, core, clock = session.oracle, session.core, session.clock
        mark = (core.counters.actions, oracle.stats.replies, clock.now())
        joining = any(r.live and not r.joined for r in core.robots.values())
        if mark != self._mark or clock.wall_delay() is not None or joining:
            self._mark = mark
            self._since = now
            return None
        if now - self._since < self.limit:
            return None
        return {"how": "no_progress", "why": self._why(now - self._since)}

    def _why(self, idle: float) -> str:
        oracle = self._ctx.session.oracle
        waiting = self._ctx.session.clock.awaited()
        text = f"no progress for {idle:.0f} wall s"
        if not waiting:
            return text
        text += f": no command from robot(s) {_ids(waiting)}"
        resent = [oracle.resends.get(r, 0) for r in waiting]
        if any(resent):
            text += f", whose latest reply was re-sent up to {max(resent)} times without effect"
        return text

    def close(self) -> None:
        """Nothing to release."""


def _ids(ids: list[int], most: int = 8) -> str:
    shown = ", ".join(str(i) for i in ids[:most])
    return shown + (f" and {len(ids) - most} more" if len(ids) > most else "")
