"""The browser app in a real browser: Debian's chromium driven by Selenium, nothing downloaded.

The app runs under uvicorn in a background thread on a free loopback port. The test loads the
page, runs the passive knee test, checks that the animation advances and that the charts hold
the run's data, changes a parameter and sees the result change, enters a bad value and sees the
API's message next to the field (the page keeps animating), then runs the arm's active test and
checks the displayed M(q) against the model, then loads the two-angle knee's swing
(knee-spherical-swing) and checks that both views draw the shank where its theta and phi put it,
from any view angle, with M(theta) of the course's and of a rigid table, and finally edits the
muscle list of knee-cocontraction (adds a third muscle, removes two, one bad value) and loads
elbow-fes-flexion, checking that the force and activation charts hold one line per muscle, named
after it, with the API's columns; and runs the Optimise panel (a short knee reach and hold) beside
the PID. Screenshots are kept in ``artifacts/gui/``.

Skipped (with the reason) when /usr/bin/chromium, /usr/bin/chromedriver or selenium is missing;
install them with ``apt-get install chromium chromium-driver`` and the test extra.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts" / "gui"
#: With ``--dist loadgroup`` (make test) these run on one worker with the app's soak test, which
#: times its answers (tests/test_app.py), so that chromium never draws beside it.
pytestmark = pytest.mark.xdist_group("loaded-server")

if not CHROMIUM.exists() or not CHROMEDRIVER.exists():
    pytest.skip(f"needs {CHROMIUM} and {CHROMEDRIVER} (apt-get install chromium chromium-driver)",
                allow_module_level=True)
webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (the test extra)")

from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402

from limbsim.app.api import create_app  # noqa: E402
from limbsim.app.payloads import decode_series  # noqa: E402
from limbsim.app.server import warm_up  # noqa: E402
from limbsim.model.chain import build_chain, build_spherical_knee  # noqa: E402
from limbsim.model.subject import Subject  # noqa: E402

HEADLESS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--window-size=1500,1100")


@pytest.fixture(scope="module")
def base_url() -> Iterator[str]:
    """The app under uvicorn in a thread, on a socket bound to a free loopback port."""
    import uvicorn

    warm_up()
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(), log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30.0
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10.0)
        sock.close()


@pytest.fixture(scope="module")
def downloads(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("downloads")


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory, downloads: Path) -> Iterator[Any]:
    os.environ.setdefault("SE_OFFLINE", "true")  # never let Selenium Manager fetch anything
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in HEADLESS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                              "download.prompt_for_download": False})
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=options)
    driver.set_script_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


def wait_for(condition: Callable[[], Any], timeout: float = 20.0, what: str = "") -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def state(driver: Any, name: str) -> Any:
    return driver.execute_script(f"return window.limbsim.state.{name};")


def chart_y(driver: Any, chart: str, trace: int = 0) -> np.ndarray:
    values = driver.execute_script(
        "return Array.from(window.limbsim.plot(arguments[0]).data[arguments[1]].y);", chart, trace)
    return np.array(values, dtype=float)


def set_field(driver: Any, key: str, text: str) -> None:
    """Type over a parameter field's text and leave it: one change event, which runs the test
    again (WebDriver's clear() would fire a change of its own, with the field empty)."""
    field = driver.find_element(By.CSS_SELECTOR, f'[data-key="{key}"]')
    field.send_keys(Keys.CONTROL, "a")
    field.send_keys(text, Keys.TAB)
    assert field.get_attribute("value") == text


def run_count_after(driver: Any, action: Callable[[], None]) -> int:
    """The run count once ``action``'s run has come back: a run of a structure no run has
    compiled yet (a third muscle, say) waits for its kernels, a minute or more on a cold cache."""
    before = state(driver, "runCount")
    action()
    return int(wait_for(lambda: (n := state(driver, "runCount")) > before and n, timeout=300.0,
                        what="a new run"))


def console_errors(driver: Any) -> list[dict[str, Any]]:
    """The browser console's errors, but for the 422 answers the bad value asks for."""
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"
            and not (e["source"] == "network" and "status of 422" in e["message"])]


def open_page(driver: Any, base_url: str) -> None:
    driver.get(f"{base_url}/")
    wait_for(lambda: driver.execute_script("return Boolean(window.limbsim && window.limbsim.state.ready)"),
             what="the page")


