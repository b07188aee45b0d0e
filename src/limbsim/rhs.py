"""The right-hand side x' = f(t, x) of a chain with its joint moments: the sum of the force terms.

State layout (length ``2n + N_MUSCLE + N_QUAD``)::

    x = [theta_1..theta_n, thetadot_1..thetadot_n,            mechanics
         a, mu, e_int,                                        muscle activation, fitness, PID integral
         E_dissipated, W_active, W_coupled, W_muscle]         energy account

theta are absolute segment angles (:mod:`limbsim.dynamics`). The muscle states stay constant when
no muscle is configured. The last four entries integrate the power of the viscous passive moment
(energy dissipated, J), of the PD torques, of the coupled Riener-Edrich moment and of the muscle
(work done on the limb, J). They ride along with the same integrator, so the energy account
T + V + U + E_dissipated - W_active - W_coupled - W_muscle is constant to the integrator's
accuracy.

``km`` is a tuple of arrays built by :func:`limbsim.simulation.kernel_model`::

    (A, B, Gs, Gk, sigma, base, passive, active, coupled_idx, coupled_fixed_deg,
     muscle, stimulation, series_t, series_s)

``passive`` and ``active`` have one row per joint (see :mod:`limbsim.forces`); ``coupled_idx``
holds the chain indices of hip, knee and ankle (-1 where absent, all -1 when the coupled model is
off) and ``coupled_fixed_deg`` their fixed angles in degrees where absent. ``muscle`` and
``stimulation`` are the rows of :mod:`limbsim.muscle` (``muscle[M_ON] = 0``: no muscle), and
``series_t``, ``series_s`` a stimulus time series (csv profile).

The loops are written out here rather than calling array functions: a compiled call with array
arguments costs ~20 ns here, more than the arithmetic. The formulas themselves live once, in the
scalar helpers of :mod:`limbsim.dynamics` and :mod:`limbsim.forces`, which numba inlines.
"""

from __future__ import annotations

import numpy as np

from limbsim import dynamics, forces, muscle, trig
from limbsim._jit import kernel, njit

#: Muscle states after the mechanical state, and integrated energy-account entries after those.
N_MUSCLE = 3
N_QUAD = 4

#: Rows of the workspace ``ws`` (shape (WS_ROWS, n)). After a call of :func:`rhs` they hold the
#: terms of that evaluation, which :mod:`limbsim.result` reads back as signals. Rows from
#: ``MS_S`` on are the muscle's scalar signals, kept in column 0.
(WS_SIN, WS_COS, WS_Q, WS_QD, WS_ELASTIC, WS_DAMPING, WS_COUPLED, WS_ACTIVE, WS_SATURATED,
 WS_MUSCLE, WS_BIAS, WS_R, WS_ACC,
 MS_S, MS_S_RAW, MS_U, MS_A, MS_MU, MS_L, MS_L_NORM, MS_V_SHORT, MS_FL, MS_FV, MS_FPE, MS_R,
 MS_F, MS_STIM_SATURATED, MS_E) = range(28)
WS_ROWS = 28
#: Muscle signal names (rows MS_S.. of the workspace), with units, for the result's columns.
MUSCLE_SIGNALS = ("stimulus", "stimulus_command", "recruitment_u", "activation_a", "fitness_mu",
                  "fiber_length_m", "fiber_length_norm", "fiber_shortening_velocity_m_s",
                  "force_length_factor", "force_velocity_factor", "parallel_elastic_factor",
                  "moment_arm_m", "muscle_force_n", "stimulus_saturated", "pid_error_rad")

#: Status codes shared by the kernels and :class:`limbsim.result.Result`.
OK, NONFINITE, ENERGY_GROWTH, SINGULAR, SETTLED = 0, 1, 2, 3, 4


