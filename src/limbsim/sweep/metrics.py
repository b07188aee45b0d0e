"""The metric columns of a group of runs, computed across the batch from its saved trajectories:
final state, pendulum-test metrics, peak torques and settle times."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from limbsim.sweep.plan import SweepPlan
    from limbsim.sweep.trajectories import Trajectories

#: The metric groups of ``[output] metrics``.
METRICS = ("final_state", "pendulum", "peak_torques", "settle_time")
#: Smallest prominence of a counted pendulum peak, deg (as
#: :func:`limbsim.analysis.pendulum.pendulum_metrics`).
MIN_PEAK_PROMINENCE_DEG = 0.5
#: Most peaks of each kind kept per run by :func:`pendulum_metrics_batch` (counts are exact).
MAX_PEAKS = 64
#: Pendulum metric names (columns ``pendulum_<name>``), as in
#: :class:`limbsim.analysis.pendulum.PendulumMetrics`.
PENDULUM_COLUMNS = ("start_deg", "rest_deg", "first_flexion_peak_deg", "first_flexion_peak_time_s",
                    "first_extension_peak_deg", "first_extension_peak_time_s",
                    "first_swing_amplitude_deg", "plateau_deg", "relaxation_index",
                    "damped_period_s", "first_period_s", "number_of_oscillations",
                    "number_of_swings", "log_decrement", "damping_ratio",
                    "peak_flexion_velocity_deg_s", "peak_extension_velocity_deg_s")
#: Torque terms of ``peak_torques`` (the optional ones only when the scenario has them).
TORQUE_TERMS = ("passive", "gravity", "active", "coupled", "muscle", "net")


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


def _compact(rows: np.ndarray, values: np.ndarray, n_rows: int, k: int) -> np.ndarray:
    """(n_rows, k) array holding, per row, the first k ``values`` of that row (NaN after).
    ``rows`` must be sorted."""
    out = np.full((n_rows, k), np.nan)
    if rows.size:
        first = np.searchsorted(rows, np.arange(n_rows))
        rank = np.arange(rows.size) - first[rows]
        keep = rank < k
        out[rows[keep], rank[keep]] = values[keep]
    return out


def _first_after(times: np.ndarray, values: np.ndarray, after: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the first (value, time) with time > ``after`` (NaN if none or after is NaN)."""
    with np.errstate(invalid="ignore"):
        later = times > after[:, None]
    has = later.any(axis=1)
    i = np.argmax(later, axis=1)
    r = np.arange(times.shape[0])
    return (np.where(has, values[r, i], np.nan), np.where(has, times[r, i], np.nan))


