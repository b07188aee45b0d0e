"""Muscle tone (a constant baseline joint torque): the resting angle it sets, and its work.

The seated shank at rest under a tone torque tau0 balances gravity, tau0 + m g d cos(q) = 0
(the gravity moment about the knee is m g d cos q, zero with the shank hanging at 90 deg), so
it rests at q* = arccos(-tau0 / (m g d)): an extensor tone lifts the resting angle above the
vertical, as the pendulum tests of spastic patients show (De Groote et al. 2018). The tone's
work over the run is tau0 (q_end - q_start), exactly what ``tone_work_j`` integrates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import limbsim


def _run(torque: float, *extra: str):
    return limbsim.run("knee-pendulum", [f"joints.knee.tone.torque_n_m={torque}",
                                         "simulation.duration_s=30", *extra])


@pytest.mark.parametrize("torque", [-4.0, 2.5])
def test_the_shank_rests_where_tone_balances_gravity(torque: float) -> None:
    res = _run(torque, "joints.knee.passive.k1=0", "joints.knee.passive.k3=0",
               "joints.knee.passive.c=2")
    mgd = float(np.max(np.abs(res["knee_gravity_torque_n_m"]) / np.maximum(
        np.abs(np.cos(np.radians(res["knee_deg"]))), 1e-9)))
    rest = math.degrees(math.acos(-torque / mgd))
    assert res["knee_deg"][-1] == pytest.approx(rest, abs=1e-6)
    assert res["knee_tone_torque_n_m"] == pytest.approx(torque)


def test_tone_work_is_torque_times_rotation_and_the_account_stays_flat() -> None:
    torque = -3.0
    res = _run(torque)
    q = np.radians(res["knee_deg"])
    np.testing.assert_allclose(res["tone_work_j"], torque * (q - q[0]), rtol=0, atol=1e-9)
    total = res["total_energy_j"]
    assert np.max(np.abs(total - total[0])) < 1e-7
    assert res.energy_balance()["tone_work_j"] == pytest.approx(torque * (q[-1] - q[0]))


def test_no_tone_table_means_no_tone_term() -> None:
    res = limbsim.run("knee-pendulum", ["simulation.duration_s=0.1"])
    assert "knee_tone_torque_n_m" not in res.columns and "tone_work_j" not in res.columns
