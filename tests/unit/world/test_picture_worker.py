"""final.png from the picture worker is the oracle's own picture, and never lost."""

from __future__ import annotations

import contextlib
import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest

from circumnav.deploy.sim import simulate
from circumnav.world import picture_layers, picture_worker
from circumnav.world.maps.generators import generate
from circumnav.world.picture import draw_layered, draw_picture, draw_run
from circumnav.world.picture_data import PictureData, picture_data
from circumnav.world.picture_layers import layers
from circumnav.world.picture_worker import PictureWorker


@pytest.fixture(scope="module")
def data() -> PictureData:
    out: list = []
    simulate(generate("grid", obstacles=9, seed=0), "distinguishable", robots=5, session_out=out)
    return picture_data(out[0])


def test_the_worker_draws_the_same_bytes_as_the_oracle(data: PictureData, tmp_path: Path) -> None:
    draw_picture(data, tmp_path / "here.png")
    worker = PictureWorker()
    worker.draw(data, tmp_path / "there.png")
    worker.finish()
    assert (tmp_path / "there.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    assert all(c._proc is None for c in worker._children)  # finished means stopped


def test_a_dead_worker_costs_only_time(data: PictureData, tmp_path: Path) -> None:
    worker = PictureWorker()
    worker._children[0]._proc.kill()
    worker._children[0]._proc.join()
    worker.draw(data, tmp_path / "final.png")
    worker.finish()
    assert (tmp_path / "final.png").stat().st_size > 10_000


def test_a_starved_worker_is_given_up(
    data: PictureData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A worker that gets no CPU (idle priority on a busy machine) is noticed, not waited on.
    monkeypatch.setattr(picture_worker, "STARVED_AFTER", 0.3)
    monkeypatch.setattr(picture_worker, "_cpu_seconds", lambda _pid: 1.0)  # never any more
    monkeypatch.setattr(picture_worker, "_foreground", lambda _pid=0: None)
    worker = PictureWorker()
    child = worker._children[0]
    child._proc.kill()  # it will never answer; only the CPU check can end the wait...
    child._proc.join()
    child._conn = _Silent()  # type: ignore[assignment]  # ...because this end never sees an EOF
    worker.draw(data, tmp_path / "final.png")
    started = time.monotonic()
    worker.finish(patience=60.0)
    assert time.monotonic() - started < 30.0  # given up for starving, not for patience
    assert (tmp_path / "final.png").exists()


class _Silent:
    def send(self, _msg: object) -> None:
        pass

    def poll(self, timeout: float) -> bool:
        time.sleep(timeout)
        return False

    def close(self) -> None:
        pass


def test_draw_run_is_gathering_then_drawing(data: PictureData, tmp_path: Path) -> None:
    out: list = []
    simulate(generate("grid", obstacles=9, seed=0), "distinguishable", robots=5, session_out=out)
    draw_run(out[0], tmp_path / "a.png")
    draw_picture(picture_data(out[0]), tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_a_large_hand_over_to_a_stopped_worker_never_blocks_the_oracle(
    data: PictureData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # An interrupted long run's paths make megabytes; a pipe takes them only as fast as the
    # worker reads. The oracle must go on at once (its metrics, its recording), and a worker
    # that never reads (stopped here, as a starved idle process is) is given up.
    import dataclasses

    import psutil

    monkeypatch.setattr(picture_worker, "STARVED_AFTER", 0.5)
    big = dataclasses.replace(data, paths=[(0, np.zeros((2_000_000, 2)))])  # 32 MB
    worker = PictureWorker()
    stopped = psutil.Process(worker._children[0]._proc.pid)
    stopped.suspend()
    try:
        started = time.monotonic()
        worker.draw(big, tmp_path / "final.png")
        assert time.monotonic() - started < 1.0  # handed to a thread, not written here
        worker.finish(patience=60.0)
        assert (tmp_path / "final.png").exists()
    finally:
        with contextlib.suppress(psutil.Error):
            stopped.resume()
        worker.close()


# ---- layers: a long run's picture drawn by two workers side by side


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGBA")).astype(int)


def test_layers_split_the_robots_in_order(data: PictureData) -> None:
    for parts in (2, 3, len(data.paths)):
        split = layers(data, parts)
        assert [layer.bottom for layer in split] == [True] + [False] * (parts - 1)
        assert [layer.top for layer in split] == [False] * (parts - 1) + [True]
        ids = [i for layer in split for i, _ in layer.data.paths]
        assert ids == [i for i, _ in data.paths]  # each robot once, in robot order


def test_two_workers_draw_the_picture_in_layers(
    data: PictureData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(picture_layers, "LAYERED_POINTS", 0)
    worker = PictureWorker(cores=2)
    worker.draw(data, tmp_path / "layered.png")
    worker.finish()
    assert all(c._proc is None for c in worker._children)
    draw_layered(data, tmp_path / "here.png", 2)
    assert (tmp_path / "layered.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    # The same picture as drawn at once, up to the rounding of stacked 8-bit layers.
    draw_picture(data, tmp_path / "once.png")
    diff = np.abs(_pixels(tmp_path / "layered.png") - _pixels(tmp_path / "once.png")).max(axis=2)
    assert diff.shape == (880, 880)
    assert (diff > 3).mean() < 0.001
    assert diff.mean() < 0.05
    # and not a blank or a partial one: what the layers show differs from the map alone
    empty = dataclasses.replace(data, paths=[], markers=[], start_markers=[], ends=[])
    draw_picture(empty, tmp_path / "map.png")
    assert (
        np.abs(_pixels(tmp_path / "map.png") - _pixels(tmp_path / "once.png")).max(axis=2) > 3
    ).sum() > 1000


def test_a_dead_layer_worker_costs_only_time(
    data: PictureData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(picture_layers, "LAYERED_POINTS", 0)
    worker = PictureWorker(cores=2)
    started = picture_worker._Child

    def dead_on_arrival() -> picture_worker._Child:
        child = started()
        child._proc.kill()
        child._proc.join()
        return child

    monkeypatch.setattr(picture_worker, "_Child", dead_on_arrival)  # the one started at the end
    worker.draw(data, tmp_path / "final.png")
    worker.finish()
    draw_layered(data, tmp_path / "here.png", 2)
    assert (tmp_path / "final.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_short_paths_are_drawn_at_once_by_one_worker(data: PictureData, tmp_path: Path) -> None:
    worker = PictureWorker(cores=2)
    worker.draw(data, tmp_path / "final.png")
    worker.finish()
    draw_picture(data, tmp_path / "here.png")
    assert (tmp_path / "final.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_the_oracle_never_imports_the_drawing_code(tmp_path: Path) -> None:
    # Importing matplotlib costs the oracle half a second at the end of every run, which is
    # why a worker draws: handing over, splitting and stacking must not import it either.
    import subprocess
    import sys

    probe = f"""
import sys
from pathlib import Path
from circumnav.world.maps.generators import generate
from circumnav.world.picture_data import PictureData
from circumnav.world.picture_worker import PictureWorker
if __name__ == "__main__":
    data = PictureData(map=generate("grid", obstacles=4, seed=0), title="t", n_robots=0,
                       start=(0.0, 0.0))
    worker = PictureWorker(cores=2)
    worker.draw(data, Path({str(tmp_path / "final.png")!r}))
    worker.finish()
    print("matplotlib" in sys.modules)
"""
    script = tmp_path / "probe.py"
    script.write_text(probe)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
    assert (tmp_path / "final.png").read_bytes()[:4] == b"\x89PNG"