def screenshot(driver: Any, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    driver.save_screenshot(str(path))
    assert path.stat().st_size > 10_000
    return path


def test_knee_passive_test_in_the_browser(browser: Any, base_url: str) -> None:
    driver = browser
    open_page(driver, base_url)
    assert driver.find_element(By.ID, "model").get_attribute("value") == "knee"

    # the passive knee test
    run_count_after(driver, lambda: driver.find_element(By.ID, "run-passive").click())
    assert "passive test completed" in driver.find_element(By.ID, "status").text
    assert "current" in driver.find_element(By.ID, "run-passive").get_attribute("class")

    # the animation advances on its own
    frames, t0 = state(driver, "frames"), state(driver, "simTime")
    time.sleep(0.6)
    assert state(driver, "frames") >= frames + 5 and state(driver, "simTime") != t0

    # the charts hold the run's data: the same samples the API gives for the same scenario
    scenario = driver.execute_script("return window.limbsim.state.lastScenario;")
    reference = httpx.post(f"{base_url}/api/simulate", json=scenario, timeout=30).json()
    knee = decode_series(reference["columns"]["knee_deg"])
    assert state(driver, "run.samples.sent") == knee.shape[0] == reference["samples"]["sent"]
    np.testing.assert_array_equal(chart_y(driver, "angles"), knee)
    np.testing.assert_array_equal(chart_y(driver, "velocities"),
                                  decode_series(reference["columns"]["knee_vel_deg_s"]))
    panels = driver.execute_script(
        "return Array.from(document.querySelectorAll('#charts .plot'), d => d.id);")
    assert panels == ["chart-angles", "chart-velocities", "chart-torques-knee", "chart-energy"]
    matrix_form = wait_for(lambda: driver.find_element(By.ID, "matrix-form").text,
                           what="the matrix form")
    assert "Named constants" in matrix_form and "mgL_2" in matrix_form
    screenshot(driver, "knee-passive.png")

    # a parameter change runs again and changes the result
    run_count_after(driver, lambda: set_field(driver, "joints.knee.passive.c", "3"))
    damped = chart_y(driver, "angles")
    assert damped.shape == knee.shape and np.max(np.abs(damped - knee)) > 5.0
    assert driver.execute_script("return window.limbsim.state.lastScenario.joints.knee.passive.c;") == 3

    # a bad value: the API's message next to the field, no run, the page keeps animating
    runs, errors = state(driver, "runCount"), state(driver, "errorCount")
    set_field(driver, "subject.height_m", "172")
    wait_for(lambda: state(driver, "errorCount") > errors, what="the error message")
    message = driver.find_element(By.CSS_SELECTOR, '[data-error-for="subject.height_m"]').text
    assert "subject.height_m = 172" in message and "0.5 to 2.5 m" in message
    assert "centimetres" in message
    label = driver.find_element(By.CSS_SELECTOR, '[data-key="subject.height_m"]').find_element(By.XPATH, "..")
    assert "invalid" in label.get_attribute("class")
    assert state(driver, "runCount") == runs
    np.testing.assert_array_equal(chart_y(driver, "angles"), damped)  # the last run stays
    frames = state(driver, "frames")
    time.sleep(0.3)
    assert state(driver, "frames") > frames
    screenshot(driver, "knee-bad-value.png")

    # fixing it clears the message
    run_count_after(driver, lambda: set_field(driver, "subject.height_m", "1.72"))
    assert driver.find_element(By.CSS_SELECTOR, '[data-error-for="subject.height_m"]').text == ""

    # the 3D view follows its controls
    driver.execute_script("const s = document.getElementById('yaw'); s.value = '90';"
                          "s.dispatchEvent(new Event('input'));")
    assert driver.execute_script("return window.limbsim.state.view.yaw;") == 90

    assert console_errors(driver) == []


def test_arm_active_test_shows_m_of_q(browser: Any, base_url: str, downloads: Path) -> None:
    driver = browser
    if not driver.current_url.startswith(base_url):  # run on its own
        open_page(driver, base_url)

    def choose_arm() -> None:
        driver.execute_script("const m = document.getElementById('model'); m.value = 'arm';"
                              "m.dispatchEvent(new Event('change'));")

    run_count_after(driver, choose_arm)
    wait_for(lambda: state(driver, "model") == "arm" and "completed" in driver.find_element(
        By.ID, "status").text, what="the arm's passive run")
    run_count_after(driver, lambda: driver.find_element(By.ID, "run-active").click())
    assert state(driver, "mode") == "active"
    targets = driver.execute_script(
        "return window.limbsim.plot('angles').data.map(d => d.name);")
    assert targets == ["shoulder", "elbow", "wrist", "shoulder target", "elbow target", "wrist target"]

    # pause at a time, then compare the displayed M(q) with the model's M at that pose
    # stop the animation and seek with the scrubber, as a user would, so that the displayed
    # time is known exactly whatever the machine's load
    driver.execute_script("window.limbsim.state.playing = false;"
                          "const s = document.getElementById('scrubber'); s.value = '2.5';"
                          "s.dispatchEvent(new Event('input'));")
    shown = wait_for(lambda: (driver.find_element(By.ID, "mass-time").text == "2.500") and "2.500",
                     what="the scrubbed time")
    cells = driver.execute_script(
        "return Array.from(document.querySelectorAll('#mass-matrix tbody tr'),"
        " r => Array.from(r.cells).slice(1).map(c => Number(c.textContent)));")
    shown_t = float(shown)
    scenario = driver.execute_script("return window.limbsim.state.lastScenario;")
    reference = httpx.post(f"{base_url}/api/simulate", json=scenario, timeout=30).json()
    t = decode_series(reference["columns"]["time_s"])
    theta = [np.interp(shown_t, t, decode_series(s)) for s in reference["geometry"]["segment_angles_rad"]]
    chain = build_chain("arm", Subject(70.0, 1.72), "course", 9.81)
    np.testing.assert_allclose(np.array(cells), chain.mass_matrix(np.array(theta)), rtol=2e-3)
    driver.execute_script("const s = document.getElementById('yaw'); s.value = '35';"
                          "s.dispatchEvent(new Event('input'));")
    screenshot(driver, "arm-active.png")

    # the downloads: the scenario as TOML and the run's full-resolution CSV
    driver.find_element(By.ID, "download-toml").click()
    toml = wait_for(lambda: next(iter(downloads.glob("arm-passive-normal-active.toml")), None),
                    what="the TOML download")
    assert tomllib.loads(toml.read_text())["joints"]["shoulder"]["active"]["kp"] == 227.0
    driver.find_element(By.ID, "download-csv").click()
    csv = wait_for(lambda: next(iter(downloads.glob("arm-passive-normal-active.csv")), None),
                   what="the CSV download")
    wait_for(lambda: len(csv.read_text().splitlines()) == 1 + reference["samples"]["saved"],
             what="the whole CSV")
    assert csv.read_text().startswith("time_s,shoulder_deg,shoulder_vel_deg_s,")

    assert console_errors(driver) == []


def rotate(p: np.ndarray, yaw: float, pitch: float, roll: float) -> tuple[float, float, float]:
    """limb.js rotate(): world (X anterior, Y lateral, Z up) -> view (right, depth, up), deg."""
    cy, sy = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    cp, sp = math.cos(math.radians(pitch)), math.sin(math.radians(pitch))
    cr, sr = math.cos(math.radians(roll)), math.sin(math.radians(roll))
    x, y, z = p
    x1, y1 = x * cy - y * sy, x * sy + y * cy
    y2, z2 = y1 * cp - z * sp, y1 * sp + z * cp
    return x1 * cr + z2 * sr, y2, -x1 * sr + z2 * cr


def test_a_tilted_thigh_is_edited_run_and_drawn(browser: Any, base_url: str) -> None:
    """The knee form's thigh angle goes into the run's scenario and geometry (base angle
    pi/2 + thigh), and the page draws it (artifacts/gui/knee-thigh-25.png)."""
    driver = browser
    open_page(driver, base_url)
    run_count_after(driver, lambda: driver.find_element(By.ID, "run-passive").click())
    run_count_after(driver, lambda: set_field(driver, "environment.thigh_deg", "25"))
    assert driver.execute_script(
        "return window.limbsim.state.lastScenario.environment.thigh_deg;") == 25
    assert state(driver, "run.geometry.base_rad") == pytest.approx(math.pi / 2 + math.radians(25))
    assert console_errors(driver) == []
    screenshot(driver, "knee-thigh-25.png")


def pixel(driver: Any, canvas: str, xy: np.ndarray) -> np.ndarray:
    """The RGB of canvas ``canvas`` at CSS pixel ``xy``."""
    rgba = driver.execute_script(
        "const c = document.getElementById(arguments[0]); const r = window.devicePixelRatio || 1;"
        "return Array.from(c.getContext('2d').getImageData(Math.round(arguments[1] * r),"
        " Math.round(arguments[2] * r), 1, 1).data);", canvas, float(xy[0]), float(xy[1]))
    return np.array(rgba[:3], dtype=float)


SHANK = np.array([0x35, 0x66, 0xB0], dtype=float)  # limb.js SEGMENT_COLOURS[0]


def assert_shank_along(driver: Any, canvas: str, knee: np.ndarray, ankle: np.ndarray,
                       com: np.ndarray) -> None:
    """The shank's colour along knee -> ankle (clear of the knee, COM and ankle dots), and not
    along its mirror image through the knee."""
    dots = (knee, com, ankle)
    checked = 0
    for f in np.linspace(0.05, 0.95, 19):
        at = knee + f * (ankle - knee)
        if min(np.hypot(*(at - d)) for d in dots) < 7.5:
            continue
        assert np.max(np.abs(pixel(driver, canvas, at) - SHANK)) < 30, (canvas, f, at)
        mirror = knee - f * (ankle - knee)
        assert np.max(np.abs(pixel(driver, canvas, mirror) - SHANK)) > 30, (canvas, f, mirror)
        checked += 1
    assert checked >= 4, (canvas, knee, ankle)


def test_knee_spherical_swing_draws_the_shank_where_the_physics_says(browser: Any, base_url: str) -> None:
    driver = browser
    if not driver.current_url.startswith(base_url):  # run on its own
        open_page(driver, base_url)

    def choose(model: str) -> None:
        driver.execute_script("const m = document.getElementById('model'); m.value = arguments[0];"
                              "m.dispatchEvent(new Event('change'));", model)

    run_count_after(driver, lambda: choose("knee-spherical"))
    wait_for(lambda: state(driver, "run.model") == "knee-spherical" and "completed" in driver.find_element(
        By.ID, "status").text, what="the two-angle knee's run")
    assert driver.find_element(By.ID, "preset").get_attribute("value") == "knee-spherical-swing"
    assert driver.find_element(By.ID, "run-active").get_attribute("disabled") is not None

    # it plays: frames advance and the 3D view draws each new time
    frames, drawn = state(driver, "frames"), state(driver, "drawn3d.time")
    time.sleep(0.5)
    assert state(driver, "frames") >= frames + 5 and state(driver, "drawn3d.time") != drawn

    # the charts: theta, phi (its own panel: it counts turns), their rates, energy, L_z
    scenario = driver.execute_script("return window.limbsim.state.lastScenario;")
    reference = httpx.post(f"{base_url}/api/simulate", json=scenario, timeout=30).json()
    columns = {name: decode_series(v) for name, v in reference["columns"].items()}
    panels = driver.execute_script(
        "return Array.from(document.querySelectorAll('#charts .plot'), d => d.id);")
    assert panels == ["chart-angles", "chart-azimuth", "chart-velocities", "chart-energy", "chart-momentum"]
    np.testing.assert_array_equal(chart_y(driver, "angles"), columns["theta_deg"])
    np.testing.assert_array_equal(chart_y(driver, "azimuth"), columns["phi_deg"])

    # stop at a saved sample's time and compare the drawn shank with theta and phi there
    shown_t = 2.4
    driver.execute_script("window.limbsim.state.playing = false;"
                          "const s = document.getElementById('scrubber'); s.value = arguments[0];"
                          "s.dispatchEvent(new Event('input'));", str(shown_t))
    wait_for(lambda: driver.find_element(By.ID, "mass-time").text == f"{shown_t:.3f}",
             what="the scrubbed time")
    t = columns["time_s"]
    th, ph = (math.radians(float(np.interp(shown_t, t, columns[c])))
              for c in ("theta_deg", "phi_deg"))
    assert th > math.radians(15.0)  # away from the vertical, so the shank's direction shows
    length = reference["geometry"]["segments"][0]["length_m"]
    e = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), -math.cos(th)])
    model = build_spherical_knee(Subject(70.0, 1.72), "course", 9.8)
    assert length == model.segment.length_m
    com_m = reference["geometry"]["com_distance_m"]

    def check_views(yaw: float, pitch: float, roll: float) -> None:
        d3 = wait_for(lambda: (d := state(driver, "drawn3d"))["time"] == pytest.approx(shown_t) and d,
                      what="the 3D view at the scrubbed time")
        np.testing.assert_allclose(d3["ankle_m"], length * e, atol=1e-6)
        right, _, up = rotate(length * e, yaw, pitch, roll)
        knee_px = np.array(d3["centre"])
        ankle_px = knee_px + d3["scale"] * np.array([right, -up])
        np.testing.assert_allclose(d3["knee"], knee_px, atol=1e-9)
        np.testing.assert_allclose(d3["ankle"], ankle_px, atol=1e-6)
        com_px = knee_px + d3["scale"] * com_m / length * np.array([right, -up])
        np.testing.assert_allclose(d3["com"], com_px, atol=1e-6)
        assert_shank_along(driver, "limb3d", knee_px, ankle_px, com_px)
        d2 = state(driver, "drawn2d")
        side = np.array(d2["origin"]) + d2["scale"] * length * np.array([e[0], -e[2]])
        np.testing.assert_allclose(d2["ankle"], side, atol=1e-6)
        knee_2d = np.array(d2["origin"])
        assert_shank_along(driver, "limb2d", knee_2d, side, knee_2d + com_m / length * (side - knee_2d))

    check_views(35, 20, 0)
    screenshot(driver, "knee-spherical.png")
    # the view's controls still turn it
    for axis, value in (("yaw", "120"), ("pitch", "-25"), ("roll", "10")):
        driver.execute_script("const s = document.getElementById(arguments[0]); s.value = arguments[1];"
                              "s.dispatchEvent(new Event('input'));", axis, value)
    wait_for(lambda: state(driver, "drawn3d.time") == pytest.approx(shown_t)
             and driver.execute_script("return window.limbsim.state.view.roll;") == 10,
             what="the turned view")
    time.sleep(0.1)  # the frame after the last input
    check_views(120, -25, 10)

    # M(theta) at that time: the course's 2x2
    cells = driver.execute_script(
        "return Array.from(document.querySelectorAll('#mass-matrix tbody tr'),"
        " r => Array.from(r.cells).slice(1).map(c => Number(c.textContent)));")
    np.testing.assert_allclose(np.array(cells), model.mass_matrix(th), rtol=2e-3)

    # a rigid table: the 3x3 in (theta, phi, psi) and the shank's spin among the rates
    run_count_after(driver, lambda: driver.execute_script(
        "const f = document.querySelector('[data-key=\"subject.segments\"]'); f.value = 'winter';"
        "f.dispatchEvent(new Event('change', {bubbles: true}));"))
    rigid = build_spherical_knee(Subject(70.0, 1.72), "winter", 9.8)
    coordinates = 3 if getattr(rigid, "rigid", False) else 2
    driver.execute_script("window.limbsim.state.playing = false;"
                          "const s = document.getElementById('scrubber'); s.value = '1.2';"
                          "s.dispatchEvent(new Event('input'));")
    wait_for(lambda: driver.find_element(By.ID, "mass-time").text == "1.200", what="the scrubbed time")
    scenario = driver.execute_script("return window.limbsim.state.lastScenario;")
    reference = httpx.post(f"{base_url}/api/simulate", json=scenario, timeout=30).json()
    th = math.radians(float(np.interp(1.2, decode_series(reference["columns"]["time_s"]),
                                      decode_series(reference["columns"]["theta_deg"]))))
    cells = driver.execute_script(
        "return Array.from(document.querySelectorAll('#mass-matrix tbody tr'),"
        " r => Array.from(r.cells).slice(1).map(c => Number(c.textContent)));")
    assert np.array(cells).shape == (coordinates, coordinates)
    np.testing.assert_allclose(np.array(cells), rigid.mass_matrix(th), rtol=2e-3)
    if "spin_deg_s" in reference["columns"]:
        names = driver.execute_script("return window.limbsim.plot('velocities').data.map(d => d.name);")
        assert names == ["theta", "phi", "spin"]

    assert console_errors(driver) == []


