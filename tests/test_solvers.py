"""The integrators against exact answers: convergence order, energy, analytic oscillator."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from limbsim.errors import SimulationError
from limbsim.model.chain import build_chain
from limbsim.model.subject import Subject
from limbsim.sim.simulation import simulate
from limbsim.sim.solvers import ORDER

ARM_START = {"shoulder": 35.0, "elbow": -15.0, "wrist": -10.0}


def damping(**c: float) -> dict[str, SimpleNamespace]:
    return {j: SimpleNamespace(c=v, k1=0.0, k2=0.0, k3=0.0, k4=0.0, phi1_deg=-1.0, phi2_deg=1.0,
                               exponent_unit="rad") for j, v in c.items()}


@pytest.fixture(scope="module")
def arm():
    return build_chain("arm", Subject(70, 1.72), "course", 9.81)


def final_angles(res, joints) -> np.ndarray:
    return np.radians([res[f"{j}_deg"][-1] for j in joints])


#: PD tracking of a different sinusoid at each joint: a right-hand side that depends on time,
#: whose targets the fixed-step kernels evaluate once per distinct stage time and reuse
TRACKING = {j: SimpleNamespace(kp=kp, kd=kd, offset_deg=10.0, amplitude_deg=25.0,
                               frequency_hz=f, phase_deg=ph, torque_limit_n_m=None)
            for j, kp, kd, f, ph in (("shoulder", 60.0, 4.0, 0.9, 0.0),
                                     ("elbow", 20.0, 1.0, 1.3, 40.0),
                                     ("wrist", 2.0, 0.05, 2.1, -70.0))}


@pytest.mark.parametrize("tracking", [False, True], ids=["damped", "pd-tracking"])
@pytest.mark.parametrize("solver", ["rk4", "semi-implicit-euler"])
def test_observed_order_matches_method(arm, solver, tracking):
    """Slope of log(max error over 2 s) against log(dt) is the method's order (damped arm, and
    with PD torques tracking sinusoids: a stage at the wrong time would lower RK4's order)."""
    pas = damping(shoulder=0.2, elbow=0.3, wrist=0.1)
    active = TRACKING if tracking else None
    ref = simulate(arm, initial_deg=ARM_START, passive=pas, active=active, solver="DOP853",
                   dt=0.02, duration=2.0, rtol=1e-13, atol=1e-14)
    exact = np.column_stack([ref[f"{j}_deg"] for j in arm.joints])
    dts = [0.002, 0.001, 0.0005, 0.00025]
    errors = []
    for dt in dts:
        res = simulate(arm, initial_deg=ARM_START, passive=pas, active=active, solver=solver,
                       dt=dt, duration=2.0, save_every=int(round(0.02 / dt)))
        got = np.column_stack([res[f"{j}_deg"] for j in arm.joints])
        errors.append(np.abs(got - exact).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert slope == pytest.approx(ORDER[solver], abs=0.2), (errors, slope)


def test_rk4_conserves_energy_without_damping(arm):
    """No damping, no springs: T + V stays constant to 1e-8 relative over 10 s at dt 1e-4."""
    res = simulate(arm, initial_deg=ARM_START, dt=1e-4, duration=10.0, save_every=100)
    total = res["kinetic_energy_j"] + res["potential_energy_j"]
    scale = np.abs(res["kinetic_energy_j"]).max() + np.abs(res["potential_energy_j"]).max()
    assert np.abs(total - total[0]).max() <= 1e-8 * scale
    assert "dissipated_energy_j" not in res.columns  # no damping: no dissipation state


def test_damped_energy_account_closes(arm):
    """With damping, T + V + dissipated equals the initial energy, and T + V only decreases."""
    pas = damping(shoulder=0.2, elbow=0.3, wrist=0.1)
    res = simulate(arm, initial_deg=ARM_START, passive=pas, dt=1e-3, duration=10.0)
    mech = res["kinetic_energy_j"] + res["potential_energy_j"]
    account = mech + res["dissipated_energy_j"]
    assert np.abs(account - account[0]).max() <= 1e-8 * abs(mech).max()
    assert res["dissipated_energy_j"][-1] > 0.5 * (mech[0] - mech.min())
    # sampled every 10 ms, the mechanical energy never rises (dissipation is non-negative)
    assert np.all(np.diff(mech[::10]) <= 1e-12)


def test_small_angle_knee_matches_damped_oscillator():
    """Seated knee about hanging (90 deg): D phi'' + c phi' + m g d phi = 0 for small phi."""
    knee = build_chain("knee", Subject(70, 1.72), "course", 9.8)
    c = 0.3
    D, mgd = knee.A[0, 0], knee.Gs[0]
    amp = math.radians(0.5)
    res = simulate(knee, initial_deg={"knee": 90.0 - math.degrees(amp)},
                   passive=damping(knee=c), dt=1e-3, duration=5.0)
    t = res.t
    wn = math.sqrt(mgd / D)
    zeta = c / (2.0 * math.sqrt(mgd * D))
    wd = wn * math.sqrt(1.0 - zeta**2)
    # extension (knee < 90) is a positive swing of the shank forward: phi = 90 deg - knee
    phi = amp * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    got = np.radians(90.0 - res["knee_deg"])
    assert np.abs(got - phi).max() <= 2e-3 * amp


def test_fixed_step_and_adaptive_agree(arm):
    pas = damping(shoulder=0.2, elbow=0.3, wrist=0.1)
    rk4 = simulate(arm, initial_deg=ARM_START, passive=pas, dt=1e-3, duration=3.0)
    for solver in ("DOP853", "Radau", "LSODA"):
        res = simulate(arm, initial_deg=ARM_START, passive=pas, solver=solver, dt=1e-3,
                       duration=3.0, rtol=1e-10, atol=1e-12)
        assert res.t.shape == rk4.t.shape
        for j in arm.joints:
            assert np.abs(res[f"{j}_deg"] - rk4[f"{j}_deg"]).max() < 1e-5, solver


def test_divergence_stops_with_state_and_keeps_result(arm):
    """RK4 with a step beyond its stability limit (the wrist swings at ~12 rad/s) diverges: the
    run stops with when and in what state, and keeps everything before."""
    with pytest.raises(SimulationError) as err:
        simulate(arm, initial_deg=ARM_START, dt=0.3, duration=60.0)
    msg = str(err.value)
    assert "diverged" in msg and "after t = " in msg and "shoulder" in msg
    partial = err.value.result
    assert partial is not None and 0 < partial.t[-1] < 60.0
    assert np.all(np.isfinite(partial["shoulder_deg"]))
    assert partial.status == "diverged"


def test_settle_detection_reports_settle_time():
    knee = build_chain("knee", Subject(70, 1.72), "winter", 9.81)
    res = simulate(knee, initial_deg={"knee": 0.0}, passive=damping(knee=2.0), dt=1e-3,
                   duration=30.0, settle_velocity_deg_s=0.5, settle_time_s=0.5)
    assert res.status == "settled"
    assert 0.5 < res.settle_time_s < res.t[-1] < 30.0
    quiet = res.t >= res.settle_time_s
    assert np.abs(res["knee_vel_deg_s"][quiet]).max() < 0.5
    assert res["knee_deg"][-1] == pytest.approx(90.0, abs=1.0)


def test_pd_tracking_and_recorded_saturation(arm):
    """PD torque follows its sinusoid; a limit that binds is recorded, never silent."""
    pd = {"shoulder": SimpleNamespace(kp=40.0, kd=4.0, offset_deg=30.0, amplitude_deg=10.0,
                                      frequency_hz=0.5, phase_deg=0.0, torque_limit_n_m=None)}
    res = simulate(arm, passive=damping(shoulder=0.5, elbow=0.5, wrist=0.1), active=pd,
                   dt=1e-3, duration=6.0)
    late = res.t > 3.0
    err = res["shoulder_deg"][late] - res["shoulder_active_target_deg"][late]
    assert np.abs(err).max() < 15.0
    kp = 40.0
    q, qt = np.radians(res["shoulder_deg"]), np.radians(res["shoulder_active_target_deg"])
    assert "shoulder_active_saturated" not in res.columns
    assert np.all(np.isfinite(res["shoulder_active_torque_n_m"]))
    assert np.abs(res["shoulder_active_torque_n_m"][0] - kp * (qt[0] - q[0]) - 4.0 * (
        math.radians(10.0) * math.pi)).max() < 1e-9
    limited = {"shoulder": SimpleNamespace(**{**vars(pd["shoulder"]), "torque_limit_n_m": 2.0})}
    res2 = simulate(arm, passive=damping(shoulder=0.5, elbow=0.5, wrist=0.1), active=limited,
                    dt=1e-3, duration=6.0)
    sat = res2["shoulder_active_saturated"]
    assert sat.any()
    assert np.abs(res2["shoulder_active_torque_n_m"]).max() == pytest.approx(2.0)
    assert res2.extra["torque_limit_hit"]["shoulder"] == pytest.approx(sat.mean())


def test_course_underdamped_arm_does_not_blow_up():
    """The course's 'underdamped' arm grew without bound: an integration artefact. With RK4 the
    energy account closes and the mechanical energy only decreases (DESIGN.md course error 7)."""
    import limbsim

    res = limbsim.run("arm-passive-underdamped")
    assert res.status == "completed"
    mech = res["kinetic_energy_j"] + res["potential_energy_j"] + res["elastic_energy_j"]
    total = res["total_energy_j"]
    # the course sets are stiff (exponents per degree): RK4 at 1 ms keeps the account to 1e-5
    assert np.abs(total - total[0]).max() < 1e-4 * np.ptp(mech)
    assert mech[-1] <= mech[0]
    assert np.abs(np.column_stack([res[f"{j}_deg"] for j in ("shoulder", "elbow", "wrist")])).max() < 180
