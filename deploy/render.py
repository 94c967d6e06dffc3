"""``circumnav replay RUN_DIR --render FILE.gif|mp4``: an animation of a run, from its recording.

The replayed world (:func:`circumnav.deploy.replay.replay_world`) gives every robot's arrivals
and departures; the recorded commands give the markers placed and picked; the recorded replies
to waits give the messages as they were delivered. Each frame shows the robots (moving along
their edges and bitangents), the paths so far, the markers lying, the robots that just heard a
message (a ring) and the robots out of the run (a cross).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import DecodeError, UserError

#: How long (virtual s, as a fraction of the run) a delivered message stays highlighted.
FLASH = 0.015


@dataclass
class _Track:
    times: list[float]
    vertices: list[int]
    departures: list[float]
    out_at: float | None


def _position(env: Any, tr: _Track, t: float) -> tuple[float, float]:
    i = max(0, bisect.bisect_right(tr.times, t) - 1)
    x, y = env.position(tr.vertices[i])
    if i + 1 < len(tr.vertices) and tr.departures[i] <= t < tr.times[i + 1]:
        dep, arr = tr.departures[i], tr.times[i + 1]
        f = (t - dep) / (arr - dep) if arr > dep else 1.0
        x2, y2 = env.position(tr.vertices[i + 1])
        return x + (x2 - x) * f, y + (y2 - y) * f
    return x, y


def _path(env: Any, tr: _Track, t: float) -> tuple[list[float], list[float]]:
    i = max(0, bisect.bisect_right(tr.times, t) - 1)
    pts = [env.position(v) for v in tr.vertices[: i + 1]]
    pts.append(_position(env, tr, t))
    return [p[0] for p in pts], [p[1] for p in pts]


@dataclass
class _DiscTrack:
    """A disc robot's centre over time (its body's trace: the start, then every control step
    it moved)."""

    times: list[float]
    xy: list[tuple[float, float]]

    def at(self, t: float) -> tuple[float, float]:
        return self.xy[max(0, bisect.bisect_right(self.times, t) - 1)]

    def path(self, t: float) -> tuple[list[float], list[float]]:
        pts = self.xy[: max(1, bisect.bisect_right(self.times, t))]
        return [p[0] for p in pts], [p[1] for p in pts]


def _disc_tracks(session: Any) -> dict[int, _DiscTrack] | None:
    """The disc bodies' tracks of a replayed session, or ``None`` for point robots."""
    bodies = getattr(getattr(session, "motion", None), "bodies", None)
    if not bodies:
        return None
    out = {}
    for rid, b in bodies.items():
        trace = b.trace or [(0.0, b.x, b.y)]
        out[rid] = _DiscTrack([p[0] for p in trace], [(p[1], p[2]) for p in trace])
    return out


def _events(run: Any, tracks: dict[int, _Track]) -> tuple[list[Any], list[Any]]:
    """(time, vertex, kind, owner, +1/-1) marker changes and (time, robot) deliveries."""
    commands: dict[tuple[int, int], m.Action] = {}
    markers: list[tuple[float, int, str, int, int]] = []
    deliveries: list[tuple[float, int]] = []
    for r in run.records:
        rid = keys.robot_of_key(r.key)
        if rid is None or rid not in tracks or r.kind not in ("rx", "tx"):
            continue
        try:
            if r.kind == "rx":
                cmd = codec.decode(r.payload, m.Command)
                commands[(rid, cmd.seq)] = cmd.action
                continue
            reply = codec.decode(r.payload, m.Reply)
        except DecodeError:
            continue
        action = commands.get((rid, reply.seq))
        tr = tracks[rid]
        vertex = tr.vertices[max(0, bisect.bisect_right(tr.times, reply.time) - 1)]
        if isinstance(reply.result, m.Done) and isinstance(action, m.PlaceMarker):
            markers.append((reply.time, vertex, action.kind, rid, +1))
        elif isinstance(reply.result, m.Done) and isinstance(action, m.PickMarker):
            markers.append((reply.time, vertex, action.kind, action.owner, -1))
        elif isinstance(reply.result, m.Messages):
            deliveries.extend((reply.time, rid) for _ in reply.result.messages)
    markers.sort()
    deliveries.sort()
    return markers, deliveries


def _disc_patches(
    ax: Any, discs: dict[int, _DiscTrack] | None, radius: float, colours: list[Any], dots: Any
) -> list[Any]:
    """Disc robots drawn to scale (one circle each, moved every frame); the dots stay hidden."""
    if discs is None or radius <= 0:
        return []
    from matplotlib.patches import Circle

    dots.set_visible(False)
    # The view takes in every place a disc stood (the start's formation lies off the map's box).
    xs = [p[0] for d in discs.values() for p in d.xy]
    ys = [p[1] for d in discs.values() for p in d.xy]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    ax.set_xlim(min(x0, min(xs) - 2 * radius), max(x1, max(xs) + 2 * radius))
    ax.set_ylim(min(y0, min(ys) - 2 * radius), max(y1, max(ys) + 2 * radius))
    patches = []
    for i, r in enumerate(sorted(discs)):
        c = Circle(discs[r].at(0.0), radius, facecolor=colours[i], edgecolor="k", lw=0.5,
                   alpha=0.7, zorder=6)  # fmt: skip
        ax.add_patch(c)
        patches.append(c)
    return patches


