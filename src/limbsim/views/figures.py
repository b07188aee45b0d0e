"""Figures of a run: the seed's charts, drawn from a trajectory's named columns.

Every figure is made from the columns of a :class:`~limbsim.sim.result.Result` (or of a saved
``trajectory.csv``), so what is drawn is exactly what was integrated and can be checked by its
data: each plotted line carries the column it shows as its ``gid`` (``line.get_gid() ==
"knee_deg"``) and each panel carries its panel key (``ax.get_gid() == "knee_angle"``).

Figures by model kind
---------------------
``knee`` (the seated knee, the seed's Figures 2 and 3 of the knee extension): ``knee.png``, the
ten charts of the course program in a 5 x 2 grid (:data:`KNEE_PANELS`), and ``energy.png``.
A passive knee run (no muscle columns) keeps the muscle panels, flat and marked "no muscle", as
in the seed's passive test.

``knee-spherical`` (the course's two-angle knee): ``spherical.png`` (theta, phi, their rates, the
conserved azimuthal momentum, the shank's direction seen from above) and ``energy.png``.

``arm`` and ``leg``: ``joints.png`` (angle and velocity of every joint, one row per joint, like
the seed's shoulder/elbow/wrist charts), ``torques.png`` (every moment term on every joint) and
``energy.png`` (the energy account and its drift).

``pendulum`` (or any run given pendulum metrics): ``pendulum.png``, the knee angle with the
pendulum-test metrics marked. Measured data need only ``time_s`` and ``knee_deg`` columns.

matplotlib is imported by this module only; nothing on the simulation path imports it. Figures
are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through pyplot, so the
caller's pyplot backend and figure registry are left alone.
"""

from __future__ import annotations

import importlib
import inspect
import json
import math
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from limbsim.errors import InputError, LimbsimError

#: Panel keys of the knee figure, row by row in its 5 x 2 grid (the seed's ten charts).
KNEE_PANELS = ("knee_angle", "knee_velocity", "muscle_torque", "gravity_torque",
               "passive_net_torque", "fiber_length", "force_length", "force_velocity",
               "length_velocity", "activation")
#: Figure names written per model kind (``pendulum`` is added when metrics are given).
FIGURES = {"knee": ("knee", "energy"), "arm": ("joints", "torques", "energy"),
           "leg": ("joints", "torques", "energy"), "knee-spherical": ("spherical", "energy"),
           "pendulum": ()}
#: Image formats :func:`write_figures` accepts.
FORMATS = ("png", "svg", "pdf")
#: Characters per line of the heading above a figure (longer lines are wrapped).
TITLE_WIDTH = 110
#: Text written on panels that have no data because the run has no muscle.
NO_MUSCLE = "no muscle"

#: Colours of the course program's knee charts (grey angle, green velocity, teal muscle torque,
#: orange gravity, purple passive/net, yellow fiber length, red force-length, blue
#: force-velocity, magenta activation with u blue and a cyan).
COLOURS = {"angle": "dimgrey", "velocity": "forestgreen", "muscle": "teal", "gravity": "darkorange",
           "net": "purple", "fiber": "goldenrod", "force_length": "crimson",
           "force_velocity": "royalblue", "phase": "saddlebrown", "stimulus": "magenta",
           "recruitment": "blue", "activation": "darkturquoise", "fitness": "dimgrey"}

#: Moment terms of a joint: column suffix, legend label, colour, line width.
TORQUE_TERMS = (("passive_elastic_torque_n_m", "passive elastic", "tab:purple", 1.4),
                ("passive_damping_torque_n_m", "passive damping", "tab:pink", 1.4),
                ("coupled_passive_torque_n_m", "coupled passive (Riener-Edrich)", "tab:brown", 1.4),
                ("active_torque_n_m", "active (PD)", "tab:red", 1.4),
                ("muscle_torque_n_m", "muscle", "teal", 1.4),
                ("gravity_torque_n_m", "gravity", "darkorange", 1.4),
                ("net_torque_n_m", "net", "black", 2.0))

#: Energy-account columns: name, legend label, colour.
ENERGY_TERMS = (("kinetic_energy_j", "kinetic T", "tab:blue"),
                ("potential_energy_j", "gravitational V", "tab:orange"),
                ("elastic_energy_j", "passive elastic U", "tab:purple"),
                ("dissipated_energy_j", "dissipated (damping)", "tab:brown"),
                ("active_work_j", "work of PD torques", "tab:red"),
                ("coupled_work_j", "work of coupled moments", "tab:pink"),
                ("muscle_work_j", "work of the muscle", "teal"),
                ("total_energy_j", "total T + V + U + dissipated - work", "black"))

_JOINTS = {"arm": ("shoulder", "elbow", "wrist"), "leg": ("hip", "knee", "ankle"),
           "knee": ("knee",)}
