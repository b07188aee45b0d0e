"""The batch path equals the single-run path, for every model family."""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.batch import Batch
from limbsim.model import build_chain
from limbsim.subject import Subject

FAMILIES = ["arm-active-1", "arm-passive-normal", "leg-passive", "knee-pendulum", "knee-extension"]


@pytest.mark.parametrize("name", FAMILIES)
def test_batch_equals_single_run_bit_for_bit(name):
    duration = 1.0
    single = limbsim.run(name, [f"simulation.duration_s={duration}", "simulation.dt_s=0.001"])
    batch = Batch.from_scenario(name).run(3, dt=1e-3, duration=duration, keep="every")
    assert list(batch.status) == ["completed"] * 3
    q = batch.joint_angles_deg()
    for i, j in enumerate(batch.joints):
        for v in range(3):
            np.testing.assert_array_equal(q[v, :, i], single[f"{j}_deg"])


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
