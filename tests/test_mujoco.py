"""limbsim against MuJoCo: the exported MJCF has the same inertia, mass matrix, bias forces and
5 s trajectories (RK4, dt 1e-4) as limbsim's closed-form chain, in clinical joint angles; the rigid
two-angle knee on a ball joint follows limbsim's runs (also through and near the pole) to 1e-8 rad.

The chains, limbsim's trajectories and the MuJoCo peer (the MJCF loaded from file, stepped, its
mass matrix) are those of validation/ (:mod:`validation.cases`, :mod:`validation.peers`), the same
ones ``make validate`` tabulates in docs/validation.md."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from limbsim.errors import InputError
from limbsim.io.export.ball import INITIAL_KEYS, orientation
from limbsim.io.export.mjcf import (
    BALL_JOINT,
    KEYFRAME,
    LONG_AXIS_INERTIA_RATIO,
    NUMERIC_PREFIX,
    chain_to_mjcf,
    mujoco_passive_callback,
    spherical_to_mjcf,
)
from limbsim.model.passive_sets import COURSE_ARM_PASSIVE_NORMAL, DAVY_AUDU_1987
from validation.cases import (
    DT_S,
    DURATION_S,
    SPHERICAL_CASES,
    SPHERICAL_DT_S,
    SPHERICAL_MUJOCO_EVERY,
    Case,
    axis_differences,
    chain_of,
    joint_mass_matrix,
    limbsim_spherical,
    limbsim_trajectory,
    random_configurations,
    spherical_case,
    spherical_file,
    stand_in_knee,
    viscous_only,
)
from validation.checks import (
    SPHERICAL_ANGLE_TOL_RAD,
    SPHERICAL_CONSERVATION_REL_TOL,
    spherical_energy_scale,
)
from validation.peers import MuJoCoPeer, SphericalMuJoCoPeer

mujoco = pytest.importorskip("mujoco")

#: Agreement required between the two RK4 trajectories, rad, compared after every one of their
#: NSTEPS steps.
TRAJECTORY_TOL_RAD = 1e-8
NSTEPS = int(round(DURATION_S / DT_S))

ARM_START = {"shoulder": 35.0, "elbow": -15.0, "wrist": -10.0}
LEG_START = {"hip": 40.0, "knee": 30.0, "ankle": 10.0}
KNEE_START = {"knee": 0.0}

CHAINS = [("arm", "course"), ("leg", "course"), ("leg", "winter"), ("knee", "course"),
          ("knee", "winter")]


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_model_structure_matches_chain(kind, table):
    """Names, masses, COMs, flexion inertias, hinge axes, damping, no extras (limits, armature,
    friction, contacts, geom mass)."""
    chain = chain_of(kind, table)
    model = MuJoCoPeer(chain, viscous_only({j: 0.1 * (i + 1) for i, j in enumerate(chain.joints)})
                       ).model
    assert model.nq == model.nv == chain.n
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == DT_S
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -9.81])
    for i, (seg, joint) in enumerate(zip(chain.segments, chain.joints, strict=True)):
        body = model.body(seg.name)
        jnt = model.joint(joint)
        assert int(jnt.qposadr[0]) == i and int(jnt.dofadr[0]) == i
        assert int(jnt.bodyid[0]) == int(body.id)
        assert jnt.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_array_equal(jnt.axis, [0.0, -chain.sigma[i], 0.0])
        assert body.mass[0] == pytest.approx(seg.mass_kg, rel=1e-15)
        np.testing.assert_allclose(body.ipos, [seg.com_offset_m, 0.0, -seg.com_m], rtol=0,
                                   atol=1e-16)
        np.testing.assert_allclose(body.inertia, [seg.inertia_kg_m2, seg.inertia_kg_m2,
                                                  LONG_AXIS_INERTIA_RATIO * seg.inertia_kg_m2],
                                   rtol=1e-15)
        np.testing.assert_allclose(body.iquat, [1.0, 0.0, 0.0, 0.0], atol=1e-16)
        assert model.dof_damping[i] == pytest.approx(0.1 * (i + 1), rel=1e-15)
    assert not model.jnt_limited.any()
    assert not model.dof_armature.any() and not model.dof_frictionloss.any()
    assert not model.jnt_stiffness.any()
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()
    # inertiafromgeom="false": the bodies' inertia is the <inertial> alone
    assert model.body_mass.sum() == pytest.approx(sum(s.mass_kg for s in chain.segments),
                                                  rel=1e-15)


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_com_positions_and_qpos_convention(kind, table):
    """MuJoCo's COM positions (x, z) equal chain.com_positions(theta(q)) for qpos = q: the base
    orientation, the hinge signs and the off-axis foot COM are right."""
    chain = chain_of(kind, table)
    peer = MuJoCoPeer(chain)
    for q in random_configurations(chain, seed=1):
        got = peer.com_positions(q)  # (x, z, y)
        np.testing.assert_allclose(got[:, :2], chain.com_positions(chain.segment_angles(q)),
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(got[:, 2], 0.0, atol=0)


def test_seated_knee_zero_is_horizontal_and_half_pi_hangs():
    """Seated knee: qpos 0 points the shank anterior, qpos pi/2 hangs it straight down."""
    chain = chain_of("knee", "winter")
    peer = MuJoCoPeer(chain)
    seg = chain.segments[0]
    for q, expected in ((0.0, [seg.com_m, -seg.com_offset_m]),
                        (math.pi / 2, [seg.com_offset_m, -seg.com_m])):
        np.testing.assert_allclose(peer.com_positions([q])[0, :2], expected, atol=1e-15)


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_mass_matrix_in_joint_coordinates(kind, table):
    """mj_fullM equals J^-T M(theta) J^-1 (J = dq/dtheta) to 1e-12 relative."""
    chain = chain_of(kind, table)
    peer = MuJoCoPeer(chain)
    for q in random_configurations(chain, seed=2):
        expected = joint_mass_matrix(chain, q)
        got = peer.mass_matrix(q)
        assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max(), (got, expected)


@pytest.mark.parametrize(("kind", "table"), CHAINS)
def test_bias_forces_in_joint_coordinates(kind, table):
    """qfrc_bias (Coriolis, centrifugal, gravity) equals J^-T (V + G) to 1e-12 relative."""
    chain = chain_of(kind, table)
    peer = MuJoCoPeer(chain)
    Jinv = np.linalg.inv(chain.joint_jacobian())
    speeds = np.random.default_rng(4)
    for q in random_configurations(chain, seed=3):
        qd = speeds.uniform(-5.0, 5.0, chain.n)
        got = peer.bias_forces(q, qd)
        V, G = chain.bias(chain.segment_angles(q), Jinv @ qd)
        expected = Jinv.T @ (V + G)
        scale = np.abs(Jinv.T @ V).max() + np.abs(Jinv.T @ G).max()
        assert np.abs(got - expected).max() <= 1e-12 * scale, (got, expected)


TRAJECTORIES = {
    "arm-course": Case("arm", "course", "damped", ARM_START,
                       viscous_only({"shoulder": 0.2, "elbow": 0.3, "wrist": 0.1})),
    "leg-course": Case("leg", "course", "damped", LEG_START,
                       viscous_only({"hip": 1.09, "knee": 1.0, "ankle": 0.943})),
    "knee-course": Case("knee", "course", "damped", KNEE_START, viscous_only({"knee": 1.0})),
    "knee-winter": Case("knee", "winter", "damped", KNEE_START, viscous_only({"knee": 1.0})),
}


@pytest.mark.parametrize("name", list(TRAJECTORIES))
def test_damped_swing_matches_mujoco_rk4(name):
    """5 s damped swings from rest: max |q_limbsim - q_mujoco| <= 1e-8 rad over every step."""
    case = TRAJECTORIES[name]
    ours = limbsim_trajectory(case).q
    theirs = MuJoCoPeer(case.chain, case.passive).trajectory(case.q0_rad, NSTEPS).q
    assert ours.shape == theirs.shape
    assert np.ptp(ours, axis=0).min() > 0.1  # every joint actually moved
    assert np.abs(ours - theirs).max() <= TRAJECTORY_TOL_RAD


ELASTIC = {
    # published set, exponents per rad, both limits of each joint
    "leg-course-davy-audu-1987": Case("leg", "course", "passive", LEG_START, DAVY_AUDU_1987),
    # the course's arm program, exponents per degree (converted by both sides)
    "arm-course-passive-normal": Case("arm", "course", "passive", ARM_START,
                                      COURSE_ARM_PASSIVE_NORMAL),
}


@pytest.mark.skipif(not hasattr(mujoco, "set_mjcb_passive"),
                    reason="this MuJoCo binding cannot install an mjcb_passive callback")
@pytest.mark.parametrize("name", list(ELASTIC))
def test_exponential_passive_moment_via_mjcb_passive(name):
    """With the double-exponential elastic moment applied through mjcb_passive, the 5 s RK4
    trajectories agree to 1e-8 rad."""
    case = ELASTIC[name]
    ours = limbsim_trajectory(case).q
    theirs = MuJoCoPeer(case.chain, case.passive).trajectory(case.q0_rad, NSTEPS).q
    assert ours.shape == theirs.shape
    assert np.abs(ours - theirs).max() <= TRAJECTORY_TOL_RAD
    assert mujoco.get_mjcb_passive() is None  # the global callback was restored


def test_passive_callback_moment_equals_passive_params():
    """The callback's moments are PassiveParams.moment without damping, also for degree
    exponents, and it adds them to qfrc_passive at the joints' dofs."""
    chain = chain_of("arm", "course")
    callback = mujoco_passive_callback(chain, COURSE_ARM_PASSIVE_NORMAL)
    q = np.radians([-25.0, 140.0, -3.0])
    expected = [COURSE_ARM_PASSIVE_NORMAL[j].moment(q[i]) for i, j in enumerate(chain.joints)]
    np.testing.assert_allclose(callback.moments(q), expected, rtol=1e-13)
    peer = MuJoCoPeer(chain, COURSE_ARM_PASSIVE_NORMAL)
    model, data = peer.model, peer.data
    data.qpos[:] = q
    data.qfrc_passive[:] = 0.0
    callback(model, data)
    np.testing.assert_allclose(data.qfrc_passive, expected, rtol=1e-13)


