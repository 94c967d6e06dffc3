"""The live view in a real browser: headless Chromium (Debian's, driven by Playwright) loads the
page of a short run and the test asserts on what a person sees.

* replay (``circumnav view``): the canvas has obstacle-coloured pixels inside every obstacle and
  none outside the map; the virtual time advances while it plays; the robot counter reaches
  "finished 8" at the end; a seek to half-time shows half-time;
* live (``circumnav run --view``): the virtual time and the frame counter advance while the
  run goes, and the page says when the run is over.

The replay screenshot is kept as ``docs/figures/view.png`` when ``CIRCUMNAV_WRITE_FIGURES=1``.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from circumnav.deploy.launch import free_port

pytestmark = pytest.mark.integration

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
OBSTACLE = (96, 104, 120)  # the page's obstacle fill, rgb(96, 104, 120)
CLI = [sys.executable, "-m", "circumnav.deploy.cli"]
RUN = ["--generate", "grid", "--obstacles", "16", "--robots", "8", "--robots-per-process", "4"]
FIGURE = Path(__file__).resolve().parents[2] / "docs" / "figures" / "view.png"


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=CHROMIUM,
            args=FLAGS,
            viewport={"width": 1280, "height": 820},
            device_scale_factor=1,
        )
        try:
            yield context
        finally:
            context.close()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("browser") / "run"
    res = subprocess.run(
        [*CLI, "run", *RUN, "--seed", "4", "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert res.returncode == 0, res.stderr
    return out


def serve(args: list[str], port: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*CLI, *args, "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def open_page(browser: Any, port: int, mode: str) -> Any:
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    deadline = time.monotonic() + 60
    while True:
        try:
            page.goto(f"http://127.0.0.1:{port}/")
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)
    page.wait_for_function(
        f"document.getElementById('mode').textContent === '{mode}'", timeout=60_000
    )
    page.errors = errors
    return page


def shown_time(page: Any) -> float:
    match = re.fullmatch(r"t = ([0-9.]+)", page.inner_text("#time"))
    assert match, page.inner_text("#time")
    return float(match.group(1))


def pixel(png: bytes, x: float, y: float) -> tuple[int, int, int]:
    from PIL import Image

    img = Image.open(io.BytesIO(png)).convert("RGB")
    return img.getpixel((round(x), round(y)))  # type: ignore[return-value]


def near(a: tuple[int, int, int], b: tuple[int, int, int], tol: int = 4) -> bool:
    return all(abs(p - q) <= tol for p, q in zip(a, b, strict=True))


def test_the_replay_page_shows_the_map_plays_and_seeks(browser: Any, run_dir: Path) -> None:
    port = free_port()
    server = serve(["view", str(run_dir), "--no-browser", "--frames", "300"], port)
    try:
        page = open_page(browser, port, "replay")
        metrics = json.loads((run_dir / "metrics.json").read_text())
        t_end = metrics["execution_time"]
        # What is drawn: obstacle colour inside every obstacle, white outside the map.
        page.wait_for_function("window.circumnavView.frame !== null")
        png = page.locator("#world").screenshot()
        obstacles = json.loads((run_dir / "map.json").read_text())["obstacles"]
        assert len(obstacles) == 16
        for ring in obstacles:
            cx = sum(p[0] for p in ring) / len(ring)
            cy = sum(p[1] for p in ring) / len(ring)
            x, y = page.evaluate(f"window.circumnavView.toScreen({cx}, {cy})")
            assert near(pixel(png, x, y), OBSTACLE), (ring, pixel(png, x, y))
        assert pixel(png, 3, 3) == (255, 255, 255)
        # The virtual time advances while it plays.
        t1 = shown_time(page)
        page.wait_for_timeout(1500)
        t2 = shown_time(page)
        assert t2 > t1
        # Faster: the run plays to its end and the robot counter reaches "finished 8".
        page.select_option("#speed", "16")
        page.wait_for_function(
            "document.getElementById('robots').dataset.finished === '8'", timeout=30_000
        )
        assert shown_time(page) == pytest.approx(t_end, abs=0.1)
        # Seek to half-time (paused): the page shows that moment.
        page.evaluate(
            "() => { const s = document.getElementById('seek'); s.value = '500';"
            " s.dispatchEvent(new Event('input')); s.dispatchEvent(new Event('change')); }"
        )
        step = t_end / 299
        page.wait_for_function(
            f"Math.abs(window.circumnavView.frame.t - {t_end / 2}) <= {step + 1e-9}",
            timeout=10_000,
        )
        assert abs(shown_time(page) - t_end / 2) <= step + 0.05
        assert page.inner_text("#robots") != ""
        assert int(page.get_attribute("#robots", "data-finished")) < 8
        page.wait_for_timeout(300)
        shot = page.screenshot()
        assert not page.errors, page.errors
        if os.environ.get("CIRCUMNAV_WRITE_FIGURES"):
            FIGURE.write_bytes(shot)
    finally:
        server.terminate()
        server.communicate(timeout=30)


def test_the_live_page_follows_the_run(browser: Any, tmp_path: Path) -> None:
    port = free_port()
    out = tmp_path / "live"
    run = serve(
        [
            "run",
            *RUN,
            "--clock",
            "realtime",
            "--realtime-scale",
            "15",
            # Short patience: a realtime run under load can miss a rendezvous (or lose an agent
            # process's link); the default's 800 virtual s would be 53 wall s per wait here.
            "--wait-timeout",
            "30",
            "--view",
            "--out",
            str(out),
            "--quiet",
        ],
        port,
    )
    try:
        page = open_page(browser, port, "live")
        page.wait_for_function("window.circumnavView.frames >= 3", timeout=30_000)
        t1, frames1 = shown_time(page), page.evaluate("window.circumnavView.frames")
        page.wait_for_timeout(1500)
        t2, frames2 = shown_time(page), page.evaluate("window.circumnavView.frames")
        assert t2 > t1 and frames2 > frames1
        assert re.match(r"robots 8 · ", page.inner_text("#robots"))
        page.wait_for_function(
            "document.getElementById('status').textContent.startsWith('the run is over')",
            timeout=120_000,
        )
        assert not page.errors, page.errors
    finally:
        _, stderr = run.communicate(timeout=120)
    assert run.returncode == 0, stderr


def test_chromium_is_what_ci_installs() -> None:
    if os.environ.get("CI"):
        assert shutil.which("chromium") == CHROMIUM
