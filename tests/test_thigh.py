"""The seated knee with its thigh tilted (``environment.thigh_deg``): gravity's direction in the
knee's frame moves, the passive moments' angles do not."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from limbsim.errors import InputError
from limbsim.model.chain import build_chain
from limbsim.model.scenario import scenario_from_dict
from limbsim.model.subject import Subject
from limbsim.sim.simulation import run
from validation.peers import OpenSimPeer


def knee(thigh: float, knee_deg: float, c: float, duration: float, dt: float = 1e-3) -> Any:
    """The seated knee of a 70 kg, 1.72 m subject with damping c only (no passive limits)."""
    return scenario_from_dict({
        "model": "knee", "subject": {"mass_kg": 70.0, "height_m": 1.72},
        "environment": {"thigh_deg": thigh}, "initial": {"knee_deg": knee_deg},
        "joints": {"knee": {"passive": {"c": c}}},
        "simulation": {"duration_s": duration, "dt_s": dt}})


@pytest.mark.parametrize("thigh", [-25.0, 0.0, 30.0])
def test_the_shank_hangs_at_ninety_plus_the_thigh_and_swings_alike(thigh: float) -> None:
    """Gravity and damping only: the shank comes to rest hanging, at 90 + thigh_deg of flexion,
    and the small swing's period is the horizontal thigh's (2 pi sqrt(D / m g d))."""
    res = run(knee(thigh, 90.0 + thigh - 5.0, 0.4, 40.0))
    assert res["knee_deg"][-1] == pytest.approx(90.0 + thigh, abs=1e-6)
    chain = build_chain("knee", Subject(70.0, 1.72), thigh_deg=thigh)
    D = chain.mass_matrix(np.array([0.0]))[0, 0]
    period = 2 * math.pi * math.sqrt(D / chain.Gs[0])
    q = res["knee_deg"] - (90.0 + thigh)
    crossings = res.t[1:][(q[:-1] < 0) & (q[1:] >= 0)]
    assert np.diff(crossings)[:3] == pytest.approx(period / math.sqrt(1 - (0.4 / (2 * math.sqrt(
        D * chain.Gs[0]))) ** 2), rel=2e-3)
    assert res.extra["model"]["thigh_deg"] == thigh


def test_opensim_follows_a_tilted_thigh() -> None:
    """The exported knee with its thigh at 30 deg (the ground frame carries the base angle):
    OpenSim's swing from extension equals limbsim's to 1e-7 rad over 2 s."""
    pytest.importorskip("opensim")
    chain = build_chain("knee", Subject(70.0, 1.72), thigh_deg=30.0)
    res = run(knee(30.0, 10.0, 0.0, 2.0, 1e-4))
    peer = OpenSimPeer(chain)
    times = res.t[::1000]
    theirs = peer.trajectory([math.radians(10.0)], times, accuracy=1e-10)
    np.testing.assert_allclose(theirs.q[:, 0], np.radians(res["knee_deg"][::1000]), atol=1e-7)
    assert np.ptp(theirs.q[:, 0]) > math.radians(100.0)


@pytest.mark.parametrize(("model", "thigh"), [("arm", 5.0), ("knee", 75.0), ("knee", math.nan)])
def test_a_thigh_angle_it_cannot_have_is_named(model: str, thigh: float) -> None:
    overrides: dict[str, Any] = {"environment.thigh_deg": thigh}
    with pytest.raises(InputError) as info:
        run("arm-passive-normal" if model == "arm" else "knee-pendulum", overrides)
    assert info.value.field == "environment.thigh_deg"


def test_the_fit_takes_the_thigh_angle(tmp_path: Any) -> None:
    """A trace of a subject on a tilted seat: fitted with its thigh angle, the tone family finds
    the trace's own tone; the fitted scenario keeps the angle."""
    from limbsim.analysis.fit import fit_pendulum

    made = run("knee-pendulum", {"environment.thigh_deg": 20.0, "simulation.duration_s": 6.0,
                                 "joints.knee.tone.torque_n_m": -1.5})
    fit = fit_pendulum(made.t[::10], made["knee_deg"][::10], mass_kg=70.0, height_m=1.72,
                       model="tone", thigh_deg=20.0, release="first", initial_deg=0.0)
    assert fit.values["tone_n_m"] == pytest.approx(-1.5, abs=0.05)
    assert fit.scenario.environment.thigh_deg == 20.0
    assert fit.rms_residual_deg < 0.05


def test_the_drawn_thigh_is_tilted() -> None:
    """The stick figure's thigh rises at thigh_deg from the hip to the knee, and the shank hangs
    straight down at rest (90 + thigh_deg of flexion)."""
    from limbsim.views.animation import frame_points

    res = run(knee(30.0, 120.0, 0.0, 0.01))
    chain = build_chain("knee", Subject(70.0, 1.72), thigh_deg=30.0)
    pts = frame_points(res.columns, chain, 0.0)
    hip, knee_pt = pts["thigh"]
    assert math.degrees(math.atan2(knee_pt[1] - hip[1], knee_pt[0] - hip[0])) == pytest.approx(30.0)
    ankle = pts["chain"][1]
    assert ankle[0] == pytest.approx(0.0, abs=1e-12) and ankle[1] < 0.0