def test_mjcf_carries_elastic_parameters_and_damping():
    """The elastic parameters are in a comment and a <numeric> per joint; c is the damping."""
    chain = chain_of("leg", "course")
    text = chain_to_mjcf(chain, passive=DAVY_AUDU_1987)
    assert "mjcb_passive" in text
    root = ET.fromstring(text)
    model = mujoco.MjModel.from_xml_string(text)
    for i, joint in enumerate(chain.joints):
        p = DAVY_AUDU_1987[joint]
        data = model.numeric(f"{NUMERIC_PREFIX}{joint}").data
        np.testing.assert_allclose(data, [p.k1, p.k2, p.k3, p.k4, p.phi1_rad, p.phi2_rad],
                                   rtol=1e-15)
        assert model.dof_damping[i] == p.c
        element = root.find(f".//joint[@name='{joint}']")
        assert element is not None and element.get("damping") == repr(p.c)
    assert chain_to_mjcf(chain).find("<custom") == -1


@pytest.mark.skipif(not hasattr(mujoco, "set_mjcb_passive"),
                    reason="this MuJoCo binding cannot install an mjcb_passive callback")
def test_export_warns_loudly_where_mujoco_needs_the_callback(tmp_path, capsys):
    """limbsim export knee-pendulum --out kp.xml: the warning opens the file and goes to stderr,
    naming the joint; measured here, MuJoCo alone reaches 122.4 deg at 2 s, and with the
    callback 56.68 deg, limbsim's to 1e-8 deg."""
    import limbsim
    from limbsim.cli.main import main
    from limbsim.io.export.mjcf import installed_passive_callback
    from limbsim.model.scenario import load_scenario
    from limbsim.sim.simulation import scenario_model

    path = tmp_path / "kp.xml"
    assert main(["export", "knee-pendulum", "--out", str(path)]) == 0
    err = capsys.readouterr().err
    assert "WARNING: MuJoCo alone simulates this model WITHOUT the passive elastic moments of " \
           "knee" in err
    first = ET.fromstring(path.read_text(encoding="utf-8"),
                          parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))[0]
    assert first.tag is ET.Comment and first.text.strip().startswith("WARNING") and "knee" in (
        first.text)
    model = mujoco.MjModel.from_xml_path(str(path))
    chain, forces = scenario_model(load_scenario("knee-pendulum"))
    final = []
    for callback in (None, mujoco_passive_callback(chain, forces["passive"])):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        with installed_passive_callback(callback):
            for _ in range(round(2.0 / model.opt.timestep)):
                mujoco.mj_step(model, data)
        final.append(math.degrees(data.qpos[0]))
    ours = limbsim.run("knee-pendulum", ["simulation.duration_s=2"])["knee_deg"][-1]
    assert final[1] == pytest.approx(ours, abs=1e-8)
    assert abs(final[0] - ours) > 60.0
    assert main(["export", "arm", "--height", "1.72", "--mass", "70",
                 "--out", str(tmp_path / "arm.xml")]) == 0
    assert "WARNING" not in capsys.readouterr().err  # no elastic moment, no callback needed


