"""``final.png`` drawn by a process that imported matplotlib while the run went.

Importing matplotlib costs a third of a CPU second, and drawing a 576-robot picture a quarter
more: at the end of a run, when the oracle has nothing else to do but wait for them. So the
oracle starts this worker with the run, at idle priority (it imports matplotlib only on CPU time
nobody else wants), and at the end hands it the picture as plain data
(:class:`~circumnav.world.picture_data.PictureData`). The worker draws while the oracle closes
its recording and its sessions; the oracle then waits for it to finish (:meth:`wait`).

A worker that did not start, died, or failed to draw costs nothing but the time: the oracle
draws the picture itself, as before (:meth:`PictureWorker.finish`). Like the coverage worker it
is started with ``spawn``: the oracle process runs Zenoh's threads.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from circumnav.protocol.proc_name import set_process_name
from circumnav.world.coverage_worker import _background, _cpu_seconds
from circumnav.world.picture_data import PictureData

log = logging.getLogger(__name__)

#: The worker's process name, as ``top`` and ``ps -o comm`` show it.
PROCESS_NAME = "cn-picture"
#: Wall seconds the oracle waits for the worker's picture before drawing it itself.
PATIENCE = 30.0
#: A worker that got less than this much CPU time in its last STARVED_AFTER seconds of the
#: wait is given up (an idle-priority process on a busy machine may never be served).
STARVED_CPU = 0.05
STARVED_AFTER = 2.0


def _serve(conn: Connection) -> None:
    """The worker: import the drawing code, then draw what arrives, once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the oracle decides when the worker stops
    set_process_name(PROCESS_NAME)
    _background()
    from circumnav.world.picture import draw_layer, draw_picture

    try:
        msg = conn.recv()
    except (EOFError, OSError):
        return  # the oracle is gone, or needs no picture
    if msg[0] not in ("draw", "layer"):
        return
    _foreground()  # the run is over: the picture is what the person waits for now
    try:
        if msg[0] == "draw":
            draw_picture(msg[1], Path(msg[2]))
            reply: tuple[Any, ...] = ("done", None)
        else:
            reply = ("layer", draw_layer(msg[1]))
    except Exception as exc:  # the oracle logs it and draws in its own process
        reply = ("done", f"{type(exc).__name__}: {exc}")
    try:
        conn.send(reply)
    except (BrokenPipeError, OSError):
        pass


def _foreground(pid: int = 0) -> None:
    """Process ``pid`` (0: this one) back to normal scheduling where allowed (an unprivileged
    process may be refused: then the worker draws at idle priority, and if that starves it, the
    oracle draws instead)."""
    try:
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))  # type: ignore[attr-defined]
    except (AttributeError, OSError):
        pass


