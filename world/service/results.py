"""What a run leaves in its folder at the end: ``metrics.json`` and ``final.png``."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from circumnav.world.metrics import write_metrics
from circumnav.world.picture_data import picture_data
from circumnav.world.picture_worker import PictureWorker
from circumnav.world.session import WorldSession

log = logging.getLogger(__name__)


def write_results(
    session: WorldSession,
    out_dir: Path,
    *,
    wall_seconds: float,
    interrupted: bool,
    picture: bool,
    picture_worker: PictureWorker | None = None,
) -> dict[str, Any]:
    """Compute the metrics, write them (and the picture, if asked); return the metrics.

    An interrupted run's metrics say so and are never ``complete``. A picture that cannot be
    drawn is logged and skipped: it must never cost the run its metrics. With a
    ``picture_worker`` the picture is only handed over here; ``picture_worker.finish()`` waits
    for it (the caller does, after closing what it can close meanwhile).
    """
    metrics = session.metrics(wall_seconds=wall_seconds)
    metrics["run_id"] = session.oracle.run_id
    if interrupted:
        metrics["interrupted"] = True
        metrics["complete"] = False
    # The metrics first: an interrupted run's launcher gives the oracle only so long.
    write_metrics(metrics, out_dir / "metrics.json")
    if picture and picture_worker is not None:
        try:
            picture_worker.draw(picture_data(session, metrics=metrics), out_dir / "final.png")
        except Exception:
            log.exception("oracle: could not gather final.png")
    if picture and picture_worker is None:
        try:
            from circumnav.world.picture import draw_run

            draw_run(session, out_dir / "final.png", metrics=metrics)
        except Exception:
            log.exception("oracle: could not draw final.png")
    return metrics
