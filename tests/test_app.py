"""The browser app's JSON API (``limbsim.app.api``): every endpoint, every error path, and a load test.

The endpoint tests use FastAPI's test client in-process. The last tests start the real server
(``python -m limbsim gui``) in a subprocess on a free loopback port: the CLI and ``serve``, its
``--open`` browser hook, and 50 concurrent simulate requests from a thread pool of httpx clients
while ``/api/health`` keeps answering.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
import tomllib
import warnings
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from limbsim import __version__
from limbsim.app import server as server_module
from limbsim.app.api import create_app
from limbsim.app.budget import MAX_SAVED_SAMPLES, MAX_STEPS
from limbsim.app.payloads import DEFAULT_MAX_SAMPLES, decode_series, downsample_indices, encode_series
from limbsim.app.server import warm_up
from limbsim.cli.main import main
from limbsim.model.anthropometry import segments
from limbsim.model.chain import build_chain, build_spherical_knee
from limbsim.model.scenario import builtin_scenarios, builtin_toml, load_scenario, scenario_to_dict
from limbsim.model.subject import Subject
from limbsim.sim.simulation import run

with warnings.catch_warnings():  # starlette's notice about httpx versions, not about this code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

WEB = Path(server_module.__file__).parent / "web"


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    warm_up()  # the compiled kernels (a machine's first run compiles them)
    with TestClient(create_app()) as test_client:
        yield test_client


def scenario(name: str, **simulation: Any) -> dict[str, Any]:
    data = scenario_to_dict(load_scenario(name))
    data["simulation"].update(simulation)
    return data


def error(response: httpx.Response, status: int = 422) -> dict[str, Any]:
    """The ``detail`` of an error answer, after checking its shape."""
    assert response.status_code == status, response.text
    detail: dict[str, Any] = response.json()["detail"]
    assert set(detail) == {"field", "value", "allowed", "hint", "message"}
    assert detail["field"] in detail["message"] and detail["allowed"] in detail["message"]
    return detail


# --------------------------------------------------------------------------------------------
# health and scenarios
# --------------------------------------------------------------------------------------------
def test_health(client: TestClient) -> None:
    data = client.get("/api/health").json()
    assert data == {"status": "ok", "version": __version__, "kernels_ready": True,
                    "requests_in_progress": 0, "requests_waiting": 0, "time_budget_s": 30.0}


def test_scenario_list_has_every_builtin_and_the_form_choices(client: TestClient) -> None:
    data = client.get("/api/scenarios").json()
    names = [row["name"] for row in data["scenarios"]]
    assert names == list(builtin_scenarios())
    models = {row["name"]: row["model"] for row in data["scenarios"]}
    assert models["knee-pendulum"] == "knee" and models["arm-active-1"] == "arm"
    assert models["leg-passive"] == "leg" and models["knee-spherical-swing"] == "knee-spherical"
    assert data["models"]["arm"] == ["shoulder", "elbow", "wrist"]
    assert "winter" in data["segment_tables"] and "course" in data["segment_tables"]
    assert data["integrators"][:2] == ["rk4", "semi-implicit-euler"]
    assert data["limits"]["max_steps"] == MAX_STEPS
    assert data["limits"]["default_max_samples"] == DEFAULT_MAX_SAMPLES


def test_scenario_detail_form_runs_exactly_as_the_builtin(client: TestClient) -> None:
    data = client.get("/api/scenarios/knee-pendulum").json()
    assert data["model"] == "knee" and data["toml"] == builtin_toml("knee-pendulum")
    assert data["scenario"]["joints"]["knee"]["passive"] == {"preset": "davy-audu-1987", "c": 0.4}
    passive = data["form"]["joints"]["knee"]["passive"]
    assert passive["preset"] == "davy-audu-1987" and passive["c"] == 0.4
    assert passive["k1"] == 10.5 and passive["exponent_unit"] == "rad"
    assert passive["phi2_deg"] == pytest.approx(math.degrees(1.92))
    short = {"duration_s": 1.0}
    a = client.post("/api/simulate?encoding=json", json={**data["scenario"], "simulation": short})
    b = client.post("/api/simulate?encoding=json", json={**data["form"], "simulation": short})
    assert a.json()["columns"]["knee_deg"] == b.json()["columns"]["knee_deg"]


def test_unknown_scenario_is_404_with_the_names(client: TestClient) -> None:
    detail = error(client.get("/api/scenarios/knee-pendulm"), status=404)
    assert detail["field"] == "scenario" and detail["value"] == "knee-pendulm"
    assert "knee-pendulum" in detail["allowed"] and detail["hint"] == "did you mean knee-pendulum?"


# --------------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------------
def test_simulate_returns_the_run_downsampled(client: TestClient) -> None:
    body = scenario("knee-pendulum")
    response = client.post("/api/simulate", json=body)
    assert response.status_code == 200
    data = response.json()
    assert data["status"] == "completed" and data["ok"] is True
    assert data["model"] == "knee" and data["joints"] == ["knee"] and data["encoding"] == "base64"
    reference = run(load_scenario("knee-pendulum"))
    saved = reference.t.shape[0]
    idx = downsample_indices(saved, DEFAULT_MAX_SAMPLES)
    assert data["samples"] == {"sent": idx.shape[0], "saved": saved, "stride": 6,
                               "max_samples": DEFAULT_MAX_SAMPLES}
    assert list(data["columns"]) == list(reference.columns)
    for name, values in reference.columns.items():
        np.testing.assert_array_equal(decode_series(data["columns"][name]), values[idx])
    time_s = decode_series(data["columns"]["time_s"])
    assert time_s[0] == 0.0 and time_s[-1] == pytest.approx(10.0)
    summary = data["summary"]
    assert summary["scenario"] == scenario_to_dict(load_scenario("knee-pendulum"))
    assert summary["solver"]["steps"] == 10_000
    assert summary["pendulum"]["relaxation_index"] > 1.0  # the pendulum metrics of a passive knee
    assert set(data["timing_ms"]) == {"validate", "queue", "simulate", "analyse", "pack", "total"}
    assert data["timing_ms"]["total"] >= data["timing_ms"]["simulate"] > 0.0
    assert re.fullmatch(r"(\w+;dur=[\d.]+, ){6}serialize;dur=[\d.]+",
                        response.headers["server-timing"])


def test_json_encoding_matches_base64(client: TestClient) -> None:
    body = scenario("arm-active-1", duration_s=1.0)
    b64 = client.post("/api/simulate", json=body).json()
    plain = client.post("/api/simulate?encoding=json", json=body).json()
    assert plain["encoding"] == "json"
    for name, series in plain["columns"].items():
        assert isinstance(series, list)
        np.testing.assert_array_equal(np.array(series), decode_series(b64["columns"][name]))


def test_max_samples_bounds_every_series(client: TestClient) -> None:
    body = scenario("arm-passive-normal", duration_s=2.0)
    data = client.post("/api/simulate?max_samples=100", json=body).json()
    assert data["samples"] == {"sent": 97, "saved": 2001, "stride": 21, "max_samples": 100}
    assert all(decode_series(s).shape == (97,) for s in data["columns"].values())
    assert all(decode_series(s).shape == (97,) for s in data["geometry"]["segment_angles_rad"])
    everything = client.post("/api/simulate?max_samples=5000", json=body).json()
    assert everything["samples"]["sent"] == 2001 and everything["samples"]["stride"] == 1


@pytest.mark.parametrize("n", [1, 2, 3, 1999, 2000, 2001, 2002, 5001, 10_001, 123_457])
@pytest.mark.parametrize("max_samples", [2, 3, 100, 2000])
def test_downsample_indices(n: int, max_samples: int) -> None:
    idx = downsample_indices(n, max_samples)
    if n <= max_samples:
        np.testing.assert_array_equal(idx, np.arange(n))
        return
    stride = math.ceil((n - 1) / (max_samples - 1))
    assert idx[0] == 0 and idx[-1] == n - 1 and idx.shape[0] <= max_samples
    assert np.all(np.diff(idx)[:-1] == stride) and 0 < idx[-1] - idx[-2] <= stride


def test_downsample_needs_two_samples() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        downsample_indices(10, 1)


def test_series_encodings_round_trip() -> None:
    values = np.array([0.0, -1.5, 1e-300, np.pi, np.nan, np.inf])
    b64 = encode_series(values, "base64")
    assert isinstance(b64, str)
    np.testing.assert_array_equal(decode_series(b64), values)
    plain = encode_series(values, "json")
    assert plain == [0.0, -1.5, 1e-300, math.pi, None, None]
    np.testing.assert_array_equal(decode_series(plain), np.where(np.isfinite(values), values, np.nan))


def test_geometry_gives_segment_angles_and_the_mass_matrix_constants(client: TestClient) -> None:
    body = scenario("arm-active-1", duration_s=1.0)
    data = client.post("/api/simulate?encoding=json", json=body).json()
    geometry = data["geometry"]
    chain = build_chain("arm", Subject(70.0, 1.72), "course", 9.81)
    assert geometry["form"] == "chain" and geometry["base_rad"] == 0.0
    assert geometry["sigma"] == [1.0, 1.0, 1.0]
    assert [s["name"] for s in geometry["segments"]] == ["upper_arm", "forearm", "hand"]
    assert geometry["segments"][1]["length_m"] == chain.segments[1].length_m
    np.testing.assert_array_equal(np.array(geometry["mass_matrix"]["A"]), chain.A)
    A, B = np.array(geometry["mass_matrix"]["A"]), np.array(geometry["mass_matrix"]["B"])
    theta = np.array(geometry["segment_angles_rad"]).T
    q = np.radians(np.column_stack([data["columns"][f"{j}_deg"] for j in chain.joints]))
    for k in (0, 250, len(theta) - 1):
        np.testing.assert_allclose(theta[k], chain.segment_angles(q[k]), rtol=0, atol=1e-14)
        # the page's formula: M_ij = A_ij cos(th_i - th_j) + B_ij sin(th_i - th_j)
        d = theta[k][:, None] - theta[k][None, :]
        page = np.triu(A * np.cos(d) + B * np.sin(d), 1)
        page = page + page.T + np.diag(np.diag(A))
        np.testing.assert_allclose(page, chain.mass_matrix(theta[k]), rtol=1e-14, atol=0)


def test_knee_and_leg_geometry_draw_the_foot_and_thigh(client: TestClient) -> None:
    knee = client.post("/api/simulate", json=scenario("knee-pendulum", duration_s=0.1)).json()
    geometry = knee["geometry"]
    assert geometry["base_rad"] == pytest.approx(math.pi / 2) and geometry["sigma"] == [-1.0]
    theta = decode_series(geometry["segment_angles_rad"][0])
    assert theta[0] == pytest.approx(math.pi / 2)  # knee 0 deg: the shank horizontal
    assert geometry["thigh_length_m"] == pytest.approx(0.245 * 1.72)  # Drillis & Contini thigh
    foot = geometry["foot"]
    assert foot["segment"] == 0 and foot["ankle_along_m"] == geometry["segments"][0]["length_m"]
    assert foot["heel"][1] < 0.0 < foot["toe"][1]
    leg = client.post("/api/simulate", json=scenario("leg-passive", duration_s=0.1)).json()
    assert leg["geometry"]["foot"]["segment"] == 2 and leg["geometry"]["foot"]["ankle_along_m"] == 0
    assert "thigh_length_m" not in leg["geometry"]


def page_spherical_mass_matrix(mm: dict[str, Any], theta: float) -> np.ndarray:
    """M(theta) as the page computes it from the geometry's constants (limb.js sphericalMassMatrix)."""
    s, c = math.sin(theta), math.cos(theta)
    if not mm["rigid"]:
        return np.array([[mm["D"], 0.0], [0.0, mm["J"] * s * s]])
    D, ia = mm["D"], mm["I_a"]
    return np.array([[D, 0.0, 0.0], [0.0, D * s * s + ia * c * c, ia * c], [0.0, ia * c, ia]])


