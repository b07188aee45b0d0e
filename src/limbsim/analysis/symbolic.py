"""Symbolic derivation of the limb models with SymPy: the independent check of the closed form.

:mod:`limbsim.physics.dynamics` evaluates the equations of motion from a handful of constants. This
module derives the same equations from nothing but the geometry, step by step as in the course
(positions -> velocities -> T, V -> Lagrangian -> Euler-Lagrange equations), so that the tests
can compare the two on random states, and so that a user can print or manipulate the equations.

Planar chain (``arm``, ``leg``, the seated ``knee``)
----------------------------------------------------
Segment k (1-based) has length l_k, mass m_k, inertia I_k about its COM, and its COM at a_k
along and b_k across its axis. theta_k(t) is its absolute angle from the downward vertical,
counter-clockwise positive (x anterior, y up). With the axis u and the normal n of a segment,

    u(theta) = (sin theta, -cos theta),    n(theta) = (cos theta, sin theta),

the COM of segment k is

    r_k = sum_{j<k} l_j u(theta_j) + a_k u(theta_k) + b_k n(theta_k),

and, the angular velocity of segment k being thetadot_k,

    T = sum_k 1/2 m_k |rdot_k|^2 + 1/2 I_k thetadot_k^2,     V = sum_k m_k g y_k,
    L = T - V,     d/dt(dL/dthetadot_i) - dL/dtheta_i = Q_i.

The Euler-Lagrange left-hand sides are linear in the accelerations; collecting them gives

    M(theta) thetaddot + V(theta, thetadot) + G(theta) = Q,

M_ij the coefficient of thetaddot_j, G the rest at thetadot = 0 and V (= C(theta, thetadot)
thetadot) what remains. Rather than asking ``trigsimp`` to find the structure, the derivation
reads the coefficients off the raw result at special angles and then proves the structure
symbolically (``expand_trig`` of the difference is identically zero):

    M_ij = A_ij cos(theta_i - theta_j) + B_ij sin(theta_i - theta_j)
    V_i  = sum_j W_ij(theta_i - theta_j) thetadot_j^2,  W_ij = A_ij sin(.) - B_ij cos(.)
    G_i  = Gs_i sin theta_i + Gk_i cos theta_i

(A_ij at theta_i = theta_j = 0, B_ij at theta_i = pi/2, theta_j = 0, and so on). A, B, Gs and Gk
are then expressions in the segment parameters only; for the arm they are the course's K_ij and
G_i. The 3-link chain takes well under a second; results are cached per chain length.

Spherical knee (``knee-spherical``)
-----------------------------------
The course's two-angle knee: the COM at distance d from the knee, q = (theta, phi) the polar
angle from the downward vertical and the azimuth, r = d (sin th cos ph, sin th sin ph, -cos th),
and exactly the seed's energies

    T = 1/2 I thetadot^2 + 1/2 m |rdot|^2 = 1/2 (I + m d^2) thetadot^2 + 1/2 m d^2 sin^2 theta phidot^2,
    V = m g d (1 - cos theta),

i.e. the segment's own rotational inertia acts on theta only (the seed omits the spin about
the vertical axis). With D = I + m d^2, J = m d^2 and mgd = m g d the Euler-Lagrange equations
are the seed's M q'' + C + G = tau. This is the ``course`` table's model.

Every other table's is the rigid shank on a ball joint (``derive_spherical_knee(rigid=True)``):
the orientation R = Rz(phi) Ry(-theta) Rz(psi), psi the twist about the shank's axis, the
inertia diag(I, I, I_a) about the COM and T = 1/2 m |rdot|^2 + 1/2 w^T diag(I, I, I_a) w, which
gives the 3x3 M(theta) of :class:`limbsim.model.chain.SphericalKnee` with
M_phiphi = D sin^2 theta + I_a cos^2 theta. :func:`kernel_difference` checks the compiled,
pole-free right-hand side (axis and angular velocity) against these equations.

Numbers
-------
:func:`evaluator` lambdifies the raw derivation (not the structured form) with NumPy and binds
a model's segment parameters, giving functions with the same signatures as
:class:`limbsim.model.chain.Chain` / :class:`limbsim.model.chain.SphericalKnee`. :func:`compare` evaluates
both on random states and returns the largest relative differences. :func:`named_equations`
writes the equations in the course's named constants (K11, ..., G1, ...; D, mgL_2, J) with the
map from those symbols to the model's numbers, for printing with SymPy.

SymPy is imported by this module only; nothing else in limbsim imports it at import time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from limbsim._extras import require

require("sympy", "limbsim.analysis.symbolic (limbsim model --verify)")
import sympy as sp  # noqa: E402

from limbsim.analysis.matrix_form import gravity_name, named_constants  # noqa: E402
from limbsim.errors import InputError  # noqa: E402
from limbsim.model.chain import Chain, SphericalKnee  # noqa: E402

Array = NDArray[np.float64]

#: Largest chain this module derives (the limbs have at most 3 links; 6 keeps a typo cheap).
MAX_LINKS = 6


# --------------------------------------------------------------------------------------------
# Planar chain
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChainDerivation:
    """The Lagrangian derivation of an n-link planar chain, in SymPy expressions.

    Every expression after the kinematics is in plain symbols: ``q`` (theta_i), ``qd``
    (thetadot_i) and ``qdd`` (thetaddot_i), so it can be substituted and lambdified.

    Attributes
    ----------
    n
        Number of links.
    t, theta_t
        Time and the angle functions theta_i(t) used for the kinematics.
    q, qd, qdd
        Symbols for theta_i, thetadot_i, thetaddot_i.
    m, l, a, b, I, g
        Segment parameter symbols (tuples of length n) and gravity.
    com, com_velocity
        COM positions r_k (2x1, in ``q``) and velocities rdot_k (in ``q``, ``qd``).
    T, V, L
        Kinetic energy, potential energy (zero with every COM at the base joint's height) and
        Lagrangian.
    equations
        Euler-Lagrange left-hand sides d/dt(dL/dqd_i) - dL/dq_i (equal to Q_i), as derived.
    M_raw, V_raw, G_raw
        Mass matrix, velocity-product vector and gravity vector collected from ``equations``,
        unsimplified (these are what :func:`evaluator` lambdifies).
    A, B, Gs, Gk
        The structure constants (expressions in the segment parameters) read off the raw
        result; proven to reproduce it exactly.
    M, Vv, G
        The structured forms M_ij = A_ij c_ij + B_ij s_ij, V_i = sum_j (A_ij s_ij - B_ij c_ij)
        qd_j^2 and G_i = Gs_i sin q_i + Gk_i cos q_i.
    """

    n: int
    t: Any
    theta_t: tuple[Any, ...]
    q: tuple[Any, ...]
    qd: tuple[Any, ...]
    qdd: tuple[Any, ...]
    m: tuple[Any, ...]
    l: tuple[Any, ...]
    a: tuple[Any, ...]
    b: tuple[Any, ...]
    I: tuple[Any, ...]
    g: Any
    com: tuple[Any, ...]
    com_velocity: tuple[Any, ...]
    T: Any
    V: Any
    L: Any
    equations: tuple[Any, ...]
    M_raw: Any
    V_raw: Any
    G_raw: Any
    A: Any
    B: Any
    Gs: Any
    Gk: Any
    M: Any
    Vv: Any
    G: Any

    @property
    def parameters(self) -> tuple[Any, ...]:
        """Parameter symbols in the order :func:`evaluator` binds them: m, l, a, b, I, g."""
        return (*self.m, *self.l, *self.a, *self.b, *self.I, self.g)


def _tidy(expr: Any, lengths: tuple[Any, ...]) -> Any:
    """A readable form of a parameter expression: expanded, grouped by the squared lengths."""
    expr = sp.expand(expr)
    return sp.collect(expr, [x**2 for x in lengths] + list(lengths), func=sp.factor)


def _pythagoras(expr: Any, angles: tuple[Any, ...]) -> Any:
    """``expr`` expanded with sin^2 x = 1 - cos^2 x for each angle (an exact identity that turns
    the translational terms a^2 (sin^2 + cos^2) into a^2)."""
    return sp.expand(expr.subs({sp.sin(x) ** 2: 1 - sp.cos(x) ** 2 for x in angles}))


def _is_zero(expr: Any) -> bool:
    """True if a trigonometric polynomial is identically zero (sum/difference formulas expanded,
    then sin^2 + cos^2 = 1 where that is still needed)."""
    e = sp.expand(sp.expand_trig(expr))
    return bool(e == 0 or sp.simplify(e) == 0)


def _closed_form(q: tuple[Any, ...], qd: tuple[Any, ...], A: Any, B: Any, Gs: Any, Gk: Any
                 ) -> tuple[Any, Any, Any]:
    """M, V, G of :mod:`limbsim.physics.dynamics` as SymPy matrices in the constants A, B, Gs, Gk:
    M_ij = A_ij c_ij + B_ij s_ij, V_i = sum_j (A_ij s_ij - B_ij c_ij) qd_j^2,
    G_i = Gs_i sin q_i + Gk_i cos q_i."""
    n = len(q)

    def c(i: int, j: int) -> Any:
        return sp.cos(q[i] - q[j])

    def s(i: int, j: int) -> Any:
        return sp.sin(q[i] - q[j])

    M = sp.Matrix(n, n, lambda i, j: A[i, i] if i == j else A[i, j] * c(i, j) + B[i, j] * s(i, j))
    V = sp.Matrix([sum(((A[i, j] * s(i, j) - B[i, j] * c(i, j)) * qd[j] ** 2
                        for j in range(n) if j != i), sp.S.Zero) for i in range(n)])
    G = sp.Matrix([Gs[i] * sp.sin(q[i]) + Gk[i] * sp.cos(q[i]) for i in range(n)])
    return M, V, G


@cache
def derive_chain(n: int) -> ChainDerivation:
    """Derive the equations of motion of an n-link planar chain from its geometry.

    Parameters
    ----------
    n
        Number of links, 1 to :data:`MAX_LINKS` (the knee 1, the arm and the leg 3).

    Returns
    -------
    ChainDerivation
        Kinematics, energies, Euler-Lagrange equations, the collected M, V, G and their
        structure constants A, B, Gs, Gk (see the module docstring).

    Raises
    ------
    InputError
        If ``n`` is out of range.
    RuntimeError
        If the derived equations did not have the structure M_ij = A c + B s, V_i quadratic in
        the velocities, G_i = Gs sin + Gk cos (an internal error: the derivation is wrong).
    """
    if not (isinstance(n, int) and 1 <= n <= MAX_LINKS):
        raise InputError("n", n, f"an integer 1 to {MAX_LINKS}")
    t = sp.Symbol("t", real=True)
    idx = range(1, n + 1)
    theta_t = tuple(sp.Function(f"theta{i}", real=True)(t) for i in idx)
    q = tuple(sp.Symbol(f"theta{i}", real=True) for i in idx)
    qd = tuple(sp.Symbol(f"thetadot{i}", real=True) for i in idx)
    qdd = tuple(sp.Symbol(f"thetaddot{i}", real=True) for i in idx)
    m = tuple(sp.Symbol(f"m{i}", positive=True) for i in idx)
    l = tuple(sp.Symbol(f"l{i}", positive=True) for i in idx)
    a = tuple(sp.Symbol(f"a{i}", real=True) for i in idx)
    b = tuple(sp.Symbol(f"b{i}", real=True) for i in idx)
    inertia = tuple(sp.Symbol(f"I{i}", nonnegative=True) for i in idx)
    g = sp.Symbol("g", nonnegative=True)

    # time functions -> plain symbols (second derivatives first: xreplace matches whole nodes)
    to_plain: dict[Any, Any] = {}
    for k in range(n):
        to_plain[theta_t[k].diff(t, 2)] = qdd[k]
        to_plain[theta_t[k].diff(t)] = qd[k]
        to_plain[theta_t[k]] = q[k]

    def u(th: Any) -> Any:
        return sp.Matrix([sp.sin(th), -sp.cos(th)])

    def nrm(th: Any) -> Any:
        return sp.Matrix([sp.cos(th), sp.sin(th)])

    # kinematics: COM positions and their time derivatives
    com_t = []
    joint = sp.zeros(2, 1)
    for k in range(n):
        com_t.append(joint + a[k] * u(theta_t[k]) + b[k] * nrm(theta_t[k]))
        joint = joint + l[k] * u(theta_t[k])
    vel_t = [r.diff(t) for r in com_t]

    # energies and Lagrangian, in the time functions
    T_t = sum((m[k] * (vel_t[k].dot(vel_t[k])) / 2 + inertia[k] * theta_t[k].diff(t) ** 2 / 2
               for k in range(n)), sp.S.Zero)
    V_t = sum((m[k] * g * com_t[k][1] for k in range(n)), sp.S.Zero)
    T_t = sp.expand(T_t)
    V_t = sp.expand(V_t)
    L_t = T_t - V_t

    # Euler-Lagrange: d/dt(dL/d thetadot_i) - dL/d theta_i
    equations = []
    for k in range(n):
        p = L_t.diff(theta_t[k].diff(t))
        lhs = p.diff(t) - L_t.diff(theta_t[k])
        equations.append(_pythagoras(lhs.xreplace(to_plain), q))

    # collect M (coefficients of the accelerations), G (rest at zero velocity) and V
    M_raw = sp.Matrix(n, n, lambda i, j: equations[i].diff(qdd[j]))
    zero_acc = {x: 0 for x in qdd}
    zero_vel = {x: 0 for x in qd}
    rest = [sp.expand(e.xreplace(zero_acc)) for e in equations]
    G_raw = sp.Matrix([r.xreplace(zero_vel) for r in rest])
    V_raw = sp.Matrix([sp.expand(rest[i] - G_raw[i]) for i in range(n)])

    # structure constants read off at special angles, then proven
    half_pi = sp.pi / 2
    A = sp.zeros(n, n)
    B = sp.zeros(n, n)
    for i in range(n):
        others = set(q) - {q[i]}
        if M_raw[i, i].free_symbols & set(q):
            raise RuntimeError(f"M[{i},{i}] depends on the configuration: {M_raw[i, i]}")
        A[i, i] = _tidy(M_raw[i, i], l)
        for j in range(i + 1, n):
            mij = M_raw[i, j]
            if mij.free_symbols & (others - {q[j]}):
                raise RuntimeError(f"M[{i},{j}] depends on other angles: {mij}")
            A[i, j] = A[j, i] = _tidy(mij.subs({q[i]: 0, q[j]: 0}), l)
            B[i, j] = _tidy(mij.subs({q[i]: half_pi, q[j]: 0}), l)
            B[j, i] = -B[i, j]
            if not _is_zero(mij - A[i, j] * sp.cos(q[i] - q[j]) - B[i, j] * sp.sin(q[i] - q[j])):
                raise RuntimeError(f"M[{i},{j}] is not A cos + B sin of the angle difference")
            if not _is_zero(M_raw[j, i] - mij):
                raise RuntimeError(f"M is not symmetric at ({i},{j})")

    Gs = sp.zeros(n, 1)
    Gk = sp.zeros(n, 1)
    for i in range(n):
        gi = G_raw[i]
        if gi.free_symbols & (set(q) - {q[i]}):
            raise RuntimeError(f"G[{i}] depends on other angles: {gi}")
        Gs[i] = _tidy(gi.subs(q[i], half_pi), l)
        Gk[i] = _tidy(gi.subs(q[i], 0), l)
        if not _is_zero(gi - Gs[i] * sp.sin(q[i]) - Gk[i] * sp.cos(q[i])):
            raise RuntimeError(f"G[{i}] is not Gs sin + Gk cos")

    M, Vv, G = _closed_form(q, qd, A, B, Gs, Gk)
    for i in range(n):
        if not _is_zero(V_raw[i] - Vv[i]):
            raise RuntimeError(f"V[{i}] is not sum_j (A_ij s_ij - B_ij c_ij) thetadot_j^2")

    com = tuple(r.xreplace(to_plain) for r in com_t)
    com_velocity = tuple(v.xreplace(to_plain) for v in vel_t)
    T = _pythagoras(T_t.xreplace(to_plain), q)
    V = V_t.xreplace(to_plain)
    return ChainDerivation(
        n=n, t=t, theta_t=theta_t, q=q, qd=qd, qdd=qdd, m=m, l=l, a=a, b=b, I=inertia, g=g,
        com=com, com_velocity=com_velocity, T=T, V=V, L=T - V, equations=tuple(equations),
        M_raw=M_raw, V_raw=V_raw, G_raw=G_raw, A=A, B=B, Gs=Gs, Gk=Gk, M=M, Vv=Vv, G=G)


# --------------------------------------------------------------------------------------------
# Spherical knee
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SphericalKneeDerivation:
    """The Lagrangian derivation of a two-angle knee, in SymPy expressions.

    Attributes
    ----------
    rigid
        False: the course's equations, q = (theta, phi); True: the rigid shank on a ball joint,
        q = (theta, phi, psi) with psi its twist (:mod:`limbsim.physics.spherical`).
    t, q_t
        Time and the angle functions theta(t), phi(t) (, psi(t)).
    q, qd, qdd
        Symbols of the angles, their rates and accelerations.
    m, d, I, Ia, g
        Mass, COM distance from the knee, inertia about the COM (transverse; in the course's
        model acting on theta only), axial inertia about the COM (rigid only, else None), gravity.
    com, com_velocity
        COM position r (3x1: x, y horizontal, z up) and its velocity.
    T, V, L
        Energies (V = m g d (1 - cos theta)) and Lagrangian.
    equations
        Euler-Lagrange left-hand sides (equal to the generalized forces).
    M_raw, C_raw, G_raw
        Collected from ``equations`` (C = C(q, qd) qd, the velocity products).
    D, J, mgd
        I + m d^2, the azimuthal coefficient (course m d^2; rigid: D) and m g d, read off.
    M, C, G
        The structured forms in D, J (or I_a), mgd, proven equal to the raw ones.
    """

    rigid: bool
    t: Any
    q_t: tuple[Any, ...]
    q: tuple[Any, ...]
    qd: tuple[Any, ...]
    qdd: tuple[Any, ...]
    m: Any
    d: Any
    I: Any
    Ia: Any
    g: Any
    com: Any
    com_velocity: Any
    T: Any
    V: Any
    L: Any
    equations: tuple[Any, ...]
    M_raw: Any
    C_raw: Any
    G_raw: Any
    D: Any
    J: Any
    mgd: Any
    M: Any
    C: Any
    G: Any

    @property
    def parameters(self) -> tuple[Any, ...]:
        """Parameter symbols in the order :func:`evaluator` binds them: m, d, I, (Ia,) g."""
        return (self.m, self.d, self.I, self.Ia, self.g) if self.rigid else (self.m, self.d, self.I, self.g)


def _rotation(axis: int, angle: Any) -> Any:
    c, s = sp.cos(angle), sp.sin(angle)
    if axis == 1:
        return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@cache
def derive_spherical_knee(rigid: bool = False) -> SphericalKneeDerivation:
    """Derive a two-angle knee from the COM's 3-D position (and, rigid, the body's rotation).

    The course's (knee-joint-matrix-form): T = 1/2 I thd^2 + 1/2 m |rdot|^2 with
    r = d (sin th cos ph, sin th sin ph, -cos th), giving M = [[D, 0], [0, J sin^2 theta]],
    C = [-J sin cos phid^2, 2 J sin cos thd phid], G = [mgd sin theta, 0].

    Rigid: the body's orientation R = Rz(phi) Ry(-theta) Rz(psi), its COM at R (0, 0, -d), the
    inertia about the COM diag(I, I, Ia) in the body frame, T = 1/2 m |rdot|^2 + 1/2 w^T I w
    with [w]x = R^T Rdot, giving (D = I + m d^2)

        M = [[D, 0, 0], [0, D s^2 + Ia c^2, Ia c], [0, Ia c, Ia]],
        C = [-(D - Ia) s c phd^2 + Ia s phd psd, 2 (D - Ia) s c thd phd - Ia s thd psd,
             -Ia s thd phd],   G = [mgd s, 0, 0]

    (s, c of theta). Each structured form is checked against the raw Euler-Lagrange result.
    """
    t = sp.Symbol("t", real=True)
    names = ("theta", "phi", "psi") if rigid else ("theta", "phi")
    q_t = tuple(sp.Function(n, real=True)(t) for n in names)
    q = tuple(sp.Symbol(n, real=True) for n in names)
    qd = tuple(sp.Symbol(n + "dot", real=True) for n in names)
    qdd = tuple(sp.Symbol(n + "ddot", real=True) for n in names)
    m, d = sp.symbols("m d", positive=True)
    inertia = sp.Symbol("I", nonnegative=True)
    ia = sp.Symbol("I_a", nonnegative=True) if rigid else None
    g = sp.Symbol("g", nonnegative=True)
    to_plain = {x.diff(t, 2): a for x, a in zip(q_t, qdd, strict=True)}
    to_plain |= {x.diff(t): v for x, v in zip(q_t, qd, strict=True)}
    to_plain |= dict(zip(q_t, q, strict=True))
    th_t, ph_t = q_t[0], q_t[1]

    if rigid:
        R = _rotation(2, ph_t) * _rotation(1, -th_t) * _rotation(2, q_t[2])
        r_t = R * sp.Matrix([0, 0, -d])
        W = R.T * R.diff(t)
        w = sp.Matrix([W[2, 1], W[0, 2], W[1, 0]]).applyfunc(lambda x: sp.trigsimp(sp.expand(x)))
        rotational = (inertia * (w[0] ** 2 + w[1] ** 2) + ia * w[2] ** 2) / 2
    else:
        r_t = d * sp.Matrix([sp.sin(th_t) * sp.cos(ph_t), sp.sin(th_t) * sp.sin(ph_t), -sp.cos(th_t)])
        rotational = inertia * th_t.diff(t) ** 2 / 2
    v_t = r_t.diff(t)
    T_t = sp.trigsimp(sp.expand(m * v_t.dot(v_t) / 2 + rotational))
    V_t = m * g * (r_t[2] + d)
    L_t = T_t - V_t
    equations = tuple(
        sp.expand(sp.trigsimp((L_t.diff(x.diff(t)).diff(t) - L_t.diff(x)).xreplace(to_plain)))
        for x in q_t)
    n = len(q)
    M_raw = sp.Matrix(n, n, lambda i, j: equations[i].diff(qdd[j]))
    rest = [sp.expand(e.xreplace(dict.fromkeys(qdd, 0))) for e in equations]
    G_raw = sp.Matrix([r.xreplace(dict.fromkeys(qd, 0)) for r in rest])
    C_raw = sp.Matrix([sp.expand(rest[i] - G_raw[i]) for i in range(n)])

    th = q[0]
    D = sp.factor(M_raw[0, 0])
    J = sp.factor(M_raw[1, 1].subs(th, sp.pi / 2))
    mgd = sp.factor(G_raw[0].subs(th, sp.pi / 2))
    sn, cs = sp.sin(th), sp.cos(th)
    if ia is not None:
        thd, phd, psd = qd
        M = sp.Matrix([[D, 0, 0], [0, D * sn**2 + ia * cs**2, ia * cs], [0, ia * cs, ia]])
        C = sp.Matrix([-(D - ia) * sn * cs * phd**2 + ia * sn * phd * psd,
                       2 * (D - ia) * sn * cs * thd * phd - ia * sn * thd * psd,
                       -ia * sn * thd * phd])
        G = sp.Matrix([mgd * sn, 0, 0])
    else:
        thd, phd = qd
        M = sp.Matrix([[D, 0], [0, J * sn**2]])
        C = sp.Matrix([-J * sn * cs * phd**2, 2 * J * sn * cs * thd * phd])
        G = sp.Matrix([mgd * sn, 0])
    for name, raw, structured in (("M", M_raw, M), ("C", C_raw, C), ("G", G_raw, G)):
        if not all(_is_zero(x) for x in (raw - structured)):
            raise RuntimeError(f"spherical knee {name} does not have the documented structure")
    return SphericalKneeDerivation(
        rigid=rigid, t=t, q_t=q_t, q=q, qd=qd, qdd=qdd, m=m, d=d, I=inertia, Ia=ia, g=g,
        com=r_t.xreplace(to_plain), com_velocity=v_t.xreplace(to_plain),
        T=T_t.xreplace(to_plain), V=V_t.xreplace(to_plain), L=L_t.xreplace(to_plain),
        equations=equations, M_raw=M_raw, C_raw=C_raw, G_raw=G_raw, D=D, J=J, mgd=mgd,
        M=M, C=C, G=G)


# --------------------------------------------------------------------------------------------
# Numbers: lambdified derivations bound to a model
# --------------------------------------------------------------------------------------------
@cache
def _chain_functions(n: int) -> dict[str, Callable[..., Any]]:
    """NumPy functions f(q, qd, params) of the raw derivation (cached per chain length)."""
    dv = derive_chain(n)
    args = (dv.q, dv.qd, dv.parameters)
    return {name: sp.lambdify(args, expr, modules="numpy", cse=True)
            for name, expr in (("M", dv.M_raw), ("V", dv.V_raw), ("G", dv.G_raw),
                               ("T", dv.T), ("Vpot", dv.V))}


@cache
def _spherical_functions(rigid: bool) -> dict[str, Callable[..., Any]]:
    """NumPy functions f(q, qd, params) of the raw two-angle-knee derivation."""
    dv = derive_spherical_knee(rigid)
    args = (dv.q, dv.qd, dv.parameters)
    return {name: sp.lambdify(args, expr, modules="numpy", cse=True)
            for name, expr in (("M", dv.M_raw), ("C", dv.C_raw), ("G", dv.G_raw),
                               ("T", dv.T), ("Vpot", dv.V))}


def _vector(x: Any) -> Array:
    return np.asarray(x, dtype=np.float64).reshape(-1)


class ChainEvaluator:
    """The SymPy-derived equations of a :class:`~limbsim.model.chain.Chain`, evaluated with NumPy.

    Same signatures and units as the chain's own methods (segment angles theta, rad; rad/s),
    so the two can be compared directly. Build with :func:`evaluator`.
    """

    def __init__(self, model: Chain) -> None:
        self.model = model
        self.n = model.n
        segs = model.segments
        self.params = (*(s.mass_kg for s in segs), *(s.length_m for s in segs),
                       *(s.com_m for s in segs), *(s.com_offset_m for s in segs),
                       *(s.inertia_kg_m2 for s in segs), model.gravity_m_s2)
        self._f = _chain_functions(self.n)
        self._zero = (0.0,) * self.n

    def _args(self, theta: Any, thetadot: Any | None = None) -> tuple[Any, ...]:
        th = tuple(_vector(theta))
        thd = self._zero if thetadot is None else tuple(_vector(thetadot))
        if len(th) != self.n or len(thd) != self.n:
            raise InputError("state", (th, thd), f"{self.n} angles and {self.n} velocities")
        return th, thd, self.params

    def mass_matrix(self, theta: Any) -> Array:
        """M(theta), kg m^2."""
        return np.asarray(self._f["M"](*self._args(theta)), dtype=np.float64)

    def bias(self, theta: Any, thetadot: Any) -> tuple[Array, Array]:
        """(V, G): velocity-product and gravity vectors, N m."""
        args = self._args(theta, thetadot)
        return _vector(self._f["V"](*args)), _vector(self._f["G"](*args))

    def kinetic_energy(self, theta: Any, thetadot: Any) -> float:
        """T, J."""
        return float(self._f["T"](*self._args(theta, thetadot)))

    def potential_energy(self, theta: Any) -> float:
        """V = sum_k m_k g y_k, J (zero with every COM at the base joint's height)."""
        return float(self._f["Vpot"](*self._args(theta)))

    def accelerations(self, theta: Any, thetadot: Any, Q: Any) -> Array:
        """thetaddot = M^-1 (Q - V - G), rad/s^2 (NumPy's dense solve)."""
        V, G = self.bias(theta, thetadot)
        return np.asarray(np.linalg.solve(self.mass_matrix(theta), _vector(Q) - V - G))


class SphericalKneeEvaluator:
    """The SymPy-derived two-angle knee bound to a :class:`~limbsim.model.chain.SphericalKnee`:
    functions of theta and the rates qd of ``model.coordinates`` (the twist psi is cyclic)."""

    def __init__(self, model: SphericalKnee) -> None:
        self.model = model
        seg = model.segment
        inertia = (seg.inertia_kg_m2,) + ((model.axial_inertia_kg_m2,) if model.rigid else ())
        self.params = (seg.mass_kg, model.com_distance_m, *inertia, model.gravity_m_s2)
        self.n = len(model.coordinates)
        self._f = _spherical_functions(model.rigid)

    def _args(self, theta: float, qd: Any = None) -> tuple[Any, ...]:
        q = (float(theta),) + (0.0,) * (self.n - 1)
        rates = tuple(float(x) for x in qd) if qd is not None else (0.0,) * self.n
        return q, rates, self.params

    def mass_matrix(self, theta: float) -> Array:
        """M(theta), kg m^2."""
        return np.asarray(self._f["M"](*self._args(theta)), dtype=np.float64)

    def bias(self, theta: float, qd: Any) -> tuple[Array, Array]:
        """(C, G): velocity products and gravity, N m."""
        args = self._args(theta, qd)
        return _vector(self._f["C"](*args)), _vector(self._f["G"](*args))

    def kinetic_energy(self, theta: float, qd: Any) -> float:
        """T, J."""
        return float(self._f["T"](*self._args(theta, qd)))

    def potential_energy(self, theta: float) -> float:
        """m g d (1 - cos theta), J."""
        return float(self._f["Vpot"](*self._args(theta)))

    def accelerations(self, theta: float, qd: Any, Q: Any = None) -> Array:
        """qdd = M^-1 (Q - C - G) (Q defaults to 0); the course's M is singular where sin theta = 0."""
        C, G = self.bias(theta, qd)
        rhs = -C - G if Q is None else np.asarray(Q, float) - C - G
        return np.asarray(np.linalg.solve(self.mass_matrix(theta), rhs))


def kernel_difference(model: SphericalKnee, theta: float, qd: Any, phi: float = 0.0,
                      damping: float = 0.0, cone: tuple[float, float, float] = (0.0, 0.0, 1.0)
                      ) -> float:
    """The rigid kernel (:func:`limbsim.physics.spherical.rigid_rhs`, state (e, omega)) against the
    SymPy Euler-Lagrange accelerations at one state: the largest relative difference of
    d(e, omega)/dt, the kernel's against d/dt of (e, omega)(q, qd) along qdd (exact
    derivatives, lambdified). With ``damping`` c and the ``cone`` limit (k3, k4, theta2 rad) the
    Lagrangian's generalized forces are Q = (-c thd + f(theta), -c sin^2(theta) phd, 0)
    (:mod:`limbsim.physics.spherical`), and the dissipated power c |omega_perp|^2 is checked
    too."""
    from limbsim.physics import spherical

    k3, k4, theta2 = cone
    p = model.parameters(c_theta=damping, c_phi=damping, k3=k3, k4=k4, theta2_rad=theta2)
    f = _rigid_state_rates()
    ev = SphericalKneeEvaluator(model)
    thd, phd, psd = (float(x) for x in qd)
    Q = (-damping * thd + spherical.cone_limit(p, float(theta)),
         -damping * math.sin(theta) ** 2 * phd, 0.0)
    qdd = ev.accelerations(theta, (thd, phd, psd), Q)
    q = (float(theta), float(phi), 0.0)
    expected = _vector(f(q, (thd, phd, psd), tuple(qdd)))
    x = spherical.rigid_state(theta, phi, thd, phd, psd + math.cos(theta) * phd)
    dx = np.empty(spherical.RIGID_SIZE)
    spherical.rigid_rhs(p, x, dx)
    power = damping * (thd**2 + math.sin(theta) ** 2 * phd**2)
    return max(relative_difference(dx[:6], expected), relative_difference(dx[6], power))


@cache
def _rigid_state_rates() -> Callable[..., Any]:
    """d/dt (e, omega) as a function of (q, qd, qdd) for the rigid two-angle knee (world frame)."""
    dv = derive_spherical_knee(True)
    t = dv.t
    R = _rotation(2, dv.q_t[1]) * _rotation(1, -dv.q_t[0]) * _rotation(2, dv.q_t[2])
    e = R * sp.Matrix([0, 0, -1])
    W = R.diff(t) * R.T
    omega = sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])
    to_plain = {x.diff(t, 2): a for x, a in zip(dv.q_t, dv.qdd, strict=True)}
    to_plain |= {x.diff(t): v for x, v in zip(dv.q_t, dv.qd, strict=True)}
    to_plain |= dict(zip(dv.q_t, dv.q, strict=True))
    rates = sp.Matrix([*e.diff(t), *omega.diff(t)]).xreplace(to_plain)
    return sp.lambdify((dv.q, dv.qd, dv.qdd), rates, modules="numpy", cse=True)


