"""``limbsim model``: the course's numbers, the three output formats and the error contract.

Runs in-process through ``limbsim.cli.main.main`` except one subprocess test of ``python -m limbsim``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import pytest

from limbsim.cli.main import main

BASE = ["--height", "1.72", "--mass", "70", "--segments", "course"]


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, Any]:
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    data: dict[str, Any] = json.loads(out)
    return data


def printed(value: str) -> Any:
    """pytest.approx to the printed digits: half a unit of the last printed digit."""
    decimals = len(value.split(".")[1]) if "." in value else 0
    return pytest.approx(float(value), abs=0.5 * 10.0**-decimals)


def test_arm_constants_are_the_courses(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "model", "arm", *BASE, "--gravity", "9.81")
    course = {"K11": "0.185", "K22": "0.053", "K33": "0.00136", "K12": "0.072", "K13": "0.006",
              "K23": "0.0055", "G1": "6.95", "G2": "2.39", "G3": "0.20"}
    constants = data["constants"]
    assert set(constants) == set(course)  # no B or Gk terms: every arm COM is on its axis
    for name, value in course.items():
        assert constants[name] == printed(value), name
    assert data["model"] == "arm" and data["table"] == "course"
    assert data["gravity_m_s2"] == 9.81
    assert data["subject"] == {"mass_kg": 70.0, "height_m": 1.72, "sex": "unspecified"}
    assert "table_reference" in data
    assert [s["name"] for s in data["segments"]] == ["upper_arm", "forearm", "hand"]
    assert set(data["segments"][0]) == {"name", "mass_kg", "length_m", "com_m", "com_offset_m",
                                        "inertia_kg_m2"}
    mf = data["matrix_form"]
    assert mf["M"]["symbolic"][0] == ["K11", "K12 c12", "K13 c13"]
    assert mf["V"]["symbolic"][1] == "-K12 s12 thd1^2 + K23 s23 thd3^2"
    assert mf["G"]["symbolic"][2] == "G3 sin th3"
    assert mf["tau"] == ["tau_shoulder - tau_elbow", "tau_elbow - tau_wrist", "tau_wrist"]
    assert mf["M"]["numeric"][0][1].endswith(" c12")
    assert float(mf["M"]["numeric"][0][1].split()[0]) == pytest.approx(constants["K12"], rel=1e-9)
    mapping = data["joint_mapping"]
    assert mapping["sigma"] == [1.0, 1.0, 1.0] and mapping["base_rad"] == 0.0
    assert [j["equation"] for j in mapping["joints"]] == [
        "q_shoulder = th1", "q_elbow = th2 - th1", "q_wrist = th3 - th2"]


def test_knee_constants_are_the_courses(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "model", "knee", *BASE, "--gravity", "9.8")
    c = data["constants"]
    expected = {"L": 0.437525, "m": 3.22, "I": 0.2054661882, "D": 0.3595658293,
                "mgL_2": 6.90326945}
    for name, value in expected.items():
        assert c[name] == pytest.approx(value, rel=1e-9), name
    assert c["d"] == pytest.approx(0.437525 / 2, rel=1e-12)
    assert c["mgd"] == pytest.approx(c["mgL_2"], rel=1e-12)  # COM at L/2 in the course
    assert data["matrix_form"]["G"]["symbolic"] == ["mgL_2 sin th1"]
    assert data["joint_mapping"]["joints"][0]["equation"] == "q_knee = -(th1 - 90 deg)"
    assert data["notes"]  # the double-counted inertia is pointed out


def test_knee_spherical_constants(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "model", "knee-spherical", *BASE, "--gravity", "9.8")
    c = data["constants"]
    assert c["J"] == pytest.approx(0.1540996411, rel=1e-9)
    assert c["D"] == pytest.approx(0.3595658293, rel=1e-9)
    assert c["mgL_2"] == pytest.approx(6.90326945, rel=1e-9)
    assert data["matrix_form"]["M"]["symbolic"] == [["D", "0"], ["0", "J sin^2 th"]]
    assert data["matrix_form"]["V"]["symbolic"] == ["-J sin th cos th phd^2",
                                                    "2 J sin th cos th thd phd"]


def test_leg_shows_the_off_axis_foot_terms(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "model", "leg", *BASE)
    c = data["constants"]
    assert {"B13", "B23", "Gk3"} <= set(c) and "B12" not in c and "Gk1" not in c
    assert data["matrix_form"]["M"]["symbolic"][0][2] == "K13 c13 + B13 s13"
    assert data["matrix_form"]["G"]["symbolic"][2] == "G3 sin th3 + Gk3 cos th3"
    assert data["matrix_form"]["tau"][1] == "-tau_knee - tau_ankle"
    code, out, _ = run(capsys, "model", "leg", *BASE)
    assert code == 0 and "B13 s13" in out and "Gk3 cos th3" in out


def test_text_output_has_the_matrix_with_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "model", "arm", *BASE, "--gravity", "9.81")
    assert code == 0 and err == ""
    assert "K12 c12" in out and "G1 sin th1" in out  # symbolic
    assert "0.1852" in out and "0.07203 c12" in out and "0.006071 c13" in out  # numeric
    assert "0.07203 s12 thd2^2 + 0.006071 s13 thd3^2" in out
    assert "6.949 sin th1" in out and "0.2013 sin th3" in out
    assert "upper_arm" in out and "kg m^2" in out
    assert "q_elbow = th2 - th1" in out and "Q1 = tau_shoulder - tau_elbow" in out
    code, out3, _ = run(capsys, "model", "arm", *BASE, "--digits", "3")
    assert code == 0 and "0.185 " in out3 and "0.072 c12" in out3 and "6.95 sin th1" in out3


def test_latex_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "model", "arm", *BASE, "--latex")
    assert code == 0
    assert r"\begin{bmatrix}" in out and r"\end{bmatrix}" in out
    assert r"K_{12} c_{12}" in out and r"\ddot\theta_{1}" in out and "0.07203 c_{12}" in out
    assert r"upper\_arm" in out  # escaped for LaTeX
    code, out, _ = run(capsys, "model", "knee-spherical", *BASE, "--gravity", "9.8", "--latex")
    assert code == 0 and r"\sin^2 \theta" in out and r"\tfrac{mgL}{2}" in out


def test_verify_runs_the_sympy_derivation(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "model", "leg", *BASE, "--verify")
    assert code == 0 and "SymPy derivation vs closed form" in out
    data = run_json(capsys, "model", "knee", *BASE, "--verify")
    assert data["sympy_check"]["ok"] is True
    assert max(data["sympy_check"]["max_relative_difference"].values()) <= 1e-12


def test_height_in_centimetres_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "model", "arm", "--height", "172", "--mass", "70",
                         "--segments", "course")
    assert code == 2 and out == ""
    assert err.startswith("limbsim: error: --height") and err.count("\n") == 1
    assert "centimetres" in err and "1.72" in err
    assert "Traceback" not in err


def test_unknown_model_lists_the_choices(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "model", "hand", *BASE)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("limbsim: error:")
    for kind in ("knee", "knee-spherical", "arm", "leg"):
        assert kind in err


def test_unknown_table_lists_the_choices(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "model", "arm", "--height", "1.72", "--mass", "70",
                       "--segments", "no-such-table")
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("limbsim: error: --segments") and "course" in err


@pytest.mark.parametrize("args", [
    ["--mass", "70000"],            # grams
    ["--gravity", "98"],
    ["--digits", "0"],
])
def test_other_user_mistakes_exit_2(capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    base = {"--height": "1.72", "--mass": "70", "--segments": "course"}
    base.update(dict(zip(args[::2], args[1::2], strict=True)))
    code, out, err = run(capsys, "model", "arm", *[x for kv in base.items() for x in kv])
    assert code == 2 and out == "" and err.startswith(f"limbsim: error: {args[0]}")


def test_help_says_units(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "model", "--help")
    assert code == 0
    assert "metres" in out and "kilograms" in out and "m/s^2" in out
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "model" in out
    code, _, err = run(capsys)
    assert code == 2 and err.startswith("limbsim: error:")


def test_python_m_limbsim_entry_point_without_sympy() -> None:
    # -X importtime lists every module imported: printing a model must not import SymPy
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "limbsim", "model", "arm", *BASE, "--json"],
        capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout)["constants"]["K11"] == pytest.approx(0.185, abs=5e-4)
    imported = [line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines()
                if line.startswith("import time:")]
    assert "limbsim.cli.main" in imported
    assert not [m for m in imported if m == "sympy" or m.startswith("sympy.")]