_TIME_LABEL = "Time (s)"
_GRID_ALPHA = 0.3


# -- entry points ------------------------------------------------------------------------------
def figure_panels(columns: Mapping[str, np.ndarray], *, kind: str, pendulum: Any = None,
                  muscle: Any = None, title: str | None = None) -> dict[str, Figure]:
    """The figures of a run, by name, without writing them.

    Parameters
    ----------
    columns
        Named arrays of a run (``time_s`` first), as in :attr:`limbsim.sim.result.Result.columns`.
    kind
        ``knee``, ``arm``, ``leg`` or ``pendulum`` (measured or simulated knee angle only).
    pendulum
        Pendulum-test metrics: an object with ``to_dict()`` (as returned by
        ``limbsim.analysis.pendulum.pendulum_metrics``) or a mapping; adds the ``pendulum`` figure.
    muscle
        The run's muscle (a :class:`limbsim.physics.muscle.Muscle` or any object with its attributes),
        for the model's force-length and force-velocity curves. Without it the curves are
        recovered from the run's operating points when they fit one of the models exactly.
    title
        Heading put above every figure (the scenario, the subject).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``knee`` and ``energy`` for a knee run; ``joints``, ``torques`` and ``energy`` for arm
        and leg runs; plus ``pendulum`` when metrics are given.
    """
    cols = _as_columns(columns)
    if kind not in FIGURES:
        raise InputError("kind", kind, ", ".join(FIGURES))
    figures: dict[str, Figure] = {}
    if kind == "knee":
        figures["knee"] = knee_figure(cols, muscle=muscle, title=title)
    elif kind in ("arm", "leg"):
        joints = _joints_of(cols, kind)
        figures["joints"] = joints_figure(cols, joints, title=title)
        figures["torques"] = torques_figure(cols, joints, title=title)
    elif kind == "knee-spherical":
        figures["spherical"] = spherical_figure(cols, title=title)
    if kind != "pendulum" and "total_energy_j" in cols:
        figures["energy"] = energy_figure(cols, title=title)
    if pendulum is not None or kind == "pendulum":
        figures["pendulum"] = pendulum_figure(cols, pendulum, title=title)
    return figures


def write_figures(columns: Mapping[str, np.ndarray], out_dir: str | Path, *, kind: str,
                  formats: Sequence[str] = ("png",), pendulum: Any = None, muscle: Any = None,
                  title: str | None = None, dpi: int = 110) -> list[Path]:
    """Draw the figures of a run (see :func:`figure_panels`) and write them into ``out_dir``.

    Parameters
    ----------
    columns, kind, pendulum, muscle, title
        As for :func:`figure_panels`.
    out_dir
        Folder for the images (created); files are named ``<figure>.<format>``.
    formats
        Any of ``png``, ``svg`` and ``pdf``.
    dpi
        Resolution of raster images.

    Returns
    -------
    list of Path
        The files written, figure by figure and format by format.
    """
    formats = tuple(formats)
    for fmt in formats:
        if fmt not in FORMATS:
            raise InputError("formats", fmt, ", ".join(FORMATS))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, fig in figure_panels(columns, kind=kind, pendulum=pendulum, muscle=muscle,
                                   title=title).items():
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            fig.savefig(path, format=fmt, dpi=dpi)
            written.append(path)
    return written


def write_result_figures(result: Any, out_dir: str | Path, *, formats: Sequence[str] = ("png",),
                         pendulum: Any = None, dpi: int = 110) -> list[Path]:
    """:func:`write_figures` for a :class:`~limbsim.sim.result.Result`: kind, muscle and title come
    from the result (``extra['model']`` and its scenario)."""
    model = dict(result.extra.get("model", {}))
    kind = model.get("kind") or infer_kind(result.columns)
    muscle = None
    scenario = getattr(result, "scenario", None)
    if scenario is not None and getattr(scenario, "muscle", None) is not None:
        muscle = scenario.muscle.build()
    title = _title(model, getattr(scenario, "description", None), result.status, result.message)
    return write_figures(result.columns, out_dir, kind=kind, formats=formats, pendulum=pendulum,
                         muscle=muscle, title=title, dpi=dpi)