@pytest.mark.parametrize(("kwargs", "field"), [({"timestep": 0.0}, "timestep"),
                                               ({"timestep": math.nan}, "timestep"),
                                               ({"integrator": "rk4"}, "integrator")])
def test_bad_options_are_input_errors(kwargs, field):
    with pytest.raises(InputError) as err:
        chain_to_mjcf(chain_of("arm", "course"), **kwargs)
    assert err.value.field == field


# -- the rigid two-angle knee on a ball joint ------------------------------------------------------
def _orientation_and_axis(theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    e = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                  -math.cos(theta)])
    return orientation(theta, phi), e


def test_spherical_mjcf_is_one_body_on_a_ball_joint():
    """Ball joint at the knee (nq 4, nv 3), mass, COM at (0, 0, -d), principal moments
    (I_t, I_t, I_a) about it, the damping, RK4 at the time step, no keyframe at rest."""
    knee = stand_in_knee()
    model = mujoco.MjModel.from_xml_string(spherical_to_mjcf(knee, damping=0.4, timestep=5e-4))
    assert (model.nq, model.nv, model.nbody, model.njnt, model.nkey) == (4, 3, 2, 1, 0)
    jnt = model.joint(BALL_JOINT)
    assert jnt.type[0] == mujoco.mjtJoint.mjJNT_BALL
    np.testing.assert_array_equal(jnt.pos, [0.0, 0.0, 0.0])
    body = model.body(knee.segment.name)
    assert body.mass[0] == 3.3
    np.testing.assert_array_equal(body.ipos, [0.0, 0.0, -0.25])
    np.testing.assert_allclose(body.inertia, [0.06, 0.06, 0.01], rtol=1e-15)
    np.testing.assert_allclose(body.iquat, [1.0, 0.0, 0.0, 0.0], atol=1e-16)
    np.testing.assert_array_equal(model.dof_damping, [0.4, 0.4, 0.4])
    assert not model.dof_armature.any() and not model.dof_frictionloss.any()
    assert not model.jnt_limited.any() and not model.geom_contype.any()
    assert model.opt.timestep == 5e-4 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -9.81])


