"""Coupled passive elastic moments of hip, knee and ankle (Riener & Edrich 1999).

Riener R, Edrich T. Identification of passive elastic joint moments in the lower extremities.
J Biomech 32:539-544, 1999. Angles in degrees as published: hip and knee flexion positive, ankle
plantarflexion positive (phi_A = -dorsiflexion); each moment, N m, positive in the direction of
increasing own angle:

    M_H = exp(1.4655 - 0.0034 phi_K - 0.0750 phi_H) - exp(1.3403 - 0.0226 phi_K + 0.0305 phi_H) + 8.072
    M_K = exp(1.800 - 0.0460 phi_A - 0.0352 phi_K + 0.0217 phi_H)
          - exp(-3.971 - 0.0004 phi_A + 0.0495 phi_K - 0.0128 phi_H) - 4.820 + exp(2.220 - 0.150 phi_K)
    M_A = exp(2.1016 - 0.0843 phi_A - 0.0176 phi_K) - exp(-7.9763 + 0.1949 phi_A + 0.0008 phi_K) - 1.792

The moments are not the gradient of a potential, so their power is accounted as work
(``coupled_work_j``). Fitted on ten healthy subjects; extrapolation outside the measured ranges
is unreliable (e.g. the -4.82 N m constant).

Model row: ``hip_index knee_index ankle_index`` (chain indices, -1 where the chain lacks the
joint, all -1 when the model is off) and ``hip_fixed_deg knee_fixed_deg ankle_fixed_deg`` (the
angles used for absent joints: the seated knee has hip 90, ankle 0 by default).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from limbsim._jit import njit
from limbsim.physics import elementary
from limbsim.physics.terms.base import WORK, Param, Term

JOINTS = ("hip", "knee", "ankle")
MODELS = ("none", "riener-edrich-1999")


@njit(inline="always")
def riener_edrich_1999(hip_deg, knee_deg, ankle_dorsi_deg):  # type: ignore[no-untyped-def]
    """(hip, knee, ankle) moments of the module docstring in limbsim's convention (the ankle's
    sign flipped to dorsiflexion positive), N m."""
    pa = -ankle_dorsi_deg
    pk = knee_deg
    ph = hip_deg
    mh = (elementary.exp(1.4655 - 0.0034 * pk - 0.0750 * ph)
          - elementary.exp(1.3403 - 0.0226 * pk + 0.0305 * ph) + 8.072)
    mk = (elementary.exp(1.800 - 0.0460 * pa - 0.0352 * pk + 0.0217 * ph)
          - elementary.exp(-3.971 - 0.0004 * pa + 0.0495 * pk - 0.0128 * ph)
          - 4.820 + elementary.exp(2.220 - 0.150 * pk))
    ma = (elementary.exp(2.1016 - 0.0843 * pa - 0.0176 * pk)
          - elementary.exp(-7.9763 + 0.1949 * pa + 0.0008 * pk) - 1.792)
    return mh, mk, -ma


def row(joints: tuple[str, ...], model: str = "none",
        fixed_deg: Mapping[str, float] | None = None) -> tuple[float, ...]:
    """The model row for a chain with ``joints``: indices of hip, knee, ankle and the fixed
    angles (deg) of those it lacks."""
    if model not in MODELS:
        raise ValueError(f"unknown coupled passive model {model!r}")
    idx = [-1.0, -1.0, -1.0]
    fixed = [90.0, 0.0, 0.0]
    if model != "none":
        for k, name in enumerate(JOINTS):
            if name in joints:
                idx[k] = float(joints.index(name))
            elif fixed_deg and name in fixed_deg:
                fixed[k] = fixed_deg[name]
        if max(idx) < 0:
            raise ValueError("the Riener & Edrich model needs a hip, knee or ankle joint")
    return (*idx, *fixed)


class Coupled(Term):
    name = "coupled"
    order = 30
    scope = "model"
    params = (Param("hip_index", "", -1.0), Param("knee_index", "", -1.0),
              Param("ankle_index", "", -1.0), Param("hip_fixed_deg", "deg", 90.0),
              Param("knee_fixed_deg", "deg", 0.0), Param("ankle_fixed_deg", "deg", 0.0))
    energy = ("coupled_work_j", WORK, "work of coupled moments")
    moments = (("coupled_passive_torque_n_m", "coupled passive (Riener-Edrich)"),)
    example = {"coupled_passive": {"model": "riener-edrich-1999"}}

    def present(self, rows: np.ndarray) -> Any:
        idx = tuple(int(self.column(rows, f"{j}_index")) for j in JOINTS)
        return idx if max(idx) >= 0 else None

    def tag(self, key: Any) -> str:
        return "".join(str(i + 1) for i in key)

    def emit(self, g: Any, key: Any) -> None:
        angles = [f"{g.q(i)} * passive.RAD2DEG" if i >= 0 else g.model_par(self, f"{JOINTS[k]}_fixed_deg")
                  for k, i in enumerate(key)]
        g.line(f"mc0, mc1, mc2 = coupled.riener_edrich_1999({', '.join(angles)})")
        for k, i in enumerate(key):
            if i >= 0:
                g.torque(i, f"mc{k}")
                g.power(self, f"mc{k} * {g.qd(i)}")
        for j in range(g.n):
            g.signal(j, "coupled_passive_torque_n_m", f"mc{key.index(j)}" if j in key else "0.0")


TERM = Coupled()
