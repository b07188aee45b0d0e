"""Inverse dynamics (issue #19): the analytic answer, the forward model's own moments, and
OpenSim's InverseDynamicsTool on the same exported model and sampled motion."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import limbsim
from limbsim.analysis.inverse import inverse_dynamics, inverse_dynamics_of_samples
from limbsim.errors import InputError
from limbsim.model.scenario import load_scenario
from limbsim.physics.terms import passive as P

#: The smooth arm motion of the OpenSim comparison: q_j = off_j + amp_j sin(w_j t), rad.
ARM_OFF, ARM_AMP, ARM_W = np.array([0.2, 0.4, 0.1]), np.array([0.5, 0.6, 0.3]), np.array(
    [2.0, 3.0, 5.0])


def _arm_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s, c = np.sin(ARM_W * t[:, None]), np.cos(ARM_W * t[:, None])
    return ARM_OFF + ARM_AMP * s, ARM_AMP * ARM_W * c, -ARM_AMP * ARM_W**2 * s


def test_the_knee_moment_is_the_analytic_one() -> None:
    """One segment: moment = I q'' + m g d sin(theta) (the gravity constants) - the passive
    moment of Davy & Audu's knee (its formula, evaluated here), to 1e-9 N m from exact
    derivatives of q = 0.6 + 0.5 sin 3t; the parts are those terms."""
    sc = load_scenario("knee-pendulum")
    chain = limbsim.build_chain("knee", limbsim.Subject(70, 1.72), "winter", 9.81)
    passive = sc.resolved_passive()
    t = np.linspace(0.0, 2.0, 401)
    q, qd, qdd = 0.6 + 0.5 * np.sin(3 * t), 1.5 * np.cos(3 * t), -4.5 * np.sin(3 * t)
    cols = inverse_dynamics(chain, t, q[:, None], qd[:, None], qdd[:, None],
                            joint_terms={"passive": passive})
    sigma = chain.sigma[0]
    theta = chain.base_rad + sigma * q
    inertial = chain.A[0, 0] * qdd
    gravity = sigma * (chain.Gs[0] * np.sin(theta) + chain.Gk[0] * np.cos(theta))
    c, k1, k2, k3, k4, phi1, phi2 = P.config_row(passive["knee"])
    applied = np.array([P.passive_elastic(k1, k2, k3, k4, phi1, phi2, x) for x in q]) - c * qd
    assert np.abs(applied).max() > 1.0 and np.abs(inertial).max() > 0.5
    for name, expected in (("inertial", inertial), ("gravity", gravity), ("passive", applied),
                           ("moment", inertial + gravity - applied)):
        np.testing.assert_allclose(cols[f"knee_{name}_n_m"], expected, rtol=0, atol=1e-9)


def test_a_forward_run_driven_by_pd_gives_back_its_moments() -> None:
    """arm-active-1 (course springs and PD tracking) run forward; its states and accelerations
    go into inverse dynamics with the springs as the passive part: the moments are the PD's, to
    1e-8 N m at every sample."""
    r = limbsim.run("arm-active-1", ["simulation.duration_s=2"])
    sc = load_scenario("arm-active-1")
    from limbsim.sim.simulation import scenario_model

    chain, forces = scenario_model(sc)
    joints = chain.joints
    q, qd, qdd = (np.radians(np.stack([r[f"{j}_{s}"] for j in joints], axis=1))
                  for s in ("deg", "vel_deg_s", "acc_deg_s2"))
    cols = inverse_dynamics(chain, r["time_s"], q, qd, qdd,
                            joint_terms={"passive": forces["passive"]})
    for j in joints:
        pd = r[f"{j}_active_torque_n_m"]
        assert np.abs(pd).max() > 1.0
        np.testing.assert_allclose(cols[f"{j}_moment_n_m"], pd, rtol=0, atol=1e-8)


def _write_mot(path: Path, t: np.ndarray, q_rad: np.ndarray, joints: tuple[str, ...]) -> None:
    lines = ["motion", "version=1", f"nRows={t.size}", f"nColumns={1 + len(joints)}",
             "inDegrees=yes", "endheader", "\t".join(["time", *joints])]
    lines += ["\t".join([repr(float(t[k]))] + [repr(float(x)) for x in np.degrees(q_rad[k])])
              for k in range(t.size)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_opensims_inverse_dynamics_tool_agrees_on_the_exported_arm(tmp_path: Path) -> None:
    """The arm with arm-passive-normal's passive moments exported by chain_to_osim; a smooth
    motion sampled at 1 kHz for 2 s as a .mot: OpenSim 4.6's InverseDynamicsTool (coordinates
    splined, no filter, the passive forces included) and limbsim's quintic spline agree to
    1e-5 N m over the middle 90 % (measured: 5e-9), and limbsim is within 1e-6 N m of the
    moments from exact derivatives there (measured: 5e-10)."""
    pytest.importorskip("opensim")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from limbsim.io.export.osim import chain_to_osim
    from validation.peers import import_opensim

    osim = import_opensim()
    sc = load_scenario("arm-passive-normal")
    chain = limbsim.build_chain("arm", sc.to_subject(), sc.subject.segments, 9.81)
    terms = {"passive": sc.resolved_passive()}
    t = np.arange(2001) * 1e-3
    q, qd, qdd = _arm_motion(t)
    exact = inverse_dynamics(chain, t, q, qd, qdd, joint_terms=terms)
    ours = inverse_dynamics_of_samples(chain, t, q, joint_terms=terms)
    (tmp_path / "arm.osim").write_text(chain_to_osim(chain, passive=terms["passive"]),
                                       encoding="utf-8")
    _write_mot(tmp_path / "motion.mot", t, q, chain.joints)
    model = osim.Model(str(tmp_path / "arm.osim"))  # kept alive: the tool holds a reference
    tool = osim.InverseDynamicsTool()
    tool.setModel(model)
    tool.setCoordinatesFileName(str(tmp_path / "motion.mot"))
    tool.setStartTime(0.0)
    tool.setEndTime(2.0)
    tool.setLowpassCutoffFrequency(-1.0)
    tool.setExcludedForces(osim.ArrayStr())  # the passive forces stay in the model
    tool.setResultsDir(str(tmp_path))
    tool.setOutputGenForceFileName("id.sto")
    assert tool.run()
    del tool  # before the model it points to (freed the other way round, OpenSim can crash)
    del model
    table = osim.TimeSeriesTable(str(tmp_path / "id.sto"))
    np.testing.assert_allclose(np.array(table.getIndependentColumn()), t, rtol=0, atol=1e-12)
    middle = (t >= 0.1) & (t <= 1.9)
    for j in chain.joints:
        theirs = table.getDependentColumn(f"{j}_moment").to_numpy()
        assert np.abs(exact[f"{j}_moment_n_m"]).max() > 1.0
        assert np.abs(theirs - ours[f"{j}_moment_n_m"])[middle].max() <= 1e-5
        assert np.abs(ours[f"{j}_moment_n_m"] - exact[f"{j}_moment_n_m"])[middle].max() <= 1e-6


def test_limbsim_inverse_writes_the_moments_and_their_parts(tmp_path: Path) -> None:
    """The CLI on a goniometer-style CSV of the arm motion (a "Time (s)" column, <joint>_deg):
    inverse.csv with time_s, one <joint>_moment_n_m per joint, then the parts, equal to the
    library's; the same motion as an OpenSim .mot (bare coordinate names, inDegrees) gives
    the same moments; a missing column is named with the file's columns."""
    t = np.arange(1001) * 2e-3
    q, _, _ = _arm_motion(t)
    data = tmp_path / "arm.csv"
    np.savetxt(data, np.column_stack([t, np.degrees(q)]), delimiter=",",
               header="Time (s),shoulder_deg,elbow_deg,wrist_deg", comments="", fmt="%.17g")
    mot = tmp_path / "arm.mot"
    chain_joints = ("shoulder", "elbow", "wrist")
    _write_mot(mot, t, q, chain_joints)
    outputs = []
    for source, out in ((data, tmp_path / "a"), (mot, tmp_path / "b")):
        done = subprocess.run([sys.executable, "-m", "limbsim", "inverse", str(source),
                               "--scenario", "arm-passive-normal", "--out", str(out)],
                              capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
        assert (out / "inverse.png").stat().st_size > 10_000
        with open(out / "inverse.csv", encoding="utf-8") as f:
            rows = list(csv.reader(f))
        outputs.append((rows[0], np.array(rows[1:], dtype=float)))
    header, values = outputs[0]
    parts = [f"{j}_{p}_n_m" for p in ("inertial", "gravity", "passive") for j in chain_joints]
    assert header == ["time_s"] + [f"{j}_moment_n_m" for j in chain_joints] + parts
    sc = load_scenario("arm-passive-normal")
    from limbsim.sim.simulation import scenario_model

    chain, forces = scenario_model(sc)
    lib = inverse_dynamics_of_samples(chain, t, q, joint_terms={"passive": forces["passive"]})
    for k, name in enumerate(header):
        np.testing.assert_allclose(values[:, k], lib[name], rtol=0, atol=1e-9)
    np.testing.assert_allclose(outputs[1][1], values, rtol=0, atol=1e-9)
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,shoulder_deg,elbow_deg\n0,1,2\n1,2,3\n", encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "limbsim", "inverse", str(bad), "--model", "arm",
                           "--height", "1.72", "--mass", "70", "--out", str(tmp_path / "c")],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert "no column for the wrist" in done.stderr and "elbow_deg" in done.stderr
    done = subprocess.run([sys.executable, "-m", "limbsim", "inverse", str(data), "--scenario",
                           "arm-passive-normal", "--mass", "80", "--out", str(tmp_path / "d")],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "--mass = 80" in done.stderr


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"lowpass_hz": 495.0}, "0 < cutoff"),
    ({"lowpass_hz": 600.0}, "0 < cutoff"),
    ({"lowpass_hz": 0.0}, "0 < cutoff"),
    ({"q_bad": True}, "non-finite angle"),
])
def test_bad_motions_are_refused_naming_the_input(kwargs: dict[str, Any], words: str) -> None:
    chain = limbsim.build_chain("knee", limbsim.Subject(70, 1.72), "winter", 9.81)
    t = np.arange(100) * 1e-3
    q = np.sin(t)[:, None]
    if kwargs.pop("q_bad", False):
        q[40] = math.nan
    with pytest.raises(InputError, match=words):
        inverse_dynamics_of_samples(chain, t, q, **kwargs)


