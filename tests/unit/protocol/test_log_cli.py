"""``circumnav log dump``: JSON lines, filters, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from circumnav.deploy.log_cli import app
from circumnav.protocol import codec, keys
from circumnav.protocol import messages as m
from circumnav.protocol.errors import UserError
from circumnav.protocol.faults import Fault
from circumnav.protocol.recording import Recorder

RUN = "r"


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "run.mcap"
    with Recorder(path, {"seed": "3"}) as rec:
        cmd = m.Command(robot=1, seq=0, action=m.TravelBitangent(rank=2))
        rec.record("rx", keys.robot_cmd(RUN, 1), codec.encode(cmd), 0.0, 100.0)
        reply = m.Reply(robot=1, seq=0, time=1.5, result=m.Done())
        rec.record("tx", keys.robot_obs(RUN, 1), codec.encode(reply), 1.5, 100.5)
        rec.record("rx-bad", keys.robot_cmd(RUN, 2), b"\xc1\x00", 1.5, 100.6)
        rec.record_event(keys.oracle_status(RUN), {"event": "crashed", "robot": 2}, 2.0, 101.0)
        fault = Fault("drop", keys.robot_obs(RUN, 2), b"\x01", 0)
        rec.record("fault", fault.key, fault.to_payload(), 2.0, 101.1)
    return path


def dump(*args: str) -> list[dict]:
    result = CliRunner().invoke(app, ["dump", *args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return [json.loads(line) for line in result.stdout.splitlines()]


def test_dump_everything(recording: Path) -> None:
    lines = dump(str(recording))
    assert [x["kind"] for x in lines] == ["rx", "tx", "rx-bad", "event", "fault"]
    first = lines[0]
    assert first["vtime"] == 0.0 and first["wall"] == 100.0
    assert first["key"] == keys.robot_cmd(RUN, 1)
    assert first["message"]["type"] == "Command"
    assert first["message"]["action"] == {"type": "TravelBitangent", "rank": 2}
    assert lines[1]["message"]["result"] == {"type": "Done"}
    assert lines[2]["message"] == {"raw_hex": "c100"}
    assert lines[3]["message"] == {"event": "crashed", "robot": 2}
    assert lines[4]["message"] == {"fault": "drop", "index": 0, "payload": {"hex": "01"}}


def test_filters(recording: Path) -> None:
    assert [x["kind"] for x in dump(str(recording), "--kind", "rx,tx")] == ["rx", "tx"]
    assert [x["kind"] for x in dump(str(recording), "--robot", "2")] == [
        "rx-bad",
        "event",
        "fault",
    ]
    assert dump(str(recording), "--robot", "1", "--kind", "tx")[0]["key"].endswith("/obs")


def test_bad_input_raises_user_error(tmp_path: Path, recording: Path) -> None:
    runner = CliRunner()
    for args in (["dump", str(tmp_path / "missing.mcap")], ["dump", str(recording), "--kind", "x"]):
        result = runner.invoke(app, args)
        assert isinstance(result.exception, UserError), result.output
    (tmp_path / "notes.txt").write_text("hello")
    result = runner.invoke(app, ["dump", str(tmp_path / "notes.txt")])
    assert isinstance(result.exception, UserError)
    assert "not an MCAP" in str(result.exception)


@pytest.mark.parametrize(("drop", "kept"), [(200, 5), (1100, 0)])
def test_truncated_recording_warns_on_stderr(
    recording: Path, tmp_path: Path, drop: int, kept: int
) -> None:
    """Cut off the summary only (all five records stay) or into the one chunk (none do)."""
    full = dump(str(recording))
    assert len(full) == 5
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - drop])
    result = CliRunner().invoke(app, ["dump", str(cut)], catch_exceptions=False)
    assert result.exit_code == 0
    assert "ends early" in result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert lines == full[:kept]


def test_attached_as_a_sub_app(recording: Path) -> None:
    """How deploy/cli.py attaches it: `circumnav log dump FILE`."""
    import typer

    main = typer.Typer()
    main.add_typer(app, name="log")

    @main.command()
    def other() -> None:  # a second command, as the real CLI has
        pass

    result = CliRunner().invoke(main, ["log", "dump", str(recording), "--kind", "rx"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["kind"] == "rx"