def reference_columns(driver: Any, base_url: str) -> dict[str, np.ndarray]:
    """The columns the API answers for the page's last scenario."""
    scenario = driver.execute_script("return window.limbsim.state.lastScenario;")
    reference = httpx.post(f"{base_url}/api/simulate", json=scenario, timeout=30).json()
    return {name: decode_series(v) for name, v in reference["columns"].items()}


def muscle_names_in_form(driver: Any) -> list[str]:
    return driver.execute_script(
        "return Array.from(document.querySelectorAll('fieldset.muscle'),"
        " (f, k) => f.querySelector(`[data-key=\"muscles.${k}.name\"]`).value);")


def assert_muscle_charts(driver: Any, base_url: str, names: list[str]) -> None:
    """One force and one activation line per muscle, labelled with its name, holding the API's
    columns (prefixed with the name among several muscles, unprefixed for one)."""
    columns = reference_columns(driver, base_url)
    prefixes = [f"{n}_" for n in names] if len(names) > 1 else [""]
    for chart, suffix in (("muscle-force", "muscle_force_n"), ("activation", "activation_a")):
        shown = driver.execute_script(
            "return window.limbsim.plot(arguments[0]).data.map(d => d.name);", chart)
        assert shown == names, chart
        for k, prefix in enumerate(prefixes):
            np.testing.assert_array_equal(chart_y(driver, chart, k), columns[f"{prefix}{suffix}"])