def check_writer(path: Path) -> None:
    """Raise a one-line :class:`UserError` if ``path``'s format cannot be written here."""
    if path.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            try:
                import av  # noqa: F401
            except ImportError:
                raise UserError(
                    "--render: writing mp4 needs an ffmpeg writer (pip install imageio-ffmpeg); "
                    "write a .gif instead"
                ) from None


def render_run(run: Any, path: Path, *, frames: int = 120, fps: int = 12) -> None:
    """Write an animation of the recorded ``run`` (a RecordedRun) into ``path`` (.gif or .mp4)."""
    check_writer(path)
    import imageio.v3 as iio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rich.progress import Progress

    from circumnav.deploy.replay import replay_world

    session = replay_world(run)
    env, core = session.env, session.core
    tracks: dict[int, _Track] = {}
    for rid, robot in core.robots.items():
        times = [t for t, _ in robot.path]
        verts = [v for _, v in robot.path]
        deps = [dep for dep, _arr, _len in robot.moves]
        out = robot.finish_time if robot.phase.value == "crashed" else None
        tracks[rid] = _Track(times, verts, deps, out)
    markers, deliveries = _events(run, tracks)
    t_end = max((r.local_time for r in core.robots.values()), default=0.0) or 1.0
    discs = _disc_tracks(session)
    if discs is not None:  # a finished disc still walks off to its slot in the line
        t_end = max(t_end, *(d.times[-1] for d in discs.values()))
    flash = FLASH * t_end

    radius = float(getattr(env, "radius", 0.0))

    def position(r: int, t: float) -> tuple[float, float]:
        return discs[r].at(t) if discs is not None else _position(env, tracks[r], t)

    def path_of(r: int, t: float) -> tuple[list[float], list[float]]:
        return discs[r].path(t) if discs is not None else _path(env, tracks[r], t)

    fig, ax = plt.subplots(figsize=(6, 6), dpi=80)
    try:
        from circumnav.world.maps.draw import draw_map

        draw_map(ax, session.map, env=env, bitangents=False)  # type: ignore[arg-type]
    except ImportError:
        for o in range(env.n_obstacles):
            xy = [env.position(v) for v in env.obstacle_vertices(o)]
            ax.fill(*zip(*xy, strict=True), color="0.25", zorder=1)
    ax.set_aspect("equal")
    ax.axis("off")
    n = len(tracks)
    cmap = plt.get_cmap("hsv" if n > 10 else "tab10")
    colours = [cmap(i / max(1, n) if n > 10 else i % 10) for i in range(n)]
    lines = [ax.plot([], [], color=colours[i], lw=1.0, alpha=0.7, zorder=3)[0] for i in range(n)]
    dots = ax.scatter([0] * n, [0] * n, s=30, c=colours, edgecolors="k", linewidths=0.5, zorder=6)
    bodies = _disc_patches(ax, discs, radius, colours, dots)
    dead = ax.scatter([], [], s=60, marker="x", c="red", zorder=7)
    rings = ax.scatter([], [], s=160, facecolors="none", edgecolors="tab:blue", zorder=5)
    start_marks = ax.scatter([], [], s=90, marker="*", c="gold", edgecolors="k", zorder=4)
    generic_marks = ax.scatter([], [], s=20, marker="o", c="tab:green", edgecolors="k", zorder=4)
    title = ax.set_title("", fontsize=9)
    ids = sorted(tracks)
    images = []
    with Progress(transient=True) as bar:
        task = bar.add_task("rendering", total=frames)
        for t in np.linspace(0.0, t_end, frames):
            pos = np.array([position(r, float(t)) for r in ids])
            for i, r in enumerate(ids):
                xs, ys = path_of(r, float(t))
                lines[i].set_data(xs, ys)
            dots.set_offsets(pos)
            for patch, p in zip(bodies, pos, strict=False):
                patch.center = (float(p[0]), float(p[1]))
            gone = [i for i, r in enumerate(ids) if (tracks[r].out_at or np.inf) <= t]
            dead.set_offsets(pos[gone] if gone else np.empty((0, 2)))
            heard = sorted({r for (td, r) in deliveries if t - flash <= td <= t})
            rings.set_offsets(pos[[ids.index(r) for r in heard]] if heard else np.empty((0, 2)))
            lying: dict[tuple[int, str, int], int] = {}
            for tm, v, kind, owner, d in markers:
                if tm > t:
                    break
                lying[(v, kind, owner)] = lying.get((v, kind, owner), 0) + d
            for artist, kind in ((start_marks, "start"), (generic_marks, "generic")):
                pts = [env.position(v) for (v, k, _o), c in lying.items() if k == kind and c > 0]
                artist.set_offsets(np.array(pts) if pts else np.empty((0, 2)))
            heard_so_far = bisect.bisect_right(deliveries, (float(t), n + 1))
            title.set_text(
                f"t = {t:7.1f}   messages delivered {heard_so_far}   out {len(gone)}/{n}"
            )
            fig.canvas.draw()
            rgba = fig.canvas.buffer_rgba()  # type: ignore[attr-defined]
            images.append(np.asarray(rgba)[..., :3].copy())
            bar.advance(task)
    plt.close(fig)
    stack = np.stack(images)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, stack, extension=".gif", duration=int(1000 / fps), loop=0)
    else:
        iio.imwrite(path, stack, extension=".mp4", fps=fps)