@pytest.mark.parametrize("table", ["course", "winter"])
def test_spherical_knee_geometry(client: TestClient, table: str) -> None:
    body = scenario("knee-spherical-swing", duration_s=0.2)
    body["subject"]["segments"] = table
    data = client.post("/api/simulate", json=body).json()
    assert data["status"] == "completed" and data["joints"] == ["theta", "phi"]
    geometry = data["geometry"]
    model = build_spherical_knee(Subject(70.0, 1.72), table, 9.8)
    rigid = bool(getattr(model, "rigid", False))
    assert rigid is (table != "course") or not hasattr(model, "rigid")
    assert geometry["form"] == "spherical"
    seg = model.segment
    assert geometry["segments"] == [{"name": seg.name, "length_m": seg.length_m, "com_m": seg.com_m,
                                     "com_offset_m": seg.com_offset_m, "mass_kg": seg.mass_kg}]
    assert geometry["com_distance_m"] == pytest.approx(math.hypot(seg.com_m, seg.com_offset_m), rel=1e-15)
    assert geometry["thigh_length_m"] == segments(table, "leg", Subject(70.0, 1.72))[0].length_m
    mm = geometry["mass_matrix"]
    assert mm["rigid"] is rigid and mm["D"] == model.D and mm["J"] == model.J
    assert mm["I_a"] == getattr(model, "axial_inertia_kg_m2", 0.0)
    if rigid:
        assert mm["coordinates"] == ["theta", "phi", "psi"] and 0.0 < mm["I_a"] < mm["D"]
        assert mm["formula"].startswith("rigid shank on a ball joint") and "I_a cos theta" in mm["formula"]
    else:
        assert mm["coordinates"] == ["theta", "phi"] and mm["I_a"] == 0.0 and mm["D"] > mm["J"]
        assert mm["formula"].startswith("course two-angle knee") and "J sin^2 theta" in mm["formula"]
    # the page's M(theta) from these constants is the model's
    for theta in (0.05, 0.7, 2.0):
        np.testing.assert_allclose(page_spherical_mass_matrix(mm, theta), model.mass_matrix(theta),
                                   rtol=1e-15, atol=1e-17)