def click_muscle_button(driver: Any, selector: str) -> None:
    button = driver.find_element(By.CSS_SELECTOR, selector)
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", button)
    button.click()


def test_muscle_list_edits_and_plots_each_muscle(browser: Any, base_url: str) -> None:
    from limbsim.model.muscles import MODELS

    driver = browser
    if not driver.current_url.startswith(base_url):  # run on its own
        open_page(driver, base_url)

    def choose(element: str, value: str) -> None:
        driver.execute_script("const m = document.getElementById(arguments[0]); m.value = arguments[1];"
                              "m.dispatchEvent(new Event('change'));", element, value)

    if state(driver, "model") != "knee":
        run_count_after(driver, lambda: choose("model", "knee"))
        wait_for(lambda: state(driver, "run.model") == "knee", what="the knee's run")
    presets = driver.execute_script(
        "return Array.from(document.getElementById('preset').options, o => o.value);")
    assert "knee-cocontraction" in presets and "elbow-fes-flexion" not in presets
    run_count_after(driver, lambda: choose("preset", "knee-cocontraction"))
    wait_for(lambda: state(driver, "lastScenario.muscles?.length") == 2, what="the two muscles' run")
    assert state(driver, "mode") == "active"

    # the form: both muscles, each with its fields and its own channel
    assert muscle_names_in_form(driver) == ["quadriceps", "hamstrings"]
    value = lambda key: driver.find_element(By.CSS_SELECTOR, f'[data-key="{key}"]').get_attribute("value")  # noqa: E731
    assert [value(f"muscles.{k}.direction") for k in (0, 1)] == ["-1", "1"]
    assert [value(f"muscles.{k}.stimulation.profile") for k in (0, 1)] == ["ramp", "step"]
    assert value("muscles.1.fmax_n") == "1000" and value("muscles.1.stimulation.onset_s") == "2.5"
    models = driver.execute_script(
        "return Array.from(document.querySelector('[data-key=\"muscles.0.model\"]').options, o => o.value);")
    assert models == list(MODELS)
    assert_muscle_charts(driver, base_url, ["quadriceps", "hamstrings"])
    screenshot(driver, "knee-cocontraction.png")

    # an edit of the second muscle's channel runs again with it
    run_count_after(driver, lambda: set_field(driver, "muscles.1.stimulation.amplitude", "0.4"))
    assert state(driver, "lastScenario.muscles[1].stimulation.amplitude") == 0.4
    assert_muscle_charts(driver, base_url, ["quadriceps", "hamstrings"])

    # add a third muscle: an extensor against the last one (the hamstrings, a flexor)
    run_count_after(driver, lambda: click_muscle_button(driver, "#add-muscle"))
    assert muscle_names_in_form(driver) == ["quadriceps", "hamstrings", "knee_extensor"]
    added = state(driver, "lastScenario.muscles[2]")
    assert added["joint"] == "knee" and added["direction"] == -1
    assert_muscle_charts(driver, base_url, ["quadriceps", "hamstrings", "knee_extensor"])

    # a bad value in it: the API's message at that field, the last run kept
    runs, errors = state(driver, "runCount"), state(driver, "errorCount")
    set_field(driver, "muscles.2.fmax_n", "-3")
    wait_for(lambda: state(driver, "errorCount") > errors, what="the error message")
    message = driver.find_element(By.CSS_SELECTOR, '[data-error-for="muscles.2.fmax_n"]').text
    assert "muscles.2.fmax_n = -3" in message and "0 < fmax_n <= 20000 N" in message
    assert state(driver, "runCount") == runs
    run_count_after(driver, lambda: set_field(driver, "muscles.2.fmax_n", "300"))
    assert driver.find_element(By.CSS_SELECTOR, '[data-error-for="muscles.2.fmax_n"]').text == ""

    # remove the quadriceps: two muscles left; then the hamstrings: one, its columns unprefixed
    run_count_after(driver, lambda: click_muscle_button(
        driver, 'fieldset.muscle[data-index="0"] [data-action="remove-muscle"]'))
    assert muscle_names_in_form(driver) == ["hamstrings", "knee_extensor"]
    assert_muscle_charts(driver, base_url, ["hamstrings", "knee_extensor"])
    run_count_after(driver, lambda: click_muscle_button(
        driver, 'fieldset.muscle[data-index="0"] [data-action="remove-muscle"]'))
    assert muscle_names_in_form(driver) == ["knee_extensor"]
    assert value("muscles.0.fmax_n") == "300"
    assert_muscle_charts(driver, base_url, ["knee_extensor"])

    # the arm's preset: biceps and triceps on the elbow, run without PD tables
    run_count_after(driver, lambda: choose("model", "arm"))
    run_count_after(driver, lambda: choose("preset", "elbow-fes-flexion"))
    wait_for(lambda: state(driver, "lastScenario.muscles?.length") == 2, what="the arm's muscles")
    assert muscle_names_in_form(driver) == ["biceps", "triceps"]
    assert not any("active" in table for table in state(driver, "lastScenario.joints").values())
    assert_muscle_charts(driver, base_url, ["biceps", "triceps"])
    screenshot(driver, "elbow-fes-flexion.png")

    assert console_errors(driver) == []


