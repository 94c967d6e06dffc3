"""The recording written by a process of its own, beside the oracle.

The MCAP writer is pure Python: about 24 microseconds per message on this machine, which at the
paper's scale (576 robots, some 236 messages per virtual-clock batch) was a third of the oracle's
busy time, and the oracle's loop thread is the critical path of every batch. So the oracle only
queues each message; once per loop turn it packs the queue into one msgpack blob (C speed, about
a microsecond per message) and writes it to a pipe. A child process unpacks the blobs and feeds
an ordinary :class:`~circumnav.protocol.recording.Recorder`: the file is exactly what the oracle
would have written itself, with the same channels, times and order.

What it changes when something dies:

* **The oracle is killed**: the child reads to the end of the pipe, sees end-of-file and closes
  the recording properly (summary and index included). Everything the oracle had handed over is
  kept, which is more than an in-process writer keeps (it loses its last open chunk).
* **The child dies** (killed, out of memory): the oracle logs an error and goes on writing, in its
  own process, into ``<name>.cont.mcap`` beside the recording, starting with what it had not yet
  handed over. What the child had received but not written is lost, and the log says so.

The child is started with the ``spawn`` method (the oracle runs Zenoh's threads; forking a
process with threads is unsafe) and ignores SIGINT, so that Ctrl-C on ``circumnav run`` ends the
run through the oracle and the child still finishes the file.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import signal
from collections.abc import Mapping
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import msgpack

from circumnav.protocol.proc_name import set_process_name
from circumnav.protocol.recording import Recorder, TurnQueue, check_metadata

log = logging.getLogger(__name__)

#: The child's process name, as ``top`` and ``ps -o comm`` show it.
PROCESS_NAME = "cn-recorder"
#: How long :meth:`RecorderProcess.close` waits for the child to finish the file.
CLOSE_TIMEOUT = 60.0

#: Pipe buffer asked for (bytes): about a second of records at the paper's scale.
PIPE_BYTES = 1 << 20

_RECORDS, _FLUSH, _CLOSE = 0, 1, 2


def _serve(conn: Connection, path: str, metadata: dict[str, str], kw: dict[str, Any]) -> None:
    """The child: unpack batches of records and write them, until told to close or EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    set_process_name(PROCESS_NAME)
    recorder = Recorder(path, metadata, **kw)
    try:
        while True:
            try:
                blob = conn.recv_bytes()
            except (EOFError, OSError):
                return  # the oracle is gone: close the file properly below
            op, body = msgpack.unpackb(blob, raw=False, use_list=False)
            if op == _RECORDS:
                record = recorder.record
                for kind, key, payload, vtime, wall in body:
                    record(kind, key, payload, vtime, wall)
            elif op == _FLUSH:
                recorder.flush()
            elif op == _CLOSE:
                return
    finally:
        recorder.close()


def _grow_pipe(conn: Connection) -> None:
    """Give the pipe 1 MiB of buffer (Linux), so that a burst never waits for the child."""
    try:
        import fcntl

        fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)  # type: ignore[attr-defined]
    except (ImportError, AttributeError, OSError):
        pass  # the default buffer only means the oracle may wait a little more often


class RecorderProcess(TurnQueue):
    """Drop-in for :class:`~circumnav.protocol.recording.DeferredRecorder` that writes the MCAP
    file in a child process (see the module doc). Use it from the loop thread only.

    ``metadata`` and the arguments are checked here, at once, as :class:`Recorder` checks them;
    the file is created here too, so that an unwritable path fails in the caller.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: Mapping[str, str],
        loop: asyncio.AbstractEventLoop,
        **kw: Any,
    ):
        super().__init__(path, loop)
        check_metadata(metadata)
        self._metadata = dict(metadata)
        self._kw = kw
        open(self.path, "wb").close()  # fail here, not in the child, if the path is unwritable
        self._sent = 0
        #: Where records go once the child is gone (or never started).
        self._local: Recorder | None = None
        self._conn: Connection | None = None
        self._proc: Any = None
        try:
            ctx = mp.get_context("spawn")
            reader, writer = ctx.Pipe(duplex=False)
            _grow_pipe(writer)
            proc = ctx.Process(
                target=_serve,
                args=(reader, self.path, self._metadata, kw),
                name="circumnav-recorder",
                daemon=True,
            )
            proc.start()
            reader.close()
            self._conn, self._proc = writer, proc
        except Exception as exc:  # no child: write in this process, as before
            log.warning("recorder process did not start (%s); recording in-process", exc)
            self._local = Recorder(self.path, self._metadata, **kw)

    @property
    def in_process(self) -> bool:
        """True once the recording is written in this process (the child failed)."""
        return self._local is not None

    @property
    def count(self) -> int:
        """Messages recorded so far (queued ones included)."""
        local = self._local.count if self._local is not None else 0
        return self._sent + len(self._queue) + local

    def _hand_on(self, queue: list[tuple[str, str, bytes, float, float]]) -> None:
        if self._local is None and self._send([_RECORDS, queue]):
            self._sent += len(queue)
            return
        assert self._local is not None  # the child is gone: write here
        for item in queue:
            self._local.record(*item)

    def flush(self, now: float | None = None) -> None:
        """Hand over the queue and have the child close its open chunk."""
        self.write_queued()
        if self._local is None:
            self._send([_FLUSH, None])
        if self._local is not None:
            self._local.flush(now)

    def close(self) -> None:
        """Hand over everything, wait for the child to finish the file. Idempotent."""
        if self._closed:
            return
        self.write_queued()
        self._closed = True
        if self._local is None and self._send([_CLOSE, None]):
            proc = self._proc
            proc.join(timeout=CLOSE_TIMEOUT)
            if proc.is_alive():
                log.error("recorder process did not finish %s in %.0f s", self.path, CLOSE_TIMEOUT)
                proc.kill()
                proc.join(timeout=2.0)
            elif proc.exitcode != 0:
                log.error("recorder process ended with status %s", proc.exitcode)
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._local is not None:
            self._local.close()

    # ------------------------------------------------------------------ internals

    def _send(self, message: list[Any]) -> bool:
        """Write one message to the child; on failure switch to in-process writing."""
        conn = self._conn
        if conn is None:
            return False
        try:
            conn.send_bytes(msgpack.packb(message, use_bin_type=True))
            return True
        except (OSError, ValueError) as exc:
            self._child_lost(exc)
            return False

    def _child_lost(self, exc: BaseException) -> None:
        cont = Path(self.path)
        cont = cont.with_name(cont.stem + ".cont" + cont.suffix)
        log.error(
            "recorder process lost (%s) after %d messages; what it had not written is lost, "
            "the rest of the run is recorded in %s",
            exc,
            self._sent,
            cont,
        )
        if self._conn is not None:
            self._conn.close()
        self._conn = None
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
        self._local = Recorder(cont, self._metadata, **self._kw)
