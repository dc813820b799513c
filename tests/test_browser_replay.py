"""The offline replay (`drake-hid run --html`) in a real browser: Debian's headless Chromium.

A 1 s `momentum_balance` run is recorded into Meshcat and exported with `StaticHtml()`; Chromium
opens the file from file:// (no server: the test's Meshcat is not reachable from the page's
origin, and the page makes no network request) and takes a screenshot. The robot is found by the
colours of its URDF materials ("limb" orange 0.85 0.55 0.15 and "torso" blue 0.15 0.25 0.55),
compared with a screenshot of the same scene with the robot hidden, so a blank, black or error
page fails.

The screenshots are kept under $DRAKE_HID_ARTIFACTS (default: pytest's tmp_path).
"""

import os
import pathlib
import signal
import subprocess

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.viz.meshcat_host import start_meshcat
from drake_hid.viz.replay import set_default_camera, write_replay_html

from conftest import require_tool

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
    "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=800,600"]
# No --virtual-time-budget: with the page's WebGL animation loop it made one screenshot in ten
# hang (Chromium 156), and the static page draws its scene by the load event without it. A
# browser that still hangs is killed (its whole process group) and started again, up to
# SCREENSHOT_ATTEMPTS times; the image each attempt gives is checked all the same.
SCREENSHOT_TIMEOUT_S = 60.0
SCREENSHOT_ATTEMPTS = 3
# Robot colours as hue windows [deg] with a saturation floor (the lit faces keep their hue).
LIMB_HUE_DEG = (25.0, 45.0)
TORSO_HUE_DEG = (212.0, 232.0)
SATURATION_MIN = 0.45
VALUE_MIN = 0.15
# At 800 x 600 the robot covers ~10^4 pixels in the default camera view.
MIN_ROBOT_PIXELS = 1500


@pytest.fixture(scope="module")
def meshcat():
    """One Meshcat for the module, on localhost (an ephemeral port)."""
    return start_meshcat(port=0)


def screenshot(chromium: str, html: pathlib.Path, png: pathlib.Path,
               profile: pathlib.Path) -> np.ndarray:
    """Renders `html` from file:// in headless Chromium (the program `chromium`); returns the
    RGB image (H, W, 3)."""
    command = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
               f"--screenshot={png}", html.resolve().as_uri()]
    stderr_file = profile.parent / f"{profile.name}_stderr.txt"
    for attempt in range(1, SCREENSHOT_ATTEMPTS + 1):
        png.unlink(missing_ok=True)
        # Output to a file, not a pipe: Chromium's crash handlers run in sessions of their own,
        # outlive a kill of the browser's group and would hold a pipe open.
        with open(stderr_file, "wb") as stderr:
            process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr,
                                       start_new_session=True)
            try:
                process.wait(timeout=SCREENSHOT_TIMEOUT_S)
                break
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
                print(f"chromium hung on {html.name} (attempt {attempt} of "
                      f"{SCREENSHOT_ATTEMPTS}, {SCREENSHOT_TIMEOUT_S:.0f} s); killed")
    else:
        raise AssertionError(f"chromium hung {SCREENSHOT_ATTEMPTS} times on {html}")
    output = stderr_file.read_text(errors="replace")
    assert process.returncode == 0 and png.is_file(), (
        f"chromium failed ({process.returncode}): {output[-2000:]}")
    return imread(png)[:, :, :3]


def robot_pixels(image: np.ndarray) -> dict:
    """Counts pixels of the robot's limb and torso colours."""
    hsv = rgb_to_hsv(np.clip(image, 0.0, 1.0))
    hue = 360.0 * hsv[..., 0]
    colourful = (hsv[..., 1] >= SATURATION_MIN) & (hsv[..., 2] >= VALUE_MIN)
    limb = colourful & (hue >= LIMB_HUE_DEG[0]) & (hue <= LIMB_HUE_DEG[1])
    torso = colourful & (hue >= TORSO_HUE_DEG[0]) & (hue <= TORSO_HUE_DEG[1])
    return {"limb": int(limb.sum()), "torso": int(torso.sum())}


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    directory = os.environ.get("DRAKE_HID_ARTIFACTS")
    if directory:
        path = pathlib.Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        return path
    return tmp_path_factory.mktemp("browser_replay")


def test_replay_html_shows_the_robot_in_headless_chromium(meshcat, artifacts, tmp_path):
    """The recorded replay, opened from file:// in headless Chromium, draws the robot.

    Property: the screenshot holds >= MIN_ROBOT_PIXELS (1500) pixels of each of the robot's two
    distinct colours (limb orange, torso blue; hue windows of 20 deg, saturation >= 0.45), and
    the same scene with the robot hidden holds fewer than a tenth of that; the image is not a
    blank page (its pixel standard deviation > 0.02). The file is self-contained: it loads no
    http(s) script.
    """
    chromium = require_tool("chromium", "chromium")
    scenario = load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 1.0}")
    meshcat.Delete()
    set_default_camera(meshcat)
    built = build_diagram(scenario, meshcat=meshcat, record=True)
    result = run_scenario(scenario, built=built)
    assert not result.summary["fell"]
    with_robot = write_replay_html(meshcat, artifacts / "replay_momentum_balance.html")
    html_text = with_robot.read_text()
    assert "<script src=\"http" not in html_text and "<script src='http" not in html_text

    meshcat.SetProperty("/drake/visualizer/sarcos", "visible", False)
    without_robot = write_replay_html(meshcat, tmp_path / "replay_without_robot.html")
    meshcat.SetProperty("/drake/visualizer/sarcos", "visible", True)

    image = screenshot(chromium, with_robot, artifacts / "replay_momentum_balance.png",
                       tmp_path / "p1")
    empty = screenshot(chromium, without_robot, artifacts / "replay_without_robot.png",
                       tmp_path / "p2")
    counts, empty_counts = robot_pixels(image), robot_pixels(empty)
    print(f"screenshot {artifacts / 'replay_momentum_balance.png'}: robot pixels {counts}, "
          f"robot hidden {empty_counts}")
    assert float(np.std(image)) > 0.02, "the screenshot is a blank page"
    for colour in ("limb", "torso"):
        assert counts[colour] >= MIN_ROBOT_PIXELS, (colour, counts)
        assert empty_counts[colour] < 0.1 * counts[colour], (colour, counts, empty_counts)
