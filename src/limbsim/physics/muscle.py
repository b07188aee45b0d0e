"""Electrical stimulation to joint torque: stimulus, recruitment, activation, Hill-type muscle.

Each stage is a small compiled function and a named model (equation, defaults with units and
reference below); :mod:`limbsim.physics.rhs` chains them for one muscle acting on one joint:

    s(t) --recruitment--> u --activation dynamics--> a --Hill--> F = mu a Fmax f_L f_V + Fmax f_PE
    tau = direction * F * r(q)

Conventions: q is the clinical joint angle (knee flexion positive, rad); the fiber lengthens with
flexion at the rate of the moment arm (rigid tendon, no pennation): dl/dq = rho r(q). Velocities
are fiber velocities in m/s (lengthening positive), never the joint's angular velocity. An
extensor has ``direction = -1`` (its torque extends the knee: negative in flexion-positive terms).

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
Force-length f_L(l~), l~ = l/l_opt:
    ``parabola`` (the course): 1 - ((l~ - 1)/w)^2 for |l~ - 1| < w, else 0; w = 0.5.
    ``gaussian`` (Thelen 2003 style): exp(-(l~ - 1)^2/gamma), gamma = 0.5 (KshapeActive).
    ``geyer`` (Geyer & Herr 2010): exp(ln(0.05) |(l~ - 1)/w|^3), w = 0.56.
Force-velocity f_V(v), v the fiber shortening velocity (m/s), v_max > 0:
    shortening (v >= 0, the course's hyperbola): (v_max - v)/(v_max + K v), K = 2.5 (course),
    zero at and beyond v_max;
    lengthening (v < 0, Geyer & Herr 2010 eccentric branch, continuous at 0):
    N - (N - 1)(v_max + v)/(v_max - 7.56 K v), rising from 1 towards N = 1.5.
Passive parallel element (optional, Thelen 2003): f_PE = (exp(k_PE (l~ - 1)/e0) - 1)/(exp(k_PE) - 1)
    for l~ > 1, k_PE = 4, e0 = 0.6.
Moment arm r(q):
    ``constant``: r = r0 (course-style; default 0.04 m, patellar tendon order of magnitude);
    ``geyer``: r = r0 cos(phi - phi_max) with phi = pi - q the inner knee angle (Geyer & Herr
    2010 vasti: r0 = 0.06 m, phi_max = 165 deg, rho = 0.7).
    Fiber length l(q) = l_opt + rho * integral_{q_opt}^{q} r(q') dq' (closed form for both).
Fatigue (Riener & Veltink 1998 fitness, as implemented in cocofest):
    dmu/dt = (mu_min - mu) a/T_fat + (1 - mu)(1 - a)/T_rec; mu_min 0.2, T_fat 30 s, T_rec 50 s.
Closed-loop stimulation (PID on the joint angle, the classic FES control task):
    e = q - q_target (rad), s = kp e + ki int(e) + kd qdot, limited to 0..1; the integral is
    held while s is saturated (anti-windup) and the saturation is recorded.
"""

from __future__ import annotations

import numpy as np

from limbsim._jit import njit
from limbsim.physics import elementary

# muscle parameter row (km[10]), one muscle
(M_ON, M_JOINT, M_DIR, M_FMAX, M_LOPT, M_VMAX, M_QOPT, M_FL_KIND, M_FL_WIDTH, M_FV_K, M_FV_N,
 M_ARM_KIND, M_R0, M_PHIMAX, M_RHO, M_REC_KIND, M_STHR, M_SSAT, M_TR, M_TF, M_PE_ON, M_KPE,
 M_E0, M_FAT_ON, M_MUMIN, M_TFAT, M_TREC) = range(27)
MUSCLE_ROW = 27

# stimulation row (km[11])
(S_KIND, S_AMP, S_ONSET, S_RISE, S_PLATEAU, S_FALL, S_TARGET, S_KP, S_KI, S_KD) = range(10)
STIM_ROW = 10

FL_KINDS = ("parabola", "gaussian", "geyer")
ARM_KINDS = ("constant", "geyer")
RECRUITMENT_KINDS = ("tanh", "linear")
STIM_KINDS = ("none", "step", "ramp", "trapezoid", "csv", "pid")
STIM_NONE, STIM_STEP, STIM_RAMP, STIM_TRAPEZOID, STIM_CSV, STIM_PID = range(6)

