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

from limbsim._jit import njit
from limbsim.physics import codegen
from limbsim.physics import rhs as rhs_mod
from limbsim.physics.muscle import S_KIND, S_TARGET, STIM_PID
from limbsim.physics.rhs import JOINT_SIGNALS

#: Energy columns computed by :func:`energy_signals`.
ENERGY_SIGNALS = ("kinetic_energy_j", "potential_energy_j", "elastic_energy_j",
                  "dissipated_energy_j", "active_work_j", "coupled_work_j", "muscle_work_j",
                  "total_energy_j")


@njit()
def energy_signals(km, X, out):  # type: ignore[no-untyped-def]
    """Fill ``out`` (samples, len(ENERGY_SIGNALS)) from saved states ``X``."""
    n = km[2].shape[0]
    ws = np.zeros((rhs_mod.WS_ROWS, n))
    for k in range(X.shape[0]):
        kin, pot, el = rhs_mod.stored_energy(km, X[k], ws)
        o = out[k]
        e = 2 * n + rhs_mod.N_MUSCLE
        o[0], o[1], o[2] = kin, pot, el
        o[3], o[4], o[5], o[6] = X[k, e], X[k, e + 1], X[k, e + 2], X[k, e + 3]
        o[7] = kin + pot + el + o[3] - o[4] - o[5] - o[6]


@dataclass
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

    def final_state(self) -> dict[str, float]:
        """Last saved joint angles and velocities (deg, deg/s)."""
        out = {}
        for j in self.joints:
            out[f"{j}_deg"] = float(self.columns[f"{j}_deg"][-1])
            out[f"{j}_vel_deg_s"] = float(self.columns[f"{j}_vel_deg_s"][-1])
        return out

    def energy_balance(self) -> dict[str, float]:
        """Initial and final energy account and its largest drift, J."""
        total = self.columns["total_energy_j"]
        out = {"initial_j": float(total[0]), "final_j": float(total[-1]),
               "max_abs_drift_j": float(np.max(np.abs(total - total[0]))),
               "dissipated_j": float(self.columns["dissipated_energy_j"][-1])}
        for work in ("active_work_j", "coupled_work_j", "muscle_work_j"):
            if work in self.columns:
                out[work] = float(self.columns[work][-1])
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
        """Write ``trajectory.csv`` and ``summary.json`` into ``out_dir`` (created)."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        self.write_csv(out_dir / "trajectory.csv")
        self.write_summary(out_dir)
        return out_dir

    def write_summary(self, out_dir: str | Path) -> Path:
        """Write ``summary.json`` into ``out_dir``."""
        path = Path(out_dir) / "summary.json"
        path.write_text(json.dumps(self.summary(), indent=2) + "\n")
        return path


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


def build_columns(km: tuple, joints: tuple[str, ...], t: np.ndarray, X: np.ndarray, *,
                  has_active: list[bool], has_limit: list[bool], coupled: bool,
                  muscle_joint: int | None = None) -> dict[str, np.ndarray]:
    """Named columns of a run from its saved states (signals that are always zero are left out:
    active torque where a joint has no controller, coupled moments when the model is off,
    muscle signals without a muscle, the PID's error without a closed loop). A closed loop adds
    its target angle, ``pid_target_deg``."""
    n = len(joints)
    js = np.empty((X.shape[0], n, len(JOINT_SIGNALS)))
    mus = np.empty((X.shape[0], len(rhs_mod.MUSCLE_SIGNALS)))
    codegen.kernels_for(km).joint_signals(km, t, X, js, mus)
    es = np.empty((X.shape[0], len(ENERGY_SIGNALS)))
    energy_signals(km, X, es)
    cols: dict[str, np.ndarray] = {"time_s": t}
    for j, name in enumerate(joints):
        cols[f"{name}_deg"] = js[:, j, 0] + 0.0  # + 0.0 turns -0.0 (q = -(theta - pi/2)) into 0
        cols[f"{name}_vel_deg_s"] = js[:, j, 1] + 0.0
    for j, name in enumerate(joints):
        for s, sig in enumerate(JOINT_SIGNALS[2:], start=2):
            if sig == "coupled_passive_torque_n_m" and not coupled:
                continue
            if sig in ("active_torque_n_m", "active_target_deg") and not has_active[j]:
                continue
            if sig == "active_saturated" and not has_limit[j]:
                continue
            if sig == "muscle_torque_n_m" and muscle_joint != j:
                continue
            cols[f"{name}_{sig}"] = js[:, j, s]
    if muscle_joint is not None:
        pid = km[11][S_KIND] == STIM_PID
        for i, sig in enumerate(rhs_mod.MUSCLE_SIGNALS):
            if sig != "pid_error_rad" or pid:
                cols[sig] = mus[:, i]
        if pid:  # the closed loop's target angle, as the joint angle is given
            cols["pid_target_deg"] = np.full(t.shape[0], math.degrees(km[11][S_TARGET]))
    for e, sig in enumerate(ENERGY_SIGNALS):
        if (sig == "coupled_work_j" and not coupled) or (sig == "muscle_work_j"
                                                        and muscle_joint is None):
            continue
        cols[sig] = es[:, e]
    return cols