def test_spherical_mass_matrix_is_the_inertia_about_the_knee():
    """qvel is the body-frame angular velocity, so mj_fullM is diag(D, D, I_a) at every
    orientation (D = I_t + m d^2), and at rest qfrc_bias is minus the gravity torque
    m g d e x (0, 0, -1) in the body frame."""
    knee = stand_in_knee()
    model = mujoco.MjModel.from_xml_string(spherical_to_mjcf(knee))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    for _ in range(10):
        theta, phi = rng.uniform(0.0, math.pi), rng.uniform(-math.pi, math.pi)
        R, e = _orientation_and_axis(theta, phi)
        mujoco.mju_mat2Quat(data.qpos, R.reshape(-1))
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        M = np.zeros((3, 3))
        mujoco.mj_fullM(model, data, M)  # MuJoCo >= 3.3
        np.testing.assert_allclose(M, np.diag([knee.D, knee.D, 0.01]), rtol=1e-14, atol=1e-16)
        tau = 3.3 * 9.81 * 0.25 * np.cross(e, [0.0, 0.0, -1.0])
        np.testing.assert_allclose(data.qfrc_bias, -R.T @ tau, rtol=0, atol=1e-14)


def test_spherical_keyframe_is_the_initial_state():
    """The keyframe 'initial' puts the COM at d e(theta, phi), moving at d edot with
    edot = thd e_th + sin(th) phd e_ph, and the spin about the shank's axis u = -e."""
    start = {"theta_deg": 35.0, "phi_deg": -50.0, "theta_vel_deg_s": 20.0,
             "phi_vel_deg_s": 60.0, "spin_deg_s": 200.0}
    model = mujoco.MjModel.from_xml_string(spherical_to_mjcf(stand_in_knee(), initial=start))
    assert model.nkey == 1 and model.key(0).name == KEYFRAME
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    th, ph, thd, phd, spin = np.radians([start[k] for k in INITIAL_KEYS])
    R, e = _orientation_and_axis(th, ph)
    e_th = np.array([math.cos(th) * math.cos(ph), math.cos(th) * math.sin(ph), math.sin(th)])
    e_ph = np.array([-math.sin(ph), math.cos(ph), 0.0])
    edot = thd * e_th + math.sin(th) * phd * e_ph
    np.testing.assert_allclose(data.xipos[1], 0.25 * e, atol=1e-15)
    np.testing.assert_allclose(data.xmat[1].reshape(3, 3), R, atol=1e-15)
    omega = R @ data.qvel
    np.testing.assert_allclose(np.cross(omega, 0.25 * e), 0.25 * edot, atol=1e-14)
    assert omega @ -e == pytest.approx(spin, rel=1e-14)


