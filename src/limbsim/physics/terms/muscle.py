"""Electrical stimulation to joint torque: stimulus, recruitment, activation, Hill-type muscle.

Each stage is a small compiled function and a named model (equation, defaults with units and
reference below); the muscle term (:data:`TERM`) chains them for each muscle of a model:

    s(t) --recruitment--> u --activation dynamics--> a --Hill--> F = mu a Fmax f_L f_V + Fmax f_PE
    tau = direction * F * r(q)

Conventions: q is the clinical joint angle (knee flexion positive, rad). An extensor has
``direction = -1`` (its torque extends the knee: negative in flexion-positive terms), a flexor
``+1``; the moment arm r(q) > 0 is a magnitude. The fiber (rigid tendon, no pennation) shortens
in the direction its torque turns the joint: dl/dq = -direction rho r(q), so an extensor
lengthens with flexion and a flexor shortens, and the muscle's power tau qd is minus its force
times its lengthening speed (exactly, with rho = 1). Velocities are fiber velocities in m/s,
never the joint's angular velocity.

Models
------
Recruitment (s: normalized stimulus 0..1):
    ``tanh`` (the course): u = 0.5 tanh(15 (s - 0.5)) + 0.5 for s > 0, and u = 0 without a
    stimulus (s = 0), so that a muscle with its stimulation off is exactly passive.
    ``linear`` (Veltink et al. 1992, threshold-saturation): u = (s - s_thr)/(s_sat - s_thr),
    0 below threshold and 1 above saturation (the recruitment curve's own shape).
Activation dynamics (McLean et al. 2003 form, the course's tes procedure):
    da/dt = (u - a)(u/t_r + (1 - u)/t_f); course t_r = 100 ms, t_f = 150 ms (no published source;
    ~10x slower than physiological); ``opensim`` preset t_r = 10 ms, t_f = 40 ms (gait2392).
    ``degroote-2016`` (De Groote et al. 2016, Eq. 1-2, as OpenSim's DeGrooteFregly2016Muscle):
    da/dt = [(f + 1/2)/(t_a (1/2 + 3a/2)) + (1/2 + 3a/2)(1/2 - f)/t_d] (u - a),
    f = tanh(b (u - a))/2, t_a = 15 ms, t_d = 60 ms, smoothing b = 10.
Force-length f_L(l~), l~ = l/l_opt:
    ``parabola`` (the course): 1 - ((l~ - 1)/w)^2 for |l~ - 1| < w, else 0; w = 0.5.
    ``gaussian`` (Thelen 2003 style): exp(-(l~ - 1)^2/gamma), gamma = 0.5 (KshapeActive).
    ``geyer`` (Geyer & Herr 2010): exp(ln(0.05) |(l~ - 1)/w|^3), w = 0.56.
    ``degroote-2016`` (De Groote et al. 2016, J Biomech 44:2116 appendix; the published
    constants, as sympy.physics.biomechanics.FiberForceLengthActiveDeGroote2016.with_defaults):
    sum_{i=1..3} b1_i exp(-1/2 (l~ - b2_i)^2 / (b3_i + b4_i l~)^2) with
    (b1, b2, b3, b4) = (0.814, 1.06, 0.162, 0.0633), (0.433, 0.717, -0.0299, 0.2),
    (0.1, 1.0, 0.354, 0); ``degroote-fregly-2016``: the same curve with OpenSim 4.6's
    full-precision constants (DeGrooteFregly2016Muscle; exactly 1 at l~ = 1), see
    :data:`DEGROOTE_FL`.
Force-velocity f_V, ``force_velocity``:
    ``course``: of v the fiber shortening velocity (m/s), v_max > 0: shortening (v >= 0, the
    course's hyperbola) (v_max - v)/(v_max + K v), K = 2.5 (course), zero at and beyond v_max;
    lengthening (v < 0, Geyer & Herr 2010 eccentric branch, continuous at 0):
    N - (N - 1)(v_max + v)/(v_max - 7.56 K v), rising from 1 towards N = 1.5.
    ``degroote-2016`` / ``degroote-fregly-2016``: of the normalized lengthening velocity
    v~ = -v / v_max, d1 ln(d2 v~ + d3 + sqrt((d2 v~ + d3)^2 + 1)) + d4 with (d1, d2, d3, d4) =
    (-0.318, -8.149, -0.374, 0.886) (De Groote 2016, sympy's with_defaults) or OpenSim's
    (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912), see :data:`DEGROOTE_FV`; its
    inverse v~ = (sinh((f_V - d4)/d1) - d3)/d2 is :func:`force_velocity_inverse`.
Passive parallel element (optional), ``parallel_elastic_curve``:
    ``thelen`` (Thelen 2003): f_PE = (exp(k_PE (l~ - 1)/e0) - 1)/(exp(k_PE) - 1) for l~ > 1,
    k_PE = 4, e0 = 0.6; ``degroote-2016``: the same exponential at every l~ (negative below
    l~ = 1, as published and in sympy's FiberForceLengthPassiveDeGroote2016);
    ``degroote-fregly-2016``: OpenSim's, (exp(k_PE (l~ - 1)/e0) - O)/(exp(k_PE) - O) with
    O = exp(k_PE (0.2 - 1)/e0), zero at l~ = 0.2.
Moment arm r(q):
    ``constant``: r = r0 (course-style; default 0.04 m, patellar tendon order of magnitude);
    ``geyer``: r = r0 cos(phi - phi_max) with phi = pi - q the inner knee angle (Geyer & Herr
    2010 vasti: r0 = 0.06 m, phi_max = 165 deg, rho = 0.7);
    ``polynomial``: r = c0 + c1 q + c2 q^2 + c3 q^3 + c4 q^4 of the joint angle q (rad), m, a
    curve fitted to published moment arms (the named ones of
    :data:`limbsim.model.muscles.ARM_PRESETS`, with their sources).
    Fiber length l(q) = l_opt - direction rho integral_{q_opt}^{q} r(q') dq' (closed form for each),
    so that dl/dq = -direction rho r(q) exactly and the muscle's work is its energy account's.
Tendon, ``tendon``:
    ``rigid``: the fiber takes the whole path, l = l(q) above (no state).
    ``degroote-2016`` / ``degroote-fregly-2016`` (De Groote et al. 2016; the explicit form of
    OpenSim's DeGrooteFregly2016Muscle): the normalized tendon force f_T is a state. The tendon
    curve f_T = c1 exp(k_T (l~_T - c2)) - c3, l~_T = l_T/l_Ts, with (c1, c2, c3) = (0.2, 0.995,
    0.25) published (sympy's TendonForceLengthDeGroote2016) or (0.2, 1, 0.2) as OpenSim 4.6
    computes it (zero at the slack length), see :data:`DEGROOTE_TENDON`; k_T from the strain
    at Fmax (0.049): 33.94 or ln 6/0.049. The path is l_MT(q) = l(q) + l_Ts long and the fiber
    l_MT - l_T. The fiber's velocity v solves the force balance f_T = mu a f_L f_V(v/v_max) +
    f_PE + beta v/v_max (:func:`fiber_velocity_elastic`), and df_T/dt = k_T (f_T + c3) v_T/l_Ts
    with v_T = v_MT - v the tendon's lengthening. beta, the fiber damping (Millard et al. 2013,
    J Biomech Eng 135:021005; default 0.1 with an elastic tendon, 0 with a rigid one), keeps
    the balance solvable at a = 0; with beta = 0 (OpenSim's explicit mode) the activation must
    stay above zero. The run starts in OpenSim's equilibrium (:func:`tendon_equilibria`). The
    relaxed tendon's force relaxes at the rate k_T c3 v_max/(l_Ts beta): a fixed step must keep
    it within the method's stability interval (:meth:`Muscles.check_run`). The muscle's work
    is the fiber's: the joint's power plus the tendon's, whose strain energy
    (:func:`tendon_energy`) is stored in the energy account's U.
Fatigue (Riener & Veltink 1998 fitness, as implemented in cocofest):
    dmu/dt = (mu_min - mu) a/T_fat + (1 - mu)(1 - a)/T_rec; mu_min 0.2, T_fat 30 s, T_rec 50 s.
Closed-loop stimulation (PID on the joint angle, the classic FES control task):
    e = -direction (q - q_target) (rad: the error in the direction the muscle moves the joint,
    e = q - q_target for an extensor), s = kp e + ki int(e) + kd de/dt, limited to 0..1; the
    integral is held while s is saturated (anti-windup) and the saturation is recorded.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from limbsim._jit import njit
from limbsim.physics import elementary
from limbsim.physics.terms.base import WORK, State, Term

#: Columns of a muscle's row (``KernelModel.muscles``, one row per muscle).
(M_JOINT, M_DIR, M_FMAX, M_LOPT, M_VMAX, M_QOPT, M_FL_KIND, M_FL_WIDTH, M_FV_K, M_FV_N,
 M_ARM_KIND, M_R0, M_PHIMAX, M_RHO, M_REC_KIND, M_STHR, M_SSAT, M_TR, M_TF, M_PE_KIND, M_KPE,
 M_E0, M_FAT_ON, M_MUMIN, M_TFAT, M_TREC, M_FV_KIND, M_ACT_KIND, M_ACT_B, M_A0,
 M_ARM_C1, M_ARM_C2, M_ARM_C3, M_ARM_C4, M_TENDON_KIND, M_LTS, M_KT, M_BETA, M_TC1, M_TC2,
 M_TC3) = range(41)
MUSCLE_ROW = 41
#: The columns of an elastic tendon's curve: k_T, then the constants c1, c2, c3.
TENDON_SHAPE = (M_KT, M_TC1, M_TC2, M_TC3)
#: The columns of a moment arm's shape (:func:`moment_arm`): r0 (the polynomial's c0), Geyer's
#: phi_max, the polynomial's c1..c4.
ARM_SHAPE = (M_R0, M_PHIMAX, M_ARM_C1, M_ARM_C2, M_ARM_C3, M_ARM_C4)

#: Columns of a muscle's stimulation row (``KernelModel.stimulation``).
(S_KIND, S_AMP, S_ONSET, S_RISE, S_PLATEAU, S_FALL, S_TARGET, S_KP, S_KI, S_KD) = range(10)
STIM_ROW = 10

FL_KINDS = ("parabola", "gaussian", "geyer", "degroote-2016", "degroote-fregly-2016")
FV_KINDS = ("course", "degroote-2016", "degroote-fregly-2016")
#: Parallel elastic curves (kind 0: none).
PE_KINDS = ("none", "thelen", "degroote-2016", "degroote-fregly-2016")
ACTIVATION_KINDS = ("mclean", "degroote-2016")

#: De Groote et al. (2016) active force-length constants (b1, b2, b3, b4) of its three terms:
#: the published ones (sympy's ``with_defaults``) and OpenSim 4.6's (DeGrooteFregly2016Muscle.h).
DEGROOTE_FL = (
    ((0.814, 1.06, 0.162, 0.0633), (0.433, 0.717, -0.0299, 0.2), (0.1, 1.0, 0.354, 0.0)),
    ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
     (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
     (0.1, 1.0, 0.353553390593274, 0.0)))
#: De Groote et al. (2016) force-velocity constants (d1, d2, d3, d4): published, OpenSim 4.6's.
DEGROOTE_FV = ((-0.318, -8.149, -0.374, 0.886),
               (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912))
#: OpenSim's passive curve is zero at this normalized fiber length (its minimum).
DEGROOTE_FREGLY_MIN_LENGTH = 0.2
ARM_KINDS = ("constant", "geyer", "polynomial")
#: Tendon models (kind 0: rigid, no state; the others integrate the normalized tendon force).
TENDON_KINDS = ("rigid", "degroote-2016", "degroote-fregly-2016")
#: De Groote et al. (2016) tendon force-length constants (c1, c2, c3) of f_T = c1 exp(k_T (l~_T -
#: c2)) - c3 by kind: the published ones (sympy's TendonForceLengthDeGroote2016.with_defaults;
#: f_T(1) = -0.013, not quite slack at the slack length) and OpenSim 4.6's
#: (DeGrooteFregly2016Muscle, measured with calcTendonForceMultiplier to 1e-15: 0.2 (exp(k_T
#: (l~_T - 1)) - 1), zero at l~_T = 1). k_T follows from the strain at Fmax
#: (:func:`tendon_stiffness`).
DEGROOTE_TENDON = {1: (0.2, 0.995, 0.25), 2: (0.2, 1.0, 0.2)}
RECRUITMENT_KINDS = ("tanh", "linear")
STIM_KINDS = ("none", "step", "ramp", "trapezoid", "csv", "pid")
STIM_NONE, STIM_STEP, STIM_RAMP, STIM_TRAPEZOID, STIM_CSV, STIM_PID = range(6)
#: A batch's CSV series that differ per variant (``Batch.run(series=...)``): a single run reads
#: it as ``csv`` (its variant's own series); the lanes read each lane's own series.
STIM_SERIES = 6

_LN005 = np.log(0.05)


# Each stage has one compiled function per kind (``<stage>_<kind>``, inline, arithmetic and
# selects only: a loop over batch lanes that calls them vectorizes), and a dispatcher
# ``<stage>(kind, ...)`` that chooses among them at run time. The generated right-hand side
# calls the dispatchers where the kinds are run-time data (single runs: one compiled kernel
# serves every kind), and the kind's own function where the structure fixes them (the batch
# lanes, :meth:`Muscles.lane_key`). The dispatchers call De Groote's curves through the
# non-inline ``degroote_*`` (compiled once, not into every right-hand side).


@njit(inline="always")
def recruitment_tanh(s_thr, s_sat, s):  # type: ignore[no-untyped-def]
    """The course's 0.5 tanh(15 (s - 0.5)) + 0.5, as the identical logistic
    1 / (1 + exp(-30 (s - 0.5))) (one inline exp, exact at s = 0.5); u = 0 for s <= 0."""
    if s <= 0.0:  # a branch that skips the exp in a single run, a select in lanes
        return 0.0
    return 1.0 / (1.0 + elementary.exp(-30.0 * (s - 0.5)))


@njit(inline="always")
def recruitment_linear(s_thr, s_sat, s):  # type: ignore[no-untyped-def]
    """Veltink et al. (1992) threshold-saturation: (s - s_thr)/(s_sat - s_thr) in 0..1."""
    u = (s - s_thr) / (s_sat - s_thr)
    return 0.0 if s <= s_thr or s <= 0.0 else (1.0 if s >= s_sat else u)


@njit(inline="always")
def recruitment(kind, s_thr, s_sat, s):  # type: ignore[no-untyped-def]
    """u(s): ``tanh`` (course, kind 0) or ``linear`` threshold-saturation (Veltink 1992, kind 1).

    No stimulus recruits nothing: u(0) = 0 exactly (the tanh curve alone gives 3e-7 there)."""
    if kind == 0:
        return recruitment_tanh(s_thr, s_sat, s)
    return recruitment_linear(s_thr, s_sat, s)


@njit(inline="always")
def activation_mclean(u, a, per_t_r, per_t_f, b):  # type: ignore[no-untyped-def]
    """da/dt = (u - a)(u/t_r + (1 - u)/t_f), 1/s, of the rates per_t_r = 1/t_r, per_t_f = 1/t_f
    (``b`` unused): the batch lanes take the reciprocals once per run, since a vector division
    costs them as much as a dozen multiply-adds."""
    return (u - a) * (u * per_t_r + (1.0 - u) * per_t_f)


@njit(inline="always")
def activation_degroote_2016(u, a, per_t_a, per_t_d, b):  # type: ignore[no-untyped-def]
    """De Groote et al. (2016) activation dynamics da/dt (OpenSim's DeGrooteFregly2016Muscle),
    1/s, of per_t_a = 1/t_a and per_t_d = 1/t_d: f + 1/2 and 1/2 - f with f = tanh(b (u - a))/2
    are the logistic of 2 b (u - a) and its complement (:func:`limbsim.physics.elementary.logistic`)."""
    up, down = elementary.logistic(2.0 * b * (u - a))
    k = 0.5 + 1.5 * a
    return (up * per_t_a / k + k * down * per_t_d) * (u - a)


@njit()
def degroote_activation(u, a, per_t_a, per_t_d, b):  # type: ignore[no-untyped-def]
    """De Groote's activation dynamics; compiled once, called."""
    return activation_degroote_2016(u, a, per_t_a, per_t_d, b)


@njit(inline="always")
def activation(kind, u, a, per_t_r, per_t_f, b):  # type: ignore[no-untyped-def]
    """da/dt of McLean's (kind 0) or De Groote's (kind 1) activation dynamics, 1/s, of the
    reciprocals of the two time constants."""
    if kind == 0:
        return activation_mclean(u, a, per_t_r, per_t_f, b)
    return degroote_activation(u, a, per_t_r, per_t_f, b)


@njit(inline="always")
def force_length_parabola(width, l_norm):  # type: ignore[no-untyped-def]
    """The course's 1 - ((l~ - 1)/w)^2, zero beyond |l~ - 1| = w."""
    x = (l_norm - 1.0) / width
    return 1.0 - x * x if abs(x) < 1.0 else 0.0


@njit(inline="always")
def force_length_gaussian(width, l_norm):  # type: ignore[no-untyped-def]
    """Thelen (2003): exp(-(l~ - 1)^2/gamma), gamma = ``width``."""
    d = l_norm - 1.0
    return elementary.exp(-d * d / width)


@njit(inline="always")
def force_length_geyer(width, l_norm):  # type: ignore[no-untyped-def]
    """Geyer & Herr (2010): exp(ln(0.05) |(l~ - 1)/w|^3)."""
    x = abs((l_norm - 1.0) / width)
    return elementary.exp(_LN005 * x * x * x)


@njit(inline="always")
def _degroote_fl(l_norm, terms):  # type: ignore[no-untyped-def]
    (a1, a2, a3, a4), (b1, b2, b3, b4), (c1, c2, c3, c4) = terms
    wa = (l_norm - a2) / (a3 + a4 * l_norm)
    wb = (l_norm - b2) / (b3 + b4 * l_norm)
    wc = (l_norm - c2) / (c3 + c4 * l_norm)
    return (a1 * elementary.exp(-0.5 * wa * wa) + b1 * elementary.exp(-0.5 * wb * wb)
            + c1 * elementary.exp(-0.5 * wc * wc))


@njit(inline="always")
def force_length_degroote_2016(width, l_norm):  # type: ignore[no-untyped-def]
    """De Groote's three-term curve, the published constants (``width`` unused)."""
    return _degroote_fl(l_norm, DEGROOTE_FL[0])


@njit(inline="always")
def force_length_degroote_fregly_2016(width, l_norm):  # type: ignore[no-untyped-def]
    """De Groote's three-term curve, OpenSim 4.6's constants (``width`` unused)."""
    return _degroote_fl(l_norm, DEGROOTE_FL[1])


@njit()
def degroote_force_length(kind, l_norm):  # type: ignore[no-untyped-def]
    """De Groote's f_L, published (kind 3) or OpenSim's (4) constants; compiled once, called."""
    if kind == 3:
        return force_length_degroote_2016(0.0, l_norm)
    return force_length_degroote_fregly_2016(0.0, l_norm)


@njit(inline="always")
def force_length(kind, width, l_norm):  # type: ignore[no-untyped-def]
    """Active force-length factor f_L(l/l_opt): parabola (0), gaussian (1), geyer (2), or De
    Groote's three-term curve with the published (3) or OpenSim's (4) constants."""
    if kind == 0:
        return force_length_parabola(width, l_norm)
    if kind == 1:
        return force_length_gaussian(width, l_norm)
    if kind == 2:
        return force_length_geyer(width, l_norm)
    return degroote_force_length(kind, l_norm)


@njit(inline="always")
def force_velocity_course(v_short, v_max, k, n_ecc):  # type: ignore[no-untyped-def]
    """The course's hyperbola (v_max - v)/(v_max + K v) in shortening, zero at and beyond v_max,
    and Geyer's eccentric branch N - (N - 1)(v_max + v)/(v_max - 7.56 K v) in lengthening."""
    shortening = v_short >= 0.0
    # one division for both branches (a loop over lanes computes every branch it selects from)
    ratio = ((v_max - v_short if shortening else (n_ecc - 1.0) * (v_max + v_short))
             / (v_max + k * v_short if shortening else v_max - 7.56 * k * v_short))
    if shortening:
        return 0.0 if v_short >= v_max else ratio
    return n_ecc - ratio


@njit(inline="always")
def _degroote_fv(v_short, v_max, d):  # type: ignore[no-untyped-def]
    d1, d2, d3, d4 = d
    x = -d2 * v_short / v_max + d3
    return d1 * elementary.log(x + np.sqrt(x * x + 1.0)) + d4


@njit(inline="always")
def force_velocity_degroote_2016(v_short, v_max, k, n_ecc):  # type: ignore[no-untyped-def]
    """De Groote's curve of v~ = -v_short/v_max, the published constants (k, n_ecc unused)."""
    return _degroote_fv(v_short, v_max, DEGROOTE_FV[0])


@njit(inline="always")
def force_velocity_degroote_fregly_2016(v_short, v_max, k, n_ecc):  # type: ignore[no-untyped-def]
    """De Groote's curve of v~ = -v_short/v_max, OpenSim 4.6's constants (k, n_ecc unused)."""
    return _degroote_fv(v_short, v_max, DEGROOTE_FV[1])


@njit()
def degroote_force_velocity(kind, v_short, v_max):  # type: ignore[no-untyped-def]
    """De Groote's f_V, published (kind 1) or OpenSim's (2) constants; compiled once, called."""
    if kind == 1:
        return force_velocity_degroote_2016(v_short, v_max, 0.0, 0.0)
    return force_velocity_degroote_fregly_2016(v_short, v_max, 0.0, 0.0)


@njit(inline="always")
def force_velocity(kind, v_short, v_max, k, n_ecc):  # type: ignore[no-untyped-def]
    """Force-velocity factor f_V of the fiber shortening velocity v_short (m/s): the course's
    hyperbola with Geyer's eccentric branch (0), or De Groote's of v~ = -v_short/v_max with the
    published (1) or OpenSim's (2) constants."""
    if kind == 0:
        return force_velocity_course(v_short, v_max, k, n_ecc)
    return degroote_force_velocity(kind, v_short, v_max)


def force_velocity_inverse(kind: int, f_v: float) -> float:
    """v~ (normalized lengthening velocity) at which De Groote's f_V (kind 1 or 2) equals f_v."""
    d1, d2, d3, d4 = DEGROOTE_FV[int(kind) - 1]
    return float((np.sinh((f_v - d4) / d1) - d3) / d2)


@njit(inline="always")
def parallel_elastic_none(k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    return 0.0


@njit(inline="always")
def parallel_elastic_thelen(k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """Thelen (2003): (exp(k_PE (l~ - 1)/e0) - 1)/(exp(k_PE) - 1), zero below l~ = 1."""
    if l_norm <= 1.0:
        return 0.0
    return parallel_elastic_degroote_2016(k_pe, e0, l_norm)


@njit(inline="always")
def parallel_elastic_degroote_2016(k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """De Groote's published exponential, at every length (negative below l~ = 1)."""
    return (elementary.exp(k_pe * (l_norm - 1.0) / e0) - 1.0) / (elementary.exp(k_pe) - 1.0)


@njit(inline="always")
def parallel_elastic_degroote_fregly_2016(k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """OpenSim's, offset to zero at l~ = 0.2."""
    offset = elementary.exp(k_pe * (DEGROOTE_FREGLY_MIN_LENGTH - 1.0) / e0)
    return (elementary.exp(k_pe * (l_norm - 1.0) / e0) - offset) / (elementary.exp(k_pe) - offset)


@njit()
def degroote_parallel_elastic(kind, k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """De Groote's f_PE, published (kind 2) or OpenSim's (3); compiled once, called."""
    if kind == 2:
        return parallel_elastic_degroote_2016(k_pe, e0, l_norm)
    return parallel_elastic_degroote_fregly_2016(k_pe, e0, l_norm)


@njit(inline="always")
def parallel_elastic(kind, k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """Passive parallel force / Fmax: none (0), Thelen (2003, 1), zero below optimal length; De
    Groote's published exponential (2) at every length; OpenSim's (3), zero at l~ = 0.2."""
    if kind == 0:
        return 0.0
    if kind == 1:
        return parallel_elastic_thelen(k_pe, e0, l_norm)
    return degroote_parallel_elastic(kind, k_pe, e0, l_norm)


@njit(inline="always")
def moment_arm_constant(shape, q):  # type: ignore[no-untyped-def]
    """r0 (``shape``: the columns :data:`ARM_SHAPE` of the muscle's row)."""
    return shape[0]


@njit(inline="always")
def moment_arm_geyer(shape, q):  # type: ignore[no-untyped-def]
    """Geyer & Herr (2010): r0 cos(pi - q - phi_max)."""
    return shape[0] * elementary.sincos_bounded(np.pi - q - shape[1])[1]


@njit(inline="always")
def moment_arm_polynomial(shape, q):  # type: ignore[no-untyped-def]
    """c0 + c1 q + c2 q^2 + c3 q^3 + c4 q^4 (Horner), q the joint angle in rad."""
    r0, _, c1, c2, c3, c4 = shape
    return r0 + q * (c1 + q * (c2 + q * (c3 + q * c4)))


@njit(inline="always")
def moment_arm(kind, shape, q):  # type: ignore[no-untyped-def]
    """r(q), m: constant (0), Geyer's r0 cos(pi - q - phi_max) (1) or a polynomial in q (2), of
    the shape (r0, phi_max, c1, c2, c3, c4) (:data:`ARM_SHAPE`)."""
    if kind == 0:
        return moment_arm_constant(shape, q)
    if kind == 1:
        return moment_arm_geyer(shape, q)
    return moment_arm_polynomial(shape, q)


@njit(inline="always")
def fiber_length_constant(direction, shape, rho, l_opt, q_opt, q):  # type: ignore[no-untyped-def]
    """l(q) = l_opt - direction rho r0 (q - q_opt), m."""
    return l_opt - direction * rho * (shape[0] * (q - q_opt))


@njit(inline="always")
def fiber_length_geyer(direction, shape, rho, l_opt, q_opt, q):  # type: ignore[no-untyped-def]
    """l(q) = l_opt - direction rho r0 (sin(pi - q_opt - phi_max) - sin(pi - q - phi_max)), m."""
    r0, phi_max = shape[0], shape[1]
    swept = r0 * (elementary.sincos_bounded(np.pi - q_opt - phi_max)[0]
                  - elementary.sincos_bounded(np.pi - q - phi_max)[0])
    return l_opt - direction * rho * swept


@njit(inline="always")
def _polynomial_integral(shape, q):  # type: ignore[no-untyped-def]
    r0, _, c1, c2, c3, c4 = shape
    return q * (r0 + q * (c1 / 2.0 + q * (c2 / 3.0 + q * (c3 / 4.0 + q * (c4 / 5.0)))))


@njit(inline="always")
def fiber_length_polynomial(direction, shape, rho, l_opt, q_opt, q):  # type: ignore[no-untyped-def]
    """l(q) = l_opt - direction rho (P(q) - P(q_opt)), P the integral of the polynomial r, m."""
    swept = _polynomial_integral(shape, q) - _polynomial_integral(shape, q_opt)
    return l_opt - direction * rho * swept


@njit(inline="always")
def fiber_length(kind, direction, shape, rho, l_opt, q_opt, q):  # type: ignore[no-untyped-def]
    """l(q) = l_opt - direction rho integral_{q_opt}^{q} r dq', m (rigid tendon)."""
    if kind == 0:
        return fiber_length_constant(direction, shape, rho, l_opt, q_opt, q)
    if kind == 1:
        return fiber_length_geyer(direction, shape, rho, l_opt, q_opt, q)
    return fiber_length_polynomial(direction, shape, rho, l_opt, q_opt, q)


def tendon_stiffness(kind: int, strain: float) -> float:
    """k_T of De Groote's tendon curve of ``kind`` that makes f_T = 1 at tendon strain
    ``strain`` (l~_T = 1 + strain): ln((1 + c3)/c1)/(1 + strain - c2); 33.94 with the published
    constants at 0.049 (sympy's, and OpenSim's default strain), ln 6/0.049 = 36.57 with OpenSim
    4.6's."""
    c1, c2, c3 = DEGROOTE_TENDON[kind]
    return float(np.log((1.0 + c3) / c1) / (1.0 + strain - c2))


@njit(inline="always")
def tendon_length(f_t, shape):  # type: ignore[no-untyped-def]
    """l~_T = l_T/l_Ts at normalized tendon force f_T, ``shape`` = (k_T, c1, c2, c3)
    (:data:`TENDON_SHAPE`): the curve's inverse c2 + ln((f_T + c3)/c1)/k_T."""
    k_t, c1, c2, c3 = shape
    return c2 + elementary.log((f_t + c3) / c1) / k_t


@njit(inline="always")
def tendon_energy(f_t, l_t, shape):  # type: ignore[no-untyped-def]
    """The tendon's strain energy per (Fmax l_Ts), from its force-free length l~_0 = c2 +
    ln(c3/c1)/k_T to l~_T: the integral of f_T, f_T/k_T - c3 (l~_T - l~_0)."""
    k_t, c1, c2, c3 = shape
    return f_t / k_t - c3 * (l_t - c2 - np.log(c3 / c1) / k_t)


@njit(inline="always")
def _newton_step(z, p, q, c):  # type: ignore[no-untyped-def]
    """One Newton step on P z + Q sinh z = c."""
    ez = elementary.exp(z)
    iz = 1.0 / ez
    return z - (p * z + q * 0.5 * (ez - iz) - c) / (p + q * 0.5 * (ez + iz))


@njit(inline="always")
def _elastic_velocity(d, active, beta, rhs):  # type: ignore[no-untyped-def]
    d1, d2, d3, d4 = d
    # active f_V(v~) + beta v~ = rhs in z = asinh(d2 v~ + d3): P z + Q sinh z = c, P, Q >= 0
    p, q = -active * d1, -beta / d2
    c = active * d4 + q * d3 - rhs
    # the start is an upper bound of |z| (phi is odd, increasing, convex for z > 0: Newton from
    # it approaches the root from outside, quadratically); asinh(w) <= ln(2 w + 1)
    size = abs(c)
    floor = max(q, 1e-300)
    bound = min(size / (p + q), elementary.log(2.0 * size + floor) - elementary.log(floor))
    z = bound if c >= 0.0 else -bound
    # written out, not a loop: a loop inside the loop over lanes keeps that one from vectorizing
    # (measured: 750 ns per sim-step in a 10,000-variant batch, as the scalar kernel)
    z = _newton_step(z, p, q, c)
    z = _newton_step(z, p, q, c)
    z = _newton_step(z, p, q, c)
    z = _newton_step(z, p, q, c)
    z = _newton_step(z, p, q, c)
    z = _newton_step(z, p, q, c)
    ez = elementary.exp(z)
    return (0.5 * (ez - 1.0 / ez) - d3) / d2, d1 * z + d4


@njit(inline="always")
def fiber_velocity_elastic(kind, active, beta, rhs):  # type: ignore[no-untyped-def]
    """(v~, f_V(v~)): the normalized lengthening velocity v~ (v/v_max) at which the fiber's
    force equals the tendon's, for an elastic tendon, and its force-velocity factor:
    active f_V(v~) + beta v~ = rhs, where active = mu a f_L, rhs = f_T - f_PE and f_V is De
    Groote's curve with the published (kind 1) or OpenSim's (2) constants.

    With beta = 0 it is f_V's inverse (OpenSim's explicit mode; it needs active > 0); with
    beta > 0 (Millard et al. 2013's damped equilibrium) it exists at every activation, a = 0
    included. Newton in z = asinh(d2 v~ + d3) from an upper bound, six steps written out
    (branch-free for the lanes): they reach the root to 1.4e-15 (relative) over 200,000 random
    |c| < 1e5, 1e-8 < P < 1, 1e-6 < Q < 0.3 (five steps: 1.6e-8). With beta = 0 and no
    active force (a = 0, or f_L = 0 outside a parabola's width) there is no root: the result
    is not finite and the run stops as diverged."""
    if kind == 1:
        return _elastic_velocity(DEGROOTE_FV[0], active, beta, rhs)
    return _elastic_velocity(DEGROOTE_FV[1], active, beta, rhs)


@njit(inline="always")
def _tendon_residual(r, rigid, fv, damping, f_t):  # type: ignore[no-untyped-def]
    """f_T minus the fiber's force (/Fmax) at tendon force f_T, of muscle row r."""
    shape = (r[M_KT], r[M_TC1], r[M_TC2], r[M_TC3])
    length = rigid + r[M_LTS] * (1.0 - tendon_length(f_t, shape))
    ln = length / r[M_LOPT]
    fl = force_length(r[M_FL_KIND], r[M_FL_WIDTH], ln)
    return f_t - (r[M_A0] * fl * fv + parallel_elastic(r[M_PE_KIND], r[M_KPE], r[M_E0], ln)
                  + damping)


@njit()
def tendon_equilibria(rows, q, qd):  # type: ignore[no-untyped-def]
    """The normalized tendon force of each muscle row (N, MUSCLE_ROW) at its joint's angle q and
    velocity qd (N,) at which the fiber's force balances the tendon's while the tendon keeps its
    length, the whole path's velocity in the fiber (OpenSim's computeInitialFiberEquilibrium of
    DeGrooteFregly2016Muscle), by bisection over -c3 < f_T <= 5 to the last bit; NaN where
    that range holds no balance."""
    out = np.empty(rows.shape[0])
    for i in range(rows.shape[0]):
        r = rows[i]
        shape = (r[M_R0], r[M_PHIMAX], r[M_ARM_C1], r[M_ARM_C2], r[M_ARM_C3], r[M_ARM_C4])
        arm = moment_arm(r[M_ARM_KIND], shape, q[i])
        rigid = fiber_length(r[M_ARM_KIND], r[M_DIR], shape, r[M_RHO], r[M_LOPT], r[M_QOPT],
                             q[i])
        v_short = r[M_DIR] * r[M_RHO] * arm * qd[i]
        fv = force_velocity(r[M_FV_KIND], v_short, r[M_VMAX], r[M_FV_K], r[M_FV_N])
        damping = -r[M_BETA] * v_short / r[M_VMAX]

        lo, hi = -r[M_TC3] * (1.0 - 1e-12), 5.0
        r_lo = _tendon_residual(r, rigid, fv, damping, lo)
        r_hi = _tendon_residual(r, rigid, fv, damping, hi)
        if not (r_lo <= 0.0 <= r_hi):
            out[i] = np.nan
            continue
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            if _tendon_residual(r, rigid, fv, damping, mid) <= 0.0:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)
    return out


def arm_shape(row: np.ndarray) -> tuple[float, ...]:
    """The shape (:data:`ARM_SHAPE`) of a muscle's row, as :func:`moment_arm` takes it."""
    return tuple(float(row[c]) for c in ARM_SHAPE)


@njit(inline="always")
def fitness_rate(mu, a, mu_min, t_fat, t_rec):  # type: ignore[no-untyped-def]
    """dmu/dt of the Riener & Veltink (1998) fitness state, 1/s."""
    return (mu_min - mu) * a / t_fat + (1.0 - mu) * (1.0 - a) / t_rec


@njit(inline="always")
def stimulus(kind, amp, onset, rise, plateau, fall, target, kp, ki, kd, per_rise, per_fall, csv,
             direction, q, qd, e_int, t):  # type: ignore[no-untyped-def]
    """s(t) of a muscle's stimulation (row ``S_*``, then 1/rise and 1/fall; ``csv`` is its
    series at t, by :func:`interpolate`): step, ramp, trapezoid (onset, rise, plateau, fall),
    the CSV series, or PID on the joint angle q (rad) limited to 0..1 with anti-windup. Returns
    (s, the command before the limit, the rate of the PID integral, the PID error e)."""
    if kind == STIM_PID:
        # the error in the direction the muscle moves the joint: an extensor (direction -1) is
        # stimulated when the joint is flexed past the target, a flexor when it is short of it
        err = -direction * (q - target)
        command = kp * err + ki * e_int + kd * (-direction * qd)
        winding = (command > 1.0 and err > 0.0) or (command < 0.0 and err < 0.0)
        return min(max(command, 0.0), 1.0), command, (0.0 if winding else err), err
    if kind == STIM_STEP:
        s = amp if t >= onset else 0.0
    elif kind == STIM_RAMP:
        s = 0.0 if t <= onset else (amp if t >= onset + rise else amp * (t - onset) * per_rise)
    elif kind == STIM_TRAPEZOID:
        # the rising and falling edges by one product (a loop over lanes computes every
        # branch it selects from)
        rising = t < onset + rise
        ratio = ((amp * (t - onset) if rising else t - onset - rise - plateau)
                 * (per_rise if rising else per_fall))
        if t <= onset:
            s = 0.0
        elif rising:
            s = ratio
        elif t <= onset + rise + plateau:
            s = amp
        elif t < onset + rise + plateau + fall:
            s = amp * (1.0 - ratio)
        else:
            s = 0.0
    elif kind == STIM_CSV or kind == STIM_SERIES:
        s = csv
    else:
        s = 0.0
    return s, s, 0.0, 0.0


@njit()
def stimulus_call(kind, amp, onset, rise, plateau, fall, target, kp, ki, kd, per_rise, per_fall,
                  csv, direction, q, qd, e_int, t):  # type: ignore[no-untyped-def]
    """:func:`stimulus` compiled once and called, for the single runs' run-time kinds (inlined
    for every profile into every right-hand side, it cost a two-muscle model a quarter more
    compile time)."""
    return stimulus(kind, amp, onset, rise, plateau, fall, target, kp, ki, kd, per_rise, per_fall,
                    csv, direction, q, qd, e_int, t)


@njit(inline="always")
def bracket(xs, x):  # type: ignore[no-untyped-def]
    """(lo, hi, w) with which ys[lo] + w (ys[hi] - ys[lo]) interpolates linearly in increasing
    ``xs`` at x, held at the ends (lo = hi, w = 0); no allocation. The lanes take it once for all
    lanes of a per-variant series (:data:`STIM_SERIES`)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return 0, 0, 0.0
    if x >= xs[n - 1]:
        return n - 1, n - 1, 0.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo, hi, (x - xs[lo]) / (xs[hi] - xs[lo])


@njit(inline="always")
def interpolate(xs, ys, x):  # type: ignore[no-untyped-def]
    """Linear interpolation of ``ys`` in increasing ``xs`` at x (:func:`bracket`)."""
    lo, hi, w = bracket(xs, x)
    return ys[lo] + w * (ys[hi] - ys[lo])


#: Each stage: (its name, the muscle row's column of its kind, the kinds' names in the order
#: of its dispatcher); the function of a kind is ``<stage>_<kind>`` (:func:`kind_function`).
STAGES = (
    ("recruitment", M_REC_KIND, RECRUITMENT_KINDS),
    ("activation", M_ACT_KIND, ACTIVATION_KINDS),
    ("moment_arm", M_ARM_KIND, ARM_KINDS),
    ("fiber_length", M_ARM_KIND, ARM_KINDS),
    ("force_length", M_FL_KIND, FL_KINDS),
    ("force_velocity", M_FV_KIND, FV_KINDS),
    ("parallel_elastic", M_PE_KIND, PE_KINDS),
)


def kind_function(stage: str, kind: int) -> str:
    """The name of the compiled function of ``stage`` for its ``kind``-th kind."""
    names = dict((s, k) for s, _, k in STAGES)[stage]
    return f"{stage}_{names[int(kind)].replace('-', '_')}"


#: Signals of each muscle (columns; a model with several muscles prefixes them with the
#: muscle's name), in the order :meth:`Muscles.emit` computes them.
SIGNALS = ("stimulus", "stimulus_command", "recruitment_u", "activation_a", "fitness_mu",
           "fiber_length_m", "fiber_length_norm", "fiber_shortening_velocity_m_s",
           "force_length_factor", "force_velocity_factor", "parallel_elastic_factor",
           "moment_arm_m", "muscle_force_n", "stimulus_saturated", "pid_error_rad")


#: The signals of a muscle with an elastic tendon, after :data:`SIGNALS`.
TENDON_SIGNALS = ("tendon_force_norm", "tendon_length_m", "tendon_lengthening_velocity_m_s")


def emit_elastic_fiber(g: Any, k: int, v: str, f_t: str, mu: str, a: str, qd: str,
                       kinds: Any) -> None:
    """The lines of muscle k's fiber on an elastic tendon (De Groote et al. 2016, the explicit
    form of OpenSim's DeGrooteFregly2016Muscle): from the normalized tendon force ``f_t`` (its
    state) the tendon length, then the fiber's (``{v}len``: the rigid-tendon fiber length
    holds the path's length l_MT - l_Ts), its velocity from the force balance
    (:func:`fiber_velocity_elastic`) and the tendon force's rate, df_T/dt = k_T (f_T + c3)
    v_T / l_Ts, v_T = v_MT - v_M the tendon's lengthening velocity. ``kinds``: the stages'
    kinds where the structure fixes them (the lanes), else None."""

    def mp(column: int, per: bool = False) -> str:
        return g.muscle_par(k, column, per)

    def call(stage: str, args: str) -> str:
        at = [s for s, _, _ in STAGES].index(stage)
        if kinds is None:
            return f"muscle.{stage}({mp(STAGES[at][1])}, {args})"
        return f"muscle.{kind_function(stage, kinds[at])}({args})"

    fv_kind = mp(M_FV_KIND) if kinds is None else str(kinds[[s for s, _, _ in STAGES].index(
        "force_velocity")])
    g.line(f"{v}ft = {f_t}")
    shape = f"({', '.join(mp(c) for c in TENDON_SHAPE)})"
    g.line(f"{v}lt = {mp(M_LTS)} * muscle.tendon_length({v}ft, {shape})")
    g.line(f"{v}len = {v}len + {mp(M_LTS)} - {v}lt")
    g.line(f"{v}ln = {v}len * {mp(M_LOPT, per=True)}")
    g.line(f"{v}fl = {call('force_length', f'{mp(M_FL_WIDTH)}, {v}ln')}")
    g.line(f"{v}fpe = {call('parallel_elastic', f'{mp(M_KPE)}, {mp(M_E0)}, {v}ln')}")
    g.line(f"{v}vn, {v}fv = muscle.fiber_velocity_elastic({fv_kind}, {mu} * {a} * {v}fl, "
           f"{mp(M_BETA)}, {v}ft - {v}fpe)")
    g.line(f"{v}vs = -{v}vn * {mp(M_VMAX)}")
    # the path lengthens at -direction rho r qd; what the fiber does not take, the tendon does
    g.line(f"{v}vt = {v}vs - {mp(M_DIR)} * {mp(M_RHO)} * {v}arm * {qd}")
    g.line(f"{v}force = {mp(M_FMAX)} * {v}ft")
    g.line(f"{v}dft = {mp(M_KT)} * ({v}ft + {mp(M_TC3)}) * {v}vt * "
           f"{mp(M_LTS, per=True)}")


class Muscles(Term):
    """Every stimulated muscle of a model, one parameter and stimulation row each.

    Structure key: the joint index of each muscle, in order; for the batch lanes
    (:meth:`lane_key`) each with its kinds of every stage (:data:`STAGES`), whose own functions
    the code then calls instead of the dispatchers. Each muscle integrates its activation, its
    fitness and (for a PID stimulus) the integral of the angle error; their torques add into
    ``<joint>_muscle_torque_n_m`` and their power into ``muscle_work_j``."""

    name = "muscle"
    order = 40
    scope = "muscle"
    energy = ("muscle_work_j", WORK, "work of the muscles")
    moments = (("muscle_torque_n_m", "muscle"),)
    example = {"muscles": [{"name": "quadriceps", "joint": "knee", "fatigue": True,
                            "stimulation": {"profile": "step", "amplitude": 0.6, "onset_s": 0.1}},
                           {"name": "hamstrings", "joint": "knee", "direction": 1,
                            "fmax_n": 900.0, "optimal_angle_deg": 80.0,
                            "stimulation": {"profile": "ramp", "amplitude": 0.5, "rise_s": 0.5}}]}

    def present(self, rows: np.ndarray) -> Any:
        """Every muscle row is a muscle (its index is its place in the compiled tables): its
        entry (joint, tendon kind), which every variant of a batch shares."""
        entries = []
        for k in range(rows.shape[1]):
            joints = set(rows[:, k, M_JOINT].astype(int).tolist())
            if len(joints) > 1:
                raise ValueError(f"a batch's muscle {k} spans one joint; got joints {sorted(joints)}")
            # the elastic tendons share code (their curves' constants are row data)
            elastic = set((rows[:, k, M_TENDON_KIND] != 0).tolist())
            if len(elastic) > 1:
                raise ValueError(f"muscles.{k}.tendon: the same kind of tendon, rigid or elastic, "
                                 "in every variant of a batch (its state is the structure's)")
            entries.append((joints.pop(), int(elastic.pop())))
        return tuple(entries) or None

    def lane_key(self, key: Any, rows: np.ndarray) -> Any:
        """Each muscle's entry with its kinds (of every stage in :data:`STAGES`, then whether
        it fatigues and its stimulus profile), where every variant has the same: a loop over
        lanes cannot call a curve per lane, and computes every branch it selects from. Else
        ``key`` (no lanes form). ``rows``: (N, m, MUSCLE_ROW + STIM_ROW), each muscle's row
        followed by its stimulation row."""
        columns = [column for _, column, _ in STAGES] + [M_FAT_ON, MUSCLE_ROW + S_KIND]
        kinds = rows[:, :, columns]
        if not np.all(kinds == kinds[:1]):
            return key
        return tuple((j, t, tuple(int(v) for v in kinds[0, k])) for k, (j, t) in enumerate(key))

    def has_lanes(self, key: Any) -> bool:
        return all(len(entry) == 3 for entry in key)

    def tag(self, key: Any) -> str:
        return "".join(f"{e[0] + 1}" + (f"t{e[1]}" if e[1] else "")
                       + (f"k{''.join(map(str, e[2]))}" if len(e) == 3 else "") for e in key)

    def states(self, key: Any) -> tuple[State, ...]:
        """Per muscle its activation, fitness and PID integral, and with an elastic tendon its
        normalized tendon force (initially in equilibrium: :func:`tendon_equilibria`)."""
        return tuple(s for k, entry in enumerate(key) for s in (
            State(f"muscle{k}_activation", "", 0.0), State(f"muscle{k}_fitness", "", 1.0),
            State(f"muscle{k}_pid_integral_rad_times_s", "rad s", 0.0))
            + ((State(f"muscle{k}_tendon_force_norm", "", 0.0),) if entry[1] else ()))

    @staticmethod
    def _offsets(key: Any) -> list[int]:
        """The index of each muscle's first own state."""
        offsets, at = [], 0
        for entry in key:
            offsets.append(at)
            at += 4 if entry[1] else 3
        return offsets

    def emit(self, g: Any, key: Any) -> None:
        names = [s for s, _, _ in STAGES]
        offsets = self._offsets(key)
        for k, entry in enumerate(key):
            j, tendon, kinds = entry if len(entry) == 3 else (*entry, None)
            first = offsets[k]
            a, mu, e = (g.state(self, first + i) for i in range(3))
            q, qd = g.q(j), g.qd(j)
            v = f"mus{k}_"  # this muscle's locals

            def mp(*columns: int, k: int = k) -> str:
                return ", ".join(g.muscle_par(k, c) for c in columns)

            def call(stage: str, args: str, kinds: Any = kinds) -> str:
                at = names.index(stage)
                if kinds is None:  # the kind is run-time data: the dispatcher
                    return f"muscle.{stage}({mp(STAGES[at][1])}, {args})"
                return f"muscle.{kind_function(stage, kinds[at])}({args})"

            # the CSV series at the stimulus time: the model's (the variant's own in a batch's
            # single runs); in the lanes one series for all lanes, or each lane's own
            # (STIM_SERIES: lane l's point i at [k, i LANES + l]) at indices taken once
            series = f"muscle.interpolate(km.series_t[{k}], km.series_s[{k}], {g.stimulus_time})"
            if kinds is None:
                fatigues, profile = f"{mp(M_FAT_ON)} != 0.0", g.stim_par(k, S_KIND)
                g.line(f"{v}csv = {series} if {profile} == {STIM_CSV} or {profile} == "
                       f"{STIM_SERIES} else 0.0")
            else:
                fatigues, profile = str(bool(kinds[-2])), str(kinds[-1])
                if kinds[-1] == STIM_CSV:
                    g.prologue(f"{v}csv = {series}")
                elif kinds[-1] == STIM_SERIES:
                    g.prologue(f"{v}lo, {v}hi, {v}w = muscle.bracket(km.series_t[{k}], "
                               f"{g.stimulus_time})")
                    lo, hi = g.series_point(k, f"{v}lo"), g.series_point(k, f"{v}hi")
                    g.line(f"{v}csv = {lo} + {v}w * ({hi} - {lo})")
                else:
                    g.line(f"{v}csv = 0.0")
            stim = ", ".join([profile] + [g.stim_par(k, c) for c in range(1, STIM_ROW)]
                             + [g.stim_par(k, c, per=True) for c in (S_RISE, S_FALL)])
            call_stimulus = "stimulus_call" if kinds is None else "stimulus"
            g.line(f"{v}stim, {v}cmd, {v}dpid, {v}err = muscle.{call_stimulus}({stim}, {v}csv, "
                   f"{mp(M_DIR)}, {q}, {qd}, {e}, {g.stimulus_time})")
            g.line(f"{v}u = {call('recruitment', f'{mp(M_STHR, M_SSAT)}, {v}stim')}")
            rates = ", ".join(g.muscle_par(k, c, per=True) for c in (M_TR, M_TF))
            g.line(f"{v}da = {call('activation', f'{v}u, {a}, {rates}, {mp(M_ACT_B)}')}")
            if kinds is None or kinds[-2]:
                g.line(f"{v}dmu = muscle.fitness_rate({mu}, {a}, "
                       f"{mp(M_MUMIN, M_TFAT, M_TREC)}) if {fatigues} else 0.0")
            shape = f"({mp(*ARM_SHAPE)})"
            g.line(f"{v}arm = {call('moment_arm', f'{shape}, {q}')}")
            length = f"{mp(M_DIR)}, {shape}, {mp(M_RHO, M_LOPT, M_QOPT)}, {q}"
            g.line(f"{v}len = {call('fiber_length', length)}")
            if tendon:
                emit_elastic_fiber(g, k, v, g.state(self, first + 3), mu, a, qd, kinds)
                g.rate(self, first + 3, f"{v}dft")
            else:
                g.line(f"{v}ln = {v}len * {g.muscle_par(k, M_LOPT, per=True)}")
                g.line(f"{v}vs = {mp(M_DIR)} * {mp(M_RHO)} * {v}arm * {qd}")
                g.line(f"{v}fl = {call('force_length', f'{mp(M_FL_WIDTH)}, {v}ln')}")
                g.line(f"{v}fv = {call('force_velocity', f'{v}vs, {mp(M_VMAX, M_FV_K, M_FV_N)}')}")
                g.line(f"{v}fpe = {call('parallel_elastic', f'{mp(M_KPE, M_E0)}, {v}ln')}")
                # fiber damping beta v~ (Millard et al. 2013), v~ the lengthening velocity / v_max
                damping = (f"{mp(M_BETA)} * {v}vs * {g.muscle_par(k, M_VMAX, per=True)}")
                g.line(f"{v}force = {mp(M_FMAX)} * ({mu} * {a} * {v}fl * {v}fv + {v}fpe"
                       f" - {damping})")
            g.line(f"{v}tm = {mp(M_DIR)} * {v}force * {v}arm")
            g.rate(self, first, f"{v}da")
            # literal zeros where the kinds fix them: the lanes then leave those states alone
            still_fitness = kinds is not None and not kinds[-2]
            still_integral = kinds is not None and kinds[-1] != STIM_PID
            g.rate(self, first + 1, "0.0" if still_fitness else f"{v}dmu")
            g.rate(self, first + 2, "0.0" if still_integral else f"{v}dpid")
            g.torque(j, f"{v}tm")
            # the joint's power, and with an elastic tendon the tendon's (its strain energy is
            # stored, :meth:`stored_energy`): the work of the fiber
            g.power(self, f"{v}tm * {qd}" + (f" + {v}force * {v}vt" if tendon else ""))
            values = [f"{v}stim", f"{v}cmd", f"{v}u", a, mu] + [
                v + name for name in ("len", "ln", "vs", "fl", "fv", "fpe", "arm", "force")] + [
                f"1.0 if {v}stim != {v}cmd else 0.0", f"{v}err"]
            for name, value in zip(SIGNALS, values, strict=True):
                g.signal(k, name, value, scope="muscle")
            if tendon:
                for name, value in zip(TENDON_SIGNALS, (f"{v}ft", f"{v}lt", f"{v}vt"),
                                       strict=True):
                    g.signal(k, name, value, scope="muscle")
        joints = [e[0] for e in key]
        for j in sorted(set(joints)):
            g.signal(j, "muscle_torque_n_m",
                     " + ".join(f"mus{k}_tm" for k, i in enumerate(joints) if i == j))

    def check_run(self, rows: np.ndarray, joints: tuple[str, ...], solver: str,
                  dt: float) -> None:
        """Refuse an elastic tendon too stiff for a fixed step: ``rows`` (N, m, MUSCLE_ROW),
        ``joints`` here the muscles' names. Relaxed (a = 0, f_T ~ 0, no passive fiber force),
        the tendon force's rate falls by lambda = k_T c3 v_max / (l_Ts beta) per unit of
        force; the step must keep lambda dt within the method's stability interval. This is
        necessary, not sufficient: a tendon under load (lambda grows with f_T + c3) or a
        fiber stretched into its passive curve is stiffer, and a run that goes unstable there
        stops as diverged (the run's own check)."""
        from limbsim.errors import InputError
        from limbsim.physics.methods import STABLE_LAMBDA_DT

        limit = STABLE_LAMBDA_DT.get(solver)
        if limit is None:
            return
        for k, name in enumerate(joints):
            r = rows[:, k, :]
            elastic = (r[:, M_TENDON_KIND] != 0) & (r[:, M_BETA] > 0.0)
            if not elastic.any():
                continue
            rate = r[:, M_KT] * r[:, M_TC3] * r[:, M_VMAX] / r[:, M_LTS]  # times beta: lambda
            need = np.where(elastic, rate * dt / limit, 0.0)
            worst = int(np.argmax(need - r[:, M_BETA]))
            if need[worst] > r[worst, M_BETA]:
                step = limit * r[worst, M_BETA] / rate[worst]
                allowed = (f">= {need[worst]:.3g} with this elastic tendon at dt = {dt:g} s "
                           f"({solver})" if need[worst] <= 1.0 else
                           f"none up to 1 with this elastic tendon at dt = {dt:g} s ({solver})")
                raise InputError(f"{name}.fiber_damping", float(r[worst, M_BETA]), allowed,
                                 f"or a step of at most {step:.3g} s: the relaxed tendon's "
                                 "force would oscillate and diverge")

    def stored_energy(self, g: Any, key: Any) -> list[str]:
        """The strain energy of each elastic tendon, Fmax l_Ts times the integral of f_T."""
        offsets = self._offsets(key)
        out = []
        for k, entry in enumerate(key):
            if entry[1]:
                f_t = g.state(self, offsets[k] + 3)
                shape = f"({', '.join(g.muscle_par(k, c) for c in TENDON_SHAPE)})"
                out.append(f"{g.muscle_par(k, M_FMAX)} * {g.muscle_par(k, M_LTS)} * "
                           f"muscle.tendon_energy({f_t}, muscle.tendon_length({f_t}, {shape}), "
                           f"{shape})")
        return out

    def keeps(self, signal: str, row: np.ndarray) -> bool:
        """``row`` is the muscle's stimulation row here: the PID error is a closed loop's."""
        return signal != "pid_error_rad" or row[S_KIND] == STIM_PID


TERM = Muscles()