def test_a_diverged_run_is_answered_with_its_data(client: TestClient) -> None:
    body = scenario("arm-passive-overdamped", dt_s=0.01, duration_s=2.0)
    data = client.post("/api/simulate", json=body).json()
    assert data["status"] == "diverged" and data["ok"] is False
    assert "after t = " in data["message"] and "The result up to that point is kept" in data["message"]
    assert data["samples"]["sent"] == data["samples"]["saved"] >= 1
    assert data["summary"]["status"] == "diverged"


# --------------------------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------------------------
def test_invalid_value_names_the_field(client: TestClient) -> None:
    body = scenario("knee-pendulum")
    body["subject"]["height_m"] = 172
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "subject.height_m" and detail["value"] == 172
    assert detail["allowed"] == "0.5 to 2.5 m" and "centimetres" in detail["hint"]


def test_invalid_nested_value_and_text_for_a_number(client: TestClient) -> None:
    body = scenario("arm-passive-normal")
    body["joints"]["elbow"]["passive"]["c"] = -1.0
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "joints.elbow.passive.c" and detail["allowed"] == "0 to 1000 N m s/rad"
    body["joints"]["elbow"]["passive"]["c"] = "abc"
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "joints.elbow.passive.c" and detail["value"] == "abc"


def test_unknown_key_is_named(client: TestClient) -> None:
    body = scenario("knee-pendulum")
    body["simulation"]["dt"] = 0.001
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "simulation.dt" and "did you mean dt_s?" in detail["hint"]


def test_missing_required_key(client: TestClient) -> None:
    detail = error(client.post("/api/simulate", json={"model": "knee"}))
    assert detail["field"] == "subject" and detail["value"] == "<missing>"


def test_body_that_is_not_a_scenario(client: TestClient) -> None:
    detail = error(client.post("/api/simulate", json=[1, 2]))
    assert detail["field"] == "scenario" and detail["value"] == "[1, 2]"
    detail = error(client.post("/api/simulate", content=b"{not json",
                               headers={"Content-Type": "application/json"}))
    assert detail["field"] == "body" and detail["allowed"] == "a JSON object: a scenario"
    assert detail["value"] == "{not json"  # the body's start, not '{}' (issue 15 item 8)
    assert detail["hint"] == "not JSON: Expecting property name enclosed in double quotes at character 1"
    detail = error(client.post("/api/simulate", headers={"Content-Type": "application/json"}))
    assert detail["field"] == "body" and detail["value"] == "<empty>"


@pytest.mark.parametrize("kind", [None, "text/plain", "application/x-www-form-urlencoded"])
def test_a_body_not_sent_as_json_is_refused(client: TestClient, kind: str | None) -> None:
    """JSON only (issue 15 item 7): a scenario sent as text or as a form is 415, not parsed."""
    text = json.dumps(scenario("knee-pendulum", duration_s=0.1)).encode()
    headers = {"Content-Type": kind} if kind else {}
    for path in ("/api/simulate", "/api/csv", "/api/model", "/api/toml"):
        detail = error(client.post(path, content=text, headers=headers), status=415)
        assert detail["field"] == "body" and detail["value"] == (
            f"Content-Type: {kind}" if kind else "no Content-Type")
    ok = client.post("/api/simulate", content=text,
                     headers={"Content-Type": "application/json; charset=utf-8"})
    assert ok.status_code == 200


def test_an_error_quotes_only_the_start_of_a_long_value(client: TestClient) -> None:
    """A 422 for a 400 kB string or array repeats 80 characters of it, not all of it."""
    from limbsim.errors import QUOTE_CHARS

    for value in ("x" * 400_000, list(range(60_000))):
        body = scenario("knee-pendulum")
        body["subject"]["mass_kg"] = value
        response = client.post("/api/simulate", json=body)
        detail = error(response)
        assert detail["field"] == "subject.mass_kg" and len(detail["value"]) <= QUOTE_CHARS
        assert detail["value"].endswith(f"({len(repr(value)):,} characters)")
        assert len(response.content) < 1000


def test_bad_query_parameters(client: TestClient) -> None:
    body = scenario("knee-pendulum", duration_s=0.1)
    detail = error(client.post("/api/simulate?max_samples=1", json=body))
    assert detail["field"] == "query.max_samples" and detail["allowed"] == "an integer from 2 to 50000"
    detail = error(client.post("/api/simulate?max_samples=lots", json=body))
    assert detail["field"] == "query.max_samples" and detail["value"] == "lots"
    detail = error(client.post("/api/simulate?encoding=xml", json=body))
    assert detail["field"] == "query.encoding" and detail["allowed"] == "base64 or json"


def test_step_budget(client: TestClient) -> None:
    body = scenario("knee-pendulum", duration_s=10.0, dt_s=1e-6)  # 10 million steps
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "simulation.dt_s" and detail["value"] == 1e-6
    assert f"at most {MAX_STEPS:,} steps" in detail["allowed"]
    assert "10,000,000 steps" in detail["hint"] and "limbsim run" in detail["hint"]
    for path in ("/api/csv", "/api/simulate"):
        assert error(client.post(path, json=body))["field"] == "simulation.dt_s"
    just = scenario("knee-pendulum", duration_s=2.0, dt_s=1e-6, save_every=100)  # the budget
    assert client.post("/api/simulate", json=just).status_code == 200


