"""The elastic tendon (issue #17): De Groote's tendon curve, the fiber's velocity from the force
balance, the tendon force as a state in single runs and lanes, its energy and its stiffness."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

import limbsim
from limbsim.errors import InputError
from limbsim.model.muscles import Muscle, Stimulation
from limbsim.physics.model import Structure
from limbsim.physics.terms import muscle as M
from limbsim.sim.batch import Batch

#: knee-extension's quadriceps as a De Groote muscle on an elastic tendon.
ELASTIC = ["muscle.model=degroote-fregly-2016", "muscle.tendon=degroote-fregly-2016",
           "muscle.force_length=degroote-fregly-2016"]


@pytest.mark.parametrize("kind", [1, 2])
def test_tendon_curve_equals_sympys_and_its_energy_is_its_integral(kind: int) -> None:
    """The inverse f_T -> l~_T equals sympy's TendonForceLengthInverseDeGroote2016 (the
    published constants from with_defaults, OpenSim 4.6's as arguments) at 200 forces to
    1e-12, and the strain energy is the curve's integral from its force-free length (quad)."""
    import sympy as sp
    from sympy.physics import biomechanics as bm

    strain = 0.049
    k_t = M.tendon_stiffness(kind, strain)
    c1, c2, c3 = M.DEGROOTE_TENDON[kind]
    f = sp.Symbol("f")
    if kind == 1:
        inverse = bm.TendonForceLengthInverseDeGroote2016.with_defaults(f)
        assert k_t == pytest.approx(33.93669377311689, abs=1e-12)  # sympy's c3
    else:
        inverse = bm.TendonForceLengthInverseDeGroote2016(f, *(sp.Float(c, 17) for c in (
            c1, c2, c3, k_t)))
        assert k_t == pytest.approx(np.log(6.0) / strain, abs=1e-12)
    ours_of = np.vectorize(lambda x: M.tendon_length(x, (k_t, c1, c2, c3)))
    forces = np.linspace(0.01 - c3, 1.5, 200)
    np.testing.assert_allclose(ours_of(forces), sp.lambdify(f, inverse.doit(), "numpy")(forces),
                               rtol=0, atol=1e-12)
    assert M.tendon_length(1.0, (k_t, c1, c2, c3)) == pytest.approx(1.0 + strain, abs=1e-15)
    curve = lambda x: c1 * np.exp(k_t * (x - c2)) - c3  # noqa: E731
    rest = brentq(curve, 0.9, 1.1, xtol=1e-15)
    for f_t in (0.0, 0.3, 1.2):
        l_t = M.tendon_length(f_t, (k_t, c1, c2, c3))
        assert M.tendon_energy(f_t, l_t, (k_t, c1, c2, c3)) == pytest.approx(
            quad(curve, rest, l_t, epsabs=1e-15)[0], abs=1e-13)


def test_fiber_velocity_balances_the_tendon_at_every_activation() -> None:
    """The fixed Newton steps solve active f_V(v~) + beta v~ = f_T - f_PE to 1e-12 over
    activations 0..1, fiber damping 0 (then f_V's own inverse, f_V up to 1.7) to 0.5, and forces
    of -0.2 to 1.8
    (De Groote's curve rises without bound both ways, so there is always a root)."""
    rng = np.random.default_rng(7)
    for kind in (1, 2):
        d1, d2, d3, d4 = M.DEGROOTE_FV[kind - 1]
        worst = 0.0
        for _ in range(3000):
            active, beta, rhs = rng.uniform(0, 1), rng.choice([0.0, 0.01, 0.1, 0.5]), rng.uniform(
                -0.2, 1.8)
            if beta == 0.0:  # then the fiber alone holds the force: f_V = rhs/active
                active = max(active, 0.05)
                rhs = rng.uniform(0.0, 1.7) * active
            v, fv = M.fiber_velocity_elastic(kind, active, beta, rhs)
            assert fv == pytest.approx(d1 * np.arcsinh(d2 * v + d3) + d4, abs=1e-12)
            worst = max(worst, abs(active * fv + beta * v - rhs))
            if beta == 0.0:
                assert v == pytest.approx(M.force_velocity_inverse(kind, rhs / active),
                                          rel=1e-12, abs=1e-12)
        assert worst <= 1e-12
    # relaxed (a = 0): the damping alone carries the force
    assert M.fiber_velocity_elastic(2, 0.0, 0.1, 0.05)[0] == pytest.approx(0.5, abs=1e-14)
    # isometric without damping (c = 0 exactly: the start is the root)
    d4 = M.DEGROOTE_FV[1][3]
    assert M.fiber_velocity_elastic(2, 0.3, 0.0, 0.3 * d4) == pytest.approx(
        (-M.DEGROOTE_FV[1][2] / M.DEGROOTE_FV[1][1], d4), abs=1e-15)