def evaluator(model: Chain | SphericalKnee) -> ChainEvaluator | SphericalKneeEvaluator:
    """The SymPy derivation of ``model``'s kind, lambdified and bound to its parameters."""
    if isinstance(model, SphericalKnee):
        return SphericalKneeEvaluator(model)
    return ChainEvaluator(model)


def relative_difference(x: Any, y: Any) -> float:
    """max|x - y| / max(max|x|, max|y|): a norm-wise relative difference (0 if both are 0)."""
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    scale = max(float(np.max(np.abs(xa), initial=0.0)), float(np.max(np.abs(ya), initial=0.0)))
    diff = float(np.max(np.abs(xa - ya), initial=0.0))
    return 0.0 if diff == 0.0 else diff / scale


def compare(model: Chain | SphericalKnee, n_states: int = 50, seed: int = 0) -> dict[str, float]:
    """Largest relative difference between the SymPy derivation and the closed form.

    States are random: angles uniform in [-pi, pi] (for the spherical knee theta in
    [0.05, pi - 0.05], away from the polar axis), velocities uniform in [-10, 10] rad/s.

    Returns
    -------
    dict
        Keys ``M``, ``V`` (velocity products), ``G``, ``T``, ``V_pot`` (and ``accel`` for the
        spherical knee; ``kernel`` for the rigid one: its compiled pole-free right-hand side
        against the Euler-Lagrange accelerations, :func:`kernel_difference`): the largest
        relative difference over the states, each expected at rounding level (~1e-15).
    """
    rng = np.random.default_rng(seed)
    worst = {"M": 0.0, "V": 0.0, "G": 0.0, "T": 0.0, "V_pot": 0.0}

    def keep(key: str, value: float) -> None:
        worst[key] = max(worst[key], value)

    if isinstance(model, SphericalKnee):
        sk = SphericalKneeEvaluator(model)
        worst["accel"] = 0.0
        if model.rigid:
            worst["kernel"] = 0.0
        for _ in range(n_states):
            th = float(rng.uniform(0.05, math.pi - 0.05))
            qd = rng.uniform(-10.0, 10.0, sk.n)
            Q = np.zeros(sk.n)
            Q[0] = rng.uniform(-10.0, 10.0)
            keep("M", relative_difference(sk.mass_matrix(th), model.mass_matrix(th)))
            C, G = sk.bias(th, qd)
            Cm, Gm = model.bias(th, qd)
            keep("V", relative_difference(C, Cm))
            keep("G", relative_difference(G, Gm))
            keep("T", relative_difference(sk.kinetic_energy(th, qd), model.kinetic_energy(th, qd)))
            keep("V_pot", relative_difference(sk.potential_energy(th), model.potential_energy(th)))
            keep("accel", relative_difference(sk.accelerations(th, qd, Q),
                                              model.accelerations(th, qd, Q)))
            if model.rigid:
                keep("kernel", kernel_difference(model, th, qd))
                keep("kernel", kernel_difference(
                    model, th, qd, phi=float(rng.uniform(-math.pi, math.pi)),
                    damping=float(rng.uniform(0.0, 2.0)),
                    cone=(float(rng.uniform(0.0, 5.0)), float(rng.uniform(0.0, 10.0)),
                          float(rng.uniform(0.2, 3.0)))))
        return worst

    ev = ChainEvaluator(model)
    for _ in range(n_states):
        ths: Array = rng.uniform(-math.pi, math.pi, model.n)
        thds: Array = rng.uniform(-10.0, 10.0, model.n)
        keep("M", relative_difference(ev.mass_matrix(ths), model.mass_matrix(ths)))
        V, G = ev.bias(ths, thds)
        Vm, Gm = model.bias(ths, thds)
        keep("V", relative_difference(V, Vm))
        keep("G", relative_difference(G, Gm))
        keep("T", relative_difference(ev.kinetic_energy(ths, thds), model.kinetic_energy(ths, thds)))
        keep("V_pot", relative_difference(ev.potential_energy(ths), model.potential_energy(ths)))
    return worst