def test_saved_sample_budget(client: TestClient) -> None:
    body = scenario("knee-pendulum", duration_s=10.0, dt_s=2e-5)  # 500 000 steps, all saved
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "simulation.save_every" and detail["value"] == 1
    need = math.ceil(500_000 / (MAX_SAVED_SAMPLES - 1))
    assert f"save_every >= {need}" in detail["allowed"]
    body["simulation"]["save_every"] = need
    assert client.post("/api/simulate?max_samples=10", json=body).status_code == 200


def test_error_raised_while_running_is_an_input_error(client: TestClient) -> None:
    body = scenario("knee-spherical-swing", integrator="DOP853")
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == "simulation.integrator" and detail["allowed"] == "rk4 for knee-spherical"


# --------------------------------------------------------------------------------------------
# model, csv, toml
# --------------------------------------------------------------------------------------------
def test_model_gives_constants_and_matrix_form(client: TestClient) -> None:
    body = {"model": "arm", "subject": {"mass_kg": 70.0, "height_m": 1.72, "segments": "course"}}
    data = client.post("/api/model", json=body).json()
    assert data["model"] == "arm" and data["constants"]["K11"] == pytest.approx(0.185, abs=5e-4)
    assert data["constants"]["G1"] == pytest.approx(6.95, abs=5e-3)
    assert data["matrix_form"]["M"]["symbolic"][0] == ["K11", "K12 c12", "K13 c13"]
    assert data["mass_matrix"]["A"][0][0] == data["constants"]["K11"]
    assert "Named constants" in data["text"] and r"\begin{bmatrix}" in data["latex"]
    knee = client.post("/api/model", json=scenario("knee-extension")).json()  # a whole scenario
    assert set(knee["constants"]) >= {"L", "m", "I", "D"}
    spherical = client.post("/api/model", json={"model": "knee-spherical",
                                                "subject": {"mass_kg": 70.0, "height_m": 1.72}})
    assert spherical.json()["model"] == "knee-spherical" and "mass_matrix" not in spherical.json()


def test_model_errors(client: TestClient) -> None:
    detail = error(client.post("/api/model", json={"model": "tail", "subject": {
        "mass_kg": 70.0, "height_m": 1.72}}))
    assert detail["field"] == "model"
    detail = error(client.post("/api/model", json={"model": "arm", "subject": {
        "mass_kg": 70000.0, "height_m": 1.72}}))
    assert detail["field"] == "subject.mass_kg"


def test_csv_is_the_full_resolution_trajectory(client: TestClient, tmp_path: Path) -> None:
    body = scenario("knee-extension", duration_s=1.0)
    response = client.post("/api/csv", json=body)
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    assert response.headers["content-disposition"] == 'attachment; filename="trajectory.csv"'
    reference = run(load_scenario("knee-extension", ["simulation.duration_s=1.0"]))
    expected = reference.write_csv(tmp_path / "trajectory.csv").read_text()
    assert response.text == expected
    lines = response.text.splitlines()
    assert lines[0].startswith("time_s,knee_deg,knee_vel_deg_s,") and len(lines) == 1 + 1001


def test_csv_errors(client: TestClient) -> None:
    detail = error(client.post("/api/csv", json={"model": "knee", "subject": {
        "mass_kg": 70.0, "height_m": 1.72}, "initial": {"knee_deg": 300.0}}))
    assert detail["field"] == "initial.knee_deg" and detail["allowed"] == "-30 to 180 deg"


def test_toml_round_trips(client: TestClient, tmp_path: Path) -> None:
    body = scenario("arm-active-2")
    body["joints"]["wrist"]["active"]["kp"] = 7.5
    response = client.post("/api/toml", json=body)
    assert response.status_code == 200 and response.headers["content-type"] == "application/toml"
    assert response.headers["content-disposition"] == 'attachment; filename="scenario.toml"'
    path = tmp_path / "edited.toml"
    path.write_text(response.text)
    assert scenario_to_dict(load_scenario(path)) == body
    assert tomllib.loads(response.text)["joints"]["wrist"]["active"]["kp"] == 7.5


def test_toml_errors(client: TestClient) -> None:
    body = scenario("arm-active-2")
    body["joints"]["wrist"]["active"]["kp"] = -7.5
    detail = error(client.post("/api/toml", json=body))
    assert detail["field"] == "joints.wrist.active.kp"
    assert error(client.post("/api/toml", content=b"model = 'arm'",
                             headers={"Content-Type": "application/json"}))["field"] == "body"


# --------------------------------------------------------------------------------------------
# the page's muscle list: the scenarios it sends
# --------------------------------------------------------------------------------------------
#: The muscle the page's "Add muscle" appends (app.js NEW_MUSCLE, with the name, joint and
#: direction it chooses).
NEW_MUSCLE = {"model": "degroote-fregly-2016", "fmax_n": 500.0, "optimal_fiber_length_m": 0.1,
              "optimal_angle_deg": 60.0, "moment_arm": "constant", "moment_arm_m": 0.03,
              "recruitment": "linear", "threshold": 0.0, "saturation": 1.0,
              "initial_activation": 0.01,
              "stimulation": {"profile": "step", "amplitude": 0.2, "onset_s": 1.0}}


def columns_of(response: httpx.Response) -> dict[str, np.ndarray]:
    assert response.status_code == 200, response.text
    return {name: decode_series(v) for name, v in response.json()["columns"].items()}