def plot_saved_run(path: str | Path, out_dir: str | Path | None = None, *,
                   formats: Sequence[str] = ("png",), pendulum: Any = "auto",
                   dpi: int = 110) -> list[Path]:
    """Re-draw the figures of a saved run without simulating (``limbsim plot DIR_OR_CSV``).

    Parameters
    ----------
    path
        A run folder holding ``trajectory.csv`` (and, if present, ``summary.json``), or the CSV
        file itself.
    out_dir
        Where to write the images; default: the folder of the CSV.
    formats, dpi
        As for :func:`write_figures`.
    pendulum
        Pendulum metrics to mark (an object with ``to_dict()`` or a mapping), None for none, or
        ``"auto"``: the metrics stored in ``summary.json`` (``pendulum`` or
        ``metrics.pendulum``), else, for a passive knee run, those computed by
        ``limbsim.analysis.pendulum.pendulum_metrics`` when that module is installed.

    Returns
    -------
    list of Path
        The files written.

    Notes
    -----
    The model kind is read from ``summary.json`` (``model.kind``) or inferred from the columns
    (:func:`infer_kind`); the muscle's curves from the scenario echoed in the summary.
    """
    csv_path = Path(path)
    if csv_path.is_dir():
        csv_path = csv_path / "trajectory.csv"
    if not csv_path.is_file():
        raise InputError("path", str(path), "a run folder with trajectory.csv, or a CSV file")
    columns = read_trajectory(csv_path)
    summary: dict[str, Any] = {}
    summary_path = csv_path.parent / "summary.json"
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    model = summary.get("model") or {}
    kind = model.get("kind") or infer_kind(columns)
    scenario = summary.get("scenario") or {}
    muscle = _muscle_from_dict(scenario.get("muscle")) if isinstance(scenario, dict) else None
    if isinstance(pendulum, str) and pendulum == "auto":
        pendulum = _saved_pendulum(summary, columns, kind)
    title = _title(model, scenario.get("description") if isinstance(scenario, dict) else None,
                   summary.get("status"), summary.get("message"))
    return write_figures(columns, out_dir if out_dir is not None else csv_path.parent, kind=kind,
                         formats=formats, pendulum=pendulum, muscle=muscle, title=title, dpi=dpi)


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a ``trajectory.csv`` (header = column names), as float arrays."""
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        header = fh.readline().strip()
    names = [n.strip() for n in header.split(",")]
    if not names or names[0] != "time_s":
        raise InputError(str(path), header[:60], "a CSV whose first column is time_s")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(names):
        raise InputError(str(path), f"{data.shape[1]} columns", f"{len(names)} (the header's)")
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def infer_kind(columns: Mapping[str, Any]) -> str:
    """Model kind from the column names: ``shoulder_deg`` -> arm, ``hip_deg`` -> leg,
    ``knee_deg`` alone -> knee, ``theta_deg`` and ``phi_deg`` -> knee-spherical."""
    if "theta_deg" in columns and "phi_deg" in columns:
        return "knee-spherical"
    if "shoulder_deg" in columns:
        return "arm"
    if "hip_deg" in columns:
        return "leg"
    if "knee_deg" in columns:
        return "knee"
    raise InputError("columns", ", ".join(list(columns)[:6]),
                     "a trajectory with shoulder_deg, hip_deg, knee_deg or theta_deg/phi_deg")


# -- the seated knee -------------------------------------------------------------------------
def knee_figure(cols: Mapping[str, np.ndarray], *, muscle: Any = None,
                title: str | None = None) -> Figure:
    """The course program's ten knee charts in a 5 x 2 grid (panels :data:`KNEE_PANELS`)."""
    t = cols["time_s"]
    has_muscle = "activation_a" in cols
    fig = _figure((12.0, 15.5))
    grid = fig.add_gridspec(5, 2)
    first = fig.add_subplot(grid[0, 0])
    axes: dict[str, Axes] = {}
    for k, key in enumerate(KNEE_PANELS):
        row, col = divmod(k, 2)
        time_axis = key not in ("force_length", "force_velocity", "length_velocity")
        ax = first if k == 0 else fig.add_subplot(grid[row, col], sharex=first if time_axis else None)
        ax.set_gid(key)
        _grid(ax)
        if time_axis:
            ax.set_xlabel(_TIME_LABEL)
        axes[key] = ax
    # what the run is (extension, closed-loop hold, ...) is the scenario's description, below
    kind = "stimulated quadriceps (FES)" if has_muscle else "passive test, no muscle"
    fig.suptitle(_heading(f"Seated knee: {kind}", title), fontsize=13)

    ax = axes["knee_angle"]
    _line(ax, t, cols, "knee_deg", "knee flexion", COLOURS["angle"], 1.8)
    if "knee_active_target_deg" in cols:
        _line(ax, t, cols, "knee_active_target_deg", "PD target", "black", 1.0, style="--")
    if "pid_target_deg" in cols:
        _line(ax, t, cols, "pid_target_deg", "PID target (stimulus)", "black", 1.0, style="--")
    _setup(ax, "Knee angle", "Knee flexion (deg)")
    ax.text(0.99, 0.03, "0 = shank horizontal, 90 = hanging", transform=ax.transAxes,
            ha="right", va="bottom", fontsize=8, color="0.35")
    _legend(ax)

    ax = axes["knee_velocity"]
    _line(ax, t, cols, "knee_vel_deg_s", "knee angular velocity", COLOURS["velocity"], 1.8)
    _setup(ax, "Knee velocity", "Angular velocity (deg/s)")
    _legend(ax)

    ax = axes["muscle_torque"]
    if "knee_muscle_torque_n_m" in cols:
        _line(ax, t, cols, "knee_muscle_torque_n_m", "muscle moment", COLOURS["muscle"], 1.8)
    else:
        _flat(ax, t, "knee_muscle_torque_n_m", COLOURS["muscle"])
    if "knee_active_torque_n_m" in cols:
        _line(ax, t, cols, "knee_active_torque_n_m", "PD torque", "tab:red", 1.4)
    _setup(ax, "Muscle torque", "Moment (N m)")
    _legend(ax)

    ax = axes["gravity_torque"]
    _line(ax, t, cols, "knee_gravity_torque_n_m", "gravity moment", COLOURS["gravity"], 1.8)
    _setup(ax, "Gravity torque", "Moment (N m)")
    _legend(ax)

    ax = axes["passive_net_torque"]
    for suffix, label, colour, width in TORQUE_TERMS:
        if suffix.startswith(("passive", "coupled")) or suffix == "net_torque_n_m":
            name = f"knee_{suffix}"
            if name in cols:
                c = COLOURS["net"] if suffix == "net_torque_n_m" else colour
                _line(ax, t, cols, name, label, c, width)
    _setup(ax, "Passive and net torque", "Moment (N m)")
    _legend(ax)

    ax = axes["fiber_length"]
    if has_muscle:
        _line(ax, t, cols, "fiber_length_m", "fiber length", COLOURS["fiber"], 1.8)
        _legend(ax)
    else:
        _no_muscle(ax)
    _setup(ax, "Fiber length", "Fiber length (m)")

    _force_length_panel(axes["force_length"], cols, muscle, has_muscle)
    _force_velocity_panel(axes["force_velocity"], cols, muscle, has_muscle)

    ax = axes["length_velocity"]
    if has_muscle:
        _line(ax, cols["fiber_length_m"], cols, "fiber_shortening_velocity_m_s", "trajectory",
              COLOURS["phase"], 1.4)
        ax.plot(cols["fiber_length_m"][:1], cols["fiber_shortening_velocity_m_s"][:1], "o",
                color=COLOURS["phase"], label="start")
        _legend(ax)
    else:
        _no_muscle(ax)
    _setup(ax, "Fiber length vs velocity", "Shortening velocity (m/s)", "Fiber length (m)")

    ax = axes["activation"]
    if has_muscle:
        _line(ax, t, cols, "stimulus", "stimulus s(t)", COLOURS["stimulus"], 1.4)
        _line(ax, t, cols, "recruitment_u", "recruitment u(t)", COLOURS["recruitment"], 1.6)
        _line(ax, t, cols, "activation_a", "activation a(t)", COLOURS["activation"], 1.8)
        mu = cols.get("fitness_mu")
        if mu is not None and np.any(mu != 1.0):
            _line(ax, t, cols, "fitness_mu", "fitness mu(t)", COLOURS["fitness"], 1.2, style="--")
    else:
        for name, label, colour in (("stimulus", "stimulus s(t)", COLOURS["stimulus"]),
                                    ("recruitment_u", "recruitment u(t)", COLOURS["recruitment"]),
                                    ("activation_a", "activation a(t)", COLOURS["activation"])):
            ax.plot(t, np.zeros_like(t), color=colour, lw=1.4, label=label, gid=name)
        _no_muscle_text(ax)
    _setup(ax, "Activation", "Normalized (0..1)")
    ax.set_ylim(-0.05, 1.08)
    _legend(ax)
    return fig


