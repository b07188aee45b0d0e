"""Muscle tone as a constant baseline joint torque.

A resting muscle tone is often modelled, to first order, as a constant moment about the joint
(the baseline torque of the textbook pendulum-test model; De Groote et al. 2018, PLoS ONE
13:e0205763, read a resting angle away from the vertical as a sign of such tone):

    tau_tone = torque_n_m        (N m, positive in the direction of increasing joint angle)

It is a source, not a spring: its work is ``tone_work_j`` in the energy account, so the account
stays constant with it. Parameter row, one per joint: ``torque_n_m``; present where nonzero.
In a scenario: ``[joints.<joint>.tone] torque_n_m = ...``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from limbsim.physics.terms.base import WORK, Param, Term


class Tone(Term):
    name = "tone"
    order = 50
    params = (Param("torque_n_m", "N m", 0.0, -200.0, 200.0,
                    "baseline joint torque, positive towards flexion"),)
    energy = ("tone_work_j", WORK, "work of the tone")
    moments = (("tone_torque_n_m", "tone"),)
    example = {"joints": {"knee": {"tone": {"torque_n_m": -3.0}}}}

    def present(self, rows: np.ndarray) -> Any:
        return self.joints_with(rows, "torque_n_m")

    def emit(self, g: Any, key: Any) -> None:
        for j in range(g.n):
            if key[j]:
                g.line(f"tt{j} = {g.par(self, j, 'torque_n_m')}")
                g.torque(j, f"tt{j}")
                g.power(self, f"tt{j} * {g.qd(j)}")
                g.signal(j, "tone_torque_n_m", f"tt{j}")


TERM = Tone()
