"""Bad disc settings on the command line: one line, status 2, no traceback, no run folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BAD = [
    (["--robot-radius", "-1"], "robot_radius must be a non-negative number"),
    (["--robot-radius", "nan"], "robot_radius must be a non-negative number"),
    (["--max-speed", "inf"], "max_speed must be a positive number"),
    (["--control-step", "0"], "control_step must be a positive number"),
    # The start of the room map is a corner with no room for a disc this large.
    (["--robot-radius", "3"], "start has no room for 4 discs of radius 3"),
]


@pytest.mark.parametrize(("flags", "message"), BAD)
def test_bad_disc_settings_are_one_line_and_status_2(
    tmp_path: Path, flags: list[str], message: str
) -> None:
    exe = Path(sys.executable).with_name("circumnav")
    out = tmp_path / "run"
    args = [str(exe), "run", "--generate", "room", "--robots", "4", "--out", str(out), "--quiet"]
    r = subprocess.run([*args, *flags], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not (out / "run.yaml").exists()
