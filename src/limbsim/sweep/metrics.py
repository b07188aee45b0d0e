"""The metric columns of a group of runs, computed across the batch from its saved trajectories:
final state, pendulum-test metrics (:mod:`limbsim.analysis.pendulum_batch`, the definitions of
the single-trace analysis), peak torques and settle times."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from limbsim.analysis.pendulum_batch import PENDULUM_COLUMNS, pendulum_metrics_batch

if TYPE_CHECKING:
    from limbsim.sweep.plan import SweepPlan
    from limbsim.sweep.trajectories import Trajectories

#: The metric groups of ``[output] metrics``.
METRICS = ("final_state", "pendulum", "peak_torques", "settle_time")


def settle_times(t: np.ndarray, qd_deg_s: np.ndarray, threshold_deg_s: float,
                 hold_s: float) -> np.ndarray:
    """Settle time of each run: the first saved time after which every |joint speed| stays
    below ``threshold_deg_s`` to the end, if at least ``hold_s`` of the run remains; else NaN.

    ``qd_deg_s`` is (G, S, n) or (G, S). The resolution is the saving interval; with a
    decaying motion this is the start of the quiet window of the kernel's settle detection
    (:func:`limbsim.physics.kernels.integrate_fixed`).
    """
    v = np.abs(qd_deg_s)
    moving = (v >= threshold_deg_s).any(axis=2) if v.ndim == 3 else v >= threshold_deg_s
    S = moving.shape[1]
    any_moving = moving.any(axis=1)
    last = S - 1 - np.argmax(moving[:, ::-1], axis=1)
    first_quiet = np.where(any_moving, last + 1, 0)
    out = np.full(moving.shape[0], np.nan)
    ok = first_quiet < S
    ts = t[np.minimum(first_quiet, S - 1)]
    ok &= (t[-1] - ts) >= hold_s - 1e-12
    out[ok] = ts[ok]
    return out


def _metrics(plan: SweepPlan, tr: Trajectories) -> dict[str, np.ndarray]:
    """The metric columns of :meth:`SweepPlan.metric_columns` for one group of runs."""
    G = tr.q_deg.shape[0]
    ok = tr.status == "completed"
    out: dict[str, np.ndarray] = {}
    if "final_state" in plan.metrics:
        for j, name in enumerate(tr.joints):
            out[f"final_{name}_deg"] = tr.q_deg[:, -1, j]
            out[f"final_{name}_vel_deg_s"] = tr.qd_deg_s[:, -1, j]
    if "pendulum" in plan.metrics:
        if tr.t.shape[0] >= 3:
            pend = pendulum_metrics_batch(tr.t, tr.q_deg[:, :, 0], tr.qd_deg_s[:, :, 0])
        else:
            pend = {m: np.full(G, np.nan) for m in PENDULUM_COLUMNS}
        for m in PENDULUM_COLUMNS:
            out[f"pendulum_{m}"] = np.where(ok, pend[m], np.nan)
    if "peak_torques" in plan.metrics:
        net = np.zeros_like(tr.q_deg)
        for term_torque in tr.torques.values():
            net += term_torque
        for j, name in enumerate(tr.joints):
            for term in plan.torque_terms[name]:
                x = net if term == "net" else tr.torques.get(term)
                peak = np.zeros(G) if x is None else np.abs(x[:, :, j]).max(axis=1)
                out[f"peak_{name}_{term}_torque_n_m"] = np.where(ok, peak, np.nan)
    if "settle_time" in plan.metrics:
        out["settle_time_s"] = np.where(ok, settle_times(tr.t, tr.qd_deg_s,
                                                         plan.settle_velocity_deg_s,
                                                         plan.settle_time_s), np.nan)
    return out
