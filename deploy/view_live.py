"""``circumnav run --view``: the launcher's side of the live view.

The oracle publishes frames on the operator's view key (:mod:`circumnav.world.service.view`).
:class:`LiveFeed` receives them in the launcher, keeps what a page that connects later needs
(the scene, every robot's path so far, the coverage curve, the latest messages) and feeds each
connected page the newest frame with what is new for *that* page since its previous one. A
page that reads slowly is simply sent fewer frames: nothing queues up, neither here nor in the
oracle.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import msgpack

from circumnav.deploy.view_server import Page
from circumnav.protocol.errors import UserError

#: Wall seconds between two keyframe requests while frames are missing.
SYNC_EVERY = 1.0
#: Messages kept for pages that fall behind.
KEEP_MESSAGES = 512


class LiveFeed:
    """Frames from the oracle in, pages out. ``ask_keyframe()`` is called when frames were
    missed (it publishes on :func:`~circumnav.protocol.keys.operator_view_sync`)."""

    def __init__(self, ask_keyframe: Callable[[], None], title: str = ""):
        self._ask = ask_keyframe
        self.title = title
        self.scene: dict[str, Any] | None = None
        #: Per robot, its path so far as flat ``[t0, v0, t1, v1, ...]``.
        self.paths: dict[int, list[Any]] = {}
        self.coverage: list[list[float]] = []
        self.messages: deque[list[Any]] = deque(maxlen=KEEP_MESSAGES)
        self.message_count = 0
        self.latest: dict[str, Any] | None = None
        self.frames = 0
        self.done = False
        self._next_seq: int | None = None
        self._last_ask = -SYNC_EVERY
        self._generation = 0  # bumped by every keyframe: pages then start over
        self._wake: set[asyncio.Event] = set()

    # ------------------------------------------------------------------ from the oracle

    def on_payload(self, _key: str, payload: bytes) -> None:
        """A frame from the oracle (msgpack). Anything malformed is ignored."""
        try:
            frame = msgpack.unpackb(payload, raw=False, strict_map_key=False)
            if not isinstance(frame, dict) or frame.get("type") != "frame":
                return
            self._take(frame)
        except (ValueError, TypeError, KeyError, IndexError, msgpack.UnpackException):
            return
        for event in self._wake:
            event.set()

    def _take(self, frame: dict[str, Any]) -> None:
        seq = int(frame["seq"])
        if frame.get("key"):
            self.scene = frame["scene"]
            self.paths = {}
            self._generation += 1
        elif self.scene is None or seq != self._next_seq:
            # Joined late or a frame was dropped: positions are still good, paths are not.
            now = time.monotonic()
            if now - self._last_ask >= SYNC_EVERY:
                self._last_ask = now
                self._ask()
            self._next_seq = None
            self.latest = frame
            self.done = self.done or bool(frame.get("done"))
            return
        self._next_seq = seq + 1
        for rid, first, flat in frame["paths"]:
            path = self.paths.setdefault(int(rid), [])
            del path[2 * int(first) :]
            path.extend(flat)
        t, cov = float(frame["t"]), float(frame["coverage"])
        if not self.coverage or self.coverage[-1] != [t, cov]:
            self.coverage.append([t, cov])
        for msg in frame["messages"]:
            self.messages.append(msg)
            self.message_count += 1
        self.latest = frame
        self.frames += 1
        self.done = self.done or bool(frame.get("done"))

    def finish(self) -> None:
        """The run is over: pages get the last frame and are told."""
        self.done = True
        for event in self._wake:
            event.set()

    # ------------------------------------------------------------------ to the pages

    async def serve(self, page: Page) -> None:
        """Feed one page until the run is over (or the page goes)."""
        wake = asyncio.Event()
        self._wake.add(wake)
        try:
            await self._serve(page, wake)
        finally:
            self._wake.discard(wake)

    async def _serve(self, page: Page, wake: asyncio.Event) -> None:
        generation = -1
        sent_paths: dict[int, int] = {}
        sent_coverage = sent_messages = 0
        last_seq = -1
        while True:
            if self.scene is not None and generation != self._generation:
                generation = self._generation
                await page.send(self._hello())
                sent_paths = {r: len(p) for r, p in self.paths.items()}
                sent_coverage, sent_messages = len(self.coverage), self.message_count
            frame = self.latest
            if self.scene is not None and frame is not None and frame["seq"] != last_seq:
                last_seq = frame["seq"]
                paths = []
                for rid, flat in self.paths.items():
                    k = sent_paths.get(rid, 0)
                    if len(flat) > k:
                        paths.append([rid, k // 2, flat[k:]])
                        sent_paths[rid] = len(flat)
                new = min(self.message_count - sent_messages, len(self.messages))
                out = {
                    **frame,
                    "paths": paths,
                    "messages": list(self.messages)[len(self.messages) - new :] if new else [],
                    "coverage_curve": self.coverage[sent_coverage:],
                }
                out.pop("scene", None)
                sent_coverage, sent_messages = len(self.coverage), self.message_count
                await page.send(out)  # waits while the page is slow: frames meanwhile drop
            if self.done and (frame is None or frame["seq"] == last_seq):
                await page.send({"type": "end", "frames": self.frames})
                return
            wake.clear()
            await wake.wait()

    def _hello(self) -> dict[str, Any]:
        return {
            "type": "hello",
            "mode": "live",
            "title": self.title,
            "scene": self.scene,
            "paths": [[rid, 0, flat] for rid, flat in self.paths.items()],
            "coverage_curve": list(self.coverage),
        }


class LiveView:
    """The launcher's live view: serves the page and feeds it the oracle's frames.

    :meth:`start` (before the oracle starts: a port in use is a user error before anything
    runs), :meth:`attach` (once the launcher's transport is open), :meth:`stop` (after the run).
    """

    def __init__(
        self,
        port: int,
        *,
        rate: float = 10.0,
        open_browser: bool = False,
        announce: Callable[[str], None] | None = None,
        title: str = "",
    ):
        from circumnav.deploy.view_server import ViewServer

        if not rate > 0:
            raise UserError(f"--view-rate must be positive, got {rate}")
        self.rate = rate
        self.feed = LiveFeed(self._ask_keyframe, title=title)
        self.server = ViewServer(self.feed.serve, port)
        self._open = open_browser
        self._announce = announce
        self._transport: Any = None
        self._sync_key = ""
        self._sub: Any = None

    @property
    def url(self) -> str:
        return self.server.url

    async def start(self) -> None:
        """Listen on the port; say where the page is; open a browser if asked."""
        await self.server.start()
        if self._announce is not None:
            self._announce(self.url)
        if self._open:
            import webbrowser

            webbrowser.open(self.url)

    def attach(self, transport: Any, run_id: str) -> None:
        """Receive the oracle's frames of run ``run_id`` through ``transport``."""
        from circumnav.protocol import keys

        self._transport = transport
        self._sync_key = keys.operator_view_sync(run_id)
        self._sub = transport.subscribe(keys.operator_view(run_id), self.feed.on_payload)

    def _ask_keyframe(self) -> None:
        if self._transport is not None:
            with contextlib.suppress(Exception):
                self._transport.put(self._sync_key, b"")

    async def stop(self) -> None:
        """The run is over: the pages get the last frame and the word; stop serving."""
        if self._sub is not None:
            self._sub.undeclare()
            self._sub = None
        self.feed.finish()
        await asyncio.sleep(0.3)  # let the pages have the last frame before the sockets close
        await self.server.stop()
