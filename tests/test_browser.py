"""The Rerun web viewer in a real headless Chromium: served traces are drawn, not a blank canvas."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from conftest import run_command, scenario_copy
from ports import free_port_pair, listening_addresses

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
SCREENSHOT = os.environ.get("SERVO_ENERGY_SCREENSHOT")  # set to write docs/rerun_viewer.png
from servo_energy.rerun_log import SIGNALS  # noqa: E402

COLOURS = (
    np.array(sorted({c for *_, c in SIGNALS if len(set(c)) > 1})) / 255.0
)  # the series' colours, not grey

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists() and not os.environ.get("CI"),
    reason="Debian's chromium is not installed here (.ci/run installs it; CI never skips)",
)


def test_served_sweep_is_drawn_in_headless_chromium(fmus: Path, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    scenario = scenario_copy(
        tmp_path, "cartesian_trapezoidal_test_T", ("start = 0.7", "start = 1.2"), ("stop = 2.0", "stop = 1.6")
    )
    port = free_port_pair()
    server = subprocess.Popen(
        run_command(scenario, fmus, "--rerun", "serve", str(port)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = ""
        deadline = time.monotonic() + 120
        assert server.stderr is not None
        while time.monotonic() < deadline:  # wait for the sweep to finish streaming
            line = server.stderr.readline()
            if "Rerun web viewer listening on" in line:
                assert "listening on 127.0.0.1 at" in line  # loopback unless --host says otherwise
                url = line.split(" at ", 1)[1].strip()
            if "still serving" in line:
                break
            assert server.poll() is None, server.stderr.read()
        assert url.startswith(f"http://127.0.0.1:{port}/")
        assert listening_addresses(port) == {"127.0.0.1"} == listening_addresses(port + 1)  # loopback only
        shot = tmp_path / "viewer.png"
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=CHROMIUM,
                args=[
                    "--no-sandbox",
                    "--use-gl=angle",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--no-first-run",
                ],
            )
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            drawn = colours = 0
            for _ in range(60):  # the viewer (wasm) loads, connects, then draws
                time.sleep(1.0)
                page.screenshot(path=str(shot))
                pixels = image.imread(str(shot))[..., :3].reshape(-1, 1, 3)
                matches = np.all(np.abs(pixels - COLOURS) < 0.06, axis=-1)  # pixel x colour
                drawn, colours = int(np.sum(matches.any(axis=-1))), int(np.sum(matches.sum(axis=0) >= 20))
                # the welcome page shows ~55 such pixels, the loading screen none; curves of several
                # views in several series colours are what "drawn" means here
                if drawn > 600 and colours >= 4:
                    break
            browser.close()
        assert page.url.startswith(f"http://127.0.0.1:{port}/")
        assert drawn > 600 and colours >= 4, f"{drawn} pixels in {colours} series colours drawn"
        if SCREENSHOT:
            shutil.copy(shot, SCREENSHOT)
    finally:
        server.terminate()
        server.wait(timeout=30)
