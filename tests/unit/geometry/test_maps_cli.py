"""Map files and the ``circumnav map`` commands: round trips and every bad input -> exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from circumnav.deploy.cli import main
from circumnav.world.environment import BOUNDARY
from circumnav.world.maps.generators import generate
from circumnav.world.maps.io import load_map, map_from_scenario_value, save_map
from circumnav.world.maps.model import Map

SQ = [[0, 0], [1, 0], [1, 1], [0, 1]]


def sq(x: float, y: float) -> list[list[float]]:
    return [[x + a, y + b] for a, b in SQ]


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
        raise SystemExit(0)
    out = capsys.readouterr()
    return int(exc.value.code or 0), out.out, out.err


def write(tmp: Path, name: str, content: object) -> Path:
    path = tmp / name
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def test_round_trip_json_geojson_and_clockwise_input(tmp_path: Path) -> None:
    m = generate("room", obstacles=5, seed=1)
    for name in ("m.json", "m.geojson"):
        save_map(m, tmp_path / name)
        assert load_map(tmp_path / name) == m
    cw = {"obstacles": [list(reversed(sq(0, 0))), sq(3, 0)], "start": {"obstacle": 0, "vertex": 1}}
    loaded = load_map(write(tmp_path, "cw.json", cw))
    assert loaded.start_point == (1.0, 1.0)  # the same point, re-indexed after reversal
    assert loaded.obstacles[0] == ((0.0, 1.0), (0.0, 0.0), (1.0, 0.0), (1.0, 1.0))


def test_scenario_values(tmp_path: Path) -> None:
    save_map(generate("grid", obstacles=4), tmp_path / "g.json")
    assert map_from_scenario_value("g.json", tmp_path).n_obstacles == 4
    embedded = {
        "obstacles": [sq(0, 0)],
        "boundary": [[-2, -2], [3, -2], [3, 3], [-2, 3]],
        "start": {"obstacle": "boundary", "vertex": 2},
    }
    m = map_from_scenario_value(embedded, tmp_path)
    assert m.start == (BOUNDARY, 2)
    scenario = write(tmp_path, "s.yaml", "map: g.json\nrobots: 4\n")
    assert load_map(scenario).n_obstacles == 4


BAD = {
    "not_json": ("{nope", "not JSON"),
    "no_obstacles_key": ({"boundary": None}, "required key 'obstacles' missing"),
    "wrong_type": (
        {"obstacles": [[[0, 0], [1, "x"], [1, 1]]]},
        "obstacle 0: vertex 1 y is not a number",
    ),
    "two_vertices": ({"obstacles": [[[0, 0], [1, 0]]]}, "obstacle 0: has 2 vertices"),
    "nan": ('{"obstacles": [[[0, 0], [1, NaN], [1, 1]]]}', "obstacle 0: vertex 1 is not finite"),
    "infinity": (
        '{"obstacles": [[[0, 0], [1, 0], [1, Infinity]]]}',
        "obstacle 0: vertex 2 is not finite",
    ),
    "repeat_consecutive": (
        {"obstacles": [[[0, 0], [1, 0], [1, 0], [1, 1]]]},
        "obstacle 0: vertex 2 repeats vertex 1",
    ),
    "repeat_far": (
        {"obstacles": [[[0, 0], [2, 0], [1, 1], [2, 2], [0, 2], [1, 1]]]},
        "obstacle 0: vertex 5 repeats vertex 2",
    ),
    "bow_tie": (
        {"obstacles": [[[0, 0], [3, 0], [0, 2], [2, 3]]]},
        "obstacle 0: is not a simple polygon",
    ),
    "zero_area": ({"obstacles": [[[0, 0], [1, 0], [2, 0]]]}, "obstacle 0: has zero area"),
    "touching": ({"obstacles": [sq(0, 0), sq(1, 0)]}, "obstacle 0: touches obstacle 1"),
    "overlapping": ({"obstacles": [sq(0, 0), sq(0.5, 0.5)]}, "obstacle 0: overlaps obstacle 1"),
    "outside_boundary": (
        {"obstacles": [sq(5, 5)], "boundary": [[0, 0], [3, 0], [3, 3], [0, 3]]},
        "obstacle 0: lies outside the boundary",
    ),
    "touching_boundary": (
        {"obstacles": [sq(0, 0)], "boundary": [[0, 0], [3, 0], [3, 3], [0, 3]]},
        "obstacle 0: touches the boundary",
    ),
    "start_not_vertex": (
        {"obstacles": [sq(0, 0)], "start": {"obstacle": 0, "vertex": 4}},
        "start vertex 4 is not a vertex",
    ),
    "start_no_obstacle": (
        {"obstacles": [sq(0, 0)], "start": {"obstacle": 3, "vertex": 0}},
        "start obstacle 3 does not exist",
    ),
    "start_no_boundary": (
        {"obstacles": [sq(0, 0)], "start": {"obstacle": "boundary", "vertex": 0}},
        "no boundary",
    ),
    "not_object": ([1, 2], "a map must be a JSON object"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_map_files_exit_2_with_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    content, message = BAD[case]
    path = write(tmp_path, f"{case}.json", content)
    code, _out, err = run_main(["map", "check", str(path)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and message in err and str(path) in err, err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["map", "generate", "nope", "-o", "x.json"], "unknown map kind"),
        (["map", "generate", "grid", "--obstacles", "0", "-o", "x.json"], "at least 1"),
        (["map", "generate", "grid", "--obstacles", "many", "-o", "x.json"], "error"),
        (["map", "check", "/definitely/missing.json"], "no such file"),
        (["map", "bitangents", "/definitely/missing.json", "--json"], "no such file"),
        (["map", "show", "/definitely/missing.json", "-o", "x.png"], "no such file"),
    ],
)
def test_bad_arguments_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_main(argv, capsys)
    assert code == 2 and message in err and err.count("\n") == 1, err


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("circumnav")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=60)


def test_console_script_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "g.geojson"
    assert cli("map", "generate", "grid", "--obstacles", "4", "-o", str(out)).returncode == 0
    r = cli("map", "check", str(out))
    assert r.returncode == 0 and "bitangents" in r.stdout and "lower bound" in r.stdout
    r = cli("map", "bitangents", str(out), "--json")
    rows = json.loads(r.stdout)
    assert rows and set(rows[0]) >= {"a", "b", "obstacles"}
    png = tmp_path / "g.png"
    assert cli("map", "show", str(out), "-o", str(png), "--bitangents").returncode == 0
    assert png.stat().st_size > 1000


@pytest.mark.parametrize(
    "args, message",
    [
        (("map", "generate", "spiral", "-o", "x.json"), "unknown map kind"),
        (("map", "check", "/definitely/missing.json"), "no such file"),
    ],
)
def test_console_script_errors(args: tuple[str, ...], message: str, tmp_path: Path) -> None:
    r = cli(*args)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr


def test_console_script_bad_file(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.json", {"obstacles": [sq(0, 0), sq(1, 0)]})
    r = cli("map", "check", str(path))
    assert r.returncode == 2 and "obstacle 0: touches obstacle 1" in r.stderr


def test_map_is_frozen() -> None:
    m = Map(obstacles=(tuple(map(tuple, SQ)),))
    with pytest.raises(AttributeError):
        m.name = "x"  # type: ignore[misc]
