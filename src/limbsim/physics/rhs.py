"""The right-hand side x' = f(t, x) of a chain with its joint moments: the sum of the force terms.

State layout (length ``2n + N_MUSCLE + N_QUAD``)::

    x = [theta_1..theta_n, thetadot_1..thetadot_n,            mechanics
         a, mu, e_int,                                        muscle activation, fitness, PID integral
         E_dissipated, W_active, W_coupled, W_muscle]         energy account

theta are absolute segment angles (:mod:`limbsim.physics.dynamics`). The muscle states stay constant when
no muscle is configured. The last four entries integrate the power of the viscous passive moment
(energy dissipated, J), of the PD torques, of the coupled Riener-Edrich moment and of the muscle
(work done on the limb, J). They ride along with the same integrator, so the energy account
T + V + U + E_dissipated - W_active - W_coupled - W_muscle is constant to the integrator's
accuracy.

``km`` is a tuple of arrays built by :func:`limbsim.sim.simulation.kernel_model`::

    (A, B, Gs, Gk, sigma, base, passive, active, coupled_idx, coupled_fixed_deg,
     muscle, stimulation, series_t, series_s)

``passive`` and ``active`` have one row per joint (see :mod:`limbsim.physics.forces`); ``coupled_idx``
holds the chain indices of hip, knee and ankle (-1 where absent, all -1 when the coupled model is
off) and ``coupled_fixed_deg`` their fixed angles in degrees where absent. ``muscle`` and
``stimulation`` are the rows of :mod:`limbsim.physics.muscle` (``muscle[M_ON] = 0``: no muscle), and
``series_t``, ``series_s`` a stimulus time series (csv profile).

The right-hand side is generated per :class:`Structure` (the number of segments and which terms
are present) by :func:`rhs_source` and compiled with the integrators by :mod:`limbsim.physics.codegen`:
unrolled for n, every state and term is a local that stays in a register, and absent terms are
not in the code at all (2.5-3x faster than loops over arrays, which numba cannot keep out of
memory). The formulas themselves live once, in the scalar helpers of :mod:`limbsim.physics.dynamics`,
:mod:`limbsim.physics.forces` and :mod:`limbsim.physics.muscle`, which numba inlines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from limbsim._jit import njit
from limbsim.physics import dynamics, forces, muscle

#: Muscle states after the mechanical state, and integrated energy-account entries after those.
N_MUSCLE = 3
N_QUAD = 4

#: Rows of the workspace ``ws`` (shape (WS_ROWS, n)). A right-hand side with signals fills them with
#: the terms of its evaluation, which :mod:`limbsim.sim.result` reads back as columns. Rows from
#: ``MS_S`` on are the muscle's scalar signals, kept in column 0.
(WS_SIN, WS_COS, WS_Q, WS_QD, WS_ELASTIC, WS_DAMPING, WS_COUPLED, WS_ACTIVE, WS_SATURATED,
 WS_MUSCLE,
 MS_S, MS_S_RAW, MS_U, MS_A, MS_MU, MS_L, MS_L_NORM, MS_V_SHORT, MS_FL, MS_FV, MS_FPE, MS_R,
 MS_F, MS_STIM_SATURATED, MS_E) = range(25)
WS_ROWS = 25
#: Muscle signal names (rows MS_S.. of the workspace), with units, for the result's columns.
MUSCLE_SIGNALS = ("stimulus", "stimulus_command", "recruitment_u", "activation_a", "fitness_mu",
                  "fiber_length_m", "fiber_length_norm", "fiber_shortening_velocity_m_s",
                  "force_length_factor", "force_velocity_factor", "parallel_elastic_factor",
                  "moment_arm_m", "muscle_force_n", "stimulus_saturated", "pid_error_rad")

#: Per-joint signal rows computed by :func:`limbsim.physics.kernels.joint_signals`, in this order.
JOINT_SIGNALS = ("deg", "vel_deg_s", "acc_deg_s2", "passive_elastic_torque_n_m",
                 "passive_damping_torque_n_m", "coupled_passive_torque_n_m", "active_torque_n_m",
                 "active_target_deg", "active_saturated", "muscle_torque_n_m",
                 "gravity_torque_n_m", "net_torque_n_m")
#: Lanes of the vectorized batch right-hand side: a multiple of the vector width (8 doubles with
#: AVX-512) times LLVM's interleave factor (4), so every lane loop runs in its vector body.
LANES = 64

#: Status codes shared by the kernels and :class:`limbsim.sim.result.Result`.
OK, NONFINITE, ENERGY_GROWTH, SINGULAR, SETTLED = 0, 1, 2, 3, 4


def workspace(n: int) -> np.ndarray:
    """The signal rows a right-hand side with signals fills, ``ws`` (WS_ROWS, n)."""
    return np.zeros((WS_ROWS, n))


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


@dataclass(frozen=True)
class Structure:
    """Which terms a right-hand side has: what its compiled code is specialized on.

    Parameter values stay run-time data (so one compiled kernel serves every subject and
    parameter variant of a batch); the number of segments and the presence of each term are
    fixed in the code, so its states live in registers and absent terms cost nothing."""

    n: int
    #: per joint: exponential passive limits (k1 or k3 nonzero), viscous damping, PD tracking
    elastic: tuple[bool, ...]
    damping: tuple[bool, ...]
    pd: tuple[bool, ...]
    #: joint of the stimulated muscle, -1 without one
    muscle_joint: int
    #: chain indices of hip, knee and ankle for the coupled moments (-1 absent), None when off
    coupled: tuple[int, int, int] | None

    @classmethod
    def of(cls, km: tuple, P: np.ndarray | None = None, D: np.ndarray | None = None,
           MU: np.ndarray | None = None) -> Structure:
        """The structure of kernel model ``km``; with a batch's per-variant rows ``P`` and ``D``
        (N, n, 7) and ``MU`` (N, MUSCLE_ROW), a term is present if any variant has it."""
        P = np.asarray(km[6] if P is None else P).reshape(-1, *np.shape(km[6]))
        D = np.asarray(km[7] if D is None else D).reshape(-1, *np.shape(km[7]))
        MU = np.asarray(km[10] if MU is None else MU).reshape(-1, muscle.MUSCLE_ROW)
        on = MU[:, muscle.M_ON] != 0.0
        joints = set(MU[on, muscle.M_JOINT].astype(int).tolist())
        if len(joints) > 1:
            raise ValueError(f"a batch's muscle spans one joint; got joints {sorted(joints)}")
        cidx = tuple(int(i) for i in km[8])
        return cls(n=int(np.shape(km[2])[0]),
                   elastic=tuple(bool(b) for b in np.any((P[:, :, 1] != 0.0)
                                                         | (P[:, :, 3] != 0.0), axis=0)),
                   damping=tuple(bool(b) for b in np.any(P[:, :, 0] != 0.0, axis=0)),
                   pd=tuple(bool(b) for b in np.any((D[:, :, 0] != 0.0) | (D[:, :, 1] != 0.0),
                                                    axis=0)),
                   muscle_joint=joints.pop() if joints else -1,
                   coupled=(cidx[0], cidx[1], cidx[2]) if max(cidx) >= 0 else None)

    @property
    def lanes(self) -> bool:
        """True if the right-hand side has a form vectorized across batch lanes: every term but
        the muscle (its stimulus profiles branch)."""
        return self.muscle_joint < 0

    def key(self) -> str:
        """A short name for file names, e.g. ``n3-e000-c111-p000-m0-rx``: n segments, then per
        joint elastic, damping and PD flags, the muscle's joint + 1 (0: none) and the coupled
        model's hip, knee, ankle indices + 1 (``x``: off)."""
        def bits(flags: tuple[bool, ...]) -> str:
            return "".join("1" if f else "0" for f in flags)
        coupled = "x" if self.coupled is None else "".join(str(i + 1) for i in self.coupled)
        return (f"n{self.n}-e{bits(self.elastic)}-c{bits(self.damping)}-p{bits(self.pd)}"
                f"-m{self.muscle_joint + 1}-r{coupled}")


