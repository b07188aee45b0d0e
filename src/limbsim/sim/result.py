"""The result of a run: named time series, status and statistics, and their files.

Column names carry their unit (``knee_deg``, ``knee_gravity_torque_n_m``, ``kinetic_energy_j``);
the same names are the CSV header, the JSON keys and the figures' labels. Every internal signal
is recomputed from the saved states with the kernels' own force functions, so what is written is
exactly what was integrated.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from limbsim._extras import require
from limbsim.physics import codegen, generator
from limbsim.physics.model import KernelModel, StateLayout, Structure, term_rows
from limbsim.physics.terms import by_name
from limbsim.physics.terms.muscle import S_KIND, S_TARGET, STIM_PID


@dataclass(repr=False)
class Result:
    """A finished (or stopped) run.

    Attributes
    ----------
    columns
        Ordered map of column name to array, ``time_s`` first, then each joint's ``<joint>_deg``
        and ``<joint>_vel_deg_s``, then every other signal with its unit in its name.
    status
        ``completed``, ``settled``, ``diverged`` or ``singular``.
    message
        What happened, with time and state when the run stopped early.
    stats
        Solver statistics: solver, dt, steps, right-hand-side evaluations, wall time.
    settle_time_s
        When motion died out (settle detection on), else None.
    scenario
        The scenario as run (a :class:`limbsim.model.scenario.Scenario`), if any.
    """

    columns: dict[str, np.ndarray]
    status: str
    message: str
    stats: dict[str, Any]
    joints: tuple[str, ...]
    settle_time_s: float | None = None
    scenario: Any = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None

    @property
    def t(self) -> np.ndarray:
        """Time, s."""
        return self.columns["time_s"]

    @property
    def ok(self) -> bool:
        """True if the run reached its end or settled."""
        return self.status in ("completed", "settled")

    def _overview(self) -> tuple[str, list[tuple[str, str]]]:
        """The heading and (label, text) rows of the reprs."""
        t = self.t
        name = getattr(self.scenario, "description", "") or ""
        head = f"limbsim Result: {self.status}, {t[-1] - t[0]:g} s, {t.size} samples"
        rows = [("scenario", name)] if name else []
        if self.message and self.message != self.status:
            rows.append(("message", self.message))
        rows.append(("final", ", ".join(f"{k} {v:.6g}" for k, v in self.final_state().items())))
        names = list(self.columns)
        shown = ", ".join(names[:8]) + (f", ... ({len(names)} in all)" if len(names) > 8 else "")
        rows.append(("columns", shown))
        return head, rows

    def __repr__(self) -> str:
        """A few lines (status, time span, final state, columns), not the arrays."""
        head, rows = self._overview()
        return "\n".join([head] + [f"  {label}: {text}" for label, text in rows])

    def _repr_html_(self) -> str:
        """The same as a small table, for notebooks."""
        import html

        head, rows = self._overview()
        cells = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                        f"<td style='text-align:left'>{html.escape(v)}</td></tr>" for k, v in rows)
        return f"<p><b>{html.escape(head)}</b></p><table>{cells}</table>"

    def final_state(self) -> dict[str, float]:
        """Last saved joint angles and velocities (deg, deg/s)."""
        out = {}
        for j in self.joints:
            out[f"{j}_deg"] = float(self.columns[f"{j}_deg"][-1])
            out[f"{j}_vel_deg_s"] = float(self.columns[f"{j}_vel_deg_s"][-1])
        return out

    def to_pandas(self) -> Any:
        """The columns as a :class:`pandas.DataFrame` indexed by ``time_s`` (the ``notebook``
        extra); ``attrs`` hold the status, the message and each column's unit."""
        pd = require("pandas", "Result.to_pandas")
        frame = pd.DataFrame({k: v for k, v in self.columns.items() if k != "time_s"},
                             index=pd.Index(self.t, name="time_s"))
        frame.attrs.update(self._attrs())
        return frame

    def to_xarray(self) -> Any:
        """The columns as an :class:`xarray.Dataset` along ``time_s`` (the ``notebook`` extra);
        each variable's ``units`` attribute is read from its name."""
        xr = require("xarray", "Result.to_xarray")
        data = {k: ("time_s", v, {"units": unit_of(k)}) for k, v in self.columns.items()
                if k != "time_s"}
        return xr.Dataset(data, coords={"time_s": ("time_s", self.t, {"units": "s"})},
                          attrs={k: v for k, v in self._attrs().items() if k != "units"})

    def _attrs(self) -> dict[str, Any]:
        return {"status": self.status, "message": self.message,
                "scenario": getattr(self.scenario, "description", "") or "",
                "units": {k: unit_of(k) for k in self.columns}}

    def energy_balance(self) -> dict[str, float]:
        """Initial and final energy account and its largest drift, J."""
        total = self.columns["total_energy_j"]
        out = {"initial_j": float(total[0]), "final_j": float(total[-1]),
               "max_abs_drift_j": float(np.max(np.abs(total - total[0]))),
               "dissipated_j": float(self.columns["dissipated_energy_j"][-1])
               if "dissipated_energy_j" in self.columns else 0.0}
        for name in self.columns:  # the work of every source the model has
            if name.endswith("_work_j"):
                out[name] = float(self.columns[name][-1])
        return out

    def summary(self) -> dict[str, Any]:
        """The content of ``summary.json``."""
        scenario = None
        if self.scenario is not None:
            from limbsim.model.scenario import scenario_to_dict

            scenario = scenario_to_dict(self.scenario)
        out: dict[str, Any] = {
            "status": self.status,
            "message": self.message,
            "scenario": scenario,
            "solver": self.stats,
            "final_state": self.final_state(),
            "energy_balance": self.energy_balance(),
            "settle_time_s": self.settle_time_s,
        }
        out.update(self.extra)
        return _json_safe(out)

    def write_csv(self, path: str | Path) -> Path:
        """Write the columns as CSV (header = column names), full double precision."""
        path = Path(path)
        data = np.column_stack(list(self.columns.values()))
        np.savetxt(path, data, delimiter=",", header=",".join(self.columns), comments="",
                   fmt="%.17g")
        return path

    def write(self, out_dir: str | Path) -> Path:
        """Write ``trajectory.csv`` and ``summary.json`` into ``out_dir`` (created), atomically
        (:func:`limbsim.io.outputs.write_run`, without figures)."""
        from limbsim.io.outputs import write_run

        write_run(self, out_dir, figures=False)
        return Path(out_dir)

    def write_summary(self, out_dir: str | Path) -> Path:
        """Write ``summary.json`` into ``out_dir``."""
        path = Path(out_dir) / "summary.json"
        path.write_text(json.dumps(self.summary(), indent=2) + "\n")
        return path