# --------------------------------------------------------------------------------------------
# Named constants (K11, ..., G1; D, mgL_2, J) for printing
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NamedEquations:
    """Equations of motion written in named constants, with the numbers to substitute.

    ``M * qdd + V + G = Q`` (chains: Q = J^T tau in segment angles; spherical knee:
    Q = (tau, 0) and V is the seed's C).

    Attributes
    ----------
    q, qd, qdd
        Coordinate, velocity and acceleration symbols.
    M, V, G, Q
        SymPy matrices in the named constants.
    symbols
        Name -> SymPy symbol of each constant used in M, V, G.
    values
        Symbol -> number (SI) from the model: ``M.subs(values)`` is the numeric mass matrix.
    definitions
        Symbol -> expression in the segment parameters of the derivation (e.g. K12 ->
        l1 (a2 m2 + l2 m3)), read off the SymPy derivation.
    """

    q: tuple[Any, ...]
    qd: tuple[Any, ...]
    qdd: tuple[Any, ...]
    M: Any
    V: Any
    G: Any
    Q: Any
    symbols: Mapping[str, Any]
    values: Mapping[Any, float]
    definitions: Mapping[Any, Any]

    def equations(self) -> list[Any]:
        """The scalar equations ``(M qdd + V + G)_i = Q_i`` as SymPy ``Eq`` objects."""
        lhs = self.M * sp.Matrix(self.qdd) + self.V + self.G
        return [sp.Eq(lhs[i], self.Q[i]) for i in range(lhs.shape[0])]

    def numeric(self) -> tuple[Any, Any, Any]:
        """(M, V, G) with the constants replaced by their numbers."""
        subs = dict(self.values)
        return self.M.xreplace(subs), self.V.xreplace(subs), self.G.xreplace(subs)