def test_the_page_two_muscle_scenario_runs_each_muscle_on_its_channel(client: TestClient) -> None:
    """knee-cocontraction as the page sends it: the form of /api/scenarios/{name}, every key
    written out, as [[muscles]] with a [muscles.stimulation] each."""
    body = client.get("/api/scenarios/knee-cocontraction").json()["form"]
    assert [m["name"] for m in body["muscles"]] == ["quadriceps", "hamstrings"]
    assert "muscle" not in body and "stimulation" not in body
    data = columns_of(client.post("/api/simulate?max_samples=50000", json=body))
    t = data["time_s"]
    quad, ham = data["quadriceps_muscle_force_n"], data["hamstrings_muscle_force_n"]
    assert "muscle_force_n" not in data  # several muscles: every muscle column is prefixed
    # each channel switches on its own muscle: the quadriceps from 0.5 s, the hamstrings from
    # 2.5 s, both pulling at the end (about 460 N and 220 N, the scenario's header says)
    before_q, before_h = (t > 0.3) & (t < 0.5), (t > 1.8) & (t < 2.5)
    assert np.max(quad[before_q]) < 20.0 and np.max(ham[before_h]) < 1.0
    assert 300.0 < quad[-1] < 600.0 and 150.0 < ham[-1] < 300.0
    assert np.min(quad[t > 1.0]) > 50.0 and np.min(ham[t > 3.0]) > 150.0
    for name, onset in (("quadriceps", 0.5), ("hamstrings", 2.5)):
        a = data[f"{name}_activation_a"]
        assert np.max(a[t < onset]) <= 0.0101 and a[-1] > 0.2, name
    # the knee is held between them, at about 16 deg (flexion from the horizontal shank)
    assert 10.0 < data["knee_deg"][-1] < 25.0


def test_the_page_third_muscle_and_one_muscle_as_a_list(client: TestClient) -> None:
    body = client.get("/api/scenarios/knee-cocontraction").json()["form"]
    body["muscles"].append({**NEW_MUSCLE, "name": "knee_extensor", "joint": "knee", "direction": -1})
    data = columns_of(client.post("/api/simulate?max_samples=50000", json=body))
    t, third = data["time_s"], data["knee_extensor_muscle_force_n"]
    assert np.max(third[(t > 0.8) & (t < 1.0)]) < 5.0 and np.min(third[t > 1.5]) > 50.0
    # the page sends one muscle as a one-entry [[muscles]]: it runs exactly as [muscle] +
    # [stimulation], with the unprefixed columns
    form = client.get("/api/scenarios/knee-extension").json()["form"]
    listed = {k: v for k, v in form.items() if k not in ("muscle", "stimulation")}
    listed["muscles"] = [{**form["muscle"], "stimulation": form["stimulation"]}]
    a = columns_of(client.post("/api/simulate", json=form))
    b = columns_of(client.post("/api/simulate", json=listed))
    assert a.keys() == b.keys() and "muscle_force_n" in b and np.max(b["muscle_force_n"]) > 500.0
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize(("preset", "joint", "direction"),
                         [("arm-active-1", "elbow", 1), ("leg-passive", "knee", 1)])
def test_the_page_added_muscle_runs_on_every_model(client: TestClient, preset: str, joint: str,
                                                   direction: int) -> None:
    body = client.get(f"/api/scenarios/{preset}").json()["form"]
    body["muscles"] = [{**NEW_MUSCLE, "name": f"{joint}_flexor", "joint": joint,
                        "direction": direction}]
    body["simulation"]["duration_s"] = 2.0
    data = columns_of(client.post("/api/simulate", json=body))
    assert np.min(data["muscle_force_n"][data["time_s"] > 1.5]) > 50.0


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("fmax_n", -3, "0 < fmax_n <= 20000 N"),
    ("direction", "-1", "-1 (extensor) or 1 (flexor)"),
    ("name", "quadriceps", "a name not used by another muscle"),
    ("joint", "hip", "a joint of the knee model: knee"),
    ("stimulation.amplitude", 3, "0 to 1"),
    ("stimulation.rise_s", 0, "> 0 s for the ramp profile"),
])
def test_a_bad_muscle_value_names_the_field_of_the_page(client: TestClient, key: str, value: Any,
                                                        allowed: str) -> None:
    """The page's fields are keyed muscles.<k>.<key>; the 422 names that key."""
    body = client.get("/api/scenarios/knee-cocontraction").json()["form"]
    muscle = body["muscles"][1]
    if key == "stimulation.rise_s":
        muscle["stimulation"]["profile"] = "ramp"
    table, _, last = key.rpartition(".")
    (muscle[table] if table else muscle)[last] = value
    detail = error(client.post("/api/simulate", json=body))
    assert detail["field"] == f"muscles.1.{key}" and detail["allowed"] == allowed


# --------------------------------------------------------------------------------------------
# the page and the schema
# --------------------------------------------------------------------------------------------
def test_page_and_its_files_are_served(client: TestClient) -> None:
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/static/app.js"></script>' in page.text
    assert '<script src="/vendor/plotly.min.js"></script>' in page.text
    for name in ("app.js", "api.js", "charts.js", "form.js", "limb.js"):
        response = client.get(f"/static/{name}")
        assert response.status_code == 200, name
        assert "javascript" in response.headers["content-type"], name
    assert client.get("/static/style.css").headers["content-type"].startswith("text/css")
    plotly = client.get("/vendor/plotly.min.js")
    assert plotly.status_code == 200 and "javascript" in plotly.headers["content-type"]
    assert len(plotly.content) > 1_000_000 and b"plotly.js" in plotly.content[:2000]
    assert client.get("/static/missing.js").status_code == 404


def test_page_loads_nothing_from_the_network() -> None:
    files = sorted(WEB.iterdir())
    assert {f.name for f in files} >= {"index.html", "app.js", "api.js", "charts.js", "form.js",
                                       "limb.js", "style.css"}
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}/", text, re.IGNORECASE), f.name
    imports = re.findall(r'from "([^"]+)"', (WEB / "app.js").read_text())
    assert imports and all(i.startswith("./") and (WEB / i[2:]).is_file() for i in imports)