@pytest.fixture(scope="module")
def knee():
    return limbsim.build_chain("knee", limbsim.Subject(70, 1.72), "winter", 9.81)


def test_elastic_tendon_energy_account_and_start_in_equilibrium(knee) -> None:
    """Without joint damping, the fiber's work equals the change of T + V + U + the tendon's
    strain energy to 1e-8 of that work (the tendon state's rate and its closed-form energy
    agree), through a trapezoid of excitation; the run starts in equilibrium (the tendon keeps
    its length at t = 0) and the tendon stretches under load."""
    from limbsim.model.scenario import load_scenario

    elastic = load_scenario("knee-extension").resolved_passive()["knee"]
    elastic = type(elastic)(**{**elastic.__dict__, "c": 0.0})
    muscle = Muscle(model="degroote-fregly-2016", tendon="degroote-fregly-2016", fmax_n=600.0,
                    parallel_elastic=True, initial_activation=0.1, recruitment="linear",
                    threshold=0.0, saturation=1.0)
    stim = Stimulation("trapezoid", amplitude=0.7, onset_s=0.3, rise_s=0.05, plateau_s=0.6,
                       fall_s=0.05)
    r = limbsim.simulate(knee, initial_deg={"knee": 80.0}, passive={"knee": elastic},
                         muscles=[(muscle, stim)], dt=1e-4, duration=2.0)
    assert r["tendon_lengthening_velocity_m_s"][0] == pytest.approx(0.0, abs=1e-15)
    stretched = r["tendon_length_m"] - muscle.tendon_slack_length_m
    assert stretched.max() > 0.01 * muscle.tendon_slack_length_m  # 4.9 % at Fmax
    mechanical = r["kinetic_energy_j"] + r["potential_energy_j"] + r["elastic_energy_j"]
    work = r["muscle_work_j"]
    assert np.abs(work).max() > 5.0
    np.testing.assert_allclose(mechanical - mechanical[0], work, rtol=0,
                               atol=1e-8 * np.abs(work).max())


def test_a_start_without_balance_is_refused_naming_the_tendon(knee) -> None:
    """A fiber stretched far into its passive curve at the start (optimum at -30 deg, the knee
    at 90, a 6 cm moment arm: l/l_opt 2.4) pulls more than 5 Fmax: no tendon force balances
    it, and the run is refused before it starts, naming the muscle's tendon slack length (the
    OpenSim export, which writes the equilibrium, refuses it the same way)."""
    from limbsim.io.export.osim import chain_to_osim

    muscle = Muscle(model="degroote-fregly-2016", tendon="degroote-fregly-2016",
                    parallel_elastic=True, optimal_angle_deg=-30.0, moment_arm_m=0.06,
                    initial_activation=0.1, fiber_damping=0.0)
    with pytest.raises(InputError, match=r"muscle\.tendon_slack_length_m = 0\.136"):
        limbsim.simulate(knee, initial_deg={"knee": 90.0}, muscles=[(muscle, None)],
                         duration=0.01)
    with pytest.raises(InputError, match=r"muscle\.tendon_slack_length_m"):
        chain_to_osim(knee, default_q_rad=[np.pi / 2], muscles=[(muscle, None)])


