"""The batch path equals the single-run path, for every model family."""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.model.chain import build_chain
from limbsim.model.subject import Subject
from limbsim.physics.model import Structure, initial_muscle_states, joint_column
from limbsim.physics.terms.muscle import M_REC_KIND, M_STHR
from limbsim.sim import solvers
from limbsim.sim.batch import Batch
from limbsim.sim.simulation import _STATUS

FAMILIES = ["arm-active-1", "arm-passive-normal", "leg-passive", "knee-pendulum", "knee-extension",
            "knee-hold", "knee-cocontraction"]


@pytest.mark.parametrize("name", FAMILIES)
def test_batch_equals_single_run(name):
    """Within 1e-13 rad where the batch runs the lanes-vectorized right-hand side (LLVM fuses
    multiply-adds differently in vector code: a few ulp in practice); every family here has one,
    the muscles' (a PID hold; De Groote's agonist and antagonist) included. 70 variants: a full
    block of lanes and a partial one."""
    duration = 1.0
    single = limbsim.run(name, [f"simulation.duration_s={duration}", "simulation.dt_s=0.001"])
    b = Batch.from_scenario(name)
    batch = b.run(70, dt=1e-3, duration=duration, keep="every")
    assert list(batch.status) == ["completed"] * 70
    assert Structure.of(b.km, lanes=True).lanes
    tol_deg = np.degrees(1e-13)
    q = batch.joint_angles_deg()
    for i, j in enumerate(batch.joints):
        for v in range(70):
            np.testing.assert_allclose(q[v, :, i], single[f"{j}_deg"], rtol=0, atol=tol_deg)


def test_muscle_kinds_run_in_the_lanes_as_in_single_runs(tmp_path):
    """The muscle curves the lanes compile for their kinds (Geyer's moment arm, Thelen's
    gaussian and passive curve, fatigue, a CSV stimulus series) give the single runs' states to
    a few ulp; a batch whose variants differ in a kind runs the single-run kernel per variant,
    bit for bit."""
    series = tmp_path / "s.csv"
    series.write_text("time_s,stimulus\n0,0\n0.2,0.7\n0.25,0.9\n1,0.4\n")
    over = ["muscle.moment_arm=geyer", "muscle.force_length=gaussian",
            "muscle.parallel_elastic=true", "muscle.parallel_elastic_curve=thelen",
            "muscle.fatigue=true", "muscle.t_fatigue_s=0.5", "stimulation.profile=csv",
            f"stimulation.csv_path={series}"]
    sc = limbsim.load_scenario("knee-extension", over + ["simulation.duration_s=1"])
    single = limbsim.run(sc)
    b = Batch.from_scenario(sc)
    res = b.run(64, duration=1.0, keep="every")
    assert set(res.status) == {"completed"}
    assert np.ptp(single["fitness_mu"]) > 0.2 and single["parallel_elastic_factor"].max() > 0.01
    for state, column in (("muscle_activation", "activation_a"), ("muscle_fitness", "fitness_mu")):
        got = res.states[:, :, res.layout.names.index(state)]
        np.testing.assert_allclose(got, np.broadcast_to(single[column], got.shape), rtol=0,
                                   atol=1e-14)
    q = res.joint_angles_deg()[:, :, 0]
    np.testing.assert_allclose(q, np.broadcast_to(single["knee_deg"], q.shape), rtol=0,
                               atol=np.degrees(1e-13))
    kinds = np.where(np.arange(64) % 2, 1.0, 0.0)  # half the variants with linear recruitment
    mixed = b.run(64, duration=0.3, keep="every", muscle={M_REC_KIND: kinds, M_STHR: 0.1})
    two = np.repeat(b.km.muscles[None], 2, axis=0)
    two[1, 0, M_REC_KIND] = 1.0
    assert not Structure.of(b.km, None, two, lanes=True).lanes
    for v in (0, 1):
        one = b.run(1, duration=0.3, keep="every", muscle={M_REC_KIND: kinds[v], M_STHR: 0.1})
        np.testing.assert_array_equal(mixed.states[v], one.states[0])


@pytest.mark.parametrize("name, joint", [("arm-passive-normal", "elbow"),
                                         ("knee-cocontraction", "knee")])
def test_lanes_that_stop_early_are_the_single_runs_exactly(name, joint):
    """In a block of vectorized lanes, variants that diverge are rerun by the single-run
    kernel: their status, steps and saved states equal a single run's bit for bit (De Groote's
    muscles included, whose curves the lanes inline and a single run calls)."""
    b = Batch.from_scenario(name)
    assert Structure.of(b.km, lanes=True).lanes
    vel = np.zeros(70)
    vel[[3, 66]] = [4e5, -6e5]  # far too fast for dt 1 ms: these two run away
    res = b.run(70, initial_vel_deg_s={joint: vel}, dt=1e-3, duration=1.0, keep="every",
                save_every=10)
    assert set(res.status[[3, 66]]) <= {"diverged", "singular"}
    assert set(np.delete(res.status, [3, 66])) == {"completed"}
    for v in (3, 66):
        q0 = np.radians([b.scenario_initial[0].get(j, 0.0) for j in b.chain.joints])
        qd0 = np.radians([vel[v] if j == joint else 0.0 for j in b.chain.joints])
        x0 = b.layout.initial(b.chain.sigma, b.chain.base_rad, q0, qd0,
                              **initial_muscle_states(b.km.muscles, b.muscle_names, q0, qd0))
        single = solvers.integrate(b.km, x0, dt=1e-3,
                                   duration=1.0, save_every=10)
        assert res.status[v] == _STATUS[single.status]
        assert res.steps[v] == single.nsteps
        saved = single.x.shape[0]
        np.testing.assert_array_equal(res.states[v, :saved], single.x)
        np.testing.assert_array_equal(res.states[v, saved:], np.broadcast_to(
            single.x[-1], res.states[v, saved:].shape))