def named_equations(model: Chain | SphericalKnee) -> NamedEquations:
    """The equations of ``model`` in the course's named constants, for printing.

    Arm and leg: K_ij (the symmetric A), B_ij (the antisymmetric off-axis terms, present only
    when non-zero, e.g. the leg's foot), G_i and Gk_i (only when non-zero). Seated knee: D and
    mgL_2 (mgd when the COM is not at L/2). Spherical knee: D, J and mgL_2 (or mgd). The names
    and numbers are those of :func:`limbsim.analysis.matrix_form.named_constants`; the definitions come
    from the SymPy derivation.
    """
    consts = named_constants(model)
    values: dict[Any, float] = {}
    symbols: dict[str, Any] = {}
    definitions: dict[Any, Any] = {}

    def sym(name: str, definition: Any) -> Any:
        s = sp.Symbol(name, real=True)
        symbols[name] = s
        values[s] = consts[name].value
        definitions[s] = definition
        return s

    if isinstance(model, SphericalKnee):
        dv = derive_spherical_knee(model.rigid)
        D = sym("D", dv.D)
        mgd = sym(gravity_name(model), dv.mgd)
        th = dv.q[0]
        sn, cs = sp.sin(th), sp.cos(th)
        tau = sp.Symbol("tau", real=True)
        if model.rigid:
            Ia = sym("I_a", dv.Ia)
            thd, phd, psd = dv.qd
            M = sp.Matrix([[D, 0, 0], [0, D * sn**2 + Ia * cs**2, Ia * cs], [0, Ia * cs, Ia]])
            V = sp.Matrix([-(D - Ia) * sn * cs * phd**2 + Ia * sn * phd * psd,
                           2 * (D - Ia) * sn * cs * thd * phd - Ia * sn * thd * psd,
                           -Ia * sn * thd * phd])
            G, Q = sp.Matrix([mgd * sn, 0, 0]), sp.Matrix([tau, 0, 0])
        else:
            J = sym("J", dv.J)
            thd, phd = dv.qd
            M = sp.Matrix([[D, 0], [0, J * sn**2]])
            V = sp.Matrix([-J * sn * cs * phd**2, 2 * J * sn * cs * thd * phd])
            G, Q = sp.Matrix([mgd * sn, 0]), sp.Matrix([tau, 0])
        return NamedEquations(q=dv.q, qd=dv.qd, qdd=dv.qdd, M=M, V=V, G=G, Q=Q, symbols=symbols,
                              values=values, definitions=definitions)

    n = model.n
    dc = derive_chain(n)
    q, qd = dc.q, dc.qd
    if n == 1:
        K = sp.Matrix([[sym("D", dc.A[0, 0])]])
        Bm = sp.zeros(1, 1)
        Gs = sp.Matrix([sym(gravity_name(model), dc.Gs[0])])
        Gk = sp.Matrix([sym("Gk1", dc.Gk[0]) if "Gk1" in consts else 0])
    else:
        K = sp.zeros(n, n)
        Bm = sp.zeros(n, n)
        Gs = sp.zeros(n, 1)
        Gk = sp.zeros(n, 1)
        for i in range(n):
            K[i, i] = sym(f"K{i + 1}{i + 1}", dc.A[i, i])
            for j in range(i + 1, n):
                K[i, j] = K[j, i] = sym(f"K{i + 1}{j + 1}", dc.A[i, j])
                if f"B{i + 1}{j + 1}" in consts:
                    Bm[i, j] = sym(f"B{i + 1}{j + 1}", dc.B[i, j])
                    Bm[j, i] = -Bm[i, j]
            Gs[i] = sym(f"G{i + 1}", dc.Gs[i])
            if f"Gk{i + 1}" in consts:
                Gk[i] = sym(f"Gk{i + 1}", dc.Gk[i])

    M, V, G = _closed_form(q, qd, K, Bm, Gs, Gk)
    Q = sp.Matrix(sp.symbols(f"Q1:{n + 1}", real=True))
    return NamedEquations(q=q, qd=qd, qdd=dc.qdd, M=M, V=V, G=G, Q=Q, symbols=symbols,
                          values=values, definitions=definitions)