_LN005 = np.log(0.05)


@njit(inline="always")
def recruitment(kind, s_thr, s_sat, s):  # type: ignore[no-untyped-def]
    """u(s): ``tanh`` (course, kind 0) or ``linear`` threshold-saturation (Veltink 1992, kind 1).

    No stimulus recruits nothing: u(0) = 0 exactly (the tanh curve alone gives 3e-7 there).
    0.5 tanh(15 (s - 0.5)) + 0.5 is evaluated as the identical logistic 1 / (1 + exp(-30 (s -
    0.5))), one inline exp (:mod:`limbsim.physics.elementary`) and exact at s = 0.5."""
    if s <= 0.0:
        return 0.0
    if kind == 0:
        return 1.0 / (1.0 + elementary.exp(-30.0 * (s - 0.5)))
    if s <= s_thr:
        return 0.0
    if s >= s_sat:
        return 1.0
    return (s - s_thr) / (s_sat - s_thr)


@njit(inline="always")
def activation_rate(u, a, t_r, t_f):  # type: ignore[no-untyped-def]
    """da/dt = (u - a)(u/t_r + (1 - u)/t_f), 1/s."""
    return (u - a) * (u / t_r + (1.0 - u) / t_f)


@njit(inline="always")
def force_length(kind, width, l_norm):  # type: ignore[no-untyped-def]
    """Active force-length factor f_L(l/l_opt): parabola (0), gaussian (1) or geyer (2)."""
    d = l_norm - 1.0
    if kind == 0:
        x = d / width
        return 1.0 - x * x if abs(x) < 1.0 else 0.0
    if kind == 1:
        return elementary.exp(-d * d / width)
    x = abs(d / width)
    return elementary.exp(_LN005 * x * x * x)


@njit(inline="always")
def force_velocity(v_short, v_max, k, n_ecc):  # type: ignore[no-untyped-def]
    """Force-velocity factor f_V of the fiber shortening velocity v_short (m/s)."""
    if v_short >= 0.0:
        if v_short >= v_max:
            return 0.0
        return (v_max - v_short) / (v_max + k * v_short)
    return n_ecc - (n_ecc - 1.0) * (v_max + v_short) / (v_max - 7.56 * k * v_short)


@njit(inline="always")
def parallel_elastic(k_pe, e0, l_norm):  # type: ignore[no-untyped-def]
    """Passive parallel force / Fmax (Thelen 2003), zero below optimal length."""
    if l_norm <= 1.0:
        return 0.0
    return (elementary.exp(k_pe * (l_norm - 1.0) / e0) - 1.0) / (elementary.exp(k_pe) - 1.0)


@njit(inline="always")
def moment_arm(kind, r0, phi_max, q):  # type: ignore[no-untyped-def]
    """r(q), m: constant (0) or Geyer's r0 cos(pi - q - phi_max) (1)."""
    if kind == 0:
        return r0
    return r0 * elementary.sincos(np.pi - q - phi_max)[1]


@njit(inline="always")
def fiber_length(kind, r0, phi_max, rho, l_opt, q_opt, q):  # type: ignore[no-untyped-def]
    """l(q) = l_opt + rho * integral_{q_opt}^{q} r dq', m (rigid tendon)."""
    if kind == 0:
        return l_opt + rho * r0 * (q - q_opt)
    return l_opt + rho * r0 * (elementary.sincos(np.pi - q_opt - phi_max)[0]
                               - elementary.sincos(np.pi - q - phi_max)[0])


@njit(inline="always")
def fitness_rate(mu, a, mu_min, t_fat, t_rec):  # type: ignore[no-untyped-def]
    """dmu/dt of the Riener & Veltink (1998) fitness state, 1/s."""
    return (mu_min - mu) * a / t_fat + (1.0 - mu) * (1.0 - a) / t_rec