def test_the_lowpass_is_3_db_down_at_its_cutoff_and_passes_slow_motion() -> None:
    """The zero-lag filter (2nd-order Butterworth forward and backward): a sine at the cutoff
    keeps 1/sqrt(2) of its amplitude (-3 dB), one at a tenth of it passes to 1e-4, one at five
    times it is gone below 1 %; at 100 and at 1000 Hz."""
    from limbsim.analysis.inverse import lowpass

    for rate, cutoff in ((100.0, 6.0), (1000.0, 6.0), (1000.0, 50.0)):
        t = np.arange(int(40 * rate)) / rate
        middle = slice(len(t) // 4, 3 * len(t) // 4)  # away from filtfilt's end transients
        for f, expected, tol in ((cutoff, 2**-0.5, 2e-3), (cutoff / 10, 1.0, 1e-4),
                                 (cutoff * 5, 0.0, 1e-2)):
            x = np.sin(2 * np.pi * f * t)
            gain = np.abs(lowpass(t, x[:, None], cutoff)[middle, 0]).max()
            assert gain == pytest.approx(expected, abs=tol), (rate, cutoff, f)


def test_a_scenarios_tone_is_part_of_the_passive_moments_and_srs_is_refused() -> None:
    """knee-pendulum with a tone table: the passive part holds the tone's constant moment on top
    of the passive knee's; knee-pendulum-spastic (short-range stiffness and a delayed reflex,
    states of their own) is refused naming its table."""
    from limbsim.analysis.inverse import scenario_terms

    t = np.linspace(0.0, 1.0, 201)
    q = (1.0 + 0.3 * np.sin(4 * t))[:, None]
    base_chain, base = scenario_terms(load_scenario("knee-pendulum"))
    toned_chain, toned = scenario_terms(load_scenario("knee-pendulum",
                                                      ["joints.knee.tone.torque_n_m=-2.5"]))
    plain = inverse_dynamics_of_samples(base_chain, t, q, **base)
    with_tone = inverse_dynamics_of_samples(toned_chain, t, q, **toned)
    np.testing.assert_allclose(with_tone["knee_passive_n_m"] - plain["knee_passive_n_m"], -2.5,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(with_tone["knee_moment_n_m"] - plain["knee_moment_n_m"], 2.5,
                               rtol=0, atol=1e-12)
    chain, spastic = scenario_terms(load_scenario("knee-pendulum-spastic"))
    with pytest.raises(InputError, match=r"joints\.knee\.srs"):
        inverse_dynamics_of_samples(chain, t, q, **spastic)
