"""limbsim against OpenSim: the exported .osim has the same bodies, COMs, inertias, mass matrix,
passive moments and 5 s trajectories (limbsim RK4 at dt 1e-4 against OpenSim's Manager at
accuracy 1e-10, to 1e-8 rad) as limbsim's closed-form chain, in clinical joint angles; trajectory
files (.sto) load as states of the exported model; ``limbsim export`` writes files both peers load.
The rigid two-angle knee's ``.osim`` (a ``BallJoint``, whose coordinates and speeds are pinned
down here) follows limbsim's runs to 1e-8 rad, also through and near the pole. The knee with one
De Groote muscle (issue #17) exported as a ``DeGrooteFregly2016Muscle`` follows limbsim's runs to
1e-6 rad over 2 s (constant activation, a step of excitation, Geyer's moment arm, the parallel
element), with the same path, force and activation; a muscle OpenSim's cannot be is refused or
listed as not exported, and ``limbsim export`` carries a scenario's De Groote muscles.

The OpenSim tests skip when ``opensim`` cannot be imported; the export tests that need only MuJoCo
or nothing run regardless. The comparisons use the cases and the OpenSim peer of validation/
(:mod:`validation.cases`, :mod:`validation.peers`), the same ones ``make validate`` tabulates in
docs/validation.md.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from limbsim.cli.main import main as cli_main
from limbsim.errors import InputError
from limbsim.io.export.ball import INITIAL_KEYS, orientation
from limbsim.io.export.cli_export import export_file
from limbsim.io.export.osim import (
    BALL_COORDINATES,
    BALL_JOINT,
    LONG_AXIS_INERTIA_RATIO,
    chain_to_osim,
    muscle_export_problem,
    passive_expression,
    spherical_to_osim,
)
from limbsim.io.export.storage import speed_label, value_label, write_sto
from limbsim.model.passive_sets import DAVY_AUDU_1987
from limbsim.sim.simulation import run
from validation.cases import (
    CASE_NAMES,
    CHAOTIC_LEG_START_DEG,
    MUSCLE_CASES,
    MUSCLE_DT_S,
    MUSCLE_OPENSIM_ACCURACY,
    MUSCLE_OPENSIM_EVERY,
    OPENSIM_ACCURACY,
    OPENSIM_EVERY,
    PASSIVE_SETS,
    SPHERICAL_CASES,
    SPHERICAL_OPENSIM_ACCURACY,
    SPHERICAL_OPENSIM_EVERY,
    axis_differences,
    chain_of,
    degroote_quadriceps,
    energy_scale,
    joint_mass_matrix,
    limbsim_muscle,
    limbsim_spherical,
    limbsim_trajectory,
    make_case,
    muscle_case,
    muscle_path,
    random_configurations,
    spherical_case,
    spherical_file,
    spherical_knee,
    stand_in_knee,
)
from validation.checks import (
    MUSCLE_ACTIVATION_TOL,
    MUSCLE_ANGLE_TOL_RAD,
    MUSCLE_FORCE_REL_TOL,
    MUSCLE_PATH_ANGLES_DEG,
    MUSCLE_PATH_TOL_M,
    OPENSIM_ANGLE_TOL_RAD,
    OPENSIM_ENERGY_DRIFT_REL_TOL,
    RK4_ENERGY_DRIFT_REL_TOL,
    SPHERICAL_ANGLE_TOL_RAD,
    SPHERICAL_CONSERVATION_REL_TOL,
    spherical_energy_scale,
)
from validation.peers import (
    MuJoCoPeer,
    MuscleOpenSimPeer,
    OpenSimPeer,
    SphericalOpenSimPeer,
    import_opensim,
    load_model,
    opensim_times,
)

#: The chains of the issue: the knee (course and Winter segments), the arm and the leg.
CHAINS = [("knee", "course"), ("knee", "winter"), ("arm", "course"), ("leg", "winter")]


@pytest.fixture(scope="module")
def osim() -> Any:
    """The opensim module (test skipped without it), log file off, console at 'warn'."""
    pytest.importorskip("opensim")
    return import_opensim()


# -- the model file ------------------------------------------------------------------------------
@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_file_loads_without_warnings(osim: Any, kind: str, table: str, tmp_path: Path) -> None:
    """No warning while loading and initializing (with every passive force); the sink does
    capture OpenSim's log (its info messages appear at level info)."""
    chain = chain_of(kind, table)
    p = OpenSimPeer(chain, PASSIVE_SETS[kind])
    assert p.warnings == ""
    path = tmp_path / "model.osim"
    path.write_text(chain_to_osim(chain, passive=PASSIVE_SETS[kind]))
    sink = osim.StringLogSink()
    osim.Logger.addSink(sink)
    osim.Logger.setLevelString("info")
    try:
        osim.Model(str(path)).initSystem()
    finally:
        osim.Logger.removeSink(sink)
        osim.Logger.setLevelString("warn")
    assert "Loaded model" in sink.getString()