@njit()
def open_loop_stimulus(st, series_t, series_s, t):  # type: ignore[no-untyped-def]
    """s(t) of the open-loop profiles: step, ramp, trapezoid (onset, rise, plateau, fall) or a
    CSV series (linear interpolation, held at its ends)."""
    kind = int(st[S_KIND])
    amp, onset = st[S_AMP], st[S_ONSET]
    if kind == STIM_STEP:
        return amp if t >= onset else 0.0
    if kind == STIM_RAMP:
        if t <= onset:
            return 0.0
        rise = st[S_RISE]
        return amp if t >= onset + rise else amp * (t - onset) / rise
    if kind == STIM_TRAPEZOID:
        rise, plateau, fall = st[S_RISE], st[S_PLATEAU], st[S_FALL]
        if t <= onset:
            return 0.0
        if t < onset + rise:
            return amp * (t - onset) / rise
        if t <= onset + rise + plateau:
            return amp
        if t < onset + rise + plateau + fall:
            return amp * (1.0 - (t - onset - rise - plateau) / fall)
        return 0.0
    if kind == STIM_CSV:
        return interpolate(series_t, series_s, t)
    return 0.0


@njit(inline="always")
def stimulated_muscle(t, a, fitness, e_int, q, qd, mp, st, series_t, series_s):  # type: ignore[no-untyped-def]
    """The stimulated muscle at joint angle q and velocity qd (rad, rad/s), each stage above in
    turn: stimulus (open-loop profile, or PID on the angle limited to 0..1 with anti-windup),
    recruitment, activation, fitness, and the Hill-type force of a rigid-tendon muscle.

    Returns ``(torque N m, da/dt, dmu/dt, de_int/dt, s, s_command, u, length m, l_norm,
    v_short m/s, f_L, f_V, f_PE, arm m, force N, saturated, e)``: the torque and state rates the
    right-hand side integrates, then the signals of :data:`limbsim.physics.rhs.MUSCLE_SIGNALS`."""
    err = 0.0
    if st[S_KIND] == STIM_PID:
        err = q - st[S_TARGET]
        s_raw = st[S_KP] * err + st[S_KI] * e_int + st[S_KD] * qd
        s = min(max(s_raw, 0.0), 1.0)
        winding = (s_raw > 1.0 and err > 0.0) or (s_raw < 0.0 and err < 0.0)
        de = 0.0 if winding else err
    else:
        s_raw = open_loop_stimulus(st, series_t, series_s, t)
        s = s_raw
        de = 0.0
    u = recruitment(mp[M_REC_KIND], mp[M_STHR], mp[M_SSAT], s)
    da = activation_rate(u, a, mp[M_TR], mp[M_TF])
    dmu = (fitness_rate(fitness, a, mp[M_MUMIN], mp[M_TFAT], mp[M_TREC])
           if mp[M_FAT_ON] != 0.0 else 0.0)
    arm = moment_arm(mp[M_ARM_KIND], mp[M_R0], mp[M_PHIMAX], q)
    length = fiber_length(mp[M_ARM_KIND], mp[M_R0], mp[M_PHIMAX], mp[M_RHO], mp[M_LOPT],
                          mp[M_QOPT], q)
    l_norm = length / mp[M_LOPT]
    v_short = -mp[M_RHO] * arm * qd
    fl = force_length(mp[M_FL_KIND], mp[M_FL_WIDTH], l_norm)
    fv = force_velocity(v_short, mp[M_VMAX], mp[M_FV_K], mp[M_FV_N])
    fpe = parallel_elastic(mp[M_KPE], mp[M_E0], l_norm) if mp[M_PE_ON] != 0.0 else 0.0
    force = mp[M_FMAX] * (fitness * a * fl * fv + fpe)
    tau = mp[M_DIR] * force * arm
    saturated = 1.0 if s != s_raw else 0.0
    return (tau, da, dmu, de, s, s_raw, u, length, l_norm, v_short, fl, fv, fpe, arm, force,
            saturated, err)


