"""Re-sending replies when the wire has gone silent.

Progress is any message in either direction. Only a wire that has been silent for a while
suggests a lost reply; re-sending then, with a back-off, unblocks the virtual clock's barrier,
while re-sending to robots that are merely busy would only add load.
"""

from __future__ import annotations

from circumnav.world.service.plugin import RunContext

#: The longest wait between two nudges, wall seconds.
MAX_NUDGE_AFTER = 5.0


class Nudger:
    """Re-sends the replies the clock waits on after ``options.nudge_after`` of silence."""

    def __init__(self, ctx: RunContext):
        self._ctx = ctx
        self._after = ctx.options.nudge_after
        self._mark = (-1, 0.0)

    def tick(self, now: float) -> None:
        """Nudge if nothing moved on the wire since the last look, for long enough."""
        oracle = self._ctx.session.oracle
        traffic = oracle.stats.received + oracle.stats.replies + oracle.stats.joins
        if traffic != self._mark[0]:
            self._mark = (traffic, now)
            self._after = self._ctx.options.nudge_after
        elif now - self._mark[1] > self._after:
            oracle.resend_overdue()
            self._mark = (traffic, now)
            self._after = min(self._after * 2, MAX_NUDGE_AFTER)

    def close(self) -> None:
        """Nothing to release."""
