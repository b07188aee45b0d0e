"""Pendulum-test metrics of N uniformly sampled knee-angle traces at once, with numpy only.

The one implementation of the definitions of :mod:`limbsim.analysis.pendulum` (peaks by
topographic prominence, refined by a parabola; resting angle, F1, E1, F1amp, plateau, relaxation
index, periods, log decrement; Whelan et al. 2018, doi:10.1186/s12984-018-0411-x; Martino et al.
2020, Front Hum Neurosci 14:602595). :func:`limbsim.analysis.pendulum.pendulum_metrics` runs it
on one trace after checking, resampling and (if noisy) smoothing it; the sweep
(:mod:`limbsim.sweep.metrics`) on the simulated trajectories of a whole batch, with the model's
exact velocity. No loop runs over the traces or over their samples: a 100,000-run sweep computes
its metrics in a few array passes.

Entry points: :func:`pendulum_analysis` (metrics and every peak), :func:`pendulum_metrics_batch`
(the metric columns), :func:`find_peaks` (the peaks of one signal, as scipy's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]

#: Smallest prominence of a counted flexion or extension peak by default, deg.
MIN_PEAK_PROMINENCE_DEG = 0.5
#: Fraction of the trace's duration, at its end, whose mean is the resting angle.
REST_FRACTION = 0.10
#: Names of the per-trace metrics of :func:`pendulum_metrics_batch` (the sweep's columns
#: ``pendulum_<name>``), as the attributes of :class:`limbsim.analysis.pendulum.PendulumMetrics`;
#: ``first_period_s`` is its ``periods_s[0]``.
PENDULUM_COLUMNS = ("start_deg", "rest_deg", "first_flexion_peak_deg", "first_flexion_peak_time_s",
                    "first_extension_peak_deg", "first_extension_peak_time_s",
                    "first_swing_amplitude_deg", "plateau_deg", "relaxation_index",
                    "damped_period_s", "first_period_s", "number_of_oscillations",
                    "number_of_swings", "log_decrement", "damping_ratio",
                    "peak_flexion_velocity_deg_s", "peak_extension_velocity_deg_s")


@dataclass(frozen=True)
class Peaks:
    """Peaks of N traces, flat: peak k is at ``time_s[k]`` (s from the release) with the angle
    ``deg[k]`` in trace ``run[k]``; sorted by trace, then time."""

    run: Index
    time_s: Array
    deg: Array

    def intervals(self) -> tuple[Index, Array]:
        """(trace, interval in s) between successive peaks of each trace, in order."""
        same = self.run[1:] == self.run[:-1]
        return self.run[1:][same], np.diff(self.time_s)[same]


@dataclass(frozen=True)
class PendulumAnalysis:
    """What :func:`pendulum_analysis` finds in N traces.

    Attributes
    ----------
    columns
        :data:`PENDULUM_COLUMNS` -> (N,) float arrays, NaN where a metric is undefined.
    flexion, extension
        The flexion (maximum) and extension (minimum) peaks.
    swings
        The peaks of both kinds, in time order.
    decay
        Per flexion peak: whether it enters the log decrement (the leading run of positive
        amplitudes about the rest angle, from F1 on).
    """

    columns: dict[str, Array]
    flexion: Peaks
    extension: Peaks
    swings: Peaks
    decay: NDArray[np.bool_]


def rest_angles(t: ArrayLike, knee_deg: ArrayLike) -> Array:
    """Resting angle of each of the (N, S) traces: the mean over the last :data:`REST_FRACTION`
    of the duration of the times ``t`` (S,)."""
    t = np.asarray(t, dtype=np.float64)
    tail = t >= t[-1] - REST_FRACTION * (t[-1] - t[0])
    return np.asarray(knee_deg, dtype=np.float64)[:, tail].mean(axis=1)


def pendulum_analysis(t: ArrayLike, knee_deg: ArrayLike, knee_vel_deg_s: ArrayLike, *,
                      rest_deg: ArrayLike | None = None,
                      min_peak_prominence_deg: float = MIN_PEAK_PROMINENCE_DEG
                      ) -> PendulumAnalysis:
    """Pendulum-test metrics and peaks of N traces sampled at the same uniform times.

    Parameters
    ----------
    t
        (S,) uniformly spaced times, s; ``t[0]`` is the release (S >= 3).
    knee_deg
        (N, S) knee angles, deg, flexion positive (taken as they are: no smoothing).
    knee_vel_deg_s
        (N, S) angular velocities, deg/s (only the peak velocities come from them): the model's
        exact velocity, or the derivative of the (smoothed) samples.
    rest_deg
        Resting angle(s), deg, a scalar or (N,); default :func:`rest_angles`.
    min_peak_prominence_deg
        Smallest prominence of a counted peak, deg.

    Notes
    -----
    The definitions, for each trace (see :class:`limbsim.analysis.pendulum.PendulumMetrics`):

    - a flexion peak is a local maximum (a sample, or the middle of a flat run of samples,
      higher than the samples either side; the ends are not peaks) whose topographic prominence
      (its height above the higher of the lowest points on either side before the trace rises
      above it again or ends, as :func:`scipy.signal.find_peaks`) is at least
      ``min_peak_prominence_deg``; an extension peak the same for a minimum. Each is refined to
      sub-sample accuracy by the parabola through it and its two neighbours;
    - start q0 = the first sample; rest q_r = ``rest_deg``; Plat = |q0 - q_r|;
    - released from extension (q0 <= q_r): F1 = the first flexion peak, E1 = the first extension
      peak after it, F1amp = F1 - q0; from a flexed start: E1 = the first extension peak, F1 =
      the first flexion peak after it, F1amp = |E1 - q0|; RI = F1amp / Plat (Plat > 0);
    - T_d = the median of the intervals between successive flexion peaks and between successive
      extension peaks, pooled; twice the median interval between successive peaks of either
      kind when no two peaks are of one kind;
    - delta = minus the slope of ln a_i against i, least squares weighted by a_i^2, over the
      leading run of positive amplitudes a_i = F_i - q_r from F1 on (two or more);
      zeta = delta / sqrt(4 pi^2 + delta^2);
    - peak flexion / extension velocity = the largest / smallest velocity.
    """
    y = np.asarray(knee_deg, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    N, S = y.shape
    dt = float(t[1] - t[0])
    v = np.asarray(knee_vel_deg_s, dtype=np.float64)
    start = y[:, 0]
    rest = rest_angles(t, y) if rest_deg is None else np.broadcast_to(
        np.asarray(rest_deg, dtype=np.float64), (N,))

    rows, idx, is_max = _extrema(y)
    counted = _prominences(y, rows, idx, is_max) >= min_peak_prominence_deg
    rows, idx, is_max = rows[counted], idx[counted], is_max[counted]
    off, value = _refine(y, rows, idx)
    when = t[idx] + off * dt - t[0]
    swings = Peaks(rows, when, value)
    flexion = Peaks(rows[is_max], when[is_max], value[is_max])
    extension = Peaks(rows[~is_max], when[~is_max], value[~is_max])

    from_extension = start <= rest
    f1_std, f1t_std = _first(flexion, N)
    e1_std, e1t_std = _first(extension, N, after=f1t_std)
    e1_flx, e1t_flx = _first(extension, N)
    f1_flx, f1t_flx = _first(flexion, N, after=e1t_flx)
    f1 = np.where(from_extension, f1_std, f1_flx)
    f1t = np.where(from_extension, f1t_std, f1t_flx)
    e1 = np.where(from_extension, e1_std, e1_flx)
    e1t = np.where(from_extension, e1t_std, e1t_flx)
    f1amp = np.abs(np.where(from_extension, f1, e1) - start)
    plateau = np.abs(start - rest)
    with np.errstate(divide="ignore", invalid="ignore"):
        ri = np.where(plateau > 0.0, f1amp / plateau, np.nan)

    fr, fper = flexion.intervals()
    er, eper = extension.intervals()
    td = _median_by_run(np.concatenate([fr, er]), np.concatenate([fper, eper]), N)
    td = np.where(np.isnan(td), 2.0 * _median_by_run(*swings.intervals(), N), td)
    first_period = _first_by_run(fr, fper, N)

    amp = flexion.deg - rest[flexion.run]
    with np.errstate(invalid="ignore"):
        from_f1 = flexion.time_s >= f1t[flexion.run]
    decay = from_f1 & (_cumsum_by_run(from_f1 & (amp <= 0.0), flexion.run) == 0)
    delta = _weighted_decrement(flexion.run[decay], amp[decay],
                                _cumsum_by_run(decay, flexion.run)[decay] - 1.0, N)
    zeta = delta / np.sqrt(4.0 * math.pi**2 + delta**2)

    n_flexion = np.bincount(flexion.run, minlength=N).astype(np.float64)
    n_extension = np.bincount(extension.run, minlength=N).astype(np.float64)
    columns = {"start_deg": start, "rest_deg": np.array(rest), "first_flexion_peak_deg": f1,
               "first_flexion_peak_time_s": f1t, "first_extension_peak_deg": e1,
               "first_extension_peak_time_s": e1t, "first_swing_amplitude_deg": f1amp,
               "plateau_deg": plateau, "relaxation_index": ri, "damped_period_s": td,
               "first_period_s": first_period, "number_of_oscillations": n_flexion,
               "number_of_swings": n_flexion + n_extension, "log_decrement": delta,
               "damping_ratio": zeta, "peak_flexion_velocity_deg_s": v.max(axis=1),
               "peak_extension_velocity_deg_s": v.min(axis=1)}
    return PendulumAnalysis(columns=columns, flexion=flexion, extension=extension,
                            swings=swings, decay=decay)


def pendulum_metrics_batch(t: ArrayLike, knee_deg: ArrayLike, knee_vel_deg_s: ArrayLike, *,
                           min_peak_prominence_deg: float = MIN_PEAK_PROMINENCE_DEG
                           ) -> dict[str, Array]:
    """The metrics of :data:`PENDULUM_COLUMNS` of N traces -> (N,) float arrays (NaN where
    undefined); see :func:`pendulum_analysis` for the arguments and definitions."""
    return pendulum_analysis(t, knee_deg, knee_vel_deg_s,
                             min_peak_prominence_deg=min_peak_prominence_deg).columns


def find_peaks(y: ArrayLike, prominence: float) -> Index:
    """Indices of the local maxima of ``y`` whose topographic prominence is at least
    ``prominence``: the same peaks as ``scipy.signal.find_peaks(y, prominence=prominence)``
    (tested), without importing scipy.signal (~0.8 s).

    A maximum is a sample (or the middle of a flat run of samples) higher than both neighbours;
    the ends are not peaks. Its prominence is its height above the higher of the lowest points
    on either side before the signal rises above the peak again (or reaches an end)."""
    x = np.asarray(y, dtype=np.float64)[None, :]
    rows, idx, is_max = _extrema(x)
    keep = is_max & (_prominences(x, rows, idx, is_max) >= prominence)
    return idx[keep]


# -- peaks ----------------------------------------------------------------------------------
def _extrema(y: Array) -> tuple[Index, Index, NDArray[np.bool_]]:
    """(trace, sample, is a maximum) of every local extremum of the (N, S) traces, sorted: a
    sample, or the middle of a flat run, above (below) the samples either side of it."""
    N, S = y.shape
    if S < 3:
        return np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0, bool)
    a, b = y[:, :-1], y[:, 1:]
    slope = (b > a).view(np.int8) - (b < a).view(np.int8)  # sign of each step: 1, 0, -1
    rows, c = np.nonzero(slope[:, 1:] != slope[:, :-1])  # the sign changes after step c
    before, after = slope[rows, c], slope[rows, c + 1]
    # where the sign becomes 0 a flat run starts (at sample c + 1); it ends at the trace's next
    # change (else it reaches the end: no extremum), and its middle is the extremum
    e = np.arange(rows.size)
    nxt = np.minimum(e + 1, max(rows.size - 1, 0))
    flat = (after == 0) & (nxt > e) & (rows[nxt] == rows)
    turn = ((before != 0) & (after != 0)) | (flat & (after[nxt] == -before))
    idx = np.where(after != 0, c + 1, (c + c[nxt] + 2) // 2)
    return rows[turn], idx[turn], before[turn] > 0


def _prominences(y: Array, rows: Index, idx: Index, is_max: NDArray[np.bool_]) -> Array:
    """Topographic prominence of each extremum (of ``-y`` for a minimum).

    The lowest point between a maximum and the nearest higher point (or the end) is one of the
    minima in between (or the end sample), so each trace is reduced to its sequence of extrema
    between its two end samples, fenced by walls. The nearest higher element on either side and
    the lowest element on the way are found for all elements at once by pointer jumping: each
    element points past elements no higher than itself and keeps the lowest of them; while the
    element it points to is not higher, it takes over that element's pointer and lowest."""
    N, S = y.shape
    if not rows.size:
        return np.empty(0)
    n = np.bincount(rows, minlength=N)
    first = np.cumsum(n + 4) - (n + 4)  # each trace: wall, y[0], extrema..., y[-1], wall
    size = int(np.sum(n + 4))
    at = first[rows] + 2 + (np.arange(rows.size) - (np.cumsum(n) - n)[rows])
    seq = np.zeros(size)
    seq[first + 1] = y[:, 0]
    seq[first + 2 + n] = y[:, -1]
    seq[at] = y[rows, idx]
    wall = np.zeros(size, dtype=bool)
    wall[first] = wall[first + 3 + n] = True
    out = np.empty(rows.size)
    for sign, sel in ((1.0, is_max), (-1.0, ~is_max)):
        x = sign * seq
        base = np.maximum(_lowest_to_higher(x, wall, -1), _lowest_to_higher(x, wall, 1))
        out[sel] = x[at[sel]] - base[at[sel]]
    return out