def test_openapi_schema_documents_the_scenario_body(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    assert set(schema["paths"]) == {"/api/health", "/api/scenarios", "/api/scenarios/{name}",
                                    "/api/simulate", "/api/model", "/api/csv", "/api/toml",
                                    "/api/optimize", "/api/optimize/{job_id}"}
    optimise = schema["paths"]["/api/optimize"]["post"]["requestBody"]["content"]
    assert set(optimise["application/json"]["schema"]["properties"]) == {
        "angle_deg", "reach_s", "hold_s", "tracking", "effort", "fatigue", "knots"}
    assert {"409", "422"} <= set(schema["paths"]["/api/optimize"]["post"]["responses"])
    components = schema["components"]["schemas"]
    assert "Scenario" in components and "SubjectConfig" in components
    assert components["Scenario"]["required"] == ["model", "subject"]
    for path in ("/api/simulate", "/api/model", "/api/csv", "/api/toml"):
        body = schema["paths"][path]["post"]["requestBody"]["content"]["application/json"]
        assert body["schema"] == {"$ref": "#/components/schemas/Scenario"}
        assert "422" in schema["paths"][path]["post"]["responses"]
    simulate = schema["paths"]["/api/simulate"]["post"]
    assert {p["name"] for p in simulate["parameters"]} == {"max_samples", "encoding"}
    ok = simulate["responses"]["200"]["content"]["application/json"]["schema"]
    assert ok == {"$ref": "#/components/schemas/SimulateResponse"}
    page = client.get("/docs")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    # every operation and schema is on the page, and nothing is loaded from elsewhere
    for path in schema["paths"]:
        assert path in page.text
    assert "id='schema-Scenario'" in page.text and "<script" not in page.text
    assert "http://" not in page.text and "https://" not in page.text


# --------------------------------------------------------------------------------------------
# limbsim gui, serve, and the load test on a real server
# --------------------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def test_gui_command_calls_serve(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[Any, ...]] = []
    monkeypatch.setattr(server_module, "serve", lambda *a, **k: calls.append((a, k)))
    assert main(["gui", "--port", "8123", "--open"]) == 0
    assert main(["gui"]) == 0
    assert main(["gui", "--time-budget-s", "2.5"]) == 0
    assert calls == [(("127.0.0.1", 8123), {"open_browser": True, "time_budget_s": 30.0}),
                     (("127.0.0.1", 8050), {"open_browser": False, "time_budget_s": 30.0}),
                     (("127.0.0.1", 8050), {"open_browser": False, "time_budget_s": 2.5})]


@pytest.mark.parametrize("budget", ["0", "-1", "nan", "inf"])
def test_gui_time_budget_must_be_positive(capsys: pytest.CaptureFixture[str], budget: str) -> None:
    assert main(["gui", "--time-budget-s", budget]) == 2
    assert capsys.readouterr().err.startswith(
        f"limbsim: error: --time-budget-s = {float(budget)!r} is not allowed; allowed: a number "
        "of seconds above 0")


def test_gui_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["gui", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--host" in out and "--port" in out and "--open" in out


@pytest.mark.parametrize("port", ["0", "70000"])
def test_gui_port_out_of_range(capsys: pytest.CaptureFixture[str], port: str) -> None:
    assert main(["gui", "--port", port]) == 2
    assert capsys.readouterr().err.strip() == (
        f"limbsim: error: --port = {port} is not allowed; allowed: 1 to 65535")


def test_gui_port_in_use(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["gui", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"limbsim: error: --port = {port} is not allowed; allowed: a free TCP port")
    assert f"try --port {port + 1}" in err


def test_gui_host_not_of_this_machine(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["gui", "--host", "192.0.2.1"]) == 2  # TEST-NET-1: no machine has it
    assert capsys.readouterr().err.startswith(
        "limbsim: error: --host = '192.0.2.1' is not allowed; allowed: an address of this machine")


def start_gui(*args: str, env: dict[str, str] | None = None) -> tuple[subprocess.Popen[str], str]:
    """``python -m limbsim gui --port <free> ARGS``, once its health answers; (process, url)."""
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "limbsim", "gui", "--port", str(port), *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60.0
    while True:
        if proc.poll() is not None:
            raise AssertionError(proc.communicate()[0])
        try:
            if httpx.get(f"{url}/api/health", timeout=1.0).status_code == 200:
                return proc, url
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError("the server did not start")
        time.sleep(0.1)


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGTERM) -> tuple[float, str]:
    """Send ``sig`` and wait for the process (killed after 10 s); (seconds it took, its output)."""
    start = time.monotonic()
    proc.send_signal(sig)
    try:
        out = proc.communicate(timeout=10)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        out = proc.communicate()[0]
    return time.monotonic() - start, out


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    """``python -m limbsim gui --open`` on a free port; the 'browser' writes the URL to a file."""
    folder = tmp_path_factory.mktemp("gui")
    opened = folder / "opened.txt"
    browser = folder / "browser.py"
    browser.write_text(f"import sys\nopen({str(opened)!r}, 'w').write(sys.argv[1])\n")
    proc, url = start_gui("--open", env={**os.environ, "BROWSER": f"{sys.executable} {browser} %s"})
    try:
        yield url, opened
    finally:
        stop(proc)
    assert proc.returncode in (0, -15), proc.returncode


def test_served_page_opens_in_the_browser(server: tuple[str, Path]) -> None:
    url, opened = server
    deadline = time.monotonic() + 10.0
    while not (opened.exists() and opened.read_text()):
        assert time.monotonic() < deadline, "the browser was not opened"
        time.sleep(0.05)
    assert opened.read_text() == f"{url}/"
    assert "/static/app.js" in httpx.get(f"{url}/").text


def test_fifty_concurrent_simulations(server: tuple[str, Path]) -> None:
    url, _ = server
    bodies = [scenario("knee-pendulum", duration_s=2.0 + 0.01 * i) for i in range(50)]
    bodies[7] = scenario("arm-active-1", duration_s=5.0)
    bodies[23]["subject"]["height_m"] = 172  # one bad request among them

    def post(body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        with httpx.Client(timeout=60.0) as http:
            response = http.post(f"{url}/api/simulate", json=body)
            return response.status_code, response.json()

    start = time.monotonic()
    # the probe only proves the server answers throughout; on a loaded 2-core machine its latency
    # reaches seconds (measured up to ~7 s with the test suite on the other core), so it is
    # reported, not bounded tightly
    with ThreadPoolExecutor(max_workers=50) as pool, httpx.Client(timeout=30.0) as probe:
        futures = [pool.submit(post, body) for body in bodies]
        health = []
        while not all(f.done() for f in futures):  # the event loop answers during the load
            t0 = time.monotonic()
            assert probe.get(f"{url}/api/health").status_code == 200
            health.append(time.monotonic() - t0)
            time.sleep(0.02)
        answers = [f.result() for f in futures]
    elapsed = time.monotonic() - start
    assert elapsed < 45.0
    statuses = [status for status, _ in answers]
    assert statuses.count(200) == 49 and statuses[23] == 422
    assert answers[23][1]["detail"]["field"] == "subject.height_m"
    for i, (status, data) in enumerate(answers):
        if status == 200:
            assert data["status"] == "completed", i
            assert decode_series(data["columns"]["time_s"])[-1] == pytest.approx(
                bodies[i]["simulation"]["duration_s"])
    assert health and max(health) < 30.0
    assert httpx.get(f"{url}/api/health").json()["status"] == "ok"  # still up
    print(json.dumps({"load_s": round(elapsed, 2), "health_max_s": round(max(health, default=0), 3),
                      "health_polls": len(health)}))


# --------------------------------------------------------------------------------------------
# budgets (issue 15: an adaptive run held a core for 25 minutes; bodies had no size limit)
def adaptive_long() -> dict[str, Any]:
    """Radau over 19,999 s of an undamped knee: within the step and sample budgets, but hours
    of wall time."""
    data = scenario("knee-pendulum", integrator="Radau", duration_s=19_999.0, dt_s=0.1)
    data["joints"]["knee"]["passive"]["c"] = 0.0
    return data


def test_an_adaptive_run_past_its_time_budget_is_stopped_and_named() -> None:
    """Radau over 19,999 s of an undamped knee passes the step and sample budgets; its wall
    time is bounded instead: the answer comes within the budget plus 2 s, names the integrator,
    and the server answers health at once after. (A short run of the same model first loads or
    compiles its kernels, outside the app: on a cold JIT cache compiling takes longer than the
    budget.)"""
    from limbsim.model.scenario import scenario_from_dict
    from limbsim.sim.simulation import run

    short = adaptive_long()
    short["simulation"]["duration_s"] = 0.2
    assert run(scenario_from_dict(short)).ok
    with TestClient(create_app(time_budget_s=1.0)) as budgeted:
        assert budgeted.post("/api/simulate", json=short).status_code == 200
        start = time.perf_counter()
        detail = error(budgeted.post("/api/simulate", json=adaptive_long()))
        assert time.perf_counter() - start < 1.0 + 2.0
        assert detail["field"] == "simulation.integrator"
        assert "within its time budget of 1 s" in detail["allowed"]
        assert "Radau had reached t = " in detail["hint"]
        assert budgeted.get("/api/health").json()["requests_in_progress"] == 0


def test_a_body_over_the_size_limit_is_refused_before_it_is_read(client: TestClient) -> None:
    from limbsim.app.budget import MAX_BODY_BYTES

    detail = error(client.post("/api/simulate", content=b" " * (MAX_BODY_BYTES + 1),
                               headers={"Content-Type": "application/json"}), status=413)
    assert detail["field"] == "body" and "at most" in detail["allowed"]


def test_a_chunked_body_over_the_size_limit_is_refused_too(client: TestClient) -> None:
    """Without a Content-Length the limit holds on the bytes read."""
    from limbsim.app.budget import MAX_BODY_BYTES

    chunks = (b" " * 65_536 for _ in range(MAX_BODY_BYTES // 65_536 + 2))
    detail = error(client.post("/api/simulate", content=chunks,
                               headers={"Content-Type": "application/json"}), status=413)
    assert detail["value"] == f"more than {MAX_BODY_BYTES:,} bytes"


# --------------------------------------------------------------------------------------------
# the soak: a real `limbsim gui` with a short budget, 200 mixed requests from 20 clients,
# clients that give up, and a Ctrl+C with runs in progress (issue 15 item 5)
# --------------------------------------------------------------------------------------------
SOAK_BUDGET_S = 2.0


# not beside the browser tests (the same group runs on one worker, one after the other): with
# chromium drawing on the other core, 14 of 110 runs once found no turn within the 2 s budget
@pytest.mark.xdist_group("loaded-server")
def test_soak_every_answer_within_its_budget_and_a_clean_first_ctrl_c() -> None:
    from limbsim.app.budget import MAX_BODY_BYTES

    proc, url = start_gui("--time-budget-s", str(SOAK_BUDGET_S))
    valid = [scenario("knee-pendulum", duration_s=1.0 + 0.01 * i) for i in range(4)]
    valid.append(scenario("arm-active-1", duration_s=1.0))
    short = adaptive_long()
    short["simulation"]["duration_s"] = 0.2
    # on a cold JIT cache, compile the kernels of every kind of run outside the server's 2 s
    # budget (into the cache it shares), and let its own warm-up finish (numba compiles one
    # function at a time: a run would wait for it); then load them in the server
    from limbsim.model.scenario import scenario_from_dict
    from limbsim.sim.simulation import run

    for body in (short, valid[0], valid[-1]):
        assert run(scenario_from_dict(body)).ok
    deadline = time.monotonic() + 600.0
    while not httpx.get(f"{url}/api/health", timeout=10.0).json()["kernels_ready"]:
        assert time.monotonic() < deadline, "the server's warm-up did not end"
        time.sleep(0.2)
    for body in (short, valid[0], valid[-1]):
        assert httpx.post(f"{url}/api/simulate", json=body, timeout=120.0).status_code == 200
    json_headers = {"Content-Type": "application/json"}
    kinds = {  # kind: (method, body kwargs, the statuses it may get)
        "valid": (lambda i: {"json": valid[i % len(valid)]}, {200, 503}),
        "adaptive-long": (lambda i: {"json": adaptive_long()}, {422, 503}),
        "oversized": (lambda i: {"content": b" " * (MAX_BODY_BYTES + 10),
                                 "headers": json_headers}, {413}),
        "malformed": (lambda i: [{"content": b"{\"model\": ", "headers": json_headers},
                                 {"content": b"model = 'knee'"},
                                 {"json": {"model": "knee", "subject": {"mass_kg": 7000}}}][i % 3],
                      {415, 422}),
    }
    plan = ["valid"] * 110 + ["adaptive-long"] * 14 + ["oversized"] * 30 + ["malformed"] * 46
    order = np.random.default_rng(15).permutation(len(plan))
    plan = [plan[i] for i in order]
    answers: list[tuple[str, int, float, dict[str, Any]]] = []

    def client_loop(k: int) -> None:  # 20 clients, 10 requests each, one after the other
        with httpx.Client(timeout=SOAK_BUDGET_S + 30.0) as http:
            for i in range(k, len(plan), 20):
                kind = plan[i]
                start = time.monotonic()
                response = http.post(f"{url}/api/simulate?max_samples=100",
                                     **kinds[kind][0](i))
                elapsed = time.monotonic() - start
                answers.append((kind, response.status_code, elapsed, response.json()))

    def impatient() -> None:  # gives up on an adaptive run after 0.3 s, ten times
        for _ in range(10):
            try:
                httpx.post(f"{url}/api/simulate", json=adaptive_long(), timeout=0.3)
            except httpx.TimeoutException:
                pass

    health: list[float] = []
    try:
        with ThreadPoolExecutor(max_workers=21) as pool, httpx.Client(timeout=10.0) as probe:
            futures = [pool.submit(client_loop, k) for k in range(20)]
            futures.append(pool.submit(impatient))
            while not all(f.done() for f in futures):
                start = time.monotonic()
                assert probe.get(f"{url}/api/health").status_code == 200
                health.append(time.monotonic() - start)
                time.sleep(0.05)
            for f in futures:
                f.result()
        assert len(answers) == 200
        for kind, status, elapsed, data in answers:
            assert status in kinds[kind][1], (kind, status, data)
            assert elapsed < SOAK_BUDGET_S + 2.0, (kind, status, elapsed)
            if status == 503:
                assert data["detail"]["field"] == "server" and "busy" in data["detail"]["message"]
        statuses = {kind: [status for k, status, _, _ in answers if k == kind] for kind in kinds}
        assert statuses["valid"].count(200) >= 100, statuses["valid"]
        assert statuses["adaptive-long"].count(422) >= 1
        assert health and max(health) < 2.0
        # the given-up runs were cancelled: nothing is left computing
        deadline = time.monotonic() + 1.0
        while httpx.get(f"{url}/api/health").json()["requests_in_progress"]:
            assert time.monotonic() < deadline, "a run outlived its client"
            time.sleep(0.05)
        # the first Ctrl+C, with two runs in progress, stops the server at once and cleanly
        with ThreadPoolExecutor(max_workers=2) as pool:
            running = [pool.submit(httpx.post, f"{url}/api/simulate", json=adaptive_long(),
                                   timeout=30.0) for _ in range(2)]
            time.sleep(0.5)
            took, out = stop(proc, signal.SIGINT)
            cut = [f.result() for f in running]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and took < 3.0, (proc.returncode, took, out)
    assert "Traceback" not in out and "Error" not in out, out
    assert out.rstrip().endswith("limbsim gui: stopped")
    assert [r.status_code for r in cut] == [503, 503]
    assert cut[0].json()["detail"]["message"].startswith("the server is shutting down")
    print(json.dumps({"answers": {k: {str(s): v.count(s) for s in set(v)}
                                  for k, v in statuses.items()},
                      "slowest_s": round(max(e for _, _, e, _ in answers), 2),
                      "health_max_s": round(max(health), 3), "stop_s": round(took, 2)}))


def _finished(client: TestClient, job: str, timeout_s: float = 120.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        s = client.get(f"/api/optimize/{job}").json()
        if s["state"] != "running":
            return s
        assert time.monotonic() < deadline, s
        time.sleep(0.05)


def test_optimise_runs_in_the_background_and_beats_the_pid(client: TestClient) -> None:
    """POST /api/optimize answers at once (202) with a running job, refuses a second while it
    runs (409), and once done gives the optimised and PID runs: the optimum tracks the hold
    better (this short hold buys it with more stimulation than the PID's), its re-run
    reproduces J, and the series span the run."""
    body = {"angle_deg": 20.0, "reach_s": 0.5, "hold_s": 1.0, "knots": 10}
    first = client.post("/api/optimize", json=body)
    assert first.status_code == 202 and first.json()["state"] == "running"
    job = first.json()["job"]
    busy = client.post("/api/optimize", json=body)
    if busy.status_code != 202:  # the first may already have finished on a warm cache
        assert busy.status_code == 409
        assert busy.json()["detail"]["field"] == "job" and job in busy.json()["detail"]["message"]
    s = _finished(client, job)
    assert s["state"] == "done", s
    assert s["iterations"] > 0 and s["message"].startswith(("converged", "no step"))
    r = s["result"]
    c = r["comparison"]
    assert c["tracking_rms_deg"] < 0.5 * c["pid_tracking_rms_deg"]
    assert abs(r["rerun_objective"] - r["objective"]) <= 1e-9 * r["objective"]
    t = decode_series(r["optimised"]["time_s"])
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.5)
    assert len(r["knots"]["stimulus"]) == 10
    assert decode_series(r["target"]["time_s"])[0] == pytest.approx(0.5)
    if busy.status_code == 202:
        _finished(client, busy.json()["job"])


def test_optimise_errors_name_the_key(client: TestClient) -> None:
    bad = client.post("/api/optimize", json={"angle_deg": 120.0})
    assert bad.status_code == 422
    assert bad.json()["detail"]["field"] == "angle_deg"
    assert "0 to 90 deg" in bad.json()["detail"]["allowed"]
    unknown = client.post("/api/optimize", json={"target": 10})
    assert unknown.status_code == 422 and unknown.json()["detail"]["field"] == "target"
    missing = client.get("/api/optimize/nosuchjob")
    assert missing.status_code == 404 and missing.json()["detail"]["field"] == "job"
    assert client.delete("/api/optimize/nosuchjob").status_code == 404


def test_a_cancelled_optimisation_ends_with_its_best_point(client: TestClient) -> None:
    """A DELETE while the search runs (the built-in's 50 knots over 6 s: several seconds of
    search) ends it at its next iteration with the best point so far, written and compared."""
    job = client.post("/api/optimize", json={"angle_deg": 30.0}).json()["job"]
    assert client.delete(f"/api/optimize/{job}").json()["job"] == job
    s = _finished(client, job)
    assert s["state"] == "cancelled" and s["message"].startswith("cancelled"), s
    assert s["iterations"] <= 1
    c = s["result"]["comparison"]
    assert math.isfinite(c["tracking_rms_deg"]) and math.isfinite(c["pid_tracking_rms_deg"])


def test_the_page_offers_every_moment_arm_it_can_edit() -> None:
    """form.js lists the moment-arm kinds and named curves by hand: they are limbsim's, all but
    the polynomial (whose coefficient list the page does not edit); and the tendon kinds."""
    from limbsim.model.muscles import ARM_PRESETS
    from limbsim.physics.terms.muscle import ARM_KINDS, TENDON_KINDS

    text = (WEB / "form.js").read_text(encoding="utf-8")
    listed = re.search(r"const MOMENT_ARMS = \[([^\]]*)\]", text)
    assert listed is not None
    names = re.findall(r'"([^"]+)"', listed.group(1))
    assert names == [k for k in ARM_KINDS if k != "polynomial"] + list(ARM_PRESETS)
    tendons = re.search(r"const TENDONS = \[([^\]]*)\]", text)
    assert tendons is not None
    assert tuple(re.findall(r'"([^"]+)"', tendons.group(1))) == TENDON_KINDS