def workspace(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Scratch arrays for :func:`rhs`: ``ws`` (WS_ROWS, n) and an n x n matrix."""
    return np.zeros((WS_ROWS, n)), np.zeros((n, n))


@njit(inline="always")
def joint_state(km, x, n, ws):  # type: ignore[no-untyped-def]
    """Clinical joint angles and velocities q_i = sigma_i (theta_i - theta_{i-1}) into ws."""
    sigma = km[4]
    prev = km[5]
    prevd = 0.0
    for i in range(n):
        ws[WS_Q, i] = sigma[i] * (x[i] - prev)
        ws[WS_QD, i] = sigma[i] * (x[n + i] - prevd)
        prev = x[i]
        prevd = x[n + i]


@kernel()
def muscle_term(t, x, km, ws, n, dx):  # type: ignore[no-untyped-def]
    """The stimulated muscle: its torque into ws[WS_MUSCLE], its state rates into dx, its
    signals into the MS_ rows; returns its power on the limb, W (see :mod:`limbsim.muscle`)."""
    mp, st = km[10], km[11]
    m = 2 * n
    j = int(mp[muscle.M_JOINT])
    q = ws[WS_Q, j]
    qd = ws[WS_QD, j]
    a = x[m]
    fitness = x[m + 1]
    # stimulus: open-loop profile or PID on the joint angle (limited to 0..1, anti-windup)
    err = 0.0
    if st[muscle.S_KIND] == muscle.STIM_PID:
        err = q - st[muscle.S_TARGET]
        s_raw = st[muscle.S_KP] * err + st[muscle.S_KI] * x[m + 2] + st[muscle.S_KD] * qd
        s = min(max(s_raw, 0.0), 1.0)
        winding = (s_raw > 1.0 and err > 0.0) or (s_raw < 0.0 and err < 0.0)
        dx[m + 2] = 0.0 if winding else err
    else:
        s_raw = muscle.open_loop_stimulus(st, km[12], km[13], t)
        s = s_raw
        dx[m + 2] = 0.0
    u = muscle.recruitment(mp[muscle.M_REC_KIND], mp[muscle.M_STHR], mp[muscle.M_SSAT], s)
    dx[m] = muscle.activation_rate(u, a, mp[muscle.M_TR], mp[muscle.M_TF])
    dx[m + 1] = (muscle.fitness_rate(fitness, a, mp[muscle.M_MUMIN], mp[muscle.M_TFAT],
                                     mp[muscle.M_TREC]) if mp[muscle.M_FAT_ON] != 0.0 else 0.0)
    # Hill-type muscle, rigid tendon: fiber length and velocity from the joint
    arm = muscle.moment_arm(mp[muscle.M_ARM_KIND], mp[muscle.M_R0], mp[muscle.M_PHIMAX], q)
    length = muscle.fiber_length(mp[muscle.M_ARM_KIND], mp[muscle.M_R0], mp[muscle.M_PHIMAX],
                                 mp[muscle.M_RHO], mp[muscle.M_LOPT], mp[muscle.M_QOPT], q)
    l_norm = length / mp[muscle.M_LOPT]
    v_short = -mp[muscle.M_RHO] * arm * qd
    fl = muscle.force_length(mp[muscle.M_FL_KIND], mp[muscle.M_FL_WIDTH], l_norm)
    fv = muscle.force_velocity(v_short, mp[muscle.M_VMAX], mp[muscle.M_FV_K], mp[muscle.M_FV_N])
    fpe = (muscle.parallel_elastic(mp[muscle.M_KPE], mp[muscle.M_E0], l_norm)
           if mp[muscle.M_PE_ON] != 0.0 else 0.0)
    force = mp[muscle.M_FMAX] * (fitness * a * fl * fv + fpe)
    tau = mp[muscle.M_DIR] * force * arm
    ws[WS_MUSCLE, j] = tau
    ws[MS_S, 0], ws[MS_S_RAW, 0], ws[MS_U, 0], ws[MS_A, 0] = s, s_raw, u, a
    ws[MS_MU, 0], ws[MS_L, 0], ws[MS_L_NORM, 0], ws[MS_V_SHORT, 0] = fitness, length, l_norm, v_short
    ws[MS_FL, 0], ws[MS_FV, 0], ws[MS_FPE, 0], ws[MS_R, 0] = fl, fv, fpe, arm
    ws[MS_F, 0] = force
    ws[MS_STIM_SATURATED, 0] = 1.0 if s != s_raw else 0.0
    ws[MS_E, 0] = err
    return tau * qd


@kernel(inline="always")
def rhs(t, x, km, ws, Mw, dx):  # type: ignore[no-untyped-def]
    """Fill ``dx`` = f(t, x) (and the terms rows of ``ws``). False if M is not positive definite."""
    A, B, Gs, Gk, sigma = km[0], km[1], km[2], km[3], km[4]
    P, D, cidx, cfix = km[6], km[7], km[8], km[9]
    n = Gs.shape[0]
    for i in range(n):
        ws[WS_SIN, i], ws[WS_COS, i] = trig.sincos(x[i])
    joint_state(km, x, n, ws)

    # mass matrix and velocity-product + gravity terms (closed form, see limbsim.dynamics)
    for i in range(n):
        Mw[i, i] = A[i, i]
        ws[WS_BIAS, i] = dynamics.gravity_entry(Gs[i], Gk[i], ws[WS_SIN, i], ws[WS_COS, i])
    for i in range(n):
        for j in range(i + 1, n):
            sij, cij = dynamics.angle_difference(ws[WS_SIN, i], ws[WS_COS, i],
                                                 ws[WS_SIN, j], ws[WS_COS, j])
            Mw[i, j] = Mw[j, i] = dynamics.mass_entry(A[i, j], B[i, j], sij, cij)
            w = dynamics.velocity_weight(A[i, j], B[i, j], sij, cij)
            ws[WS_BIAS, i] += w * x[n + j] * x[n + j]
            ws[WS_BIAS, j] -= w * x[n + i] * x[n + i]

    p_diss = 0.0
    p_active = 0.0
    for j in range(n):
        q = ws[WS_Q, j]
        qd = ws[WS_QD, j]
        # passive joint moment: exponential limits and viscous damping
        ws[WS_ELASTIC, j] = forces.passive_elastic(P[j, 1], P[j, 2], P[j, 3], P[j, 4], P[j, 5],
                                                   P[j, 6], q)
        td = forces.passive_damping(P[j, 0], qd)
        ws[WS_DAMPING, j] = td
        p_diss -= td * qd
        # PD tracking torque
        ta = 0.0
        sat = False
        if D[j, 0] != 0.0 or D[j, 1] != 0.0:
            ta, sat = forces.pd_torque(D[j, 0], D[j, 1], D[j, 2], D[j, 3], D[j, 4], D[j, 5],
                                       D[j, 6], t, q, qd)
        ws[WS_ACTIVE, j] = ta
        ws[WS_SATURATED, j] = 1.0 if sat else 0.0
        p_active += ta * qd
        ws[WS_COUPLED, j] = 0.0
        ws[WS_MUSCLE, j] = 0.0

    # muscle driven by electrical stimulation
    p_muscle = 0.0
    if km[10][muscle.M_ON] != 0.0:
        p_muscle = muscle_term(t, x, km, ws, n, dx)
    else:
        dx[2 * n] = 0.0
        dx[2 * n + 1] = 0.0
        dx[2 * n + 2] = 0.0

    # coupled passive elastic moments (Riener & Edrich 1999), degrees as published
    p_coupled = 0.0
    if cidx[0] >= 0 or cidx[1] >= 0 or cidx[2] >= 0:
        hip = ws[WS_Q, cidx[0]] * forces.RAD2DEG if cidx[0] >= 0 else cfix[0]
        knee = ws[WS_Q, cidx[1]] * forces.RAD2DEG if cidx[1] >= 0 else cfix[1]
        ankle = ws[WS_Q, cidx[2]] * forces.RAD2DEG if cidx[2] >= 0 else cfix[2]
        mh, mk, ma = forces.riener_edrich_1999(hip, knee, ankle)
        if cidx[0] >= 0:
            ws[WS_COUPLED, cidx[0]] = mh
        if cidx[1] >= 0:
            ws[WS_COUPLED, cidx[1]] = mk
        if cidx[2] >= 0:
            ws[WS_COUPLED, cidx[2]] = ma
        for j in range(n):
            p_coupled += ws[WS_COUPLED, j] * ws[WS_QD, j]

    # Q = J^T tau with J = dq/dtheta (limbsim.model.Chain.joint_jacobian): Q_i = sigma_i tau_i -
    # sigma_{i+1} tau_{i+1}, each joint moment equal and opposite on its two segments; minus V + G
    for i in range(n):
        tau_i = (ws[WS_ELASTIC, i] + ws[WS_DAMPING, i] + ws[WS_ACTIVE, i] + ws[WS_COUPLED, i]
                 + ws[WS_MUSCLE, i])
        ws[WS_R, i] = sigma[i] * tau_i - ws[WS_BIAS, i]
        if i > 0:
            ws[WS_R, i - 1] -= sigma[i] * tau_i
    ok = dynamics.solve_spd(Mw, ws[WS_R], ws[WS_ACC])
    for i in range(n):
        dx[i] = x[n + i]
        dx[n + i] = ws[WS_ACC, i]
    e = 2 * n + N_MUSCLE
    dx[e] = p_diss
    dx[e + 1] = p_active
    dx[e + 2] = p_coupled
    dx[e + 3] = p_muscle
    return ok


@njit()
def stored_energy(km, x, ws):  # type: ignore[no-untyped-def]
    """(T, V, U): kinetic, gravitational and passive-elastic potential energy, J."""
    A, B, Gs, Gk, P = km[0], km[1], km[2], km[3], km[6]
    n = Gs.shape[0]
    joint_state(km, x, n, ws)
    kin = dynamics.kinetic_energy(A, B, x[:n], x[n:2 * n])
    pot = dynamics.potential_energy(Gs, Gk, x[:n])
    el = 0.0
    for j in range(n):
        el += forces.passive_elastic_energy(P[j, 1], P[j, 2], P[j, 3], P[j, 4], P[j, 5], P[j, 6],
                                            ws[WS_Q, j])
    return kin, pot, el


@njit()
def energy_balance(km, x, ws):  # type: ignore[no-untyped-def]
    """T + V + U + E_dissipated - W_active - W_coupled - W_muscle: constant for an exact
    solution, J."""
    e = km[2].shape[0] * 2 + N_MUSCLE
    kin, pot, el = stored_energy(km, x, ws)
    return kin + pot + el + x[e] - x[e + 1] - x[e + 2] - x[e + 3]