@dataclass(frozen=True)
class _ForceLength:
    kind: str
    width: float
    source: str


@dataclass(frozen=True)
class _ForceVelocity:
    vmax: float
    k: float
    n_ecc: float | None
    source: str


def _force_length_panel(ax: Axes, cols: Mapping[str, np.ndarray], muscle: Any,
                        has_muscle: bool) -> None:
    """Model f_L over normalized fiber length with the run's operating points on it."""
    from limbsim.physics import muscle as mus

    model: _ForceLength | None = None
    if muscle is not None:
        model = _ForceLength(muscle.force_length, float(muscle.force_length_width), "the muscle")
    elif has_muscle:
        model = infer_force_length(cols["fiber_length_norm"], cols["force_length_factor"])
    lo, hi = 0.3, 1.7
    if has_muscle:
        data = cols["fiber_length_norm"][np.isfinite(cols["fiber_length_norm"])]
        if data.size:
            lo, hi = min(lo, float(data.min())), max(hi, float(data.max()))
    if model is not None:
        x = np.linspace(lo, hi, 400)
        kind = mus.FL_KINDS.index(model.kind)
        y = np.array([mus.force_length(kind, model.width, v) for v in x])
        ax.plot(x, y, color="0.55", lw=1.5, gid="force_length_curve",
                label=f"{model.kind} f_L, width {model.width:.3g} ({model.source})")
        if muscle is not None and getattr(muscle, "parallel_elastic", False):
            ype = np.array([mus.parallel_elastic(muscle.k_pe, muscle.strain_pe, v) for v in x])
            ax.plot(x, ype, color="0.55", lw=1.2, ls="--", gid="parallel_elastic_curve",
                    label="parallel elastic f_PE")
    if has_muscle:
        _line(ax, cols["fiber_length_norm"], cols, "force_length_factor", "operating points",
              COLOURS["force_length"], 1.0, marker=".")
        fpe = cols.get("parallel_elastic_factor")
        if fpe is not None and np.any(fpe != 0.0):
            _line(ax, cols["fiber_length_norm"], cols, "parallel_elastic_factor",
                  "parallel elastic (run)", "tab:purple", 1.0, marker=".")
        _legend(ax)
    else:
        _no_muscle(ax)
        if model is not None:
            _legend(ax)
    _setup(ax, "Force-length relationship", "Force-length factor f_L",
           "Normalized fiber length l/l_opt")