def test_no_log_file_in_the_working_directory(osim: Any, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    OpenSimPeer(chain_of("knee", "winter"), DAVY_AUDU_1987)
    assert not (tmp_path / "opensim.log").exists()


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_bodies_joints_and_forces_match_the_chain(osim: Any, kind: str, table: str) -> None:
    """Masses, mass centers (body frame), inertias about the mass center, pin joints whose
    coordinates are named after the joints, gravity, and one passive force per joint."""
    chain = chain_of(kind, table)
    p = OpenSimPeer(chain, PASSIVE_SETS[kind])
    model = p.model
    assert model.getBodySet().getSize() == chain.n
    assert model.getJointSet().getSize() == chain.n
    assert model.getCoordinateSet().getSize() == chain.n
    gravity = model.getGravity()
    assert [gravity.get(i) for i in range(3)] == [0.0, -chain.gravity_m_s2, 0.0]
    for i, (seg, joint) in enumerate(zip(chain.segments, chain.joints, strict=True)):
        body = model.getBodySet().get(seg.name)
        assert body.getMass() == seg.mass_kg
        com = body.getMassCenter()
        assert [com.get(k) for k in range(3)] == [seg.com_offset_m, -seg.com_m, 0.0]
        inertia = body.getInertia()
        moments = inertia.getMoments()
        products = inertia.getProducts()
        assert [moments.get(k) for k in range(3)] == pytest.approx(
            [seg.inertia_kg_m2, LONG_AXIS_INERTIA_RATIO * seg.inertia_kg_m2, seg.inertia_kg_m2],
            rel=1e-15)
        assert [products.get(k) for k in range(3)] == [0.0, 0.0, 0.0]
        j = model.getJointSet().get(joint)
        assert j.getConcreteClassName() == "PinJoint"
        assert j.numCoordinates() == 1 and j.get_coordinates(0).getName() == joint
        assert p.coordinates[i].getName() == joint
        assert not p.coordinates[i].get_clamped() and not p.coordinates[i].get_locked()
    forces = model.getForceSet()
    assert [forces.get(i).getName() for i in range(forces.getSize())] == [
        f"{j}_passive" for j in chain.joints]
    assert all(forces.get(i).getConcreteClassName() == "ExpressionBasedCoordinateForce"
               for i in range(forces.getSize()))


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_com_positions_and_coordinate_convention(osim: Any, kind: str, table: str) -> None:
    """Ground COM positions (x, y) equal chain.com_positions(theta(q)) with coordinates = q, and
    z = 0: base orientation, pin-axis signs (knee flexion positive) and the foot's offset COM."""
    chain = chain_of(kind, table)
    p = OpenSimPeer(chain)
    for q in random_configurations(chain, seed=1):
        got = p.com_positions(q)
        np.testing.assert_allclose(got[:, :2], chain.com_positions(chain.segment_angles(q)),
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(got[:, 2], 0.0, atol=1e-15)  # sin(pi) of the knee flip


def test_seated_knee_zero_is_horizontal_and_half_pi_hangs(osim: Any) -> None:
    """The seated knee's coordinate is the clinical knee angle: 0 points the shank anterior
    (horizontal), pi/2 hangs it, and flexion beyond pi/2 swings it posterior."""
    chain = chain_of("knee", "winter")
    seg = chain.segments[0]
    p = OpenSimPeer(chain)
    np.testing.assert_allclose(p.com_positions([0.0])[0], [seg.com_m, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.com_positions([math.pi / 2])[0], [0.0, -seg.com_m, 0.0],
                               atol=1e-15)
    assert p.com_positions([2.0])[0][0] < 0.0


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_mass_matrix_in_joint_coordinates(osim: Any, kind: str, table: str) -> None:
    """calcM (after realizing Position) equals J^-T M(theta) J^-1 to 1e-12 relative."""
    chain = chain_of(kind, table)
    p = OpenSimPeer(chain)
    for q in random_configurations(chain, seed=2):
        expected = joint_mass_matrix(chain, q)
        got = p.mass_matrix(q)
        assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max(), (got, expected)


@pytest.mark.parametrize("kind", ["knee", "arm", "leg"])
def test_passive_force_equals_passive_params(osim: Any, kind: str) -> None:
    """The ExpressionBasedCoordinateForce of each joint is PassiveParams.moment(q, qdot), also for
    the course arm set's exponents per degree."""
    table = "winter"
    chain = chain_of(kind, table)
    p = OpenSimPeer(chain, PASSIVE_SETS[kind])
    forces = p.model.getForceSet()
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(-0.5, 2.0, chain.n)
        qd = rng.uniform(-3.0, 3.0, chain.n)
        p.set_state(q, qd)
        p.model.realizeVelocity(p.state)
        for i, joint in enumerate(chain.joints):
            force = osim.ExpressionBasedCoordinateForce.safeDownCast(forces.get(f"{joint}_passive"))
            expected = float(PASSIVE_SETS[kind][joint].moment(q[i], qd[i]))
            assert force.calcExpressionForce(p.state) == pytest.approx(expected, rel=1e-12,
                                                                       abs=1e-12)


def test_passive_expression_text() -> None:
    """No whitespace (OpenSim forbids it), negative numbers parenthesized, zero terms left out."""
    text = passive_expression(1.0, 2.0, 5.0, 9.0, 5.0, -0.5236, 0.3491)
    assert " " not in text
    assert text == "-(1.0)*qdot+(2.0)*exp(-(5.0)*(q-(-0.5236)))-(9.0)*exp(-(5.0)*((0.3491)-q))"
    assert passive_expression(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0) == "0"
    assert passive_expression(0.0, 3.0, 1.0, 0.0, 1.0, 0.0, 1.0) == "(3.0)*exp(-(1.0)*(q-(0.0)))"


def test_no_force_without_passive_parameters() -> None:
    text = chain_to_osim(chain_of("leg", "winter"))
    assert "ExpressionBasedCoordinateForce" not in text
    assert "CoordinateLimitForce" not in text


def test_bad_defaults_are_input_errors() -> None:
    chain = chain_of("arm", "course")
    with pytest.raises(InputError) as err:
        chain_to_osim(chain, default_q_rad=[0.0, 1.0])
    assert err.value.field == "default_q_rad"
    with pytest.raises(InputError):
        chain_to_osim(chain, default_qd_rad_s=[0.0, math.nan, 0.0])


# -- simulation ------------------------------------------------------------------------------------
@pytest.mark.parametrize("case_name", CASE_NAMES)
@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_trajectory_matches_opensim(osim: Any, kind: str, table: str, case_name: str) -> None:
    """5 s from rest, limbsim RK4 (dt 1e-4) against OpenSim's Manager (accuracy 1e-10), read at
    every 10 ms: joint angles within 1e-8 rad, the mechanical energy T + V (calcKineticEnergy +
    calcPotentialEnergy) within 1e-8 of the energy scale, and conserved without damping."""
    case = make_case(kind, table, case_name)
    assert case.opensim_accuracy == OPENSIM_ACCURACY
    chain = case.chain
    ours = limbsim_trajectory(case)
    assert np.ptp(ours.q, axis=0).min() > 0.1  # every joint actually moved
    theirs = OpenSimPeer(chain, case.passive).trajectory(case.q0_rad, opensim_times())
    ours10 = ours.every(OPENSIM_EVERY)
    np.testing.assert_array_equal(ours10.t, theirs.t)
    assert np.abs(ours10.q - theirs.q).max() <= OPENSIM_ANGLE_TOL_RAD
    scale = energy_scale(ours, chain)
    assert np.abs(ours10.energy - theirs.energy).max() <= OPENSIM_ANGLE_TOL_RAD * scale
    if case_name == "free":
        assert np.abs(theirs.energy - theirs.energy[0]).max() <= OPENSIM_ENERGY_DRIFT_REL_TOL * scale
        assert np.abs(ours.energy - ours.energy[0]).max() <= RK4_ENERGY_DRIFT_REL_TOL * scale
    else:
        assert theirs.energy[-1] < theirs.energy[0]  # the damping dissipated energy


def test_chaotic_leg_converges_with_opensim_accuracy(osim: Any) -> None:
    """The undamped leg from hip 40, knee 30, ankle 10 deg is chaotic: there OpenSim's own error
    at accuracy 1e-10 exceeds 1e-8 rad, and it shrinks a hundredfold at 1e-13 (towards limbsim)."""
    from dataclasses import replace

    case = replace(make_case("leg", "winter", "free"), start_deg=CHAOTIC_LEG_START_DEG)
    ours = limbsim_trajectory(case).every(OPENSIM_EVERY)
    p = OpenSimPeer(case.chain)
    coarse = np.abs(ours.q - p.trajectory(case.q0_rad, opensim_times(), accuracy=1e-10).q).max()
    fine = np.abs(ours.q - p.trajectory(case.q0_rad, opensim_times(), accuracy=1e-13).q).max()
    assert coarse > OPENSIM_ANGLE_TOL_RAD
    assert fine < coarse / 100 and fine <= OPENSIM_ANGLE_TOL_RAD


# -- trajectory files --------------------------------------------------------------------------------
def test_sto_loads_as_storage_table_and_states(osim: Any, tmp_path: Path) -> None:
    """write_sto: time first, inDegrees=yes, the exported coordinates' state paths; Storage and
    TimeSeriesTable read it; converted to radians it is a StatesTrajectory of the exported model
    with limbsim's angles and speeds."""
    res = run("arm-passive-normal", ["simulation.duration_s=0.2"])
    path = write_sto(res, tmp_path / "trajectory.sto")
    joints = res.joints
    labels = ["time"] + [value_label(j) for j in joints] + [speed_label(j) for j in joints]
    assert path.read_text().splitlines()[6].split("\t") == labels

    sto = osim.Storage(str(path))
    got = sto.getColumnLabels()
    assert [got.get(i) for i in range(got.getSize())] == labels
    assert sto.isInDegrees()
    assert sto.getSize() == res.t.shape[0]

    table = osim.TimeSeriesTable(str(path))
    assert list(table.getColumnLabels()) == labels[1:]
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    np.testing.assert_allclose(np.array(table.getIndependentColumn()), res.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(table.getDependentColumn(value_label("elbow")).to_numpy(),
                               res["elbow_deg"], rtol=1e-11, atol=1e-9)

    from limbsim.model.scenario import load_scenario, resolved_passive

    sc = load_scenario("arm-passive-normal")
    p = OpenSimPeer(chain_of("arm", "course"), resolved_passive(sc))
    for i, joint in enumerate(joints):
        assert sto.getStateIndex(f"/jointset/{joint}/{joint}/value") == i
        assert sto.getStateIndex(f"/jointset/{joint}/{joint}/speed") == len(joints) + i
    p.model.getSimbodyEngine().convertDegreesToRadians(sto)
    states = osim.StatesTrajectory.createFromStatesStorage(p.model, sto)
    assert states.getSize() == res.t.shape[0]
    k = res.t.shape[0] // 2
    state = states.get(k)
    assert state.getTime() == pytest.approx(res.t[k], abs=1e-12)
    for c, joint in zip(p.coordinates, joints, strict=True):
        assert c.getValue(state) == pytest.approx(math.radians(res[f"{joint}_deg"][k]),
                                                  rel=1e-10, abs=1e-12)
        assert c.getSpeedValue(state) == pytest.approx(
            math.radians(res[f"{joint}_vel_deg_s"][k]), rel=1e-10, abs=1e-12)


def test_sto_has_no_negative_zero(tmp_path: Path) -> None:
    res = run("knee-pendulum", ["simulation.duration_s=0.01"])
    text = write_sto(res, tmp_path / "t.sto").read_text()
    assert "\t-0\t" not in text and "\t-0\n" not in text


# -- limbsim export -----------------------------------------------------------------------------------
def test_export_scenario_to_osim_carries_passive_and_initial_state(osim: Any, tmp_path: Path
                                                                   ) -> None:
    """limbsim export SCENARIO --format osim: the coordinates default to the scenario's initial
    state and the passive force is the scenario's (Davy & Audu knee with c = 0.4)."""
    out = tmp_path / "pendulum.osim"
    assert cli_main(["export", "knee-pendulum", "--format", "osim", "--out", str(out)]) == 0
    model, state, warnings = load_model(osim, out)
    assert warnings == ""
    coord = model.getCoordinateSet().get("knee")
    assert coord.getValue(state) == 0.0
    force = osim.ExpressionBasedCoordinateForce.safeDownCast(model.getForceSet().get("knee_passive"))
    coord.setValue(state, 0.7)
    coord.setSpeedValue(state, 1.5)
    model.realizeVelocity(state)
    from limbsim.model.scenario import load_scenario, resolved_passive

    params = resolved_passive(load_scenario("knee-pendulum"))["knee"]
    assert params is not None and params.c == 0.4
    assert force.calcExpressionForce(state) == pytest.approx(float(params.moment(0.7, 1.5)),
                                                             rel=1e-12)

    out2 = tmp_path / "arm.osim"
    assert cli_main(["export", "arm-passive-normal", "--out", str(out2)]) == 0
    model2 = osim.Model(str(out2))
    state2 = model2.initSystem()
    assert model2.getCoordinateSet().get("elbow").getValue(state2) == pytest.approx(
        math.radians(20.0), rel=1e-15)


def test_export_model_kind_to_both_formats(tmp_path: Path, capfd: pytest.CaptureFixture[str]
                                           ) -> None:
    """limbsim export MODEL: the MJCF loads from its path in MuJoCo, silently, with the chain's
    masses; the .osim (format from the suffix) is OpenSim XML with one body per segment."""
    mujoco = pytest.importorskip("mujoco")
    xml = tmp_path / "leg.xml"
    assert cli_main(["export", "leg", "--height", "1.8", "--mass", "80", "--segments", "winter",
                     "--format", "mjcf", "--out", str(xml)]) == 0
    assert capfd.readouterr().err == ""
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert capfd.readouterr() == ("", "")
    from limbsim.model.chain import build_chain
    from limbsim.model.subject import Subject

    chain = build_chain("leg", Subject(80.0, 1.8), "winter", 9.81)
    assert [model.body(s.name).mass[0] for s in chain.segments] == [s.mass_kg for s in chain.segments]
    osim_path = tmp_path / "sub" / "leg.osim"
    report = export_file("leg", None, osim_path, height_m=1.8, mass_kg=80.0)
    assert report.fmt == "osim" and report.path == osim_path and osim_path.is_file()
    assert osim_path.read_text().count("<Body ") == 3


def test_export_scenario_to_mjcf_keeps_initial_state_and_notes(tmp_path: Path) -> None:
    """A scenario with a muscle: MJCF with the dt, the passive damping, an 'initial' keyframe and
    a comment naming what was not exported; the same simulation as limbsim over 0.2 s."""
    mujoco = pytest.importorskip("mujoco")
    out = tmp_path / "ext.xml"
    report = export_file("knee-extension", "mjcf", out)
    assert any("muscle" in n for n in report.not_exported)
    assert any("stimulation" in n for n in report.not_exported)
    text = out.read_text()
    assert "not exported" in text and "<keyframe>" in text
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.opt.timestep == 1e-3
    assert model.nkey == 1
    np.testing.assert_allclose(model.key_qpos[0], [math.radians(90.0)], rtol=1e-15)
    assert model.dof_damping[0] == DAVY_AUDU_1987["knee"].c
    # the pendulum scenario exported and stepped in MuJoCo is limbsim's run
    out2 = tmp_path / "pend.xml"
    export_file("arm-passive-normal", None, out2)
    from limbsim.model.scenario import load_scenario, resolved_passive

    sc = load_scenario("arm-passive-normal", ["simulation.duration_s=0.2"])
    chain = chain_of("arm", "course")
    peer_mj = MuJoCoPeer(chain, resolved_passive(sc), dt=sc.simulation.dt_s)
    m2 = mujoco.MjModel.from_xml_path(str(out2))
    np.testing.assert_allclose(m2.key_qpos[0], np.radians([35.0, 20.0, 10.0]), rtol=1e-15)
    theirs = peer_mj.trajectory(m2.key_qpos[0], int(round(0.2 / sc.simulation.dt_s)))
    res = run(sc)
    ours = np.radians(np.column_stack([res[f"{j}_deg"] for j in chain.joints]))
    assert np.abs(ours - theirs.q).max() <= 1e-12


def test_export_refuses_the_course_spherical_knee(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The course table's two-angle knee (a point-mass azimuthal inertia) is refused, naming the
    table, as a model kind and as the knee-spherical-swing scenario (whose table is course)."""
    out = tmp_path / "x.osim"
    code = cli_main(["export", "knee-spherical", "--segments", "course", "--height", "1.72",
                     "--mass", "70", "--out", str(out)])
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err
    assert err.startswith("limbsim: error: --segments = 'course'") and err.count("\n") == 1
    assert "not a rigid body" in err and "point mass" in err
    with pytest.raises(InputError) as exc:
        export_file("knee-spherical-swing", "mjcf", out)
    assert exc.value.field == "subject.segments" and exc.value.value == "course"


def test_export_spherical_knee_to_both_formats(osim: Any, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """limbsim export knee-spherical (winter by default) and the swing scenario with a rigid
    table: both files load, silently; unequal damping of theta and phi is refused."""
    mujoco = pytest.importorskip("mujoco")
    xml = tmp_path / "f.xml"
    assert cli_main(["export", "knee-spherical", "--height", "1.72", "--mass", "70", "--format",
                     "mjcf", "--out", str(xml)]) == 0
    assert "ball joint" in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert (model.nq, model.nv, model.nkey) == (4, 3, 0)
    path = tmp_path / "f.osim"
    assert cli_main(["export", "knee-spherical-swing", "--set", "subject.segments=winter",
                     "--out", str(path)]) == 0
    m, state, warnings = load_model(osim, path)
    assert warnings == ""
    assert m.getJointSet().get(BALL_JOINT).getConcreteClassName() == "BallJoint"
    # released at theta 40 deg with phidot 60 deg/s: R = Ry(-40 deg), omega = (0, 0, 60) deg/s
    # less its part along e
    values = [m.getCoordinateSet().get(c).getValue(state) for c in BALL_COORDINATES]
    np.testing.assert_allclose(values, [0.0, -math.radians(40.0), 0.0], atol=1e-15)
    with pytest.raises(InputError) as exc:
        export_file("knee-spherical-swing", "osim", path,
                    overrides=["subject.segments=winter", "joints.theta.passive.c=0.5"])
    assert exc.value.field == "joints.phi.passive.c"


# -- the rigid two-angle knee on a ball joint ------------------------------------------------------


#: limbsim's frame (x anterior, y left, z up) in OpenSim's ground (x anterior, y up, z right):
#: columns are limbsim's axes.
LIMBSIM_AXES = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _vec3(v: Any) -> np.ndarray:
    return np.array([v.get(i) for i in range(3)])


def test_spherical_osim_is_one_body_on_a_ball_joint(osim: Any) -> None:
    """No warning; mass, mass center (0, -d, 0), inertia (I_t, I_a, I_t) about it, a BallJoint
    with three free coordinates, gravity, and one damping force per coordinate."""
    knee = stand_in_knee()
    model, state, warnings = load_model(osim, spherical_to_osim(knee, damping=0.4))
    assert warnings == ""
    body = model.getBodySet().get(knee.segment.name)
    assert body.getMass() == 3.3
    assert list(_vec3(body.getMassCenter())) == [0.0, -0.25, 0.0]
    assert list(_vec3(body.getInertia().getMoments())) == [0.06, 0.01, 0.06]
    assert list(_vec3(body.getInertia().getProducts())) == [0.0, 0.0, 0.0]
    joint = model.getJointSet().get(BALL_JOINT)
    assert joint.getConcreteClassName() == "BallJoint" and joint.numCoordinates() == 3
    coords = model.getCoordinateSet()
    assert [coords.get(i).getName() for i in range(coords.getSize())] == list(BALL_COORDINATES)
    assert list(_vec3(model.getGravity())) == [0.0, -9.81, 0.0]
    forces = model.getForceSet()
    assert [forces.get(i).getName() for i in range(forces.getSize())] == [
        f"{c}_passive" for c in BALL_COORDINATES]
    speeds = (0.7, -1.1, 0.4)
    for c, u in zip(BALL_COORDINATES, speeds, strict=True):
        model.getCoordinateSet().get(c).setSpeedValue(state, u)
    model.realizeVelocity(state)
    for c, u in zip(BALL_COORDINATES, speeds, strict=True):
        force = osim.ExpressionBasedCoordinateForce.safeDownCast(forces.get(f"{c}_passive"))
        assert force.getCoordinateName() == c
        assert force.calcExpressionForce(state) == pytest.approx(-0.4 * u, rel=1e-15)
    assert "ExpressionBasedCoordinateForce" not in spherical_to_osim(knee)


def test_spherical_coordinates_are_xyz_angles_and_speeds_are_omega(osim: Any) -> None:
    """Found with OpenSim 4.6 and relied on by spherical_to_osim: the ball joint's coordinates
    are the body-fixed X-Y-Z angles of R = Rz(phi) Ry(-theta) in limbsim's frame and its speeds
    the angular velocity in that (world) frame, not the angles' rates. The defaults written are
    the initial state: COM at d e, COM velocity d edot, spin about u = -e; the mass matrix in the
    speeds is the inertia about the knee in the world, D (1 - e e^T) + I_a e e^T."""
    start = {"theta_deg": 35.0, "phi_deg": -50.0, "theta_vel_deg_s": 20.0,
             "phi_vel_deg_s": 60.0, "spin_deg_s": 200.0}
    knee = stand_in_knee()
    model, state, _ = load_model(osim, spherical_to_osim(knee, initial=start))
    assert state.getNQ() == 4 and state.getNU() == 3  # Euler angles, a 4th q unused
    th, ph, thd, phd, spin = np.radians([start[k] for k in INITIAL_KEYS])
    R = orientation(th, ph)
    e = -R[:, 2]
    edot = (thd * np.array([math.cos(th) * math.cos(ph), math.cos(th) * math.sin(ph), math.sin(th)])
            + math.sin(th) * phd * np.array([-math.sin(ph), math.cos(ph), 0.0]))
    body = model.getBodySet().get(knee.segment.name)
    model.realizeVelocity(state)
    com = LIMBSIM_AXES.T @ _vec3(body.findStationLocationInGround(state, body.getMassCenter()))
    np.testing.assert_allclose(com, 0.25 * e, atol=1e-15)
    v = LIMBSIM_AXES.T @ _vec3(body.findStationVelocityInGround(state, body.getMassCenter()))
    np.testing.assert_allclose(v, 0.25 * edot, atol=1e-14)
    omega = LIMBSIM_AXES.T @ _vec3(body.getAngularVelocityInGround(state))
    assert omega @ -e == pytest.approx(spin, rel=1e-14)
    coords = [model.getCoordinateSet().get(c) for c in BALL_COORDINATES]
    np.testing.assert_allclose([c.getSpeedValue(state) for c in coords], omega, atol=1e-15)
    # a second, arbitrary state: X-Y-Z angles, speeds omega
    q, u = [0.3, -0.2, 0.5], [0.7, -1.1, 0.4]
    for c, qi, ui in zip(coords, q, u, strict=True):
        c.setValue(state, qi, False)
        c.setSpeedValue(state, ui)
    model.realizeVelocity(state)
    rot = body.getTransformInGround(state).R()
    Rg = LIMBSIM_AXES.T @ np.array([[rot.get(i, j) for j in range(3)] for i in range(3)])
    Rg = Rg @ LIMBSIM_AXES  # the body's orientation in limbsim's frame, body z up the shank
    from scipy.spatial.transform import Rotation

    np.testing.assert_allclose(Rg, Rotation.from_euler("XYZ", q).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(LIMBSIM_AXES.T @ _vec3(body.getAngularVelocityInGround(state)), u,
                               atol=1e-15)
    M = osim.Matrix()
    model.getMatterSubsystem().calcM(state, M)
    e = -Rg[:, 2]
    expected = knee.D * (np.eye(3) - np.outer(e, e)) + 0.01 * np.outer(e, e)
    np.testing.assert_allclose([[M.get(i, j) for j in range(3)] for i in range(3)], expected,
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize(("argv", "field"), [
    (["knee", "--mass", "70", "--out", "k.osim"], "--height"),
    (["knee-pendulum", "--height", "1.8", "--out", "k.osim"], "--height"),
    (["arm", "--height", "1.72", "--mass", "70", "--out", "a.txt"], "--format"),
    (["arm", "--height", "172", "--mass", "70", "--out", "a.osim"], "--height"),
    (["no-such-scenario", "--out", "a.osim"], "MODEL_OR_SCENARIO"),
    (["knee", "--height", "1.72", "--mass", "70", "--set", "x=1", "--out", "k.osim"], "--set"),
])
def test_export_input_errors_name_the_option(argv: list[str], field: str, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli_main(["export", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"limbsim: error: {field} = ")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", [c.name for c in SPHERICAL_CASES])
def test_spherical_knee_follows_limbsim(osim: Any, name: str, tmp_path: Path) -> None:
    """limbsim's two-angle knee (knee-spherical-swing, winter table) written by limbsim export
    and integrated by OpenSim's Manager (accuracy 1e-12) on its BallJoint, read every 10 ms:
    theta, phi (away from the pole) and the shank's axis within 1e-8 rad over 5 s; T + V
    conserved without damping; the file loads silently and its mass matrix in the speeds is
    limbsim's inertia about the knee."""
    case = spherical_case(name)
    ours, res = limbsim_spherical(case)
    peer = SphericalOpenSimPeer(spherical_file(case, "osim", tmp_path))
    assert peer.warnings == ""
    knee = spherical_knee()
    e = -peer.rotation(peer.state)[:, 2]
    np.testing.assert_allclose(e, ours.e[0], atol=1e-15)
    expected = knee.D * (np.eye(3) - np.outer(e, e)) + knee.axial_inertia_kg_m2 * np.outer(e, e)
    np.testing.assert_allclose(peer.mass_matrix(), expected, rtol=0, atol=1e-15)
    theirs = peer.trajectory(ours.t[::SPHERICAL_OPENSIM_EVERY], accuracy=SPHERICAL_OPENSIM_ACCURACY)
    d = axis_differences(ours.every(SPHERICAL_OPENSIM_EVERY), theirs)
    assert d["axis"] <= SPHERICAL_ANGLE_TOL_RAD and d["theta"] <= SPHERICAL_ANGLE_TOL_RAD, d
    assert d["phi"] <= SPHERICAL_ANGLE_TOL_RAD, d
    if not case.damping:
        scale = spherical_energy_scale(res)
        assert np.ptp(theirs.energy) <= SPHERICAL_CONSERVATION_REL_TOL * scale
    else:
        assert theirs.energy[-1] < theirs.energy[0]


# -- one De Groote muscle at the seated knee (issue #17) -------------------------------------------
@pytest.mark.parametrize("name", [c.name for c in MUSCLE_CASES])
def test_muscle_knee_follows_limbsim(osim: Any, name: str) -> None:
    """The seated knee with its passive moments and one degroote-fregly-2016 extensor, exported
    by chain_to_osim and loaded silently: one DeGrooteFregly2016Muscle (rigid tendon, or
    elastic in OpenSim's explicit mode from limbsim's equilibrium) whose path is limbsim's
    rigid-tendon fiber length and moment arm, and over 2 s (limbsim RK4 at dt 1e-4 in one
    run; OpenSim's Manager at accuracy 1e-12, read every 10 ms) the knee angle
    within 1e-6 rad, the tendon force within 1e-6 Fmax and the activation within 1e-6."""
    case = muscle_case(name)
    peer = MuscleOpenSimPeer(case)
    assert peer.warnings == ""
    muscles = peer.model.getMuscles()
    assert muscles.getSize() == 1 and peer.muscle is not None
    elastic = case.muscle.tendon != "rigid"
    assert peer.muscle.get_ignore_tendon_compliance() is not elastic
    assert peer.muscle.get_tendon_slack_length() == case.muscle.tendon_slack_length_m
    if elastic:  # OpenSim starts from the exported equilibrium, to the last bit
        f_t = limbsim_muscle(case, duration=MUSCLE_DT_S).force[0] / case.muscle.fmax_n
        assert peer.muscle.getNormalizedTendonForce(peer.model.initializeState()) == f_t
    assert peer.model.getControllerSet().getSize() == 1
    q = np.radians(MUSCLE_PATH_ANGLES_DEG)
    length, arm = muscle_path(case, q)
    their_length, their_arm = peer.path(q)
    assert np.abs(their_length - length).max() <= MUSCLE_PATH_TOL_M
    assert np.abs(their_arm - arm).max() <= MUSCLE_PATH_TOL_M
    # an extensor: its moment extends the knee (negative q), Geyer's up to phi_max - 90 deg
    # flexion (105 deg)
    assert (arm[MUSCLE_PATH_ANGLES_DEG <= 100.0] < 0).all()
    ours = limbsim_muscle(case).every(MUSCLE_OPENSIM_EVERY)
    assert np.ptp(ours.q) > math.radians(60.0)  # the muscle lifted the shank
    theirs = peer.trajectory(ours.t, accuracy=MUSCLE_OPENSIM_ACCURACY)
    np.testing.assert_array_equal(theirs.t, ours.t)
    assert np.abs(theirs.q - ours.q).max() <= MUSCLE_ANGLE_TOL_RAD
    assert np.abs(theirs.force - ours.force).max() <= MUSCLE_FORCE_REL_TOL * case.muscle.fmax_n
    assert np.abs(theirs.activation - ours.activation).max() <= MUSCLE_ACTIVATION_TOL
    assert np.abs(theirs.fiber_length_norm - ours.fiber_length_norm).max() <= MUSCLE_ANGLE_TOL_RAD


def test_a_step_of_excitation_keeps_rk4_fourth_order() -> None:
    """The step of excitation at 0.5 s (on the time grid) in one run: RK4 converges at fourth
    order through it (the last stage of the step ending at the onset sees the stimulus from the
    left; seen from the right, as before, the run was first order: 6e-5 rad at dt 1e-4)."""
    case = muscle_case("step")
    assert case.step_onset_s == 0.5
    coarse, half, quarter = (limbsim_muscle(case, dt=4 * MUSCLE_DT_S / k) for k in (1, 2, 4))
    errors = [float(np.abs(a.q - b.every(2).q).max()) for a, b in ((coarse, half), (half, quarter))]
    assert errors[0] <= 1e-7 and 12.0 < errors[0] / errors[1] < 20.0


def test_muscle_cases_share_opensim_activation_constants() -> None:
    """OpenSim 4.6 latches the activation constants of the first DeGrooteFregly2016Muscle it
    evaluates in a process: every muscle compared here (the cases, knee-cocontraction's) has the
    same t_a, t_d and smoothing."""
    from limbsim.model.scenario import load_scenario

    muscles = [c.muscle for c in MUSCLE_CASES]
    muscles += [m for m, _ in load_scenario("knee-cocontraction").muscle_channels()]
    constants = {(m.t_rise_s, m.t_fall_s, m.activation_smoothing) for m in muscles}
    assert constants == {(0.015, 0.060, 10.0)}


@pytest.mark.parametrize(("fields", "profile", "words"), [
    ({"model": "course"}, {"profile": "step"}, "only the degroote-fregly-2016 model's curves"),
    ({"activation": "course"}, {"profile": "step"}, "De Groote's activation"),
    ({"fatigue": True}, {"profile": "step"}, "no fatigue"),
    ({"moment_arm": "geyer"}, {"profile": "step"}, "rho = 1"),  # Geyer's default rho 0.7
    ({"parallel_elastic": True, "k_pe": 5.0}, {"profile": "step"}, "k_pe = 4"),
    ({"initial_activation": 0.0}, {"profile": "step"}, "must be positive"),
    ({}, {"profile": "pid", "target_deg": 30.0, "kp": 2.0}, "closed loop"),
    ({"recruitment": "tanh"}, {"profile": "ramp", "rise_s": 0.2}, "not piecewise linear"),
    ({}, {"profile": "ramp", "onset_s": 0.5}, "zero rise or fall"),
    ({}, {"profile": "trapezoid", "rise_s": 0.2, "plateau_s": 0.5}, "zero rise or fall"),
    ({}, {"profile": "csv", "times_s": np.array([0.0, 0.5, 0.5, 1.0]),
          "values": np.array([0.0, 0.0, 0.8, 0.8])}, "increasing times"),
])
def test_unexportable_muscle_is_refused(fields: dict[str, Any], profile: dict[str, Any],
                                        words: str) -> None:
    """chain_to_osim refuses, as an InputError naming the muscle and the reason, a muscle
    OpenSim's DeGrooteFregly2016Muscle cannot be or an excitation its PrescribedController
    would not follow (a jump inside a piecewise linear profile)."""
    from limbsim.model.muscles import Stimulation

    muscle = degroote_quadriceps(**{"initial_activation": 0.05, **fields})
    stimulation = Stimulation(**profile)
    problem = muscle_export_problem(muscle, stimulation)
    assert problem is not None and words in problem
    with pytest.raises(InputError) as err:
        chain_to_osim(chain_of("knee", "winter"), muscles=[(muscle, stimulation)])
    assert err.value.field == "muscles.quadriceps" and words in str(err.value)
    assert muscle_export_problem(degroote_quadriceps(initial_activation=0.05),
                                 Stimulation("ramp", rise_s=0.2)) is None
    with pytest.raises(InputError) as err:
        chain_to_osim(chain_of("knee", "winter"),
                      muscles=[(degroote_quadriceps(joint="elbow", initial_activation=0.05),
                                Stimulation("step"))])
    assert err.value.field == "muscles.quadriceps.joint"


def test_export_lists_the_course_muscle_as_not_exported(osim: Any, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """limbsim export knee-extension --format osim: the course's quadriceps (parabola, course
    activation) is printed and commented as not exported, with the reason; the file loads
    silently with the passive model and no muscle or controller."""
    out = tmp_path / "extension.osim"
    assert cli_main(["export", "knee-extension", "--format", "osim", "--out", str(out)]) == 0
    printed = capsys.readouterr().err
    assert "not exported" in printed and "stimulated muscle muscle at knee" in printed
    assert "only the degroote-fregly-2016 model's curves" in printed
    text = out.read_text()
    assert "not exported" in text and "stimulation profile trapezoid ([muscle])" in text
    assert "<DeGrooteFregly2016Muscle" not in text and "<ControllerSet" not in text
    model, _, warnings = load_model(osim, out)
    assert warnings == ""
    assert model.getMuscles().getSize() == 0 and model.getControllerSet().getSize() == 0
    assert model.getForceSet().get("knee_passive") is not None


def test_export_carries_a_scenarios_degroote_muscles(osim: Any, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """limbsim export knee-cocontraction: both De Groote muscles (the quadriceps an extensor,
    the hamstrings a flexor) with their controllers and initial activations, nothing left out;
    OpenSim (accuracy 1e-12) follows limbsim's run (RK4 at dt 1e-4) to 1e-6 rad over its 5 s,
    the quadriceps' ramp and the hamstrings' step at 2.5 s included."""
    from limbsim.model.scenario import load_scenario

    out = tmp_path / "cocontraction.osim"
    assert cli_main(["export", "knee-cocontraction", "--format", "osim", "--out", str(out)]) == 0
    assert "not exported" not in capsys.readouterr().err
    assert "not exported" not in out.read_text()
    model, state, warnings = load_model(osim, out)
    assert warnings == ""
    channels = load_scenario("knee-cocontraction").muscle_channels()
    names = [m.name for m, _ in channels]
    assert names == ["quadriceps", "hamstrings"]
    muscles = model.getMuscles()
    assert [muscles.get(i).getName() for i in range(muscles.getSize())] == names
    controllers = model.getControllerSet()
    assert [controllers.get(i).getName() for i in range(controllers.getSize())] == [
        f"{n}_excitation" for n in names]
    coord = model.getCoordinateSet().get("knee")
    assert coord.getValue(state) == pytest.approx(math.radians(90.0), rel=1e-15)
    model.realizeDynamics(state)
    for muscle, _ in channels:
        m = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(muscle.name))
        assert m.getConcreteClassName() == "DeGrooteFregly2016Muscle"
        assert m.getActivation(state) == muscle.initial_activation
        assert m.get_max_isometric_force() == muscle.fmax_n
        controller = osim.PrescribedController.safeDownCast(
            controllers.get(f"{muscle.name}_excitation"))
        assert controller.getNumActuators() == 1
        assert controller.getSocket("actuators").getConnecteePath(0) == f"/forceset/{muscle.name}"
        # OpenSim's moment arm -dL/dq is direction * r: the flexor's positive
        assert m.computeMomentArm(state, coord) == pytest.approx(
            muscle.direction * muscle.moment_arm_m, rel=1e-14)
    ours, theirs = _scenario_and_opensim(osim, "knee-cocontraction", model, state)
    assert np.ptp(ours) > math.radians(60.0)
    assert np.abs(theirs - ours).max() <= MUSCLE_ANGLE_TOL_RAD


def _scenario_and_opensim(osim: Any, scenario: str, model: Any, state: Any) -> tuple[Any, Any]:
    """Joint angles (rad, (samples, joints)) of ``scenario`` run by limbsim (RK4 at dt 1e-4)
    and by OpenSim (RK-Merson at accuracy 1e-12) on its exported ``model`` from ``state``,
    every 10 ms over the scenario's duration."""
    res = run(scenario, [f"simulation.dt_s={MUSCLE_DT_S!r}"])
    every = MUSCLE_OPENSIM_EVERY
    ours = np.radians(np.column_stack([res[f"{j}_deg"][::every] for j in res.joints]))
    coords = [model.getCoordinateSet().get(j) for j in res.joints]
    manager = osim.Manager(model)
    manager.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
    manager.setIntegratorAccuracy(MUSCLE_OPENSIM_ACCURACY)
    state.setTime(0.0)
    manager.initialize(state)
    theirs = [[c.getValue(state) for c in coords]]
    for t in res.t[::every][1:]:
        reached = manager.integrate(float(t))
        theirs.append([c.getValue(reached) for c in coords])
    return ours, np.array(theirs)


def test_the_seeds_knee_extension_round_trips_with_opensims_muscle(osim: Any, tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]
                                                                    ) -> None:
    """limbsim export knee-extension-opensim: the seed's FES extension (trapezoid stimulus) with
    OpenSim's DeGrooteFregly2016Muscle is written whole, and OpenSim's run of the file follows
    limbsim's knee to 1e-6 rad over its 5 s: the lift, the hold and the fall after the stimulus."""
    out = tmp_path / "extension.osim"
    assert cli_main(["-q", "export", "knee-extension-opensim", "--out", str(out)]) == 0
    assert "not exported" not in capsys.readouterr().err + out.read_text()
    model, state, warnings = load_model(osim, out)
    assert warnings == "" and model.getMuscles().getSize() == 1
    ours, theirs = _scenario_and_opensim(osim, "knee-extension-opensim", model, state)
    assert ours.min() < math.radians(30.0) and ours[-1, 0] > math.radians(60.0)
    assert np.abs(theirs - ours).max() <= MUSCLE_ANGLE_TOL_RAD


def test_export_carries_the_arms_biceps_and_triceps(osim: Any, tmp_path: Path) -> None:
    """limbsim export elbow-fes-flexion: the arm chain with a flexor (biceps) and an extensor
    (triceps) of the elbow; OpenSim follows every joint of limbsim's 5 s run to 1e-6 rad."""
    out = tmp_path / "elbow.osim"
    assert cli_main(["-q", "export", "elbow-fes-flexion", "--format", "osim", "--out",
                     str(out)]) == 0
    model, state, warnings = load_model(osim, out)
    assert warnings == "" and model.getMuscles().getSize() == 2
    ours, theirs = _scenario_and_opensim(osim, "elbow-fes-flexion", model, state)
    assert np.ptp(ours[:, 1]) > math.radians(90.0)  # the elbow flexed
    assert np.abs(theirs - ours).max() <= MUSCLE_ANGLE_TOL_RAD


def test_muscles_with_different_activation_constants_are_not_exported_together() -> None:
    """OpenSim 4.6 uses the first DeGrooteFregly2016Muscle's activation constants for every one
    in the process, so a second muscle with others is refused (not silently changed)."""
    from limbsim.model.muscles import Stimulation

    first = degroote_quadriceps(initial_activation=0.05)
    slower = degroote_quadriceps(name="hamstrings", direction=1, initial_activation=0.05,
                                 t_fall_s=0.08)
    with pytest.raises(InputError) as err:
        chain_to_osim(chain_of("knee", "winter"),
                      muscles=[(first, Stimulation("step")), (slower, Stimulation("step"))])
    assert err.value.field == "muscles.hamstrings" and "activation constants" in str(err.value)