#: Column-name endings and their units, longest first (``knee_vel_deg_s`` is deg/s).
UNIT_SUFFIXES = (("_deg_s2", "deg/s^2"), ("_deg_s", "deg/s"), ("_n_m", "N m"), ("_m_s", "m/s"),
                 ("_deg", "deg"), ("_j", "J"), ("_w", "W"), ("_n", "N"), ("_m", "m"), ("_s", "s"))


def unit_of(name: str) -> str:
    """The unit a column's name ends in (``"1"`` for a dimensionless one: a factor, an
    activation, a normalized force)."""
    return next((unit for suffix, unit in UNIT_SUFFIXES if name.endswith(suffix)), "1")


def _json_safe(obj: Any) -> Any:
    """Replace non-finite floats by strings so the JSON stays standard ("nan", "inf")."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float | np.floating) and not math.isfinite(float(obj)):
        return str(float(obj))
    if isinstance(obj, np.floating | np.integer):
        return obj.item()
    return obj


def build_columns(km: KernelModel, joints: tuple[str, ...], muscles: tuple[str, ...],
                  t: np.ndarray, X: np.ndarray) -> dict[str, np.ndarray]:
    """Named columns of a run from its saved states: ``time_s``, each joint's angle and
    velocity, then each joint's signals (every term's, as the registry declares them, and the
    mechanics': acceleration, gravity and net moment), each muscle's signals (prefixed with its
    name when there are several), a closed loop's target, and the energy account.

    Signals that the run's parameters make meaningless are left out (``Term.keeps``: a
    saturation flag without a limit, the PID's error without a closed loop)."""
    st = Structure.of(km)
    kernels = codegen.kernels(st)
    spec = generator.signal_columns(st)
    sig = np.empty((X.shape[0], len(spec)))
    kernels.joint_signals(km, t, X, sig)
    energy = generator.energy_columns_of(st)
    es = np.empty((X.shape[0], len(energy)))
    kernels.energy_columns(km, X, es)
    q, qd = StateLayout.of(st).joint_state(km.sigma, km.base, X)
    cols: dict[str, np.ndarray] = {"time_s": t}
    for j, name in enumerate(joints):
        cols[f"{name}_deg"] = np.degrees(q[:, j]) + 0.0  # + 0.0 turns -0.0 into 0
        cols[f"{name}_vel_deg_s"] = np.degrees(qd[:, j]) + 0.0

    def label(c: generator.Column) -> str:
        if c.scope == "joint":
            return f"{joints[c.at]}_{c.name}"
        return c.name if len(muscles) == 1 else f"{muscles[c.at]}_{c.name}"

    def kept(c: generator.Column) -> bool:
        if c.term is None:
            return True
        term = by_name(c.term)
        if c.scope == "muscle":  # a muscle's own signal: its stimulation row decides
            return term.keeps(c.name, km.stimulation[c.at])
        if term.scope != "joint":  # a joint signal of a muscle or model term (moments)
            return True
        return term.keeps(c.name, term_rows(term, km.joints)[c.at])

    # per joint: the acceleration first, then the terms' moments, then gravity and the net
    order = sorted(range(len(spec)), key=lambda i: (
        spec[i].scope != "joint", spec[i].at, spec[i].name != "acc_deg_s2",
        spec[i].name in ("gravity_torque_n_m", "net_torque_n_m"), i))
    for i in order:
        if kept(spec[i]):
            cols[label(spec[i])] = sig[:, i]
    for k, name in enumerate(muscles):  # a closed loop's target angle, as the joint angle is
        if km.stimulation[k, S_KIND] == STIM_PID:
            column = "pid_target_deg" if len(muscles) == 1 else f"{name}_pid_target_deg"
            cols[column] = np.full(t.shape[0], math.degrees(km.stimulation[k, S_TARGET]))
    for e, name in enumerate(energy):
        cols[name] = es[:, e]
    return cols