@njit(inline="always")
def interpolate(xs, ys, x):  # type: ignore[no-untyped-def]
    """Linear interpolation in increasing ``xs``, held at the ends (no allocation)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] + w * (ys[hi] - ys[lo])


# -- configuration (Python side) --------------------------------------------------------------

#: Activation time constants (rise, fall), s: the course's and OpenSim gait2392's.
ACTIVATION_PRESETS = {"course": (0.100, 0.150), "opensim": (0.010, 0.040)}


def _deg(x: float) -> float:
    return float(np.radians(x))


class Muscle:
    """A Hill-type muscle on one joint, SI units; defaults are the course's quadriceps.

    Parameters (keyword only; see the module docstring for the models)
    ----------
    joint : str
        Joint it spans (``knee``).
    direction : float
        -1 for an extensor (the quadriceps), +1 for a flexor.
    fmax_n : float
        Maximum isometric force, N (course 1800 N).
    optimal_fiber_length_m : float
        l_opt, m (0.087 m: gait2392 vasti, the course gives none).
    vmax_m_s : float
        Maximum shortening velocity, m/s (10 l_opt/s as in gait2392).
    optimal_angle_deg : float
        Joint angle at which the fiber is at l_opt (60 deg: knee-extensor torque peaks at 60-70 deg
        of flexion).
    force_length : str
        ``parabola`` (course), ``gaussian`` (Thelen 2003) or ``geyer`` (Geyer & Herr 2010).
    force_length_width : float or None
        w of the parabola (0.5), gamma of the gaussian (0.5) or w of Geyer's curve (0.56).
    fv_curvature, fv_eccentric_max : float
        K of the concentric hyperbola (course 2.5) and N, the eccentric force asymptote (1.5).
    moment_arm : str
        ``constant`` or ``geyer``; ``moment_arm_m`` its r0 (0.04 m; Geyer 0.06 m), ``phi_max_deg``
        Geyer's angle of maximum moment arm (165 deg inner angle), ``rho`` the fiber/tendon
        length factor (1; Geyer 0.7).
    recruitment : str
        ``tanh`` (course) or ``linear`` (Veltink 1992) with ``threshold``, ``saturation`` in s.
    activation : str
        ``course`` (t_r 100 ms, t_f 150 ms) or ``opensim`` (10 ms, 40 ms); or give
        ``t_rise_s``, ``t_fall_s``.
    parallel_elastic : bool
        Add Thelen's passive parallel element (k_PE 4, e0 0.6).
    fatigue : bool
        Riener & Veltink (1998) fitness with ``fitness_min`` 0.2, ``t_fatigue_s`` 30, ``t_recovery_s`` 50.
    """

    def __init__(self, *, joint: str = "knee", direction: float = -1.0, fmax_n: float = 1800.0,
                 optimal_fiber_length_m: float = 0.087, vmax_m_s: float | None = None,
                 optimal_angle_deg: float = 60.0, force_length: str = "parabola",
                 force_length_width: float | None = None, fv_curvature: float = 2.5,
                 fv_eccentric_max: float = 1.5, moment_arm: str = "constant",
                 moment_arm_m: float | None = None, phi_max_deg: float = 165.0,
                 rho: float | None = None, recruitment: str = "tanh", threshold: float = 0.1,
                 saturation: float = 0.9, activation: str = "course",
                 t_rise_s: float | None = None, t_fall_s: float | None = None,
                 parallel_elastic: bool = False, k_pe: float = 4.0, strain_pe: float = 0.6,
                 fatigue: bool = False, fitness_min: float = 0.2, t_fatigue_s: float = 30.0,
                 t_recovery_s: float = 50.0) -> None:
        self.joint = joint
        self.direction = direction
        self.fmax_n = fmax_n
        self.optimal_fiber_length_m = optimal_fiber_length_m
        self.vmax_m_s = 10.0 * optimal_fiber_length_m if vmax_m_s is None else vmax_m_s
        self.optimal_angle_deg = optimal_angle_deg
        self.force_length = force_length
        default_w = {"parabola": 0.5, "gaussian": 0.5, "geyer": 0.56}.get(force_length, 0.5)
        self.force_length_width = default_w if force_length_width is None else force_length_width
        self.fv_curvature = fv_curvature
        self.fv_eccentric_max = fv_eccentric_max
        self.moment_arm = moment_arm
        geyer = moment_arm == "geyer"
        self.moment_arm_m = (0.06 if geyer else 0.04) if moment_arm_m is None else moment_arm_m
        self.phi_max_deg = phi_max_deg
        self.rho = (0.7 if geyer else 1.0) if rho is None else rho
        self.recruitment = recruitment
        self.threshold = threshold
        self.saturation = saturation
        t_r, t_f = ACTIVATION_PRESETS[activation]
        self.activation = activation
        self.t_rise_s = t_r if t_rise_s is None else t_rise_s
        self.t_fall_s = t_f if t_fall_s is None else t_fall_s
        self.parallel_elastic = parallel_elastic
        self.k_pe = k_pe
        self.strain_pe = strain_pe
        self.fatigue = fatigue
        self.fitness_min = fitness_min
        self.t_fatigue_s = t_fatigue_s
        self.t_recovery_s = t_recovery_s

    def row(self, joint_index: int) -> np.ndarray:
        """The kernel's muscle row (layout M_*)."""
        r = np.zeros(MUSCLE_ROW)
        r[M_ON] = 1.0
        r[M_JOINT] = joint_index
        r[M_DIR] = self.direction
        r[M_FMAX] = self.fmax_n
        r[M_LOPT] = self.optimal_fiber_length_m
        r[M_VMAX] = self.vmax_m_s
        r[M_QOPT] = _deg(self.optimal_angle_deg)
        r[M_FL_KIND] = FL_KINDS.index(self.force_length)
        r[M_FL_WIDTH] = self.force_length_width
        r[M_FV_K] = self.fv_curvature
        r[M_FV_N] = self.fv_eccentric_max
        r[M_ARM_KIND] = ARM_KINDS.index(self.moment_arm)
        r[M_R0] = self.moment_arm_m
        r[M_PHIMAX] = _deg(self.phi_max_deg)
        r[M_RHO] = self.rho
        r[M_REC_KIND] = RECRUITMENT_KINDS.index(self.recruitment)
        r[M_STHR] = self.threshold
        r[M_SSAT] = self.saturation
        r[M_TR] = self.t_rise_s
        r[M_TF] = self.t_fall_s
        r[M_PE_ON] = 1.0 if self.parallel_elastic else 0.0
        r[M_KPE] = self.k_pe
        r[M_E0] = self.strain_pe
        r[M_FAT_ON] = 1.0 if self.fatigue else 0.0
        r[M_MUMIN] = self.fitness_min
        r[M_TFAT] = self.t_fatigue_s
        r[M_TREC] = self.t_recovery_s
        return r


