"""The live view through real processes: a recorded run replayed into frames, its Foxglove scene
read back with the mcap library, the page's websocket live and replayed, and bad input.

The browser itself is tested in ``test_view_browser.py``.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import aiohttp
import pytest

from circumnav.deploy.launch import free_port
from circumnav.deploy.replay import load_run
from circumnav.deploy.view_replay import Player, build_replay
from circumnav.world.view_state import STATES

pytestmark = pytest.mark.integration

CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
SMALL = ["--generate", "grid", "--obstacles", "9", "--robots", "4", "--robots-per-process", "2"]


def run_cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("view") / "run"
    res = run_cli("run", *SMALL, "--seed", "2", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture(scope="module")
def replay(run_dir: Path) -> Any:
    return build_replay(load_run(run_dir), frames=50)


def test_replayed_frames_end_where_the_robots_ended(run_dir: Path, replay: Any) -> None:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    frames = [json.loads(f) for f in replay.frames]
    assert len(frames) == 50
    times = [f["t"] for f in frames]
    assert times == sorted(times) and times[0] == 0.0
    assert times[-1] == pytest.approx(metrics["execution_time"], abs=1e-6)
    last = frames[-1]
    assert last["done"]
    assert [STATES[r[2]] for r in last["robots"]] == ["finished"] * 4
    xy = replay.scene["vertices"]
    for rid, _first, flat in replay.paths:
        final_vertex = flat[-1]
        assert last["robots"][rid][:2] == pytest.approx(
            [xy[2 * final_vertex], xy[2 * final_vertex + 1]]
        )
        # Each robot's distance in the last frame is what metrics.json says.
        assert last["robots"][rid][5] == pytest.approx(metrics["robot_distance"][rid], abs=1e-3)
    assert len(last["circumnavigated"]) == metrics["obstacles_circumnavigated"]
    assert last["coverage"] == pytest.approx(metrics["coverage"], abs=1e-6)
    assert frames[0]["coverage"] < last["coverage"]


def test_the_player_seeks_clamps_and_ignores_bad_commands(replay: Any) -> None:
    p = Player(replay)
    assert p.command({"cmd": "pause"}) and not p.playing
    assert p.command({"cmd": "seek", "t": replay.t_end / 2})
    assert replay.times[replay.frame_at(p.t)] <= p.t < replay.times[replay.frame_at(p.t) + 1]
    assert p.command({"cmd": "seek", "t": 1e9}) and p.t == replay.t_end
    assert p.command({"cmd": "seek", "t": -5}) and p.t == 0.0
    for bad in (
        {"cmd": "seek"},
        {"cmd": "seek", "t": "x"},
        {"cmd": "speed", "value": -1},
        {"cmd": "rm -rf"},
        {},
    ):
        assert not p.command(bad)
    assert p.command({"cmd": "speed", "value": 4}) and p.command({"cmd": "play"})
    p.advance(1.0)
    assert p.t == pytest.approx(4 * replay.t_end / 30.0)


def test_the_foxglove_scene_reads_back_with_the_mcap_library(tmp_path: Path, replay: Any) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from circumnav.deploy.foxglove_scene import TOPIC, write_scene

    path = tmp_path / "scene.mcap"
    assert write_scene(replay, path) == len(replay.frames)
    frames = [json.loads(f) for f in replay.frames]
    seen = 0
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, scene in reader.iter_decoded_messages():
            assert schema.name == "foxglove.SceneUpdate"
            assert channel.topic == TOPIC and channel.message_encoding == "protobuf"
            frame = frames[seen]
            assert message.log_time == round(frame["t"] * 1e9)
            robots = {e.id: e for e in scene.entities if e.id.startswith("robot/")}
            assert len(robots) == 4
            for rid, r in enumerate(frame["robots"]):
                sphere = robots[f"robot/{rid}"].spheres[0]
                assert (sphere.pose.position.x, sphere.pose.position.y) == pytest.approx(r[:2])
                state = {kv.key: kv.value for kv in robots[f"robot/{rid}"].metadata}["state"]
                assert state == STATES[r[2]]
            obstacles = next(e for e in scene.entities if e.id == "obstacles")
            assert len(obstacles.lines) == 9 and len(obstacles.triangles) == 9
            seen += 1
    assert seen == len(frames)


# ---------------------------------------------------------------------- bad input


def one_error_line(res: subprocess.CompletedProcess[str]) -> str:
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    return lines[0]


def test_a_folder_without_a_recording_is_one_line(tmp_path: Path, run_dir: Path) -> None:
    folder = tmp_path / "norec"
    folder.mkdir()
    shutil.copy(run_dir / "map.json", folder / "map.json")
    line = one_error_line(run_cli("view", str(folder), "--no-browser", "--port", str(free_port())))
    assert "no recording.mcap" in line


def test_a_truncated_recording_is_one_line(tmp_path: Path, run_dir: Path) -> None:
    folder = tmp_path / "cut"
    shutil.copytree(run_dir, folder)
    data = (folder / "recording.mcap").read_bytes()
    (folder / "recording.mcap").write_bytes(data[: len(data) * 2 // 3])
    line = one_error_line(run_cli("view", str(folder), "--no-browser", "--port", str(free_port())))
    assert "recording ends early" in line and "cannot be viewed" in line


def test_a_port_in_use_is_one_line_for_view_and_for_run(tmp_path: Path, run_dir: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = str(s.getsockname()[1])
        line = one_error_line(run_cli("view", str(run_dir), "--no-browser", "--port", port))
        assert f"port {port} is already in use" in line
        out = tmp_path / "never"
        line = one_error_line(run_cli("run", *SMALL, "--view", "--port", port, "--out", str(out)))
        assert f"port {port} is already in use" in line
        assert not out.exists(), "a port in use must stop the run before it writes anything"
    line = one_error_line(run_cli("run", *SMALL, "--port", "9000", "--out", str(out)))
    assert "--view" in line


# ---------------------------------------------------------------------- the websocket


async def _read(
    url: str, until: Any, commands: Sequence[Any] = (), limit: float = 60
) -> list[dict[str, Any]]:
    """Connect to the page's websocket (retrying until the server is up) and collect messages
    until ``until(messages)`` says so; ``commands`` are sent after the hello."""
    deadline = time.monotonic() + limit
    async with aiohttp.ClientSession() as http:
        while True:
            try:
                ws = await http.ws_connect(url)
                break
            except aiohttp.ClientError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.2)
        got: list[dict[str, Any]] = []
        async with ws:
            while not until(got):
                msg = await asyncio.wait_for(ws.receive(), max(0.1, deadline - time.monotonic()))
                if msg.type != aiohttp.WSMsgType.TEXT:
                    break
                got.append(json.loads(msg.data))
                if got[-1]["type"] == "hello":
                    for c in commands:
                        await ws.send_str(c if isinstance(c, str) else json.dumps(c))
        return got


def test_the_live_page_gets_the_scene_then_frames_that_advance_then_the_end(tmp_path: Path) -> None:
    port = free_port()
    out = tmp_path / "live"
    proc = subprocess.Popen(
        [
            *CLI,
            "run",
            *SMALL,
            "--clock",
            "realtime",
            "--realtime-scale",
            "25",
            "--view",
            "--port",
            str(port),
            "--out",
            str(out),
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # A realtime run on a loaded machine (CI shares its cores) can take minutes of wall time;
        # the run's own watchdog and patience bound it, so the page waits as long as they do.
        got = asyncio.run(
            _read(f"ws://127.0.0.1:{port}/ws", lambda g: g and g[-1]["type"] == "end", limit=240)
        )
    except TimeoutError:
        proc.kill()
        _stdout, stderr = proc.communicate(timeout=30)
        pytest.fail(f"no end frame within 240 s; the run said: {stderr[-2000:]}")
    finally:
        if proc.returncode is None:  # not yet read (the page saw the end, or failed otherwise)
            _stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 0, stderr
    assert f"live view: http://127.0.0.1:{port}/" in stderr
    assert got[0]["type"] == "hello" and got[0]["mode"] == "live"
    assert got[0]["scene"]["robots"] == 4 and len(got[0]["scene"]["polygons"]) == 9
    frames = [g for g in got if g["type"] == "frame"]
    assert len(frames) >= 5
    times = [f["t"] for f in frames]
    assert times == sorted(times) and times[-1] > times[0]
    assert all(len(f["robots"]) == 4 for f in frames)
    # The paths the page was sent add up to the robots' whole paths (the last frame comes
    # after the run, so every arrival is in).
    paths: dict[int, list[Any]] = {r: list(flat) for r, _first, flat in got[0]["paths"]}
    for f in frames:
        for rid, first, flat in f["paths"]:
            paths.setdefault(rid, [])
            del paths[rid][2 * first :]
            paths[rid].extend(flat)
    metrics = json.loads((out / "metrics.json").read_text())
    xy = got[0]["scene"]["vertices"]
    for rid, flat in paths.items():
        verts = flat[1::2]
        length = sum(
            ((xy[2 * b] - xy[2 * a]) ** 2 + (xy[2 * b + 1] - xy[2 * a + 1]) ** 2) ** 0.5
            for a, b in itertools.pairwise(verts)
        )
        assert length == pytest.approx(metrics["robot_distance"][rid], rel=1e-6)


def test_the_replay_page_plays_and_seeks(run_dir: Path) -> None:
    port = free_port()
    proc = subprocess.Popen(
        [*CLI, "view", str(run_dir), "--no-browser", "--port", str(port), "--frames", "100"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    metrics = json.loads((run_dir / "metrics.json").read_text())
    target = metrics["execution_time"] / 2

    def seeked(g: list[dict[str, Any]]) -> bool:
        return (
            any(x["type"] == "player" and not x["playing"] and x["t"] == target for x in g)
            and g[-1]["type"] == "frame"
            and abs(g[-1]["t"] - target) <= metrics["execution_time"] / 99
        )

    try:
        got = asyncio.run(
            _read(
                f"ws://127.0.0.1:{port}/ws",
                seeked,
                commands=[
                    "not json",
                    "[1, 2]",
                    *[{"cmd": "speed", "value": "fast"}] * 20,
                    {"cmd": "seek", "t": float("nan")},
                    {"cmd": "pause"},
                    {"cmd": "seek", "t": target},
                ],
            )
        )
        asyncio.run(_check_http(port))
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    assert got[0]["type"] == "hello" and got[0]["mode"] == "replay"
    assert got[0]["frames"] == 100 and got[0]["t_end"] == pytest.approx(metrics["execution_time"])


async def _check_http(port: int) -> None:
    async with aiohttp.ClientSession() as http:
        async with http.get(f"http://127.0.0.1:{port}/") as r:
            assert r.status == 200 and '<canvas id="world"' in await r.text()
        for name, kind in (("view.js", "text/javascript"), ("view.css", "text/css")):
            async with http.get(f"http://127.0.0.1:{port}/static/{name}") as r:
                assert r.status == 200 and r.content_type == kind
        async with http.get(f"http://127.0.0.1:{port}/static/..%2Fview_cli.py") as r:
            assert r.status == 404
