"""Map files may list targets: JSON and GeoJSON round trips, one-line errors for bad ones."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from circumnav.protocol.errors import MapError
from circumnav.world.maps.io import load_map, map_from_dict, map_to_dict, save_map

SQUARES = {
    "obstacles": [[[0, 0], [1, 0], [1, 1], [0, 1]], [[3, 0], [4, 0], [4, 1], [3, 1]]],
    "boundary": [[-1, -1], [6, -1], [6, 2], [-1, 2]],
}


@pytest.mark.parametrize("suffix", [".json", ".geojson"])
def test_targets_round_trip(tmp_path: Path, suffix: str) -> None:
    m = map_from_dict({**SQUARES, "targets": [[0.5, 1.5], [5, 0.25]]})
    assert m.targets == ((0.5, 1.5), (5.0, 0.25))
    save_map(m, tmp_path / f"m{suffix}")
    assert load_map(tmp_path / f"m{suffix}").targets == m.targets


def test_a_map_without_targets_is_written_as_before() -> None:
    assert "targets" not in map_to_dict(map_from_dict(SQUARES))


@pytest.mark.parametrize(
    "targets,message",
    [
        ([[0.5, 0.5]], "target 0 at (0.5, 0.5) is not in the free space"),
        ([[0.5, 1.5], [9, 9]], "target 1 at (9, 9) is not in the free space"),
        ([[1, 0.5]], "target 0 at (1, 0.5) is not in the free space"),  # on an obstacle edge
        ([[0.5]], "target 0 is not an [x, y] pair"),
        ([["a", 1]], "target 0 x is not a number"),
        ({"x": 1}, "'targets' must be a list of [x, y] points"),
    ],
)
def test_bad_targets_are_one_line_errors(targets: object, message: str) -> None:
    with pytest.raises(MapError, match=re.escape(message)):
        map_from_dict({**SQUARES, "targets": targets})


def test_map_check_names_a_bad_target_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**SQUARES, "targets": [[3.5, 0.5]]}))
    proc = subprocess.run(
        [sys.executable, "-m", "circumnav.deploy.cli", "map", "check", str(path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "target 0 at (3.5, 0.5)" in lines[0], proc.stderr