class Stimulation:
    """The stimulus s(t) in 0..1: an open-loop profile or a PID on the joint angle.

    ``profile``: ``none``, ``step`` (``amplitude`` from ``onset_s``), ``ramp`` (rising over
    ``rise_s``), ``trapezoid`` (``rise_s``, ``plateau_s``, ``fall_s``), ``csv`` (``times_s`` and
    ``values`` arrays, e.g. read from a CSV file) or ``pid`` (``target_deg``; gains ``kp`` per rad,
    ``ki`` per rad s, ``kd`` per rad/s)."""

    def __init__(self, profile: str = "none", *, amplitude: float = 1.0, onset_s: float = 0.0,
                 rise_s: float = 0.0, plateau_s: float = 0.0, fall_s: float = 0.0,
                 times_s: np.ndarray | None = None, values: np.ndarray | None = None,
                 target_deg: float = 0.0, kp: float = 0.0, ki: float = 0.0, kd: float = 0.0
                 ) -> None:
        self.profile = profile
        self.amplitude = amplitude
        self.onset_s = onset_s
        self.rise_s = rise_s
        self.plateau_s = plateau_s
        self.fall_s = fall_s
        self.times_s = np.zeros(1) if times_s is None else np.asarray(times_s, dtype=float)
        self.values = np.zeros(1) if values is None else np.asarray(values, dtype=float)
        self.target_deg = target_deg
        self.kp, self.ki, self.kd = kp, ki, kd

    def row(self) -> np.ndarray:
        """The kernel's stimulation row (layout S_*)."""
        r = np.zeros(STIM_ROW)
        r[S_KIND] = STIM_KINDS.index(self.profile)
        r[S_AMP] = self.amplitude
        r[S_ONSET] = self.onset_s
        r[S_RISE] = self.rise_s
        r[S_PLATEAU] = self.plateau_s
        r[S_FALL] = self.fall_s
        r[S_TARGET] = _deg(self.target_deg)
        r[S_KP], r[S_KI], r[S_KD] = self.kp, self.ki, self.kd
        return r