def _force_velocity_panel(ax: Axes, cols: Mapping[str, np.ndarray], muscle: Any,
                          has_muscle: bool) -> None:
    """Model f_V over shortening velocity with the run's operating points on it."""
    from limbsim.physics import muscle as mus

    model: _ForceVelocity | None = None
    if muscle is not None:
        model = _ForceVelocity(float(muscle.vmax_m_s), float(muscle.fv_curvature),
                               float(muscle.fv_eccentric_max), "the muscle")
    elif has_muscle:
        model = infer_force_velocity(cols["fiber_shortening_velocity_m_s"],
                                     cols["force_velocity_factor"])
    if model is not None:
        lo = -0.3 * model.vmax if model.n_ecc is not None else 0.0
        hi = 1.05 * model.vmax
        if has_muscle:
            v = cols["fiber_shortening_velocity_m_s"][np.isfinite(cols["fiber_shortening_velocity_m_s"])]
            if v.size:
                lo = min(lo, float(v.min())) if model.n_ecc is not None else lo
                hi = max(hi, float(v.max()))
        x = np.linspace(lo, hi, 400)
        n_ecc = model.n_ecc if model.n_ecc is not None else 1.0
        y = np.array([mus.force_velocity(v, model.vmax, model.k, n_ecc) for v in x])
        label = f"Hill f_V, vmax {model.vmax:.3g} m/s, K {model.k:.3g}"
        if model.n_ecc is not None:
            label += f", N {model.n_ecc:.3g}"
        ax.plot(x, y, color="0.55", lw=1.5, gid="force_velocity_curve",
                label=f"{label} ({model.source})")
    if has_muscle:
        _line(ax, cols["fiber_shortening_velocity_m_s"], cols, "force_velocity_factor",
              "operating points", COLOURS["force_velocity"], 1.0, marker=".")
        _legend(ax)
    else:
        _no_muscle(ax)
        if model is not None:
            _legend(ax)
    ax.axvline(0.0, color="0.75", lw=0.8)
    ax.text(0.99, 0.97, "shortening (concentric) >", transform=ax.transAxes, ha="right",
            va="top", fontsize=8, color="0.35")
    _setup(ax, "Force-velocity relationship", "Force-velocity factor f_V",
           "Fiber shortening velocity (m/s)")


def infer_force_length(l_norm: np.ndarray, fl: np.ndarray, tol: float = 1e-6
                       ) -> _ForceLength | None:
    """The force-length model (kind and width) that reproduces a run's operating points.

    For each kind of :data:`limbsim.physics.muscle.FL_KINDS` the width is solved from the points with
    0 < f_L < 1 (parabola: w = |l - 1|/sqrt(1 - f_L); gaussian: gamma = -(l - 1)^2/ln f_L; geyer:
    w = |l - 1|/(ln f_L/ln 0.05)^(1/3)) and kept if every point then agrees within ``tol``.
    None when no model fits (or no point carries the information).
    """
    from limbsim.physics import muscle as mus

    l_norm, fl = np.asarray(l_norm, float), np.asarray(fl, float)
    ok = np.isfinite(l_norm) & np.isfinite(fl)
    x, y = l_norm[ok], fl[ok]
    d = x - 1.0
    informative = (np.abs(d) > 1e-6) & (y > 1e-9) & (y < 1.0 - 1e-9)
    if not informative.any():
        return None
    di, yi = np.abs(d[informative]), y[informative]
    candidates = {"parabola": di / np.sqrt(1.0 - yi), "gaussian": -di**2 / np.log(yi),
                  "geyer": di / np.cbrt(np.log(yi) / math.log(0.05))}
    for name, widths in candidates.items():
        width = float(np.median(widths))
        if not (math.isfinite(width) and width > 0.0):
            continue
        kind = mus.FL_KINDS.index(name)
        model = np.array([mus.force_length(kind, width, v) for v in x])
        if np.max(np.abs(model - y)) <= tol:
            return _ForceLength(name, width, "fitted to the run")
    return None