def test_optimise_panel_runs_in_the_background_and_shows_it_beside_the_pid(
        browser: Any, base_url: str) -> None:
    """The Optimise panel: a bad value is answered next to the panel (422, naming the key); a
    short reach and hold with 10 knots runs while the page keeps animating, reports its
    iterations, and draws target, optimised and PID runs with the comparison table, whose
    numbers are the API's (optimised RMS below the PID's)."""
    driver = browser
    open_page(driver, base_url)
    driver.find_element(By.CSS_SELECTOR, "#optimise summary").click()

    def fill(values: dict[str, str]) -> None:
        for name, text in values.items():
            field = driver.find_element(By.CSS_SELECTOR, f'#optimise-form input[name="{name}"]')
            field.send_keys(Keys.CONTROL, "a")
            field.send_keys(text)

    fill({"angle_deg": "120"})
    driver.find_element(By.ID, "optimise-run").click()
    progress = driver.find_element(By.ID, "optimise-progress")
    wait_for(lambda: "angle_deg" in progress.text, what="the 422 message")
    assert "0 to 90 deg" in progress.text and progress.get_attribute("class") == "error"
    fill({"angle_deg": "20", "reach_s": "0.5", "hold_s": "1", "knots": "10"})
    frames = state(driver, "frames")
    driver.find_element(By.ID, "optimise-run").click()
    wait_for(lambda: driver.execute_script(
        "const s = window.limbsim.optimise.last; return s && s.state !== 'running';"),
        timeout=120.0, what="the optimisation")
    last = driver.execute_script("return window.limbsim.optimise.last;")
    assert last["state"] == "done", last
    assert state(driver, "frames") > frames  # the page animated meanwhile
    assert "done" in progress.text and "tracking RMS" in progress.text
    angle = driver.execute_script(
        "return document.getElementById('optimise-angle').data.map((t) => t.name);")
    assert angle == ["target", "optimised", "PID"]
    cells = [td.text for td in driver.find_elements(By.CSS_SELECTOR, "#optimise-table td")]
    c = last["result"]["comparison"]
    assert cells[:3] == ["tracking_rms_deg", f"{c['tracking_rms_deg']:.4f}",
                         f"{c['pid_tracking_rms_deg']:.4f}"]
    assert c["tracking_rms_deg"] < c["pid_tracking_rms_deg"]
    assert not console_errors(driver)
    screenshot(driver, "optimise.png")