class _Child:
    """One drawing process: started with the run, handed one job at the end."""

    def __init__(self) -> None:
        self._conn: Connection | None = None
        self._proc: Any = None
        self._sending: threading.Thread | None = None
        self._lost: str | None = None
        try:
            ctx = mp.get_context("spawn")
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_serve, args=(child,), name="circumnav-picture", daemon=True)
            proc.start()
            child.close()
            self._conn, self._proc = parent, proc
        except Exception as exc:  # no worker: the oracle draws, as it did before
            log.warning("picture worker did not start (%s); drawing in-process", exc)

    def hand_over(self, msg: tuple[Any, ...]) -> None:
        """Send the job (never waits: a long run's paths make megabytes, and the pipe takes
        them only as fast as the worker reads, which it does once its imports are done)."""
        if self._conn is None:
            return
        # The picture is what the person waits for now: out of idle priority (the worker may
        # not even have imported matplotlib yet on a machine that had no idle time).
        _foreground(self._proc.pid)
        self._sending = threading.Thread(target=self._send, args=(msg,), name="picture-handover")
        self._sending.daemon = True
        self._sending.start()

    def _send(self, msg: tuple[Any, ...]) -> None:
        conn = self._conn
        if conn is None:
            return
        try:
            conn.send(msg)
        except Exception as exc:  # a broken pipe, or the pipe closed meanwhile
            self._lost = f"the hand-over failed ({type(exc).__name__}: {exc})"

    def wait(self, deadline: float) -> tuple[str | None, Any]:
        """``(None, reply)`` once the worker has answered; ``(why not, None)`` otherwise. The
        wait covers the hand-over and the drawing, in slices, so that a starved worker is
        given up."""
        if self._conn is None:
            return "no worker", None
        since, cpu = time.monotonic(), _cpu_seconds(self._proc.pid)
        try:
            while not self._answered():
                if self._lost is not None:
                    return self._lost, None
                now = time.monotonic()
                if now > deadline:
                    return "no picture in time", None
                if now - since > STARVED_AFTER:
                    got = _cpu_seconds(self._proc.pid)
                    if got - cpu < STARVED_CPU:
                        return (
                            f"the worker got {got - cpu:.2f} s of CPU in {now - since:.0f} s",
                            None,
                        )
                    since, cpu = now, got
            reply = self._conn.recv()
        except (EOFError, OSError) as exc:
            return f"the worker exited ({exc or type(exc).__name__})", None
        if isinstance(reply, tuple) and reply and reply[0] == "done":
            return reply[1], None
        if isinstance(reply, tuple) and reply and reply[0] == "layer":
            return None, reply[1]
        return "bad reply", None

    def _answered(self) -> bool:
        """Wait a slice for the worker's answer (after the hand-over has gone through)."""
        assert self._conn is not None
        if self._sending is not None and self._sending.is_alive():
            self._sending.join(0.25)
            return False
        return self._conn.poll(0.25)

    def close(self) -> None:
        """Stop the worker (idempotent)."""
        conn, proc = self._conn, self._proc
        self._conn = self._proc = None
        if conn is not None:
            conn.close()  # a worker still waiting for a picture ends on EOF
        if proc is not None:
            proc.join(timeout=2.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=30.0)


class PictureWorker:
    """The oracle's handle on the picture worker: one process started with the run, and at the
    end, for a picture with long paths, more that draw it in layers side by side
    (:func:`~circumnav.world.picture.layers`), one per core, which the oracle stacks. Whatever
    fails, the oracle draws the same picture itself."""

    def __init__(self, cores: int | None = None) -> None:
        self._children = [_Child()]
        self._cores = cores if cores is not None else (os.cpu_count() or 1)
        self._pending: tuple[PictureData, Path, int] | None = None

    def draw(self, data: PictureData, path: Path) -> None:
        """Hand the picture over (never waits); :meth:`finish` makes sure it is drawn."""
        from circumnav.world.picture_layers import layer_count, layers

        parts = layer_count(data, self._cores)
        self._pending = (data, path, parts)
        if parts == 1:
            self._children[0].hand_over(("draw", data, str(path)))
            return
        # The others start now, not with the run: most runs' pictures are drawn at once, and an
        # idle process importing matplotlib beside every run would cost CPU and memory for
        # nothing. Starting costs about a second; the layer it draws, several.
        self._children += [_Child() for _ in range(parts - 1)]
        for child, layer in zip(self._children, layers(data, parts), strict=True):
            child.hand_over(("layer", layer))

    def finish(self, patience: float = PATIENCE) -> None:
        """Wait for the handed-over picture; draw it here if a worker could not."""
        pending, self._pending = self._pending, None
        if pending is None:
            self.close()
            return
        data, path, parts = pending
        deadline = time.monotonic() + patience
        answers = [child.wait(deadline) for child in self._children[:parts]]
        self.close()
        error = next((e for e, _ in answers if e is not None), None)
        if error is None and parts > 1:
            from circumnav.world.picture_layers import compose_layers

            try:
                compose_layers([layer for _, layer in answers], path)
                return
            except Exception as exc:
                error = f"{type(exc).__name__}: {exc}"
        if error is not None:
            log.warning("picture worker failed (%s); drawing in-process", error)
            from circumnav.world.picture import draw_layered, draw_picture

            if parts == 1:
                draw_picture(data, path)
            else:
                draw_layered(data, path, parts)

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        for child in self._children:
            child.close()
