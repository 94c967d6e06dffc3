"""``circumnav map ...``: generate, check, list bitangents of and draw map files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from circumnav.protocol.errors import UserError

app = typer.Typer(help="Map files: generate, check, bitangents, show.", no_args_is_help=True)


@app.command()
def generate(
    kind: Annotated[str, typer.Argument(help="grid, few, chain, world, random, room or courtyard")],
    output: Annotated[Path, typer.Option("--output", "-o", help="map file (.json or .geojson)")],
    obstacles: Annotated[int | None, typer.Option("--obstacles", "-n", help="obstacles")] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="random seed")] = 0,
) -> None:
    """Generate a map and write it (GeoJSON if the name ends in .geojson)."""
    from circumnav.world.maps.generators import generate as make
    from circumnav.world.maps.io import save_map

    save_map(make(kind, obstacles=obstacles, seed=seed), output)
    typer.echo(f"wrote {output}")


@app.command()
def check(file: Annotated[Path, typer.Argument(help="map file")]) -> None:
    """Validate a map and print a summary: obstacles, vertices, bitangents, areas, bounds."""
    from circumnav.world.geometry.bounds import lower_bound
    from circumnav.world.geometry.environment import build_environment
    from circumnav.world.geometry.visibility import free_region
    from circumnav.world.maps.io import load_map

    m = load_map(file)
    env = build_environment(m)
    pairs = env.bitangent_pairs()
    corners = sum(1 for _, _, k in pairs if k == "corner")
    bound = lower_bound(env)
    typer.echo(f"map {m.name}: ok")
    typer.echo(f"  obstacles    {m.n_obstacles}" + ("  (+ boundary)" if m.boundary else ""))
    typer.echo(f"  vertices     {env.n_vertices}")
    typer.echo(
        f"  bitangents   {len(pairs) - corners}"
        + (f"  (+ {corners} corner segments)" if corners else "")
    )
    typer.echo(
        f"  free area    {free_region(env.layout).area:.6g}"
        + ("" if m.boundary else "  (frame: bbox +10%)")
    )
    typer.echo(
        f"  lower bound  {bound.total:.6g} = perimeters {bound.perimeters:.6g}"
        f" + spanning tree {bound.spanning_tree:.6g}"
    )
    if bound.components > 1:
        typer.echo(f"  warning: obstacle graph has {bound.components} components")


@app.command()
def bitangents(
    file: Annotated[Path, typer.Argument(help="map file")],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """List every bitangent once: endpoints and obstacles (boundary = -1)."""
    from circumnav.world.geometry.environment import build_environment
    from circumnav.world.maps.io import load_map

    env = build_environment(load_map(file))
    rows = [
        {
            "a": list(env.position(u)),
            "b": list(env.position(w)),
            "obstacles": [env.obstacle_of(u), env.obstacle_of(w)],
            "kind": kind,
        }
        for u, w, kind in env.bitangent_pairs()
    ]
    if as_json:
        typer.echo(json.dumps(rows))
    else:
        for r in rows:
            typer.echo(f"{r['a']} -> {r['b']}  obstacles {r['obstacles']}  {r['kind']}")


@app.command()
def show(
    file: Annotated[Path, typer.Argument(help="map file")],
    output: Annotated[Path, typer.Option("--output", "-o", help="PNG file")],
    draw_bitangents: Annotated[bool, typer.Option("--bitangents", help="draw bitangents")] = False,
) -> None:
    """Draw a map to a PNG (start vertex marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from circumnav.world.maps.draw import draw_map
    from circumnav.world.maps.io import load_map

    m = load_map(file)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=120)
    try:
        draw_map(ax, m, bitangents=draw_bitangents)
        fig.savefig(output)
    except OSError as exc:
        raise UserError(f"{output}: cannot write: {exc.strerror or exc}") from None
    except ValueError as exc:  # e.g. an unknown image format suffix
        raise UserError(f"{output}: {exc}") from None
    finally:
        plt.close(fig)
    typer.echo(f"wrote {output}")