def pendulum_metrics_batch(t: np.ndarray, knee_deg: np.ndarray, knee_vel_deg_s: np.ndarray, *,
                           min_peak_prominence_deg: float = MIN_PEAK_PROMINENCE_DEG,
                           max_peaks: int = MAX_PEAKS) -> dict[str, np.ndarray]:
    """Pendulum-test metrics of N noise-free simulated traces at once, with numpy only.

    The definitions are those of :func:`limbsim.analysis.pendulum.pendulum_metrics` (Whelan et al. 2018,
    doi:10.1186/s12984-018-0411-x; Martino et al. 2020, Front Hum Neurosci 14:602595), computed
    from the model's exact angular velocity instead of peak finding with scipy:

    - turning points are the sign changes of the velocity; each is the larger (maximum) or
      smaller (minimum) of the two samples around the change, refined to sub-sample accuracy by
      the parabola through it and its neighbours, exactly as the scalar analysis refines peaks
      (times then are ``t_i + offset dt``, dt = t[1] - t[0]); turning points on the first or
      last sample are not peaks (the release at rest is not an extension peak);
    - a turning point counts as a peak if its prominence, approximated by the smaller of its
      swings to the neighbouring turning points (the trace's first sample on the left of the
      first, the extreme of the rest of the trace on the right of the last), is at least
      ``min_peak_prominence_deg``: for a monotonically decaying oscillation this is the
      prominence of :func:`scipy.signal.find_peaks`;
    - rest q_r = mean of the samples in the last 10 % of the duration; start q_0 = first sample;
    - released from extension (q_0 <= q_r): F1 = first flexion peak, E1 = first extension peak
      after F1, F1amp = F1 - q_0; from a flexed start: E1 = first extension peak, F1 = the first
      flexion peak after it, F1amp = |E1 - q_0|;
    - Plat = |q_0 - q_r|, RI = F1amp / Plat; T_d = median of the intervals between successive
      flexion peaks and between successive extension peaks, pooled (twice the half period
      when there is one peak of each kind); first_period_s = F2 - F1 time;
    - log decrement delta = -slope of ln a_i against i, weighted by a_i^2, over the leading run
      of positive flexion amplitudes a_i = F_i - q_r from F1 on; zeta = delta / sqrt(4 pi^2 +
      delta^2);
    - peak flexion / extension velocity = max / min of the saved velocity.

    Parameters
    ----------
    t
        (S,) uniformly spaced times, s, from the release.
    knee_deg, knee_vel_deg_s
        (N, S) knee angle (deg, flexion positive) and its exact velocity (deg/s).

    Returns
    -------
    dict
        The names of :data:`PENDULUM_COLUMNS` -> (N,) float arrays (NaN where undefined).
    """
    y = np.asarray(knee_deg, dtype=np.float64)
    v = np.asarray(knee_vel_deg_s, dtype=np.float64)
    N, S = y.shape
    dt = float(t[1] - t[0])
    start = y[:, 0]
    tail = t >= t[-1] - 0.10 * (t[-1] - t[0])
    rest = y[:, tail].mean(axis=1)

    pos = v > 0.0
    rows, cols = np.nonzero(pos[:, :-1] != pos[:, 1:])
    k = cols + 1
    is_max = pos[rows, cols]
    ya, yb = y[rows, k - 1], y[rows, k]
    i = np.where(is_max, np.where(yb > ya, k, k - 1), np.where(yb < ya, k, k - 1))
    inner = (i > 0) & (i < S - 1)
    rows, i, is_max = rows[inner], i[inner], is_max[inner]
    ym, y0, yp = y[rows, i - 1], y[rows, i], y[rows, i + 1]
    curv = ym - 2.0 * y0 + yp
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(curv != 0.0, np.clip(0.5 * (ym - yp) / curv, -0.5, 0.5), 0.0)
    value = y0 - 0.25 * (ym - yp) * off
    when = t[i] + off * dt

    # prominence ~ the smaller swing to the neighbouring turning points
    same_prev = np.concatenate([[False], rows[1:] == rows[:-1]])
    same_next = np.concatenate([rows[:-1] == rows[1:], [False]])
    prev_val = np.where(same_prev, np.roll(value, 1), start[rows])
    if rows.size:
        suffix_min = np.minimum.accumulate(y[:, ::-1], axis=1)[:, ::-1]
        suffix_max = np.maximum.accumulate(y[:, ::-1], axis=1)[:, ::-1]
        end_val = np.where(is_max, suffix_min[rows, i], suffix_max[rows, i])
    else:
        end_val = value
    next_val = np.where(same_next, np.roll(value, -1), end_val)
    prom = np.minimum(np.abs(value - prev_val), np.abs(value - next_val))
    counted = prom >= min_peak_prominence_deg

    sel_max = counted & is_max
    sel_min = counted & ~is_max
    n_max = np.bincount(rows[sel_max], minlength=N).astype(float)
    n_min = np.bincount(rows[sel_min], minlength=N).astype(float)
    tmax = _compact(rows[sel_max], when[sel_max], N, max_peaks)
    vmax = _compact(rows[sel_max], value[sel_max], N, max_peaks)
    tmin = _compact(rows[sel_min], when[sel_min], N, max_peaks)
    vmin = _compact(rows[sel_min], value[sel_min], N, max_peaks)

    from_ext = start <= rest
    f1_std, f1t_std = vmax[:, 0], tmax[:, 0]
    e1_std, e1t_std = _first_after(tmin, vmin, f1t_std)
    e1_flx, e1t_flx = vmin[:, 0], tmin[:, 0]
    f1_flx, f1t_flx = _first_after(tmax, vmax, e1t_flx)
    f1 = np.where(from_ext, f1_std, f1_flx)
    f1t = np.where(from_ext, f1t_std, f1t_flx)
    e1 = np.where(from_ext, e1_std, e1_flx)
    e1t = np.where(from_ext, e1t_std, e1t_flx)
    swing = np.where(from_ext, f1, e1)
    f1amp = np.abs(swing - start)
    plateau = np.abs(start - rest)
    with np.errstate(divide="ignore", invalid="ignore"):
        ri = np.where(plateau > 0.0, f1amp / plateau, np.nan)

    pooled = np.concatenate([np.diff(tmax, axis=1), np.diff(tmin, axis=1)], axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: no period
        td = np.nanmedian(pooled, axis=1) if pooled.shape[1] else np.full(N, np.nan)
    one_each = np.isnan(td) & (n_max == 1) & (n_min == 1)
    td = np.where(one_each, 2.0 * np.abs(tmax[:, 0] - tmin[:, 0]), td)

    # log decrement over the leading positive flexion amplitudes from F1 on
    with np.errstate(invalid="ignore"):
        from_f1 = tmax >= f1t[:, None]
        amp = vmax - rest[:, None]
        positive = amp > 0.0
    stop = np.cumsum(from_f1 & ~positive, axis=1) > 0
    use = from_f1 & positive & ~stop
    w = np.where(use, np.where(use, amp, 1.0) ** 2, 0.0)
    la = np.where(use, np.log(np.where(use, amp, 1.0)), 0.0)
    kk = np.arange(max_peaks, dtype=float)[None, :]
    sw = w.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kbar = (w * kk).sum(axis=1) / sw
        lbar = (w * la).sum(axis=1) / sw
        num = (w * (kk - kbar[:, None]) * (la - lbar[:, None])).sum(axis=1)
        den = (w * (kk - kbar[:, None]) ** 2).sum(axis=1)
        delta = np.where(use.sum(axis=1) >= 2, -num / den, np.nan)
    zeta = delta / np.sqrt(4.0 * math.pi**2 + delta**2)

    return {"start_deg": start, "rest_deg": rest, "first_flexion_peak_deg": f1,
            "first_flexion_peak_time_s": f1t - t[0], "first_extension_peak_deg": e1,
            "first_extension_peak_time_s": e1t - t[0], "first_swing_amplitude_deg": f1amp,
            "plateau_deg": plateau, "relaxation_index": ri, "damped_period_s": td,
            "first_period_s": tmax[:, 1] - tmax[:, 0], "number_of_oscillations": n_max,
            "number_of_swings": n_max + n_min, "log_decrement": delta, "damping_ratio": zeta,
            "peak_flexion_velocity_deg_s": v.max(axis=1),
            "peak_extension_velocity_deg_s": v.min(axis=1)}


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
