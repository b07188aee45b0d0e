"""Joint moments, one function per physical term, compiled with numba.

Every function takes the clinical joint angle q (rad, flexion positive, ankle dorsiflexion
positive) and returns a moment positive in the direction of increasing q (N m). The right-hand
side (:mod:`limbsim.physics.rhs`) maps joint moments to generalized forces, Q = J^T tau, so each acts
equal and opposite on the two segments the joint connects.

Parameter rows (built by :mod:`limbsim.sim.simulation` from a scenario):

``passive`` row, the double-exponential moment of DESIGN.md (one row per joint)::

    [c, k1, k2, k3, k4, phi1, phi2]     N m s/rad, N m, 1/rad, N m, 1/rad, rad, rad

``active`` row, PD tracking of a sinusoid (the course's ComputeActiveTorque)::

    [kp, kd, offset, amplitude, omega, phase, limit]   N m/rad, N m s/rad, rad, rad, rad/s, rad, N m

A course parameter set with ``exponent_unit = "deg"`` has k2 and k4 in 1/deg; the simulator
multiplies them by 180/pi so the kernels work in radians only.
"""

from __future__ import annotations

import numpy as np

from limbsim._jit import njit
from limbsim.physics import elementary

RAD2DEG = 180.0 / np.pi


@njit(inline="always")
def passive_elastic(k1, k2, k3, k4, phi1, phi2, q):  # type: ignore[no-untyped-def]
    """Elastic part of the double-exponential passive moment (Davy & Audu 1987 form), N m.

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


@njit(inline="always")
def pd_target(offset, amplitude, omega, phase, t):  # type: ignore[no-untyped-def]
    """Target angle and velocity: q* = offset + A sin(omega t + phase), qd* = A omega cos(...)."""
    return _sinusoid(offset, amplitude, omega, elementary.sincos(omega * t + phase))


@njit(inline="always")
def pd_target_bounded(offset, amplitude, omega, phase, t):  # type: ignore[no-untyped-def]
    """:func:`pd_target` by :func:`limbsim.physics.elementary.sincos_bounded`, for the vectorized batch
    lanes: NaN where |omega t + phase| exceeds its reduction limit (the lane is then rerun).
    (A flag choosing the sincos costs single runs 7%: LLVM keeps both.)"""
    return _sinusoid(offset, amplitude, omega, elementary.sincos_bounded(omega * t + phase))


@njit(inline="always")
def _sinusoid(offset, amplitude, omega, sin_cos):  # type: ignore[no-untyped-def]
    return offset + amplitude * sin_cos[0], amplitude * omega * sin_cos[1]


@njit(inline="always")
def pd_torque(kp, kd, limit, target, target_vel, q, qd):  # type: ignore[no-untyped-def]
    """PD tracking torque, tau = kp (q* - q) + kd (qd* - qd), limited to +-limit, N m, for the
    target angle and velocity q*, qd* of :func:`pd_target`.

    Returns (tau, saturated). The course clamped this at +-50 N m silently; limbsim reports
    whether the limit was hit (``limit`` = inf means no limit)."""
    tau = kp * (target - q) + kd * (target_vel - qd)
    # selects, not returns, so that a loop over batch lanes stays vectorizable; NaN stays NaN
    limited = limit if tau > limit else (-limit if tau < -limit else tau)
    return limited, (tau > limit) | (tau < -limit)


@njit(inline="always")
def riener_edrich_1999(hip_deg, knee_deg, ankle_dorsi_deg):  # type: ignore[no-untyped-def]
    """Passive elastic moments of Riener & Edrich (1999), with hip-knee-ankle coupling.

    Riener R, Edrich T. Identification of passive elastic joint moments in the lower
    extremities. J Biomech 32:539-544, 1999. Angles in degrees as published: hip and knee
    flexion positive, ankle plantarflexion positive (phi_A = -dorsiflexion); each moment, N m,
    positive in the direction of increasing own angle:

        M_H = exp(1.4655 - 0.0034 phi_K - 0.0750 phi_H) - exp(1.3403 - 0.0226 phi_K + 0.0305 phi_H) + 8.072
        M_K = exp(1.800 - 0.0460 phi_A - 0.0352 phi_K + 0.0217 phi_H)
              - exp(-3.971 - 0.0004 phi_A + 0.0495 phi_K - 0.0128 phi_H) - 4.820 + exp(2.220 - 0.150 phi_K)
        M_A = exp(2.1016 - 0.0843 phi_A - 0.0176 phi_K) - exp(-7.9763 + 0.1949 phi_A + 0.0008 phi_K) - 1.792

    Returns (hip, knee, ankle) moments in limbsim's convention (the ankle's sign flipped to
    dorsiflexion positive). Fitted on ten healthy subjects; extrapolation outside the measured
    ranges is unreliable (e.g. the -4.82 N m constant).
    """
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