def _lowest_to_higher(x: Array, wall: NDArray[np.bool_], step: int) -> Array:
    """For each element of ``x``, the lowest element between it and the nearest higher one (or
    the wall) in the direction ``step`` (-1: left, 1: right); +inf if there is none between."""
    jump = np.arange(x.size) + step
    low = np.full(x.size, np.inf)
    live = np.flatnonzero(~wall)
    with np.errstate(invalid="ignore"):
        while True:
            live = live[~wall[jump[live]]]
            live = live[x[jump[live]] <= x[live]]
            if not live.size:
                return low
            j = jump[live]
            low[live] = np.minimum(low[live], np.minimum(x[j], low[j]))
            jump[live] = jump[j]


def _refine(y: Array, rows: Index, idx: Index) -> tuple[Array, Array]:
    """Sub-sample (offset in samples, value) of the extrema at ``idx`` by a parabola through
    the samples idx - 1, idx, idx + 1 (offset within +-0.5)."""
    ym, y0, yp = y[rows, idx - 1], y[rows, idx], y[rows, idx + 1]
    curv = ym - 2.0 * y0 + yp
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(curv != 0.0, np.clip(0.5 * (ym - yp) / curv, -0.5, 0.5), 0.0)
    return off, y0 - 0.25 * (ym - yp) * off


