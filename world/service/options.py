"""How the oracle process behaves, apart from the run's settings."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ServiceOptions:
    """How the oracle process behaves, apart from the run's settings."""

    #: Wall seconds to wait for every robot to send its first command before starting without it.
    join_timeout: float = 60.0
    #: Wall seconds between progress publications.
    status_period: float = 0.25
    #: Draw final.png at the end.
    picture: bool = True
    #: Give up (and write what we have) after this many wall seconds; ``None``: never.
    wall_limit: float | None = None
    #: Wall seconds without progress after which the replies the barrier waits on are re-sent.
    nudge_after: float = 0.3
    #: Compute coverage in a worker process, off the oracle's critical path
    #: (:mod:`circumnav.world.coverage_worker`); ``None``: on maps of at least
    #: :data:`~circumnav.world.session.COVERAGE_WORKER_VERTICES` vertices.
    coverage_worker: bool | None = None
    #: Draw final.png in a worker process that imports matplotlib while the run goes
    #: (:mod:`circumnav.world.picture_worker`); ``None``: on machines with at least
    #: :data:`PICTURE_WORKER_CORES` cores.
    picture_worker: bool | None = None
    #: Write the recording in a child process (:mod:`circumnav.protocol.recorder_process`);
    #: ``None``: for teams of at least :data:`RECORDER_PROCESS_ROBOTS` robots on machines with
    #: at least :data:`RECORDER_PROCESS_CORES` cores.
    recorder_process: bool | None = None
    #: Publish live-view frames at most this many times per wall second (``None``: no view;
    #: :mod:`circumnav.world.service.view`).
    view_rate: float | None = None
    #: Wall seconds without any progress after which the run is ended (``None``: never);
    #: see :mod:`circumnav.world.service.watchdog`.
    watchdog: float | None = 30.0


#: Teams at least this big get a recorder process when the caller leaves it open: below it the
#: writer costs the oracle little and a process start (about half a second) would cost more.
RECORDER_PROCESS_ROBOTS = 100
#: ... and machines with at least this many cores.
RECORDER_PROCESS_CORES = 4
#: Machines with at least this many cores draw final.png in a worker process when the caller
#: leaves it open: on one core its import would compete with the run itself.
PICTURE_WORKER_CORES = 2