def infer_force_velocity(v_short: np.ndarray, fv: np.ndarray, tol: float = 1e-6
                         ) -> _ForceVelocity | None:
    """vmax, K (and N, if the run lengthened) of the Hill force-velocity curve through a run's
    operating points.

    Concentric points (v > 0) satisfy f_V (vmax + K v) = vmax - v, linear in (vmax, K), solved
    by least squares; eccentric points give N = (f_V - r)/(1 - r), r = (vmax + v)/(vmax - 7.56 K v).
    None unless every point then agrees within ``tol``.
    """
    from limbsim.physics import muscle as mus

    v_short, fv = np.asarray(v_short, float), np.asarray(fv, float)
    ok = np.isfinite(v_short) & np.isfinite(fv)
    v, y = v_short[ok], fv[ok]
    conc = (v > 1e-9) & (y > 1e-9) & (y < 1.0 - 1e-9)
    if np.unique(np.round(v[conc], 12)).size < 2:
        return None
    A = np.column_stack([y[conc] - 1.0, v[conc] * y[conc]])
    (vmax, k), *_ = np.linalg.lstsq(A, -v[conc], rcond=None)
    vmax, k = float(vmax), float(k)
    if not (vmax > 0.0 and k > 0.0):
        return None
    ecc = v < -1e-9
    n_ecc: float | None = None
    if ecc.any():
        r = (vmax + v[ecc]) / (vmax - 7.56 * k * v[ecc])
        n_ecc = float(np.median((y[ecc] - r) / (1.0 - r)))
    model = np.array([mus.force_velocity(s, vmax, k, n_ecc if n_ecc is not None else 1.0)
                      for s in v])
    if np.max(np.abs(model - y)) > tol:
        return None
    return _ForceVelocity(vmax, k, n_ecc, "fitted to the run")


# -- arm and leg -----------------------------------------------------------------------------
def joints_figure(cols: Mapping[str, np.ndarray], joints: Sequence[str], *,
                  title: str | None = None) -> Figure:
    """Angle and angular velocity of every joint, one row per joint (panels ``<joint>_angle``
    and ``<joint>_velocity``)."""
    t = cols["time_s"]
    fig = _figure((12.0, 2.9 * len(joints) + 0.8))
    grid = fig.add_gridspec(len(joints), 2)
    first: Axes | None = None
    for i, joint in enumerate(joints):
        colour = f"C{i}"
        ax = fig.add_subplot(grid[i, 0], sharex=first)
        first = first or ax
        ax.set_gid(f"{joint}_angle")
        _line(ax, t, cols, f"{joint}_deg", f"{joint} angle", colour, 1.8)
        if f"{joint}_active_target_deg" in cols:
            _line(ax, t, cols, f"{joint}_active_target_deg", "PD target", "black", 1.0, style="--")
        _setup(ax, f"{_joint_title(joint)} angle", f"{_angle_word(joint)} (deg)", _TIME_LABEL)
        _grid(ax)
        _legend(ax)
        ax = fig.add_subplot(grid[i, 1], sharex=first)
        ax.set_gid(f"{joint}_velocity")
        _line(ax, t, cols, f"{joint}_vel_deg_s", f"{joint} angular velocity", colour, 1.8)
        _setup(ax, f"{_joint_title(joint)} velocity", "Angular velocity (deg/s)", _TIME_LABEL)
        _grid(ax)
        _legend(ax)
    fig.suptitle(_heading("Joint angles and velocities", title), fontsize=13)
    return fig


def torques_figure(cols: Mapping[str, np.ndarray], joints: Sequence[str], *,
                   title: str | None = None) -> Figure:
    """Every moment term acting on every joint (panels ``<joint>_torques``), flexion positive."""
    t = cols["time_s"]
    fig = _figure((12.0, 3.0 * len(joints) + 0.8))
    first: Axes | None = None
    for i, joint in enumerate(joints):
        ax = fig.add_subplot(len(joints), 1, i + 1, sharex=first)
        first = first or ax
        ax.set_gid(f"{joint}_torques")
        for suffix, label, colour, width in TORQUE_TERMS:
            name = f"{joint}_{suffix}"
            if name in cols:
                _line(ax, t, cols, name, label, colour, width)
        _setup(ax, f"{_joint_title(joint)} moments", "Moment (N m)", _TIME_LABEL)
        _grid(ax)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    fig.suptitle(_heading("Joint moments (positive: towards flexion / dorsiflexion)", title),
                 fontsize=13)
    return fig