# -- per-trace reductions of flat arrays sorted by trace ------------------------------------
def _first(peaks: Peaks, N: int, after: Array | None = None) -> tuple[Array, Array]:
    """Per trace, the (angle, time) of its first peak (later than ``after``, if given); NaN if
    there is none or ``after`` is NaN."""
    if after is None:
        sel = np.arange(peaks.run.size)
    else:
        with np.errstate(invalid="ignore"):
            sel = np.flatnonzero(peaks.time_s > after[peaks.run])
    if not sel.size:
        return np.full(N, np.nan), np.full(N, np.nan)
    k = _first_index(peaks.run[sel], N)
    j = sel[np.maximum(k, 0)]
    return np.where(k >= 0, peaks.deg[j], np.nan), np.where(k >= 0, peaks.time_s[j], np.nan)


def _first_index(run: Index, N: int) -> Index:
    """Index in ``run`` (sorted) of the first element of each trace 0 .. N-1, or -1."""
    r = np.arange(N)
    if not run.size:
        return np.full(N, -1, dtype=np.intp)
    k = np.minimum(np.searchsorted(run, r), run.size - 1)
    return np.where(run[k] == r, k, -1)


def _first_by_run(run: Index, values: Array, N: int) -> Array:
    """Per trace, its first value (NaN if none)."""
    if not values.size:
        return np.full(N, np.nan)
    k = _first_index(run, N)
    return np.where(k >= 0, values[np.maximum(k, 0)], np.nan)


