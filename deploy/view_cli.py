"""``circumnav view RUN_DIR``: replay a finished run in the live view's page, or write it as a
Foxglove scene (``--foxglove FILE.mcap``)."""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path
from typing import Annotated, Any

import typer

from circumnav.protocol.errors import UserError


def register(app: typer.Typer) -> None:
    """Attach ``view`` to the main app."""

    @app.command("view")
    def view_cmd(
        run_dir: Annotated[Path, typer.Argument(help="Run folder written by `circumnav run`.")],
        port: Annotated[int, typer.Option("--port", help="Port of the page.")] = 8765,
        no_browser: Annotated[
            bool, typer.Option("--no-browser", help="Do not open a browser; print the URL.")
        ] = False,
        frames: Annotated[
            int, typer.Option("--frames", help="Frames computed over the run.", min=2)
        ] = 600,
        foxglove: Annotated[
            Path | None,
            typer.Option(
                "--foxglove",
                help="Write a foxglove.SceneUpdate MCAP to FILE (open it in Foxglove or "
                "Lichtblick) instead of serving the page.",
            ),
        ] = None,
    ) -> None:
        """Replay a recorded run in the browser: play, pause, speed, seek, follow a robot."""
        from circumnav.deploy.replay import load_run
        from circumnav.deploy.view_server import check_port, ensure_free

        if foxglove is not None and foxglove.suffix.lower() != ".mcap":
            raise UserError(f"--foxglove: {foxglove.name} must end in .mcap")
        if foxglove is None:
            check_port(port)
            ensure_free(port)
        # The replayed oracle repeats the original's warnings (robots lost...): not news here.
        logging.getLogger("circumnav").setLevel(logging.ERROR)
        run = load_run(run_dir)
        view = _build(run, frames)
        if foxglove is not None:
            from circumnav.deploy.foxglove_scene import write_scene

            n = write_scene(view, foxglove)
            typer.echo(f"wrote {foxglove}: {n} scene updates on /circumnav/scene")
            return
        try:
            asyncio.run(_serve(view, port, open_browser=not no_browser))
        except KeyboardInterrupt:
            typer.echo("stopped")


def _build(run: Any, frames: int) -> Any:
    from rich.progress import Progress

    from circumnav.deploy.view_replay import build_replay

    with Progress(transient=True) as bar:
        task = bar.add_task("replaying the recording", total=frames)
        return build_replay(run, frames=frames, on_frame=lambda: bar.advance(task))


async def _serve(view: Any, port: int, *, open_browser: bool) -> None:
    from circumnav.deploy.view_server import ViewServer

    server = ViewServer(view.serve, port)
    await server.start()
    typer.echo(f"view: {server.url}  (Ctrl-C stops)")
    if open_browser:
        import webbrowser

        webbrowser.open(server.url)
    try:
        await asyncio.Event().wait()  # until Ctrl-C
    finally:
        await server.stop()
