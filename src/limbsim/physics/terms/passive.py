"""The passive joint moment: viscous damping and two exponential limits (Davy & Audu 1987 form).

Positive in the direction of increasing clinical joint angle q (DESIGN.md)::

    tau_p = -c qdot + k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q))

q, phi in rad, k2 and k4 in 1/rad, k1 and k3 in N m, c in N m s/rad. A course parameter set with
``exponent_unit = "deg"`` has k2 and k4 in 1/deg; :func:`row` multiplies them by 180/pi so the
kernels work in radians only. The elastic part is conservative (its potential U is in the energy
account), the viscous part dissipates (``dissipated_energy_j``).

Parameter row, one per joint: ``c k1 k2 k3 k4 phi1 phi2`` (SI, exponents per rad). Present per
joint: the limits where k1 or k3 is nonzero, the damping where c is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from limbsim._jit import njit
from limbsim.physics import elementary
from limbsim.physics.terms.base import DISSIPATED, Param, Term

RAD2DEG = 180.0 / math.pi


@njit(inline="always")
def passive_elastic(k1, k2, k3, k4, phi1, phi2, q):  # type: ignore[no-untyped-def]
    """Elastic part of the double-exponential passive moment, N m.

        tau_e = k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q))

    The first term resists extension below phi1, the second flexion above phi2 (restoring form;
    the course's printed ``+k3 exp(k4 (q - phi2))`` pushes past the limit, see DESIGN.md). A term
    with zero amplitude is zero (not 0 * exp(...), which overflows to NaN far past its limit)."""
    lower = k1 * elementary.exp(-k2 * (q - phi1)) if k1 != 0.0 else 0.0
    upper = k3 * elementary.exp(-k4 * (phi2 - q)) if k3 != 0.0 else 0.0
    return lower - upper


@njit(inline="always")
def passive_elastic_energy(k1, k2, k3, k4, phi1, phi2, q):  # type: ignore[no-untyped-def]
    """Potential U of the elastic moment, tau_e = -dU/dq, J.

        U = (k1/k2) exp(-k2 (q - phi1)) + (k3/k4) exp(-k4 (phi2 - q))

    With k2 = 0 (or k4 = 0) the term is a constant moment and its potential is linear in q."""
    u = 0.0
    if k1 == 0.0:
        pass
    elif k2 > 0.0:
        u += k1 / k2 * elementary.exp(-k2 * (q - phi1))
    else:
        u -= k1 * (q - phi1)
    if k3 == 0.0:
        pass
    elif k4 > 0.0:
        u += k3 / k4 * elementary.exp(-k4 * (phi2 - q))
    else:
        u += k3 * (q - phi2)
    return u


@njit(inline="always")
def passive_damping(c, qd):  # type: ignore[no-untyped-def]
    """Viscous part of the passive moment, tau_d = -c qdot, N m."""
    return -c * qd


ELASTIC_FIELDS = ("k1", "k2", "k3", "k4", "phi1", "phi2")


def config_row(p: Any) -> tuple[Any, ...]:
    """The kernel row of a :class:`limbsim.model.passive_sets.PassiveParams` (degrees and the
    course's degree-valued exponents turned into SI); its values may be arrays (a sweep's
    variants), which convert element by element."""
    scale = RAD2DEG if p.exponent_unit == "deg" else 1.0
    return (p.c, p.k1, p.k2 * scale, p.k3, p.k4 * scale, np.radians(p.phi1_deg),
            np.radians(p.phi2_deg))


class Passive(Term):
    name = "passive"
    order = 10
    params = (Param("c", "N m s/rad", 0.0, 0.0, 1e3, "viscous damping"),
              Param("k1", "N m", 0.0, 0.0, 1e4, "lower-limit amplitude"),
              Param("k2", "1/rad", 0.0, 0.0, 1e3, "lower-limit exponential rate"),
              Param("k3", "N m", 0.0, 0.0, 1e4, "upper-limit amplitude"),
              Param("k4", "1/rad", 0.0, 0.0, 1e3, "upper-limit exponential rate"),
              Param("phi1", "rad", -1.0, doc="lower limit"),
              Param("phi2", "rad", 1.0, doc="upper limit"))
    energy = ("dissipated_energy_j", DISSIPATED, "dissipated (damping)")
    moments = (("passive_elastic_torque_n_m", "passive elastic"),
               ("passive_damping_torque_n_m", "passive damping"))
    example = {"joints": {"knee": {"passive": {"c": 0.5, "k1": 2.0, "k2": 3.0, "k3": 2.0, "k4": 3.0,
                                               "phi1_deg": 10.0, "phi2_deg": 100.0}}}}

    def row(self, config: Any) -> tuple[Any, ...]:
        return config_row(config)

    def present(self, rows: np.ndarray) -> Any:
        elastic, damping = self.joints_with(rows, "k1", "k3"), self.joints_with(rows, "c")
        if elastic is None and damping is None:
            return None
        off = (False,) * rows.shape[1]
        return (elastic or off, damping or off)

    def tag(self, key: Any) -> str:
        elastic, damping = key
        return "e" + super().tag(elastic) + "c" + super().tag(damping)

    def emit(self, g: Any, key: Any) -> None:
        elastic, damping = key
        for j in range(g.n):
            if not (elastic[j] or damping[j]):
                continue
            if elastic[j]:
                args = ", ".join(g.par(self, j, f) for f in ELASTIC_FIELDS)
                g.line(f"te{j} = passive.passive_elastic({args}, {g.q(j)})")
                g.torque(j, f"te{j}")
            if damping[j]:
                g.line(f"td{j} = passive.passive_damping({g.par(self, j, 'c')}, {g.qd(j)})")
                g.torque(j, f"td{j}")
                g.power(self, f"td{j} * {g.qd(j)}")
            g.signal(j, "passive_elastic_torque_n_m", f"te{j}" if elastic[j] else "0.0")
            g.signal(j, "passive_damping_torque_n_m", f"td{j}" if damping[j] else "0.0")

    def stored_energy(self, g: Any, key: Any) -> list[str]:
        elastic, _ = key
        return [f"passive.passive_elastic_energy("
                f"{', '.join(g.par(self, j, f) for f in ELASTIC_FIELDS)}, {g.q(j)})"
                for j in range(g.n) if elastic[j]]


TERM = Passive()