def _median_by_run(run: Index, values: Array, N: int) -> Array:
    """Per trace, the median of its values (NaN if none), as :func:`numpy.median`."""
    if not values.size:
        return np.full(N, np.nan)
    v = values[np.lexsort((values, run))]
    n = np.bincount(run, minlength=N)
    lo = np.cumsum(n) - n
    has = n > 0
    mid_lo = np.where(has, lo + (n - 1) // 2, 0)
    mid_hi = np.where(has, lo + n // 2, 0)
    return np.where(has, (v[mid_lo] + v[mid_hi]) / 2.0, np.nan)


def _cumsum_by_run(x: NDArray[np.bool_], run: Index) -> Array:
    """Cumulative count of ``x`` within each trace (``run`` sorted)."""
    c = np.cumsum(x, dtype=np.float64)
    start = np.searchsorted(run, run)
    return c - (c[start] - x[start]) if c.size else c


def _weighted_decrement(run: Index, a: Array, k: Array, N: int) -> Array:
    """Per trace, minus the slope of ln a against k, least squares weighted by a^2 (NaN for
    fewer than two amplitudes)."""
    w = a**2
    la = np.log(a)
    sw = np.bincount(run, w, minlength=N)
    with np.errstate(divide="ignore", invalid="ignore"):
        kbar = np.bincount(run, w * k, minlength=N) / sw
        lbar = np.bincount(run, w * la, minlength=N) / sw
        dk = k - kbar[run]
        num = np.bincount(run, w * dk * (la - lbar[run]), minlength=N)
        den = np.bincount(run, w * dk**2, minlength=N)
        return np.where(np.bincount(run, minlength=N) >= 2, -num / den, np.nan)