def test_spherical_export_refuses_the_course_table_and_a_damped_spin():
    """The course's two-angle knee is not a rigid body (named: the table, the point-mass J); a
    damping with a spin would be damped about the axis too (MuJoCo's -c omega)."""
    with pytest.raises(InputError) as err:
        spherical_to_mjcf(stand_in_knee(rigid=False, table="course"))
    assert err.value.field == "table" and err.value.value == "course"
    assert "point mass" in str(err.value) and "J sin^2 theta" in str(err.value)
    with pytest.raises(InputError) as err:
        spherical_to_mjcf(stand_in_knee(), initial={"spin_deg_s": 90.0}, damping=0.2)
    assert err.value.field == "initial.spin_deg_s"
    with pytest.raises(InputError) as err:
        spherical_to_mjcf(stand_in_knee(), initial={"psi_deg": 1.0})
    assert err.value.field == "initial.psi_deg"
    with pytest.raises(InputError) as err:
        spherical_to_mjcf(stand_in_knee(), damping=-1.0)
    assert err.value.field == "damping"


@pytest.mark.parametrize("name", [c.name for c in SPHERICAL_CASES])
def test_spherical_knee_follows_limbsim(name, tmp_path):
    """limbsim's two-angle knee (knee-spherical-swing, winter table) written by limbsim export
    and stepped by MuJoCo's RK4 on its ball joint at the same dt: theta, phi (away from the pole)
    and the shank's axis within 1e-8 rad over 5 s, compared every 1 ms; T + V conserved without
    damping. The runs near the pole are judged on the axis (phi has no value there)."""
    case = spherical_case(name)
    ours, res = limbsim_spherical(case)
    peer = SphericalMuJoCoPeer(spherical_file(case, "mjcf", tmp_path))
    assert peer.model.opt.timestep == SPHERICAL_DT_S and peer.model.nkey == 1
    theirs = peer.trajectory(len(ours.t) - 1, SPHERICAL_MUJOCO_EVERY)
    d = axis_differences(ours.every(SPHERICAL_MUJOCO_EVERY), theirs)
    assert d["axis"] <= SPHERICAL_ANGLE_TOL_RAD and d["theta"] <= SPHERICAL_ANGLE_TOL_RAD, d
    assert d["phi"] <= SPHERICAL_ANGLE_TOL_RAD, d
    assert np.ptp(ours.theta) > 0.1  # it swung
    if not case.damping:
        scale = spherical_energy_scale(res)
        assert np.ptp(theirs.energy) <= SPHERICAL_CONSERVATION_REL_TOL * scale


def test_spherical_runs_near_the_pole_cross_it_as_mujoco_does(tmp_path):
    """The planar swing from theta 10 deg passes through the pole: limbsim's phi jumps between 0
    and 180 deg and MuJoCo's axis stays in the x-z plane, crossing with limbsim's. The tiny
    azimuthal rate passes within 0.1 deg of the pole, phi racing there, and the run completes."""
    ours, res = limbsim_spherical(spherical_case("pole-planar"))
    assert set(np.unique(res["phi_deg"])) == {0.0, 180.0}
    assert np.degrees(ours.theta.min()) < 0.01
    theirs = SphericalMuJoCoPeer(spherical_file(spherical_case("pole-planar"), "mjcf", tmp_path)
                                 ).trajectory(len(ours.t) - 1, 1)
    assert not theirs.e[:, 1].any()
    np.testing.assert_array_equal(np.sign(ours.e[:, 0]) * np.sign(theirs.e[:, 0]) >= 0, True)
    assert (np.diff(np.sign(ours.e[:, 0])) != 0).sum() >= 8  # crosses at every half swing

    ours, res = limbsim_spherical(spherical_case("pole-near"))
    assert 0.0 < np.degrees(ours.theta.min()) < 0.1
    assert np.abs(res["phi_vel_deg_s"]).max() > 1e3
    assert np.ptp(res["phi_deg"]) > 360.0  # phi turns round the pole, continuous
