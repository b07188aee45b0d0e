"""The pendulum-test figure: the knee angle with the test's metrics marked, and the oscillation
periods. Measured data need only ``time_s`` and ``knee_deg`` columns.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from limbsim.errors import InputError
from limbsim.views.style import COLOURS, TIME_LABEL, add_grid, heading, label_axes, new_figure, plot_column


def pendulum_figure(cols: Mapping[str, np.ndarray], pendulum: Any = None, *,
                    title: str | None = None) -> Figure:
    """The knee angle of a pendulum test with its metrics marked (panel ``pendulum``) and the
    oscillation periods (panel ``periods``).

    ``pendulum`` is an object with ``to_dict()`` (:class:`limbsim.analysis.pendulum.PendulumMetrics`) or a
    mapping. Drawn when present: ``start_deg`` and ``rest_deg`` (levels), ``plateau_deg`` (Plat =
    |start - rest|, an arrow from start to rest), ``first_flexion_peak_deg``/``_time_s`` (F1)
    with the first-swing excursion (``first_swing_amplitude_deg``, else ``excursion_deg``, else
    |F1 - start|), ``first_extension_peak_deg``/``_time_s`` (E1), the flexion and extension
    peaks (``flexion_peaks``/``extension_peaks`` as lists of [t, deg], or
    ``flexion_peak_times_s`` with ``flexion_peaks_deg`` and likewise for extension), the first
    periods between flexion peaks and ``periods_s``. Times are from ``release_time_s`` (0 when
    absent). Missing or non-finite entries are skipped; the other scalar metrics (relaxation
    index, damping, ...) are listed beside the chart.
    """
    if "knee_deg" not in cols:
        raise InputError("columns", ", ".join(list(cols)[:6]), "a knee_deg column for the pendulum")
    m = metrics_dict(pendulum)
    t = cols["time_s"]
    t0 = _number(m.get("release_time_s")) or 0.0
    fig = new_figure((12.5, 7.5))
    grid = fig.add_gridspec(3, 1)
    ax = fig.add_subplot(grid[:2, 0])
    ax.set_gid("pendulum")
    plot_column(ax, t, cols, "knee_deg", "knee flexion", COLOURS["angle"], 1.8)
    start, rest = _number(m.get("start_deg")), _number(m.get("rest_deg"))
    for value, key, label, colour, style in ((start, "start_deg", "start", "tab:green", "--"),
                                             (rest, "rest_deg", "rest", "tab:blue", ":")):
        if value is not None:
            ax.axhline(value, color=colour, ls=style, lw=1.1, gid=key,
                       label=f"{label} {_deg(value)} deg")
    plateau = _number(m.get("plateau_deg"))
    if start is not None and rest is not None:
        x = float(t[-1]) - 0.03 * float(t[-1] - t[0])
        plateau = abs(start - rest) if plateau is None else plateau
        ax.annotate("", xy=(x, rest), xytext=(x, start), gid="plateau_deg",
                    arrowprops={"arrowstyle": "<->", "color": "tab:purple", "lw": 1.2})
        ax.text(x, 0.5 * (start + rest), f"plateau {_deg(plateau)} deg  ", color="tab:purple",
                ha="right", va="center", fontsize=9, gid="plateau_text")
    flex_peaks = _peak_list(m, "flexion", t0)
    ext_peaks = _peak_list(m, "extension", t0)
    for peaks, key, label, marker, colour in ((flex_peaks, "flexion_peaks", "flexion peaks", "v",
                                               "tab:red"),
                                              (ext_peaks, "extension_peaks", "extension peaks",
                                               "^", "tab:blue")):
        if peaks.size:
            ax.plot(peaks[:, 0], peaks[:, 1], marker, color=colour, ms=6, ls="none", gid=key,
                    label=label)
    flex, flex_t = _peak_of(m, "first_flexion_peak", flex_peaks, t0)
    if flex is not None and flex_t is not None:
        ax.plot([flex_t], [flex], "*", color="tab:red", ms=14, ls="none",
                gid="first_flexion_peak", label=f"first flexion peak F1 {_deg(flex)} deg")
        if start is not None:
            excursion = _number(m.get("first_swing_amplitude_deg"))
            if excursion is None:
                excursion = _number(m.get("excursion_deg"))
            excursion = abs(flex - start) if excursion is None else excursion
            ax.annotate("", xy=(flex_t, flex), xytext=(flex_t, start), gid="excursion",
                        arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 1.2})
            ax.text(flex_t, 0.5 * (flex + start), f"  excursion {_deg(excursion)} deg",
                    color="tab:red", va="center", fontsize=9, gid="excursion_text")
    ext, ext_t = _peak_of(m, "first_extension_peak", ext_peaks, t0)
    if ext is not None and ext_t is not None:
        ax.plot([ext_t], [ext], "*", color="tab:blue", ms=14, ls="none",
                gid="first_extension_peak", label=f"first extension peak E1 {_deg(ext)} deg")
    span = float(np.nanmax(cols["knee_deg"]) - np.nanmin(cols["knee_deg"])) or 1.0
    top = ax.get_ylim()[1]
    for i in range(min(3, flex_peaks.shape[0] - 1)):
        (ta, ya), (tb, yb) = flex_peaks[i], flex_peaks[i + 1]
        y = max(ya, yb) + 0.04 * span
        ax.annotate("", xy=(tb, y), xytext=(ta, y), gid=f"period_{i + 1}",
                    arrowprops={"arrowstyle": "<->", "color": "tab:green", "lw": 1.0})
        ax.text(0.5 * (ta + tb), y, f"T{i + 1} {tb - ta:.2f} s", color="tab:green", ha="center",
                va="bottom", fontsize=8)
        top = max(top, y + 0.1 * span)
    ax.set_ylim(top=top)
    label_axes(ax, "Pendulum test: knee angle", "Knee flexion (deg)", TIME_LABEL)
    add_grid(ax)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    lines = _metric_lines(m)
    if lines:
        ax.text(1.01, 0.0, "\n".join(lines), transform=ax.transAxes, fontsize=8, va="bottom",
                ha="left", family="monospace", gid="metrics_text")

    ax2 = fig.add_subplot(grid[2, 0])
    ax2.set_gid("periods")
    periods = np.asarray([v for v in (_number(p) for p in (m.get("periods_s") or []))
                          if v is not None], float)
    if periods.size:
        cycles = np.arange(1, periods.size + 1)
        ax2.plot(cycles, periods, "o-", color="tab:green", gid="periods_s",
                 label=f"flexion-peak periods (mean {periods.mean():.3f} s)")
        ax2.set_xticks(cycles)
        ax2.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    else:
        ax2.text(0.5, 0.5, "no periods (fewer than two flexion peaks)", transform=ax2.transAxes,
                 ha="center", va="center", color="0.4")
    label_axes(ax2, "Oscillation periods", "Period (s)", "Cycle")
    add_grid(ax2)
    fig.suptitle(heading("Pendulum test", title), fontsize=13)
    return fig


def pendulum_trace_figure(time_s: np.ndarray, knee_deg: np.ndarray, pendulum: Any = None, *,
                          title: str | None = None) -> Figure:
    """:func:`pendulum_figure` of a bare trace (measured data, ``limbsim analyze pendulum``)."""
    return pendulum_figure({"time_s": np.asarray(time_s, dtype=float),
                            "knee_deg": np.asarray(knee_deg, dtype=float)}, pendulum, title=title)


#: Scalar pendulum metrics listed beside the chart first, in this order (then any other).
_METRIC_ORDER = ("relaxation_index", "r2n", "first_swing_amplitude_deg", "excursion_deg",
                 "plateau_deg", "first_flexion_peak_deg", "first_extension_peak_deg",
                 "damped_period_s", "damped_frequency_hz", "undamped_frequency_hz",
                 "log_decrement", "damping_ratio", "number_of_oscillations", "number_of_swings",
                 "oscillation_duration_s", "peak_flexion_velocity_deg_s",
                 "peak_extension_velocity_deg_s")
#: Metrics that describe the analysis rather than the knee: not listed.
_METRIC_SKIP = ("release_time_s", "start_deg", "rest_deg", "first_flexion_peak_time_s",
                "first_extension_peak_time_s", "damped_angular_frequency_rad_s",
                "smoothing_window_s", "noise_deg", "peak_prominence_deg", "sample_rate_hz")


def _metric_lines(m: Mapping[str, Any]) -> list[str]:
    keys = [k for k in _METRIC_ORDER if k in m]
    keys += [k for k in m if k not in _METRIC_ORDER and k not in _METRIC_SKIP]
    out = []
    for key in keys:
        value = _number(m.get(key))
        if value is not None:
            out.append(f"{key} = {value:.4g}")
    return out


def _peak_list(m: Mapping[str, Any], which: str, t0: float) -> np.ndarray:
    """Peaks of one kind as an (k, 2) array [t, deg] (absolute time): from ``<which>_peaks``
    pairs or from ``<which>_peak_times_s`` with ``<which>_peaks_deg``."""
    peaks = _peaks(m.get(f"{which}_peaks"))
    if not peaks.size:
        times, values = m.get(f"{which}_peak_times_s"), m.get(f"{which}_peaks_deg")
        if isinstance(times, Iterable) and isinstance(values, Iterable):
            peaks = _peaks(list(zip(times, values, strict=False)))
    if peaks.size:
        peaks[:, 0] += t0
    return peaks


def _peak_of(m: Mapping[str, Any], key: str, peaks: np.ndarray, t0: float
             ) -> tuple[float | None, float | None]:
    """(deg, absolute time) of a first peak: its own keys, the time from the peak list if only
    the angle is given."""
    value = _number(m.get(f"{key}_deg"))
    time = _number(m.get(f"{key}_time_s"))
    if value is None:
        return None, None
    if time is not None:
        return value, time + t0
    if peaks.size:
        return value, float(peaks[np.argmin(np.abs(peaks[:, 1] - value)), 0])
    return value, None


def metrics_dict(pendulum: Any) -> dict[str, Any]:
    """Pendulum metrics as a dict: from ``to_dict()``, a mapping, or None (empty)."""
    if pendulum is None:
        return {}
    if hasattr(pendulum, "to_dict"):
        return dict(pendulum.to_dict())
    if isinstance(pendulum, Mapping):
        return dict(pendulum)
    raise InputError("pendulum", type(pendulum).__name__, "an object with to_dict() or a mapping")


def _deg(value: float) -> str:
    """An angle to 0.1 deg, without a negative zero."""
    return f"{round(value, 1) + 0.0:.1f}"


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _peaks(value: Any) -> np.ndarray:
    """A list of [t, deg] pairs (or dicts with time_s and deg) as an (k, 2) array."""
    if value is None:
        return np.empty((0, 2))
    rows = []
    for item in value if isinstance(value, Iterable) else ():
        if isinstance(item, Mapping):
            pair = (_number(item.get("time_s", item.get("t"))), _number(item.get("deg")))
        else:
            seq = list(item) if isinstance(item, Iterable) else []
            pair = (_number(seq[0]), _number(seq[1])) if len(seq) >= 2 else (None, None)
        if pair[0] is not None and pair[1] is not None:
            rows.append(pair)
    return np.asarray(rows, dtype=float).reshape(-1, 2)