def targets_source(st: Structure) -> str:
    """Python source of ``pd_targets(t, km)``: the PD targets (q*_j, qd*_j of
    :func:`limbsim.physics.forces.pd_target`) of every joint at time t, as a tuple of 2n floats (0.0
    where a joint has no PD tracking). They depend on time only, so the integrators evaluate
    them once per distinct stage time and pass them to ``rhs_at`` (:func:`rhs_source`)."""
    body = ["D = km[7]"]
    values = []
    for j in range(st.n):
        if st.pd[j]:
            body.append(f"qt{j}, qdt{j} = forces.pd_target(D[{j}, 2], D[{j}, 3], D[{j}, 4], "
                        f"D[{j}, 5], t)")
            values += [f"qt{j}", f"qdt{j}"]
        else:
            values += ["0.0", "0.0"]
    body.append(f"return ({', '.join(values)})")
    head = ["@kernel(inline=\"always\")", "def pd_targets(t, km):  # type: ignore[no-untyped-def]"]
    return "\n".join(head + ["    " + line for line in body]) + "\n"


def rhs_source(st: Structure, name: str, signals: bool = False, lanes: bool = False) -> str:
    """Python source of the right-hand side of structure ``st``: ``name(t, x, km, ws, dx)``
    fills ``dx`` = f(t, x) and returns False if M is not positive definite, and
    ``name_at(t, x, km, ws, dx, tg)`` does the same given the PD targets ``tg`` =
    ``pd_targets(t, km)`` (:func:`targets_source`). With ``signals``
    it also stores every term in the rows of ``ws`` (the WS_* and MS_* layout above), for
    :func:`limbsim.sim.result.build_columns`. With ``lanes`` it is ``name(t, X, lk, DX, OK)``
    instead, the same sum for each of :data:`LANES` lanes: X and DX are flat (state row r of
    lane l at ``r * LANES + l``), the lanes' parameters ``lk`` = (A, B, Gs, Gk, sigma, base, P,
    D, coupled_fixed_deg) likewise (entry e of A, B, Gs, Gk, P, D in C order at ``e * LANES +
    l``; sigma, base and the fixed angles shared), and ``OK[l]`` receives M's pivot test: a
    branch-free loop that LLVM vectorizes across lanes (:func:`limbsim.physics.kernels.run_chunk_lanes`).
    Each lane evaluates its own PD targets there, with the bounded sincos.

    Every formula is a call of the scalar helpers of :mod:`limbsim.physics.dynamics`,
    :mod:`limbsim.physics.forces` and :mod:`limbsim.physics.muscle`, which numba inlines; what is written out
    here is only the sum over segments and joints, unrolled for ``st.n``, and the L D L^T solve
    of :func:`limbsim.physics.dynamics.solve_spd` unrolled likewise."""
    if lanes and not st.lanes:
        raise ValueError(f"{st} has no lanes form (a muscle)")
    n = st.n
    body: list[str] = []
    b = body.append
    # lanes: flat arrays, row r of lane l at r * LANES + l. With a constant row stride LLVM
    # sees that the rows of one array lie apart and merges their overlap checks into one per
    # array pair (a run-time stride costs a check per pair of rows, ~1 us per call)
    dims = {"A": (n, n), "B": (n, n), "Gs": (n,), "Gk": (n,), "P": (n, 7), "D": (n, 7)}

    def x(i: int) -> str:  # state entry i (of lane l)
        return f"X[{i * LANES} + l]" if lanes else f"x[{i}]"

    def par(array: str, *index: int) -> str:  # a parameter (of lane l)
        if not lanes:
            return f"{array}[{', '.join(map(str, index))}]"
        return f"{array}[{int(np.ravel_multi_index(index, dims[array])) * LANES} + l]"

    def store(row: int, col: int, value: str) -> None:
        if signals:
            b(f"ws[{row}, {col}] = {value}")

    if not lanes:
        b("A, B, Gs, Gk, sg, base, P, D = km[0], km[1], km[2], km[3], km[4], km[5], km[6], km[7]")
        b("cfix = km[9]")
    for i in range(n):
        b(f"th{i} = {x(i)}")
        b(f"w{i} = {x(n + i)}")
        b(f"s{i}, c{i} = elementary.{'sincos_bounded' if lanes else 'sincos'}(th{i})")
        b(f"q{i} = sg[{i}] * (th{i} - {'base' if i == 0 else f'th{i - 1}'})")
        b(f"qd{i} = sg[{i}] * {'w0' if i == 0 else f'(w{i} - w{i - 1})'}")
        store(WS_SIN, i, f"s{i}")
        store(WS_COS, i, f"c{i}")
        store(WS_Q, i, f"q{i}")
        store(WS_QD, i, f"qd{i}")
    # mass matrix and velocity-product + gravity terms (closed form, see limbsim.physics.dynamics)
    bias = [f"dynamics.gravity_entry({par('Gs', i)}, {par('Gk', i)}, s{i}, c{i})" for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            b(f"s{i}_{j}, c{i}_{j} = dynamics.angle_difference(s{i}, c{i}, s{j}, c{j})")
            ab = f"{par('A', i, j)}, {par('B', i, j)}, s{i}_{j}, c{i}_{j}"
            b(f"m{i}_{j} = dynamics.mass_entry({ab})")
            b(f"v{i}_{j} = dynamics.velocity_weight({ab})")
            bias[i] += f" + v{i}_{j} * w{j} * w{j}"
            bias[j] += f" - v{i}_{j} * w{i} * w{i}"
    for i in range(n):
        b(f"m{i}_{i} = {par('A', i, i)}")
        b(f"g{i} = {bias[i]}")
    # joint moments
    terms: list[list[str]] = [[] for _ in range(n)]
    p_diss, p_active = ["0.0"], ["0.0"]
    for j in range(n):
        if st.elastic[j]:
            args = ", ".join(par("P", j, k) for k in range(1, 7))
            b(f"te{j} = forces.passive_elastic({args}, q{j})")
            terms[j].append(f"te{j}")
        store(WS_ELASTIC, j, f"te{j}" if st.elastic[j] else "0.0")
        if st.damping[j]:
            b(f"td{j} = forces.passive_damping({par('P', j, 0)}, qd{j})")
            terms[j].append(f"td{j}")
            p_diss.append(f"td{j} * qd{j}")
        store(WS_DAMPING, j, f"td{j}" if st.damping[j] else "0.0")
        if st.pd[j]:
            gains = ", ".join(par("D", j, k) for k in (0, 1, 6))
            target = f"tg[{2 * j}], tg[{2 * j + 1}]"
            if lanes:  # each lane's own target, with the bounded sincos
                wave = ", ".join(par("D", j, k) for k in range(2, 6))
                b(f"tq{j}, tqd{j} = forces.pd_target_bounded({wave}, t)")
                target = f"tq{j}, tqd{j}"
            b(f"ta{j}, sat{j} = forces.pd_torque({gains}, {target}, q{j}, qd{j})")
            terms[j].append(f"ta{j}")
            p_active.append(f"ta{j} * qd{j}")
        store(WS_ACTIVE, j, f"ta{j}" if st.pd[j] else "0.0")
        store(WS_SATURATED, j, f"1.0 if sat{j} else 0.0" if st.pd[j] else "0.0")
    m = 2 * n
    mj = st.muscle_joint
    if mj >= 0:
        b(f"(tm, da, dmu, de, ms_s, ms_cmd, ms_u, ms_l, ms_ln, ms_v, ms_fl, ms_fv, ms_fpe, ms_r, "
          f"ms_f, ms_sat, ms_e) = muscle.stimulated_muscle(t, x[{m}], x[{m + 1}], x[{m + 2}], "
          f"q{mj}, qd{mj}, km[10], km[11], km[12], km[13])")
        terms[mj].append("tm")
        b(f"p_muscle = tm * qd{mj}")
        for k, value in enumerate(("ms_s", "ms_cmd", "ms_u", f"x[{m}]", f"x[{m + 1}]", "ms_l",
                                   "ms_ln", "ms_v", "ms_fl", "ms_fv", "ms_fpe", "ms_r", "ms_f",
                                   "ms_sat", "ms_e")):
            store(MS_S + k, 0, value)
    else:
        b("da = dmu = de = p_muscle = 0.0")
    for j in range(n):
        store(WS_MUSCLE, j, "tm" if j == mj else "0.0")
    # coupled passive elastic moments (Riener & Edrich 1999), degrees as published
    p_coupled = ["0.0"]
    coupled_at = [""] * n
    if st.coupled is not None:
        angles = [f"q{i} * forces.RAD2DEG" if i >= 0 else f"cfix[{k}]"
                  for k, i in enumerate(st.coupled)]
        b(f"mc0, mc1, mc2 = forces.riener_edrich_1999({', '.join(angles)})")
        for k, i in enumerate(st.coupled):
            if i >= 0:
                coupled_at[i] = f"mc{k}"
    for j in range(n):
        if coupled_at[j]:
            # the coupled term comes after PD tracking in the sum of joint moments
            terms[j].insert(len(terms[j]) - (1 if j == mj else 0), coupled_at[j])
            p_coupled.append(f"{coupled_at[j]} * qd{j}")
        store(WS_COUPLED, j, coupled_at[j] or "0.0")
    # Q = J^T tau (J = dq/dtheta, limbsim.model.chain.Chain.joint_jacobian): each joint moment acts
    # equal and opposite on its two segments; minus the velocity-product and gravity terms
    for j in range(n):
        b(f"tau{j} = {' + '.join(terms[j]) or '0.0'}")
    for i in range(n):
        r = f"sg[{i}] * tau{i} - g{i}"
        if i + 1 < n:
            r += f" - sg[{i + 1}] * tau{i + 1}"
        b(f"r{i} = {r}")
    # M acc = r by M = L D L^T (limbsim.physics.dynamics.solve_spd, unrolled)
    ok = []
    for j in range(n):
        d = f"m{j}_{j}" + "".join(f" - l{j}_{k} * l{j}_{k} * d{k}" for k in range(j))
        b(f"d{j} = {d}")
        ok.append(f"d{j} > 0.0")
        b(f"inv{j} = 1.0 / d{j}")
        for i in range(j + 1, n):
            v = f"m{j}_{i}" + "".join(f" - l{i}_{k} * l{j}_{k} * d{k}" for k in range(j))
            b(f"l{i}_{j} = ({v}) * inv{j}")
    for i in range(n):
        b(f"y{i} = r{i}" + "".join(f" - l{i}_{k} * y{k}" for k in range(i)))
    for i in range(n - 1, -1, -1):
        b(f"acc{i} = y{i} / d{i}" + "".join(f" - l{k}_{i} * acc{k}" for k in range(i + 1, n)))
    e = m + N_MUSCLE
    rates = [f"w{i}" for i in range(n)] + [f"acc{i}" for i in range(n)] + [
        "da", "dmu", "de", " - ".join(p_diss), " + ".join(p_active), " + ".join(p_coupled),
        "p_muscle"]
    assert len(rates) == e + N_QUAD
    for i, rate in enumerate(rates):
        b(f"DX[{i * LANES} + l] = {rate}" if lanes else f"dx[{i}] = {rate}")
    if not lanes:
        b(f"return {' and '.join(ok)}")
        head = ["@kernel(inline=\"always\")",
                f"def {name}_at(t, x, km, ws, dx, tg):  # type: ignore[no-untyped-def]"]
        wrapper = ["@kernel(inline=\"always\")",
                   f"def {name}(t, x, km, ws, dx):  # type: ignore[no-untyped-def]",
                   f"    return {name}_at(t, x, km, ws, dx, pd_targets(t, km))"]
        return "\n".join(head + ["    " + line for line in body] + ["", ""] + wrapper) + "\n"
    b(f"OK[l] = {' & '.join(f'({c})' for c in ok)}")
    head = ["@kernel(inline=\"always\")",
            f"def {name}(t, X, lk, DX, OK):  # type: ignore[no-untyped-def]",
            "    A, B, Gs, Gk, sg, base, P, D, cfix = lk",
            f"    for l in range({LANES}):"]
    return "\n".join(head + ["        " + line for line in body]) + "\n"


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


@njit()
def energy_tolerance(km, x0, ws, fraction):  # type: ignore[no-untyped-def]
    """``fraction`` of the run's energy scale (the sum of the gravity constants plus the initial
    kinetic and elastic energy), J: how far the energy account may grow before a run counts as
    diverging. inf when ``fraction`` <= 0 (no check)."""
    if not fraction > 0.0:
        return np.inf
    kin, _, el = stored_energy(km, x0, ws)
    scale = abs(kin) + abs(el) + 1e-6
    for i in range(km[2].shape[0]):
        scale += abs(km[2][i]) + abs(km[3][i])
    return fraction * scale
