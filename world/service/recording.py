"""The oracle process's recording: which writer, and the metadata a replay needs."""

from __future__ import annotations

import asyncio
import json
import os
from pathlib import Path
from typing import Any

from circumnav.protocol import messages as m
from circumnav.protocol.recorder_process import RecorderProcess
from circumnav.protocol.recording import DeferredRecorder
from circumnav.world.faults import FaultPlan
from circumnav.world.service.options import (
    RECORDER_PROCESS_CORES,
    RECORDER_PROCESS_ROBOTS,
    ServiceOptions,
)
from circumnav.world.session import RunSettings


def open_recorder(
    out_dir: Path,
    map_: Any,
    settings: RunSettings,
    faults: FaultPlan | None,
    options: ServiceOptions,
    loop: asyncio.AbstractEventLoop,
) -> DeferredRecorder | RecorderProcess:
    """``out_dir/recording.mcap``, written after the replies go out (or by a child process)."""
    use_process = options.recorder_process
    if use_process is None:
        # A child only helps when it has a core of its own: on 2 cores it was measured to cost
        # the agents as much as it saved the oracle (docs/runtime.md).
        use_process = (
            settings.robots >= RECORDER_PROCESS_ROBOTS
            and (os.cpu_count() or 1) >= RECORDER_PROCESS_CORES
        )
    writer = RecorderProcess if use_process else DeferredRecorder
    return writer(
        out_dir / "recording.mcap",
        metadata={
            "settings": json.dumps(settings.as_dict(), sort_keys=True),
            "map": getattr(map_, "name", "") or "",
            "schema_version": str(m.SCHEMA_VERSION),
            "faults": json.dumps(faults.as_dict() if faults is not None else None),
        },
        loop=loop,
    )