def test_a_pd_target_beyond_the_bounded_sine_is_rerun_as_the_single_run():
    """PD tracking runs in the vectorized lanes with the bounded sincos, which gives NaN beyond
    its reduction limit; such a lane (here a phase of 2e5 rad) is rerun by the single-run
    kernel (libm's sine there) and completes with exactly the single run's states."""
    b = Batch.from_scenario("arm-active-1")
    assert Structure.of(b.km).lanes and any(Structure.of(b.km)["active"])
    phase = np.full(64, b.km.joints[0, joint_column("active", "phase")])
    phase[5] = 2.0e5
    kw = {"duration": 0.5, "keep": "every", "save_every": 10}
    res = b.run(64, active={("shoulder", "phase"): phase}, **kw)
    assert set(res.status) == {"completed"}
    alone = b.run(1, active={("shoulder", "phase"): 2.0e5}, **kw)  # fewer than 64: scalar
    np.testing.assert_array_equal(res.states[5], alone.states[0])
    base = b.run(1, **kw)
    assert np.abs(res.states[0] - base.states[0]).max() <= 1e-13
    assert np.abs(res.states[5] - base.states[0]).max() > 1e-3  # the phase did matter


def test_a_pd_target_the_variants_share_is_taken_once_for_all_lanes():
    """Where every variant has the same target wave, the lanes take the target once per stage
    (lane key "s"), where one differs each lane its own (True); both equal single runs, and a
    shared target past the bounded sincos' limit sends every lane to the single-run kernel."""
    b = Batch.from_scenario("arm-active-1")
    J = np.repeat(b.km.joints[None], 64, axis=0)
    assert Structure.of(b.km, J, lanes=True)["active"] == ("s", "s", "s")
    J[5, 0, joint_column("active", "phase")] += 0.1
    assert Structure.of(b.km, J, lanes=True)["active"] == (True, "s", "s")
    kw = {"duration": 0.5, "keep": "every", "save_every": 10}
    gains = np.linspace(0.5, 1.5, 64) * b.km.joints[1, joint_column("active", "kp")]
    shared = b.run(64, active={("elbow", "kp"): gains}, **kw)  # gains vary, the wave does not
    for v in (0, 63):
        alone = b.run(1, active={("elbow", "kp"): gains[v]}, **kw)
        assert np.abs(shared.states[v] - alone.states[0]).max() <= 1e-13
    far = b.run(64, active={("shoulder", "phase"): 2.0e5}, **kw)
    alone = b.run(1, active={("shoulder", "phase"): 2.0e5}, **kw)
    assert set(far.status) == {"completed"}
    np.testing.assert_array_equal(far.states[7], alone.states[0])


@pytest.mark.parametrize("kind, table", [("arm", "course"), ("leg", "winter"), ("knee", "winter"),
                                         ("knee", "de-leva-female")])
