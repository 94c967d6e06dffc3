"""The live view's web server: one page, its static files and one websocket (aiohttp).

Everything the page needs is served from the installed package (``deploy/static/``): no build
step, no CDN, so the view works on a machine without internet access. The server listens on
loopback only: what it shows are the oracle's true positions, for the operator at this machine.

A *source* feeds each connected page: :class:`circumnav.deploy.view_live.LiveFeed` (frames of a
run that is going on) or :class:`circumnav.deploy.view_replay.ReplayView` (frames replayed from
a recording). For every page it is handed a :class:`Page`: it sends with :meth:`Page.send`
(which waits while the page's socket is full, so the source sends the newest frame next and the
frames in between are dropped) and reads the page's commands (play, seek...) from
:attr:`Page.commands`.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import json
import logging
from collections.abc import Awaitable, Callable
from importlib import resources
from typing import Any

from aiohttp import WSMsgType, web

from circumnav.protocol.errors import UserError

log = logging.getLogger(__name__)

#: The static files of the page (``deploy/static/``), by name, with their content types.
STATIC = {
    "view.html": "text/html",
    "view.js": "text/javascript",
    "view.css": "text/css",
}
#: Default port of ``circumnav view`` and ``circumnav run --view``.
DEFAULT_PORT = 8765
HOST = "127.0.0.1"
#: Commands a page may have waiting (more are dropped).
COMMANDS = 64


def static_file(name: str) -> bytes:
    """The bytes of one of the page's files, from the installed package."""
    return resources.files("circumnav.deploy").joinpath("static", name).read_bytes()


def check_port(port: int) -> None:
    """Raise a one-line :class:`UserError` if ``port`` is not a port this server can take."""
    if not 0 < port < 65536:
        raise UserError(f"--port: {port} is not a TCP port (1-65535)")


def ensure_free(port: int) -> None:
    """Raise a one-line :class:`UserError` unless ``port`` can be listened on right now
    (checked before a run writes anything; the server binds it for real later)."""
    import socket

    check_port(port)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # As the server binds: connections of a previous page lingering in TIME_WAIT do not
        # count as "in use" (on Linux SO_REUSEADDR never lets two listeners share a port).
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((HOST, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise UserError(
                    f"port {port} is already in use; choose another with --port"
                ) from None
            raise UserError(f"cannot listen on {HOST}:{port}: {exc.strerror}") from None


class Page:
    """One connected page: send JSON to it, read its commands."""

    def __init__(self, ws: web.WebSocketResponse):
        self._ws = ws
        #: Commands from the page (decoded JSON objects), in order; bounded, so that a page
        #: nobody reads commands from (the live view) cannot pile them up.
        self.commands: asyncio.Queue[dict[str, Any]] = asyncio.Queue(maxsize=COMMANDS)

    async def send(self, message: dict[str, Any] | str) -> None:
        """Send one message (a dict, or JSON text already encoded); waits while the socket's
        buffer is full, which is how a slow page makes its source drop frames."""
        text = message if isinstance(message, str) else json.dumps(message, separators=(",", ":"))
        await self._ws.send_str(text)

    @property
    def closed(self) -> bool:
        return self._ws.closed


Source = Callable[[Page], Awaitable[None]]


class ViewServer:
    """Serves the page on ``http://127.0.0.1:PORT/`` and hands every page to ``source``."""

    def __init__(self, source: Source, port: int = DEFAULT_PORT):
        check_port(port)
        self.port = port
        self._source = source
        self._runner: web.AppRunner | None = None
        self._pages: set[web.WebSocketResponse] = set()
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/ws", self._websocket)
        self._app = app

    @property
    def url(self) -> str:
        """Where the page is."""
        return f"http://{HOST}:{self.port}/"

    async def start(self) -> None:
        """Listen; a port already in use is a one-line :class:`UserError`."""
        runner = web.AppRunner(self._app, access_log=None, handle_signals=False)
        await runner.setup()
        site = web.TCPSite(runner, HOST, self.port, reuse_address=True)
        try:
            await site.start()
        except OSError as exc:
            await runner.cleanup()
            if exc.errno == errno.EADDRINUSE:
                raise UserError(
                    f"port {self.port} is already in use; choose another with --port"
                ) from None
            raise UserError(f"cannot listen on {HOST}:{self.port}: {exc.strerror}") from None
        self._runner = runner

    async def stop(self) -> None:
        """Close every page's socket and stop listening."""
        for ws in list(self._pages):
            with contextlib.suppress(Exception):
                await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None

    async def _index(self, _request: web.Request) -> web.Response:
        return web.Response(body=static_file("view.html"), content_type="text/html")

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in STATIC:
            raise web.HTTPNotFound()
        return web.Response(body=static_file(name), content_type=STATIC[name])

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=20.0, max_msg_size=1 << 16)
        await ws.prepare(request)
        self._pages.add(ws)
        page = Page(ws)
        feeder = asyncio.create_task(self._feed(page))
        try:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                try:
                    command = json.loads(msg.data)
                except ValueError:
                    continue  # a page can only send what its script sends; ignore the rest
                if isinstance(command, dict):
                    with contextlib.suppress(asyncio.QueueFull):
                        page.commands.put_nowait(command)
        finally:
            feeder.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await feeder
            self._pages.discard(ws)
        return ws

    async def _feed(self, page: Page) -> None:
        try:
            await self._source(page)
        except (ConnectionError, RuntimeError) as exc:  # the page went away mid-send
            log.debug("view: page gone: %s", exc)
        except asyncio.CancelledError:
            raise
        except Exception:
            log.exception("view: feeding a page failed")
