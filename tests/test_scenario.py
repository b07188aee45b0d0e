"""Scenario schema, built-in scenarios, overrides, error messages and the passive parameter sets."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from limbsim.errors import InputError
from limbsim.model import anthropometry
from limbsim.model.passive_sets import (
    COUPLED_PASSIVE_MODELS,
    PASSIVE_SET_SOURCES,
    PASSIVE_SETS,
    PassiveParams,
    sets_with_joint,
)
from limbsim.model.scenario import (
    INTEGRATORS,
    MODEL_JOINTS,
    Scenario,
    apply_overrides,
    builtin_scenarios,
    builtin_toml,
    load_scenario,
    resolved_passive,
    scenario_from_dict,
    scenario_to_dict,
    scenario_to_toml,
    with_overrides,
)
from limbsim.model.subject import Subject

BUILTINS = ("arm-active-1", "arm-active-2", "arm-active-3", "arm-passive-normal",
            "arm-passive-overdamped", "arm-passive-underdamped", "elbow-fes-flexion",
            "knee-cocontraction",
            "knee-extension", "knee-extension-course", "knee-extension-opensim", "knee-hold",
            "knee-pendulum", "knee-pendulum-child",
            "knee-pendulum-spastic", "knee-spherical-swing",
            "leg-passive")

MINIMAL_KNEE = """
model = "knee"
[subject]
mass_kg = 70.0
height_m = 1.72
"""


def _error(name: str, overrides: list[str]) -> InputError:
    with pytest.raises(InputError) as info:
        load_scenario(name, overrides)
    return info.value


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- built-in scenarios -----------------------------------------------------------------------
def test_builtin_names_and_descriptions() -> None:
    listing = builtin_scenarios()
    assert tuple(listing) == BUILTINS
    for name, description in listing.items():
        assert description and "\n" not in description, name


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_loads_and_is_documented(name: str) -> None:
    sc = load_scenario(name)
    assert isinstance(sc, Scenario)
    text = builtin_toml(name)
    assert text.startswith(f"# {name}:")  # header comment explaining source and choices
    assert sc.joint_names == MODEL_JOINTS[sc.model]
    assert sc.subject.segments in anthropometry.TABLES
    passive = resolved_passive(sc)
    assert set(passive) == set(sc.joint_names)
    if sc.model != "knee-spherical":  # the two-angle knee has gravity only
        assert all(p is not None for p in passive.values())
    # the initial state is complete, in joint order (the two-angle knee's spin last)
    assert list(sc.initial) == ([f"{j}_deg" for j in sc.joint_names]
                                + [f"{j}_vel_deg_s" for j in sc.joint_names]
                                + (["spin_deg_s"] if sc.model == "knee-spherical" else []))


def test_builtin_choices() -> None:
    normal = load_scenario("arm-passive-normal")
    assert normal.subject.segments == "course"
    assert (normal.subject.mass_kg, normal.subject.height_m) == (70.0, 1.72)
    assert normal.initial_angles_rad == pytest.approx(tuple(math.radians(a) for a in (35, 20, 10)))
    assert normal.simulation.integrator == "rk4" and normal.simulation.dt_s == 0.001
    assert normal.simulation.duration_s == 10.0
    assert resolved_passive(normal)["elbow"] == PASSIVE_SETS["course-arm-passive-normal"]["elbow"]
    over = load_scenario("arm-passive-overdamped")
    assert over.simulation.dt_s == pytest.approx(1e-4)  # the wrist's c/I ~ 1.7e4 1/s is stiff
    for n in (1, 2, 3):
        sc = load_scenario(f"arm-active-{n}")
        assert sc.initial_angles_rad == (0.0, 0.0, 0.0)
        assert resolved_passive(sc)["wrist"] == PASSIVE_SETS[f"course-arm-active-{n}"]["wrist"]
        for joint in sc.joint_names:
            active = sc.active(joint)
            assert active is not None and active.torque_limit_n_m == 50.0
            assert active.frequency_hz == 0.5 and active.kp > 0 and active.kd > 0
    leg = load_scenario("leg-passive")
    assert leg.subject.segments == "winter" and leg.initial["hip_deg"] == 45.0
    assert leg.simulation.dt_s == 0.0005 and leg.simulation.duration_s == 5.0
    assert resolved_passive(leg) == PASSIVE_SETS["course-table-1.1"]
    knee = load_scenario("knee-pendulum")
    assert knee.model == "knee" and knee.initial == {"knee_deg": 0.0, "knee_vel_deg_s": 0.0}
    # Davy & Audu's limits with a healthy damping (see the file's header)
    assert resolved_passive(knee)["knee"] == dataclasses.replace(
        PASSIVE_SETS["davy-audu-1987"]["knee"], c=0.4)
    assert not knee.simulation.settle and knee.coupled_model == "none"


def test_model_joints_match_the_chains() -> None:
    """MODEL_JOINTS (one list, limbsim.model.chain's) is what the built models carry."""
    from limbsim.model.chain import build_model
    from limbsim.model.subject import Subject

    for kind, joints in MODEL_JOINTS.items():
        built = build_model(kind, Subject(70.0, 1.72))
        if kind == "knee-spherical":
            assert joints == ("theta", "phi")  # SphericalKnee's coordinates
            continue
        assert built.joints == joints


# -- round trip -----------------------------------------------------------------------------
@pytest.mark.parametrize("name", BUILTINS)
def test_round_trip_builtin(name: str, tmp_path: Path) -> None:
    sc = load_scenario(name)
    text = scenario_to_toml(sc)
    assert load_scenario(_write(tmp_path, text)) == sc
    assert scenario_from_dict(tomllib.loads(text)) == sc
    assert scenario_from_dict(scenario_to_dict(sc)) == sc


def test_round_trip_every_table(tmp_path: Path) -> None:
    sc = load_scenario("knee-pendulum", [
        "description='all tables'",
        "subject.sex=female",
        "initial.knee_vel_deg_s=-12.5",
        "joints.knee.passive.c=0.25",
        "joints.knee.passive.exponent_unit=rad",
        "joints.knee.active.kp=12",
        "joints.knee.active.torque_limit_n_m=80",
        "joints.knee.active.phase_deg=45",
        "coupled_passive.model=riener-edrich-1999",
        "simulation.integrator=DOP853",
        "simulation.rtol=1e-7",
        "simulation.settle=true",
        "simulation.save_every=3",
    ])
    back = load_scenario(_write(tmp_path, scenario_to_toml(sc)))
    assert back == sc
    assert back.coupled_passive is not None and back.coupled_passive.hip_deg == 90.0
    assert back.active("knee") is not None


def test_scenario_is_frozen() -> None:
    sc = load_scenario("knee-pendulum")
    with pytest.raises(ValidationError):
        sc.model = "arm"  # type: ignore[misc]
    with pytest.raises(ValidationError):
        sc.simulation.dt_s = 1.0  # type: ignore[misc]


# -- overrides ------------------------------------------------------------------------------
def test_overrides_nested_and_typed() -> None:
    sc = load_scenario("knee-pendulum", ["simulation.dt_s=0.0005", "joints.knee.passive.c=2",
                                         "subject.segments=de-leva-male", "simulation.settle=true",
                                         "simulation.save_every=5", 'simulation.integrator="Radau"'])
    assert sc.simulation.dt_s == 0.0005
    assert isinstance(sc.joints["knee"].passive.c, float) and sc.joints["knee"].passive.c == 2.0
    assert sc.subject.segments == "de-leva-male"  # a bare word falls back to a string
    assert sc.simulation.settle is True and sc.simulation.save_every == 5
    assert sc.simulation.integrator == "Radau"


def test_overrides_create_tables() -> None:
    sc = load_scenario("knee-pendulum", ["joints.knee.active.kp=10", "joints.knee.active.offset_deg=30",
                                         "coupled_passive.model=riener-edrich-1999"])
    active = sc.active("knee")
    assert active is not None and (active.kp, active.offset_deg, active.kd) == (10.0, 30.0, 0.0)
    assert sc.coupled_model == "riener-edrich-1999"
    data = apply_overrides({}, ["a.b.c=1", "a.b.d=x", "a.e=[1, 2]"])
    assert data == {"a": {"b": {"c": 1, "d": "x"}, "e": [1, 2]}}


def test_overrides_do_not_touch_the_input() -> None:
    data = tomllib.loads(builtin_toml("knee-pendulum"))
    apply_overrides(data, ["joints.knee.passive.c=5"])
    assert data["joints"]["knee"]["passive"]["c"] == 0.4
    sc = load_scenario("knee-pendulum")
    assert with_overrides(sc, ["simulation.duration_s=2"]).simulation.duration_s == 2.0
    assert sc.simulation.duration_s == 10.0


@pytest.mark.parametrize("item", ["nokey", "=3", "model.x=1", "simulation=3", "a b=1"])
def test_malformed_overrides(item: str) -> None:
    err = _error("knee-pendulum", [item])
    assert err.field == "--set"


def test_load_from_path_and_errors(tmp_path: Path) -> None:
    sc = load_scenario(_write(tmp_path, MINIMAL_KNEE))
    assert sc.subject.segments == "winter" and sc.simulation.integrator == "rk4"
    assert sc.initial == {"knee_deg": 0.0, "knee_vel_deg_s": 0.0}
    assert resolved_passive(sc) == {"knee": None}
    assert load_scenario(str(_write(tmp_path, MINIMAL_KNEE, "t.toml"))) == sc
    err = _error(str(tmp_path / "missing.toml"), [])
    assert err.field == "scenario" and "not found" in str(err)
    err = _error("knee-pendulm", [])
    assert "knee-pendulum" in err.allowed and "did you mean knee-pendulum" in str(err)
    bad = _write(tmp_path, "model = \n", "bad.toml")
    assert "valid TOML" in _error(str(bad), []).allowed


# -- errors: each names the dotted key and what is allowed ------------------------------------
@pytest.mark.parametrize(("name", "overrides", "field", "allowed"), [
    ("knee-pendulum", ["colour=1"], "colour", "the keys model, description, subject"),
    ("knee-pendulum", ["simulation.dtt=1"], "simulation.dtt", "duration_s, dt_s, integrator"),
    ("knee-pendulum", ["joints.knee.passive.kk=1"], "joints.knee.passive.kk", "preset, c, k1"),
    ("knee-pendulum", ["simulation.dt_s=0"], "simulation.dt_s", "0 < dt_s <= duration_s"),
    ("knee-pendulum", ["simulation.dt_s=-1"], "simulation.dt_s", "0 < dt_s <= duration_s"),
    ("knee-pendulum", ["simulation.dt_s=20"], "simulation.dt_s", "duration_s = 10 s"),
    ("knee-pendulum", ["simulation.duration_s=0"], "simulation.duration_s", "> 0 s"),
    ("knee-pendulum", ["simulation.dt_s=1e-7"], "simulation.dt_s", "50,000,000"),
    ("knee-pendulum", ["joints.knee.passive.c=nan"], "joints.knee.passive.c", "finite"),
    ("knee-pendulum", ["joints.knee.passive.k2=inf"], "joints.knee.passive.k2", "finite"),
    ("knee-pendulum", ["environment.gravity_m_s2=nan"], "environment.gravity_m_s2", "0 to 30 m/s^2"),
    ("knee-pendulum", ["initial.knee_deg=nan"], "initial.knee_deg", "finite"),
    ("knee-pendulum", ["simulation.integrator=euler"], "simulation.integrator", ", ".join(INTEGRATORS)),
    ("knee-pendulum", ["joints.elbow.passive.c=1"], "joints.elbow", "joints of the knee model: knee"),
    ("knee-pendulum", ["initial.elbow_deg=10"], "initial.elbow_deg", "knee_deg, knee_vel_deg_s"),
    ("arm-passive-normal", ["initial.knee_deg=10"], "initial.knee_deg", "shoulder_deg"),
    ("knee-pendulum", ["joints.knee.passive.phi1_deg=120"], "joints.knee.passive.phi1_deg",
     "less than phi2_deg"),
    ("knee-pendulum", ["joints.knee.passive.c=-1"], "joints.knee.passive.c", "0 to 1000 N m s/rad"),
    ("knee-pendulum", ["joints.knee.passive.k3=-0.5"], "joints.knee.passive.k3", "0 to 10000 N m"),
    ("knee-pendulum", ["joints.knee.passive.exponent_unit=grad"], "joints.knee.passive.exponent_unit",
     "rad or deg"),
    ("knee-pendulum", ["joints.knee.passive.preset=davy-audu"], "joints.knee.passive.preset",
     "davy-audu-1987"),
    ("knee-pendulum", ["joints.knee.passive.preset=course-arm-passive-normal"],
     "joints.knee.passive.preset", "a set with a knee row: course-table-1.1, davy-audu-1987, audu-1985"),
    ("knee-pendulum", ["subject.height_m=172"], "subject.height_m", "0.5 to 2.5 m"),
    ("knee-pendulum", ["subject.mass_kg=0"], "subject.mass_kg", "10 to 250 kg"),
    ("knee-pendulum", ["subject.segments=wintr"], "subject.segments", "winter"),
    ("knee-pendulum", ["subject.sex=x"], "subject.sex", "male, female or unspecified"),
    ("knee-pendulum", ["model=elbow"], "model", "arm, leg, knee or knee-spherical"),
    ("knee-pendulum", ["environment.gravity_m_s2=31"], "environment.gravity_m_s2", "0 to 30 m/s^2"),
    ("knee-pendulum", ["initial.knee_deg=-40"], "initial.knee_deg", "-30 to 180 deg"),
    ("leg-passive", ["initial.knee_deg=-181"], "initial.knee_deg", "-180 to 180 deg"),
    ("knee-pendulum", ["initial.knee_vel_deg_s=5001"], "initial.knee_vel_deg_s", "5000 deg/s"),
    ("knee-pendulum", ["simulation.save_every=0"], "simulation.save_every", "an integer >= 1"),
    ("knee-pendulum", ["simulation.save_every=2.5"], "simulation.save_every", "an integer >= 1"),
    ("knee-pendulum", ["simulation.rtol=0"], "simulation.rtol", "0 < rtol < 1"),
    ("knee-pendulum", ["simulation.atol=-1"], "simulation.atol", "> 0"),
    ("knee-pendulum", ["simulation.settle=maybe"], "simulation.settle", "true or false"),
    ("knee-pendulum", ["joints.knee.active.kd=1"], "joints.knee.active.kp", "0 to 100000 N m/rad"),
    ("knee-pendulum", ["joints.knee.active.kp=1", "joints.knee.active.torque_limit_n_m=0"],
     "joints.knee.active.torque_limit_n_m", "> 0 N m"),
    ("knee-pendulum", ["joints.knee.active.kp=-1"], "joints.knee.active.kp", "0 to 100000 N m/rad"),
    ("knee-pendulum", ["joints.knee.active.kp=1", "joints.knee.active.frequency_hz=-1"],
     "joints.knee.active.frequency_hz", ">= 0 Hz"),
    ("arm-passive-normal", ["coupled_passive.model=riener-edrich-1999"], "coupled_passive.model",
     "none for the arm model"),
    ("knee-pendulum", ["coupled_passive.model=riener"], "coupled_passive.model",
     "none or riener-edrich-1999"),
])
def test_bad_input_names_key_and_range(name: str, overrides: list[str], field: str, allowed: str) -> None:
    err = _error(name, overrides)
    assert err.field == field
    assert allowed in err.allowed
    message = str(err)
    assert message.startswith(f"{field} = ") and "\n" not in message


def test_height_in_centimetres_is_suggested() -> None:
    err = _error("knee-pendulum", ["subject.height_m=172"])
    assert err.hint is not None and "centimetres" in err.hint and "1.72" in err.hint


def test_step_limit_explains_the_count() -> None:
    err = _error("knee-pendulum", ["simulation.dt_s=1e-7"])
    assert "100,000,000 steps" in str(err)


def test_nan_and_unknown_keys_in_a_toml_file(tmp_path: Path) -> None:
    base = MINIMAL_KNEE + "[joints.knee.passive]\npreset = \"davy-audu-1987\"\n"
    err = _error(str(_write(tmp_path, base + "c = nan\n")), [])
    assert err.field == "joints.knee.passive.c" and "finite" in err.allowed
    err = _error(str(_write(tmp_path, base + "k4 = -inf\n")), [])
    assert err.field == "joints.knee.passive.k4"
    err = _error(str(_write(tmp_path, "speed = 3\n" + MINIMAL_KNEE)), [])
    assert err.field == "speed" and "unknown key" in str(err)
    err = _error(str(_write(tmp_path, MINIMAL_KNEE + "heigth_m = 1.7\n")), [])
    assert err.field == "subject.heigth_m" and "did you mean height_m" in str(err)


def test_riener_edrich_is_not_a_per_joint_preset() -> None:
    err = _error("knee-pendulum", ["joints.knee.passive.preset=riener-edrich-1999"])
    assert err.hint is not None and "[coupled_passive]" in err.hint
    assert "riener-edrich-1999" in COUPLED_PASSIVE_MODELS


def test_explicit_passive_needs_every_value() -> None:
    data = tomllib.loads(MINIMAL_KNEE)
    data["joints"] = {"knee": {"passive": {"c": 1.0, "k1": 1.0, "k2": 1.0, "k3": 1.0, "k4": 1.0,
                                           "phi1_deg": 0.0}}}
    with pytest.raises(InputError) as info:
        scenario_from_dict(data)
    assert info.value.field == "joints.knee.passive.phi2_deg" and "preset" in str(info.value)


def test_several_errors_in_one_message() -> None:
    data = tomllib.loads(MINIMAL_KNEE)
    data["simulation"] = {"dt_s": -1.0, "rtol": 2.0}
    with pytest.raises(InputError) as info:
        scenario_from_dict(data)
    assert info.value.field == "simulation.dt_s"
    assert "also invalid: simulation.rtol" in str(info.value)


# -- passive resolution -----------------------------------------------------------------------
def test_preset_with_overrides() -> None:
    sc = load_scenario("knee-pendulum", ["joints.knee.passive.c=2", "joints.knee.passive.phi2_deg=100"])
    p = resolved_passive(sc)["knee"]
    base = PASSIVE_SETS["davy-audu-1987"]["knee"]
    assert p == PassiveParams(c=2.0, k1=base.k1, k2=base.k2, k3=base.k3, k4=base.k4,
                              phi1_deg=base.phi1_deg, phi2_deg=100.0, exponent_unit="rad")
    assert sc.resolved_passive() == resolved_passive(sc)


def test_explicit_passive_and_missing_tables() -> None:
    data = tomllib.loads(MINIMAL_KNEE.replace('"knee"', '"leg"'))
    data["joints"] = {"knee": {"passive": {"c": 1, "k1": 2, "k2": 3, "k3": 4, "k4": 5,
                                           "phi1_deg": -10, "phi2_deg": 100}}}
    sc = scenario_from_dict(data)
    passive = resolved_passive(sc)
    assert passive["hip"] is None and passive["ankle"] is None
    assert passive["knee"] == PassiveParams(1.0, 2.0, 3.0, 4.0, 5.0, -10.0, 100.0, "rad")


def test_initial_state_and_subject() -> None:
    sc = load_scenario("arm-passive-normal", ["initial.wrist_vel_deg_s=90"])
    assert sc.initial_velocities_rad_s == pytest.approx((0.0, 0.0, math.pi / 2))
    assert sc.initial_angles_deg() == {"shoulder": 35.0, "elbow": 20.0, "wrist": 10.0}
    assert sc.initial_velocities_deg_s() == {"shoulder": 0.0, "elbow": 0.0, "wrist": 90.0}
    assert sc.to_subject() == Subject(70.0, 1.72)


# -- the passive parameter sets -----------------------------------------------------------------
def test_every_set_is_valid_and_sourced() -> None:
    assert set(PASSIVE_SET_SOURCES) == set(PASSIVE_SETS)
    for name, rows in PASSIVE_SETS.items():
        for joint, p in rows.items():
            assert min(p.c, p.k1, p.k2, p.k3, p.k4) >= 0, (name, joint)
            assert p.phi1_deg < p.phi2_deg, (name, joint)
            assert p.exponent_unit in ("rad", "deg")
    assert sets_with_joint("ankle") == ("course-table-1.1", "davy-audu-1987")


def test_course_table_as_printed() -> None:
    t = PASSIVE_SETS["course-table-1.1"]
    assert t["hip"] == PassiveParams(3.09, 2.6, 5.8, 8.7, 1.3, -10.0, 10.0, "rad")
    assert t["knee"] == PassiveParams(10.0, 6.1, 5.9, 10.5, 21.8, 10.0, 67.0, "rad")
    assert t["ankle"] == PassiveParams(0.943, 2.0, 5.0, 2.0, 5.0, -15.0, 25.0, "rad")


def test_course_knee_row_cannot_hang_at_90_deg() -> None:
    """With Table 1.1's knee a seated shank rests near 63 deg (gravity m g d cos q against tau_p)."""
    knee = PASSIVE_SETS["course-table-1.1"]["knee"]
    for table in ("course", "winter"):
        (seg,) = anthropometry.segments(table, "knee", Subject(70.0, 1.72))
        mgd = seg.mass_kg * 9.81 * math.hypot(seg.com_m, seg.com_offset_m)
        q = np.radians(np.linspace(30.0, 89.0, 59001))
        net = knee.moment(q) + mgd * np.cos(q)
        rest = math.degrees(q[np.argmax(net < 0)])
        assert 62.0 < rest < 66.0, (table, rest)
        assert knee.moment(math.radians(90.0)) < -5e4  # ~ -6.6e4 N m at 90 deg


def test_arm_sets_match_the_course() -> None:
    normal = PASSIVE_SETS["course-arm-passive-normal"]
    assert normal["shoulder"] == PassiveParams(0.2, 2.5, 0.25, 2.0, 0.20, -20.0, 150.0, "deg")
    assert normal["elbow"] == PassiveParams(0.3, 3.0, 0.35, 7.0, 0.45, -5.0, 150.0, "deg")
    assert normal["wrist"] == PassiveParams(0.10, 1.8, 0.30, 1.8, 0.30, 0.0, 80.0, "deg")
    under = PASSIVE_SETS["course-arm-passive-underdamped"]
    over = PASSIVE_SETS["course-arm-passive-overdamped"]
    for joint, (cu, co) in {"shoulder": (0.02, 2.0), "elbow": (0.03, 3.0), "wrist": (0.01, 10.0)}.items():
        assert under[joint].c == cu and over[joint].c == co
        for p in (under[joint], over[joint]):
            assert (p.k1, p.k2, p.k3, p.k4, p.phi1_deg, p.phi2_deg) == (
                normal[joint].k1, normal[joint].k2, normal[joint].k3, normal[joint].k4,
                normal[joint].phi1_deg, normal[joint].phi2_deg)
    a1, a2, a3 = (PASSIVE_SETS[f"course-arm-active-{n}"] for n in (1, 2, 3))
    assert a1["shoulder"] == PassiveParams(0.5, 0.1, 0.5, 0.1, 0.5, -45.0, 120.0, "deg")
    assert a1["elbow"] == PassiveParams(0.2, 0.1, 0.5, 0.1, 0.5, 0.0, 140.0, "deg")
    assert a1["wrist"] == PassiveParams(0.05, 0.01, 0.5, 0.01, 0.5, 0.0, 60.0, "deg")
    assert a2["shoulder"] == PassiveParams(0.8, 0.1, 0.5, 0.1, 0.5, -45.0, 120.0, "deg")
    assert a2["elbow"] == PassiveParams(0.5, 0.1, 0.5, 0.1, 0.5, 0.0, 280.0, "deg")
    assert a2["wrist"] == PassiveParams(0.35, 0.01, 0.5, 0.01, 0.5, 0.0, 120.0, "deg")
    assert a3["shoulder"].phi2_deg == 220.0 and a3["elbow"] == a2["elbow"] and a3["wrist"] == a2["wrist"]


def test_degree_exponent_reproduces_the_course_program() -> None:
    """ComputePassiveTorque: -c dtheta + k1 exp(-k2 (thDeg - phi1)) - k3 exp(k4 (thDeg - phi2))."""
    p = PASSIVE_SETS["course-arm-passive-normal"]["elbow"]
    for th_deg, dth in ((-8.0, 0.3), (20.0, -1.0), (140.0, 2.0), (155.0, 0.0)):
        course = (-p.c * dth + p.k1 * math.exp(-p.k2 * (th_deg - p.phi1_deg))
                  - p.k3 * math.exp(p.k4 * (th_deg - p.phi2_deg)))
        assert p.moment(math.radians(th_deg), dth) == pytest.approx(course, rel=1e-12)


def test_davy_audu_knee_reproduces_simm() -> None:
    """SIMM knee (angle negative in flexion): tau_simm = 3.1 e^{-5.9 (q_s + 1.92)}
    - 10.5 e^{-11.8 (-0.1 - q_s)} - 1.0 qdot_s. With q_s = -q, the flexion moment is -tau_simm."""
    knee = PASSIVE_SETS["davy-audu-1987"]["knee"]
    assert (knee.k1, knee.k2, knee.k3, knee.k4, knee.c) == (10.5, 11.8, 3.1, 5.9, 1.0)
    assert knee.phi1_deg == pytest.approx(5.73, abs=5e-3) and knee.phi2_deg == pytest.approx(110.0, abs=0.01)
    for q_deg in (-10.0, 0.0, 5.0, 30.0, 60.0, 90.0, 110.0, 125.0):
        for qdot in (-2.0, 0.0, 1.5):
            q_s, qdot_s = -math.radians(q_deg), -qdot
            simm = (3.1 * math.exp(-5.9 * (q_s + 1.92)) - 10.5 * math.exp(-11.8 * (-0.1 - q_s))
                    - 1.0 * qdot_s)
            assert knee.moment(math.radians(q_deg), qdot) == pytest.approx(-simm, rel=1e-12, abs=1e-12)


def test_davy_audu_hip_and_ankle_reproduce_simm() -> None:
    hip, ankle = PASSIVE_SETS["davy-audu-1987"]["hip"], PASSIVE_SETS["davy-audu-1987"]["ankle"]
    assert hip.phi1_deg == pytest.approx(10.0, abs=5e-3) and hip.phi2_deg == pytest.approx(110.0, abs=0.01)
    assert ankle.phi1_deg == pytest.approx(-30.0, abs=5e-3)
    assert ankle.phi2_deg == pytest.approx(20.0, abs=5e-3)
    for q in np.radians([-40.0, -20.0, 0.0, 15.0, 45.0, 100.0, 120.0]):
        for qdot in (-1.0, 0.0, 2.0):
            h = 2.6 * math.exp(-5.8 * (q - 0.1745)) - 8.7 * math.exp(-1.3 * (1.92 - q)) - 1.09 * qdot
            a = 2.0 * math.exp(-5.0 * (q + 0.5236)) - 9.0 * math.exp(-5.0 * (0.3491 - q)) - 0.943 * qdot
            assert hip.moment(q, qdot) == pytest.approx(h, rel=1e-12, abs=1e-12)
            assert ankle.moment(q, qdot) == pytest.approx(a, rel=1e-12, abs=1e-12)


def test_audu_1985() -> None:
    audu = PASSIVE_SETS["audu-1985"]
    assert set(audu) == {"hip", "knee"} and audu["knee"].c == 0.0 and audu["hip"].c == 0.0
    assert audu["knee"].phi2_deg == pytest.approx(69.79, abs=0.01)
    assert audu["hip"].phi2_deg == pytest.approx(54.4, abs=0.05)
    for a in (0.0, 0.5, 1.0, 1.4):  # the thesis' knee equation, flexion a > 0
        t = -3.1 * math.exp(-5.9 * (-a + 1.218)) + 10.5 * math.exp(-11.8 * (a - 0.09))
        assert audu["knee"].moment(a) == pytest.approx(t, rel=1e-12)


def test_overrides_reach_into_arrays_of_tables_by_index():
    """``muscles.1.fmax_n=900``: the second [[muscles]] table; the base is not changed, and an
    index past the list, or a key into a list, is refused with the range allowed."""
    from limbsim.model.scenario import load_scenario

    base = load_scenario("knee-cocontraction")
    sc = load_scenario("knee-cocontraction", ["muscles.1.fmax_n=900.0",
                                              "muscles.0.stimulation.amplitude=0.7"])
    assert sc.muscles[1].fmax_n == 900.0 and sc.muscles[0].fmax_n == base.muscles[0].fmax_n
    assert sc.muscles[0].stimulation.amplitude == 0.7
    assert load_scenario("knee-cocontraction").muscles[1].fmax_n == base.muscles[1].fmax_n
    with pytest.raises(InputError, match=r"muscles\.<index>\.<key> with an index of the 2 "
                                         r"\[\[muscles\]\] tables, 0 to 1"):
        load_scenario("knee-cocontraction", ["muscles.2.fmax_n=900.0"])
    with pytest.raises(InputError, match="0 to 1"):
        load_scenario("knee-cocontraction", ["muscles.fmax_n=900.0"])


def test_a_relative_csv_path_is_read_beside_the_scenario_file(tmp_path, monkeypatch):
    """A scenario and its stimulus table move together: ``csv_path = "stim.csv"`` names the file
    beside the TOML whatever the working directory; one found only from the working directory
    is still read from there."""
    from limbsim.model.scenario import builtin_toml, load_scenario

    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "stim.csv").write_text("time_s,stimulus\n0.0,0.0\n1.0,0.7\n")
    text = builtin_toml("knee-extension").replace(
        'profile = "trapezoid"', 'profile = "csv"\ncsv_path = "stim.csv"')
    (folder / "run.toml").write_text(text)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(tmp_path / "study" / "run.toml")
    assert sc.stimulation.csv_path == str(folder / "stim.csv")
    stim = sc.muscle_channels()[0][1]
    assert list(stim.values) == [0.0, 0.7]
    (elsewhere / "own.csv").write_text("time_s,stimulus\n0.0,0.1\n1.0,0.2\n")
    (folder / "cwd.toml").write_text(text.replace('"stim.csv"', '"own.csv"'))
    assert load_scenario(folder / "cwd.toml").stimulation.csv_path == "own.csv"


def test_keyword_and_dict_overrides_are_the_set_strings() -> None:
    """run(name, a__b=v) and run(name, {"a.b": v}) run the scenario that --set a.b=v loads; a
    key that is not in the schema is named as the dotted key."""
    from limbsim.sim.simulation import run

    by_set = load_scenario("knee-pendulum", ["joints.knee.passive.c=2.5", "simulation.duration_s=0.5"])
    by_keyword = run("knee-pendulum", joints__knee__passive__c=2.5, simulation__duration_s=0.5)
    by_dict = run("knee-pendulum", {"joints.knee.passive.c": 2.5, "simulation.duration_s": 0.5})
    assert by_keyword.scenario == by_set == by_dict.scenario
    np.testing.assert_array_equal(by_keyword["knee_deg"], by_dict["knee_deg"])
    with pytest.raises(InputError) as info:
        run("knee-pendulum", joints__knee__passive__cc=2.5)
    assert info.value.field == "joints.knee.passive.cc"
    with pytest.raises(InputError) as info:
        run("knee-pendulum", joints__knee__passive__c__x=2.5)
    assert info.value.field == "override joints.knee.passive.c.x" and info.value.value == 2.5
