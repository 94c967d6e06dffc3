"""final.png from the picture worker is the oracle's own picture, and never lost."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np
import pytest

from circumnav.deploy.sim import simulate
from circumnav.world import picture_worker
from circumnav.world.maps.generators import generate
from circumnav.world.picture import draw_picture, draw_run
from circumnav.world.picture_data import PictureData, picture_data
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
    assert worker._proc is None  # finished means stopped


def test_a_dead_worker_costs_only_time(data: PictureData, tmp_path: Path) -> None:
    worker = PictureWorker()
    worker._proc.kill()
    worker._proc.join()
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
    worker._proc.kill()  # it will never answer; only the CPU check can end the wait...
    worker._proc.join()
    worker._conn = _Silent()  # ...because this end never sees an EOF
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
    stopped = psutil.Process(worker._proc.pid)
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