def test_subject_scaling_law_matches_building_the_chain(kind, table):
    """A, B ~ m h^2 and Gs, Gk ~ m h hold exactly for every table (linear anthropometry)."""
    base = build_chain(kind, Subject(70.0, 1.72), table)
    other = build_chain(kind, Subject(55.0, 1.58), table)
    fm, fh = 55.0 / 70.0, 1.58 / 1.72
    np.testing.assert_allclose(other.A, base.A * fm * fh**2, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(other.B, base.B * fm * fh**2, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(other.Gs, base.Gs * fm * fh, rtol=1e-13)
    np.testing.assert_allclose(other.Gk, base.Gk * fm * fh, rtol=1e-13, atol=1e-16)


def test_batch_subjects_and_parameters_equal_single_runs():
    masses = np.array([50.0, 70.0, 95.0])
    heights = np.array([1.55, 1.72, 1.90])
    damping = np.array([0.3, 0.4, 1.0])
    b = Batch.from_scenario("knee-pendulum")
    res = b.run(3, mass_kg=masses, height_m=heights, passive={("knee", "c"): damping},
                initial_deg={"knee": [0.0, 10.0, 20.0]}, dt=1e-3, duration=2.0, keep="every",
                save_every=10)
    q = res.joint_angles_deg()[:, :, 0]
    for v in range(3):
        single = limbsim.run("knee-pendulum", [
            f"subject.mass_kg={masses[v]}", f"subject.height_m={heights[v]}",
            f"joints.knee.passive.c={damping[v]}", f"initial.knee_deg={10.0 * v}",
            "simulation.duration_s=2.0", "simulation.save_every=10"])
        np.testing.assert_allclose(q[v], single["knee_deg"], rtol=0, atol=1e-11)


def test_final_only_keeps_memory_small_and_matches():
    b = Batch.from_scenario("arm-passive-normal")
    final = b.run(5, duration=1.0, keep="final")
    every = b.run(5, duration=1.0, keep="every", save_every=100)
    assert final.states.shape[1] == 2 and final.t[-1] == pytest.approx(1.0)
    np.testing.assert_array_equal(final.states[:, -1], every.states[:, -1])


def test_a_diverging_variant_is_reported_and_others_complete():
    b = Batch.from_scenario("arm-passive-normal")
    res = b.run(2, dt=0.3, duration=30.0, passive={("wrist", "c"): [0.1, 0.1]},
                initial_deg={"shoulder": [35.0, 35.0]}, keep="final")
    assert set(res.status) <= {"diverged", "singular"}
    ok = b.run(2, dt=1e-3, duration=1.0)
    assert list(ok.status) == ["completed", "completed"]


def test_per_variant_stimulus_series_equal_single_runs_with_their_csv():
    """``Batch.run(series=...)``: each variant's own piecewise-linear stimulus (the csv profile's
    values at shared times) in the lanes (70 variants: a full and a partial block; 65 on two
    threads, whose second slice is one variant) and in the single-run kernel (10), against
    single runs that each read their own series; the two-muscle model with one channel per
    variant and the other's series shared."""
    from limbsim.model.muscles import Stimulation
    from limbsim.model.scenario import load_scenario
    from limbsim.sim.simulation import scenario_model

    rng = np.random.default_rng(7)
    times = np.linspace(0.0, 0.6, 9)
    for name, dt in (("knee-extension", 1e-3), ("knee-cocontraction", 5e-4)):
        sc = load_scenario(name)
        chain, forces = scenario_model(sc)
        pairs = [(m, Stimulation("csv", times_s=times, values=np.full(times.size, 0.3)))
                 for m, _ in forces["muscles"]]
        values = rng.uniform(0.2, 0.9, (70, times.size))
        b = Batch(chain, **{**forces, "muscles": pairs})
        b.scenario_initial = (sc.initial_angles_deg(), sc.initial_velocities_deg_s())
        lanes = b.run(70, series={0: values}, dt=dt, duration=0.6, keep="every")
        scalar = b.run(10, series={0: values[:10]}, dt=dt, duration=0.6, keep="every")
        # 65 on two threads: the second thread's slice is one variant (its series its own)
        odd = b.run(65, series={0: values[:65]}, dt=dt, duration=0.6, keep="every", workers=2)
        q, q10 = lanes.joint_angles_deg()[:, :, 0], scalar.joint_angles_deg()[:, :, 0]
        np.testing.assert_allclose(odd.joint_angles_deg()[:, :, 0], q[:65], rtol=0,
                                   atol=np.degrees(1e-13))
        assert np.ptp(q[:, -1]) > 5.0  # the series differ enough to matter
        for v in (0, 9, 63, 69):
            own = [(pairs[0][0], Stimulation("csv", times_s=times, values=values[v]))] + pairs[1:]
            single = limbsim.simulate(chain, initial_deg=sc.initial_angles_deg(),
                                      **{**forces, "muscles": own}, dt=dt, duration=0.6)
            np.testing.assert_allclose(q[v], single["knee_deg"], rtol=0, atol=np.degrees(1e-13))
            if v < 10:
                np.testing.assert_array_equal(q10[v], single["knee_deg"])


def test_per_variant_series_refuse_what_they_cannot_be():
    from limbsim.model.muscles import Stimulation
    from limbsim.sim.simulation import scenario_model

    b = Batch.from_scenario("knee-extension")  # a trapezoid profile, no series
    with pytest.raises(ValueError, match="no csv stimulation"):
        b.run(2, series={0: np.zeros((2, 3))}, duration=0.01)
    # the same muscle with a csv profile of 3 points
    chain, forces = scenario_model(limbsim.load_scenario("knee-extension"))
    forces["muscles"] = [(forces["muscles"][0][0],
                          Stimulation("csv", times_s=np.array([0.0, 0.5, 1.0]),
                                      values=np.zeros(3)))]
    b = Batch(chain, **forces)
    with pytest.raises(ValueError, match=r"\(2, 3\) expected, got \(2, 4\)"):
        b.run(2, series={0: np.zeros((2, 4))}, duration=0.01)
    with pytest.raises(ValueError, match="within 0..1, got 1.5"):
        b.run(2, series={0: [[0.0, 1.5, 0.2], [0.0, 0.1, 0.2]]}, duration=0.01)
    with pytest.raises(ValueError, match="within 0..1, got nan"):
        b.run(2, series={0: [[0.0, np.nan, 0.2], [0.0, 0.1, 0.2]]}, duration=0.01)
    with pytest.raises(ValueError, match="muscle 1 does not exist"):
        b.run(2, series={1: np.zeros((2, 3))}, duration=0.01)