def test_elastic_tendon_converges_at_fourth_order_at_1_ms() -> None:
    """knee-extension with the quadriceps on an elastic tendon (fiber damping 0.1, a = 0 at rest)
    is stable at dt 2 ms and RK4's error falls about 16-fold per halving of the step: 1 ms is
    within 1e-6 deg of 0.25 ms."""
    runs = {dt: limbsim.run("knee-extension", ELASTIC + [f"simulation.dt_s={dt}",
                                                          "simulation.duration_s=2"])
            for dt in (2e-3, 1e-3, 5e-4)}
    q = {dt: r["knee_deg"] for dt, r in runs.items()}
    e1 = np.abs(q[2e-3] - q[1e-3][::2]).max()
    e2 = np.abs(q[1e-3][::2] - q[5e-4][::4]).max()
    assert np.ptp(q[5e-4]) > 60.0 and runs[1e-3]["tendon_force_norm"].max() > 0.2
    assert e2 < 1e-6 and 12.0 < e1 / e2 < 20.0


def test_a_stiff_tendon_for_the_step_is_refused_naming_the_damping(monkeypatch) -> None:
    """RK4's stability interval bounds the relaxed tendon's rate k_T c3 v_max/(l_Ts beta): at
    1 ms this quadriceps needs beta >= 0.0168, and the bound is sharp (unchecked, 0.018 runs
    and 0.016 diverges); the error says which damping or step would do."""
    with pytest.raises(InputError, match=r"muscle\.fiber_damping = 0\.016 .*>= 0\.0168.*"
                                         r"at most 0\.000952 s"):
        limbsim.run("knee-extension", ELASTIC + ["muscle.fiber_damping=0.016"])
    with pytest.raises(InputError, match="force_velocity"):
        limbsim.run("knee-extension", ["muscle.tendon=degroote-2016"])  # the course's f_V
    monkeypatch.setattr(M.Muscles, "check_run", lambda *args: None)
    assert limbsim.run("knee-extension", ELASTIC + ["muscle.fiber_damping=0.018"]).ok
    with pytest.raises(limbsim.SimulationError, match="diverged"):
        limbsim.run("knee-extension", ELASTIC + ["muscle.fiber_damping=0.016"])


def test_elastic_tendons_run_in_the_lanes_as_in_single_runs() -> None:
    """70 variants of knee-cocontraction with both muscles on elastic tendons (a lanes block and
    a partial one), the quadriceps' Fmax varying: each equals its single run to 1e-12 rad (the
    tendon forces to 1e-11)."""
    over = [f"muscles.{k}.tendon=degroote-fregly-2016" for k in (0, 1)]
    sc = limbsim.load_scenario("knee-cocontraction", over + ["simulation.duration_s=1"])
    b = Batch.from_scenario(sc)
    fmax = np.linspace(1200.0, 2400.0, 70)
    dt = sc.simulation.dt_s
    res = b.run(70, dt=dt, duration=1.0, keep="every", muscle={(0, M.M_FMAX): fmax})
    assert set(res.status) == {"completed"}
    assert Structure.of(b.km, lanes=True).lanes
    for v in (0, 33, 69):
        one = limbsim.run(limbsim.load_scenario(
            "knee-cocontraction", over + ["simulation.duration_s=1", f"muscles.0.fmax_n={fmax[v]}"]))
        np.testing.assert_allclose(res.joint_angles_deg()[v, :, 0], one["knee_deg"], rtol=0,
                                   atol=np.degrees(1e-12))
        name = f"{sc.muscles[0].name}_tendon_force_norm"
        np.testing.assert_allclose(res.states[v, :, res.layout.names.index(name)],
                                   one[f"{sc.muscles[0].name}_tendon_force_norm"], rtol=0,
                                   atol=1e-11)