def energy_figure(cols: Mapping[str, np.ndarray], *, title: str | None = None) -> Figure:
    """The energy account (panel ``energy``; work terms that stay zero are left out) and the
    drift of its total (panel ``energy_drift``), which is zero for an exact solution."""
    t = cols["time_s"]
    fig = _figure((12.0, 7.5))
    ax = fig.add_subplot(2, 1, 1)
    ax.set_gid("energy")
    for name, label, colour in ENERGY_TERMS:
        if name in cols and not (name.endswith("_work_j") and not np.any(cols[name])):
            _line(ax, t, cols, name, label, colour, 2.0 if name == "total_energy_j" else 1.4)
    _setup(ax, "Energy account", "Energy (J)", _TIME_LABEL)
    _grid(ax)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    ax2.set_gid("energy_drift")
    total = cols["total_energy_j"]
    drift = total - total[0]
    ax2.plot(t, drift, color="black", lw=1.4, gid="total_energy_j-drift",
             label=f"total - initial (max |drift| {np.nanmax(np.abs(drift)):.3g} J)")
    _setup(ax2, "Energy-account drift (integration error)", "Energy (J)", _TIME_LABEL)
    _grid(ax2)
    ax2.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    fig.suptitle(_heading("Energy: T + V + U + dissipated - work done on the limb = constant",
                          title), fontsize=13)
    return fig


# -- the course's two-angle knee --------------------------------------------------------------
def spherical_figure(cols: Mapping[str, np.ndarray], *, title: str | None = None) -> Figure:
    """The two-angle knee (``knee-spherical``): polar angle theta and azimuth phi with their
    rates (panels ``theta``, ``phi``, ``theta_velocity``, ``phi_velocity``), the azimuthal
    momentum J sin^2(theta) phidot, which the exact solution conserves (``momentum``), and the
    shank's direction seen from above, (sin theta cos phi, sin theta sin phi) (``top_view``)."""
    t = cols["time_s"]
    fig = _figure((12.0, 10.0))
    grid = fig.add_gridspec(3, 2)
    first = fig.add_subplot(grid[0, 0])
    specs = (("theta", (0, 0), "theta_deg", "theta", "Polar angle theta", "Angle (deg)",
              "tab:blue"),
             ("phi", (0, 1), "phi_deg", "phi", "Azimuth phi", "Angle (deg)", "tab:orange"),
             ("theta_velocity", (1, 0), "theta_vel_deg_s", "theta rate", "Polar angle velocity",
              "Angular velocity (deg/s)", "tab:blue"),
             ("phi_velocity", (1, 1), "phi_vel_deg_s", "phi rate", "Azimuth velocity",
              "Angular velocity (deg/s)", "tab:orange"))
    for gid, (row, col), name, label, panel_title, ylabel, colour in specs:
        ax = first if gid == "theta" else fig.add_subplot(grid[row, col], sharex=first)
        ax.set_gid(gid)
        _line(ax, t, cols, name, label, colour, 1.8)
        _setup(ax, panel_title, ylabel, _TIME_LABEL)
        _grid(ax)
        _legend(ax)
    ax = fig.add_subplot(grid[2, 0], sharex=first)
    ax.set_gid("momentum")
    if "azimuthal_momentum_kg_m2_s" in cols:
        _line(ax, t, cols, "azimuthal_momentum_kg_m2_s", "J sin^2(theta) phidot", "tab:green", 1.8)
        _legend(ax)
    _setup(ax, "Azimuthal momentum (conserved)", "Momentum (kg m^2/s)", _TIME_LABEL)
    _grid(ax)
    ax = fig.add_subplot(grid[2, 1])
    ax.set_gid("top_view")
    th, ph = np.radians(cols["theta_deg"]), np.radians(cols["phi_deg"])
    ax.plot(np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), color="tab:purple", lw=1.2,
            gid="top_view_path", label="shank direction")
    ax.plot([0.0], [0.0], "+", color="black", ms=10, label="knee (vertical below)")
    ax.set_aspect("equal", adjustable="datalim")
    _setup(ax, "Shank direction seen from above", "sin(theta) sin(phi)", "sin(theta) cos(phi)")
    _grid(ax)
    _legend(ax)
    fig.suptitle(_heading("Two-angle knee (spherical pendulum)", title), fontsize=13)
    return fig


# -- pendulum test ---------------------------------------------------------------------------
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
    fig = _figure((12.5, 7.5))
    grid = fig.add_gridspec(3, 1)
    ax = fig.add_subplot(grid[:2, 0])
    ax.set_gid("pendulum")
    _line(ax, t, cols, "knee_deg", "knee flexion", COLOURS["angle"], 1.8)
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
    _setup(ax, "Pendulum test: knee angle", "Knee flexion (deg)", _TIME_LABEL)
    _grid(ax)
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
    _setup(ax2, "Oscillation periods", "Period (s)", "Cycle")
    _grid(ax2)
    fig.suptitle(_heading("Pendulum test", title), fontsize=13)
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


