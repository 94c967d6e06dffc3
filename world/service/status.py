"""Progress for operators: the status key, the recording's status records, a callback."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.world.service.plugin import RunContext
from circumnav.world.session import WorldSession

#: Wall seconds of coverage computation a progress report may take (it may lag behind).
PROGRESS_COVERAGE_BUDGET = 0.01


def run_status(session: WorldSession, exact: bool = False) -> m.Status:
    """The run's status now; coverage exact only if ``exact`` (it may otherwise lag a little)."""
    status = session.oracle.status()
    budget = None if exact else PROGRESS_COVERAGE_BUDGET
    coverage = min(1.0, max(0.0, session.coverage_now(budget=budget)))
    return dataclasses.replace(status, coverage=coverage)


class StatusPublisher:
    """Publishes the status every ``options.status_period`` wall seconds, and once at the end."""

    def __init__(
        self,
        ctx: RunContext,
        recorder: object,
        on_status: Callable[[m.Status], None] | None = None,
    ):
        self._ctx = ctx
        self._recorder = recorder
        self._on_status = on_status
        self._key = keys.operator_status(ctx.run_id)
        self._last = 0.0

    def _publish(self, status: m.Status) -> None:
        payload = codec.encode(status)
        self._ctx.transport.put(self._key, payload)
        self._recorder.record("status", self._key, payload, status.time)  # type: ignore[attr-defined]
        if self._on_status is not None:
            self._on_status(status)

    def tick(self, now: float) -> None:
        """Publish if a period has passed since the last publication."""
        if now - self._last < self._ctx.options.status_period:
            return
        self._last = now
        self._publish(run_status(self._ctx.session))
        self._recorder.flush()  # type: ignore[attr-defined]

    def final(self) -> None:
        """The last status: exact coverage, marked done."""
        self._publish(dataclasses.replace(run_status(self._ctx.session, exact=True), done=True))

    def close(self) -> None:
        """Nothing to release."""