# -- helpers ---------------------------------------------------------------------------------
def _as_columns(columns: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if "time_s" not in columns:
        raise InputError("columns", ", ".join(list(columns)[:6]), "columns with time_s")
    return {name: np.asarray(values, dtype=float) for name, values in columns.items()}


def _joints_of(cols: Mapping[str, Any], kind: str) -> tuple[str, ...]:
    joints = tuple(j for j in _JOINTS[kind] if f"{j}_deg" in cols)
    if not joints:
        raise InputError("columns", ", ".join(list(cols)[:6]), f"joint angles of the {kind}")
    return joints


def _figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _line(ax: Axes, x: np.ndarray, cols: Mapping[str, np.ndarray], name: str, label: str,
          colour: str, width: float, *, style: str = "-", marker: str | None = None) -> None:
    """Plot column ``name`` against ``x``; the line's gid is the column name."""
    ax.plot(x, cols[name], color=colour, lw=width, ls=style, marker=marker, ms=3, label=label,
            gid=name)


def _flat(ax: Axes, t: np.ndarray, name: str, colour: str) -> None:
    ax.plot(t, np.zeros_like(t), color=colour, lw=1.8, label=f"{NO_MUSCLE} (zero)", gid=name)
    _no_muscle_text(ax)


def _no_muscle(ax: Axes) -> None:
    _no_muscle_text(ax)


def _no_muscle_text(ax: Axes) -> None:
    ax.text(0.5, 0.62, NO_MUSCLE, transform=ax.transAxes, ha="center", va="center", fontsize=14,
            color="0.45", gid="no_muscle")


def _grid(ax: Axes) -> None:
    ax.grid(True, alpha=_GRID_ALPHA)


def _setup(ax: Axes, title: str, ylabel: str, xlabel: str | None = None) -> None:
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    if xlabel is not None:
        ax.set_xlabel(xlabel)


def _legend(ax: Axes) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8, framealpha=0.8)


def _heading(what: str, title: str | None) -> str:
    return what if not title else f"{what}\n{title}"


def _title(model: Mapping[str, Any], description: str | None, status: str | None,
           message: str | None) -> str | None:
    parts = []
    if description:
        parts.append(str(description))
    if model:
        bits = [f"{model['mass_kg']:g} kg" if "mass_kg" in model else None,
                f"{model['height_m']:g} m" if "height_m" in model else None,
                f"table {model['table']}" if "table" in model else None,
                f"g {model['gravity_m_s2']:g} m/s^2" if "gravity_m_s2" in model else None]
        parts.append(", ".join(b for b in bits if b))
    if status and status not in ("completed", "settled"):
        parts.append(f"status {status}: {message or ''}"[:300])
    lines = [line for p in parts if p for line in textwrap.wrap(p, TITLE_WIDTH)]
    return "\n".join(lines) or None


def _deg(value: float) -> str:
    """An angle to 0.1 deg, without a negative zero."""
    return f"{round(value, 1) + 0.0:.1f}"


def _joint_title(joint: str) -> str:
    return joint.capitalize()


def _angle_word(joint: str) -> str:
    return "Dorsiflexion" if joint == "ankle" else "Flexion"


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


def _muscle_from_dict(spec: Any) -> Any:
    """A :class:`limbsim.physics.muscle.Muscle` from the scenario echo's ``muscle`` table, or None."""
    if not isinstance(spec, Mapping):
        return None
    from limbsim.physics.muscle import Muscle

    accepted = inspect.signature(Muscle).parameters
    return Muscle(**{k: v for k, v in spec.items() if k in accepted})


def _saved_pendulum(summary: Mapping[str, Any], cols: Mapping[str, np.ndarray],
                    kind: str) -> Any:
    """Pendulum metrics for a saved run: stored in the summary, or computed for a passive knee."""
    stored = summary.get("pendulum")
    metrics = summary.get("metrics")
    if stored is None and isinstance(metrics, Mapping):
        stored = metrics.get("pendulum")
    if isinstance(stored, Mapping):
        return None if "error" in stored else stored
    if kind != "knee" or "activation_a" in cols or "knee_active_torque_n_m" in cols:
        return None
    try:
        analysis = importlib.import_module("limbsim.analysis.pendulum")
    except ImportError:
        return None
    pendulum_metrics = getattr(analysis, "pendulum_metrics", None)
    if pendulum_metrics is None:
        return None
    try:
        return pendulum_metrics(cols["time_s"], cols["knee_deg"])
    except (LimbsimError, ValueError):
        return None  # a passive knee trace that is not a pendulum test (no swing to measure)
