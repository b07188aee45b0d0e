"""The configuration of stimulated muscles: :class:`Muscle` and its :class:`Stimulation`.

The models, their equations, units and references are in :mod:`limbsim.physics.terms.muscle`,
which also holds the compiled row layouts these classes fill (``M_*`` and ``S_*``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from limbsim.physics.terms.muscle import (
    ACTIVATION_KINDS,
    ARM_KINDS,
    DEGROOTE_TENDON,
    FL_KINDS,
    FV_KINDS,
    M_A0,
    M_ACT_B,
    M_ACT_KIND,
    M_ARM_C1,
    M_ARM_C2,
    M_ARM_C3,
    M_ARM_C4,
    M_ARM_KIND,
    M_BETA,
    M_DIR,
    M_E0,
    M_FAT_ON,
    M_FL_KIND,
    M_FL_WIDTH,
    M_FMAX,
    M_FV_K,
    M_FV_KIND,
    M_FV_N,
    M_JOINT,
    M_KPE,
    M_KT,
    M_LOPT,
    M_LTS,
    M_MUMIN,
    M_PE_KIND,
    M_PHIMAX,
    M_QOPT,
    M_R0,
    M_REC_KIND,
    M_RHO,
    M_SSAT,
    M_STHR,
    M_TC1,
    M_TC2,
    M_TC3,
    M_TENDON_KIND,
    M_TF,
    M_TFAT,
    M_TR,
    M_TREC,
    M_VMAX,
    MUSCLE_ROW,
    PE_KINDS,
    RECRUITMENT_KINDS,
    S_AMP,
    S_FALL,
    S_KD,
    S_KI,
    S_KIND,
    S_KP,
    S_ONSET,
    S_PLATEAU,
    S_RISE,
    S_TARGET,
    STIM_KINDS,
    STIM_ROW,
    TENDON_KINDS,
    tendon_stiffness,
)


def _deg(x: float) -> float:
    return float(np.radians(x))


#: Activation time constants (rise, fall), s: the course's and OpenSim gait2392's (both of the
#: McLean form), and De Groote et al. 2016's activation and deactivation time constants.
ACTIVATION_PRESETS = {"course": (0.100, 0.150), "opensim": (0.010, 0.040),
                      "degroote-2016": (0.015, 0.060)}
#: Named musculotendon models: the curves and activation dynamics each one fills in for the
#: fields left unset (force_length, force_velocity, parallel_elastic_curve, activation).
MODELS = {
    "course": ("parabola", "course", "thelen", "course"),
    # De Groote et al. (2016) J Biomech 44:2116, the published constants (sympy's
    # MusculotendonDeGroote2016 curves), rigid tendon
    "degroote-2016": ("degroote-2016", "degroote-2016", "degroote-2016", "degroote-2016"),
    # the same model with OpenSim 4.6's constants (DeGrooteFregly2016Muscle), rigid tendon
    "degroote-fregly-2016": ("degroote-fregly-2016", "degroote-fregly-2016",
                             "degroote-fregly-2016", "degroote-2016"),
}


@dataclass(frozen=True)
class ArmCurve:
    """A published moment-arm curve r(q) = c0 + c1 q + ... + c4 q^4 (m, q the joint angle in rad,
    flexion positive), the magnitude for the muscle's own action, with its source and the range
    of q (deg) it was fitted over."""

    coefficients: tuple[float, ...]
    joint: str
    source: str
    range_deg: tuple[float, float]


_ARM26 = ("Holzbaur et al. (2005) elbow geometry as in OpenSim's arm26 model (opensim-models, "
          "Models/Arm26/arm26.osim): its {muscle} moment arm about r_elbow_flex by OpenSim 4.6's "
          "computeMomentArm (shoulder at 0), least-squares quartic over 0-130 deg on a 1-deg "
          "grid; largest residual {residual} mm")

_LEG6 = ("Delp et al. (1990) lower-limb geometry as in OpenSim's Leg6Dof9Musc model "
         "(opensim-models, Models/Leg6Dof9Musc/leg6dof9musc.osim; the quadriceps on moving "
         "path points of the tibia): its {muscle} moment arm about knee_angle_r by OpenSim "
         "4.6's computeMomentArm (hip and ankle at 0, the patella's coordinate coupled), "
         "least-squares quartic over 0-120 deg of flexion on a 1-deg grid; largest residual "
         "{residual} mm{note}")

#: The published moment-arm curves a muscle can name (``moment_arm = "<name>"``): fits, in this
#: module's convention (q the clinical joint angle in rad, flexion positive; r the magnitude of
#: the muscle's own action), to moment arms computed by OpenSim from published musculoskeletal
#: geometry. The fits are limbsim's; each names its geometry, how the arms were computed and
#: the fit's largest residual. (Published polynomials were checked too: Rankin & Neptune's
#: (2012) brachialis and triceps quartics, as the CusToM toolbox carries them, differ from
#: arm26's moment arms by up to 8.6 and 2.9 mm over 0-120 deg, most beyond 110 deg.)
ARM_PRESETS: dict[str, ArmCurve] = {
    "delp-1990-vasti": ArmCurve(
        (0.05247174, 0.002437252, -0.01332716, 0.00115376, 0.0008120366), "knee",
        _LEG6.format(muscle="vas_int_r", residual=2.66,
                     note=" (at full extension, where the path's moment arm rises steeply)"),
        (0.0, 120.0)),
    "delp-1990-rectus-femoris": ArmCurve(
        (0.05306811, 0.02600628, -0.04898059, 0.01792854, -0.001732168), "knee",
        _LEG6.format(muscle="rect_fem_r", residual=3.04, note=" (at full extension)"),
        (0.0, 120.0)),
    "delp-1990-biceps-femoris": ArmCurve(
        (0.02341814, 0.03938265, -0.03131473, 0.006624651, -0.001351795), "knee",
        _LEG6.format(muscle="bifemsh_r (the short head)", residual=0.86,
                     note="; past 120 deg the quartic falls to zero at about 125 deg, as the "
                          "model's straight-line hamstring paths cross the joint"),
        (0.0, 120.0)),
    "holzbaur-2005-biceps": ArmCurve(
        (0.00924777, 0.0359193, -0.0066849, 0.00274912, -0.00181006), "elbow",
        _ARM26.format(muscle="BIClong (= BICshort at the elbow)", residual=0.16), (0.0, 130.0)),
    "holzbaur-2005-triceps": ArmCurve(
        (0.0201578, 0.0237353, -0.042324, 0.0245208, -0.00465816), "elbow",
        _ARM26.format(muscle="TRIlong (TRIlat and TRImed within 0.03 mm)", residual=0.69),
        (0.0, 130.0)),
}


#: The joint angles over which a polynomial moment arm must stay positive, deg.
ARM_CHECK_DEG = (0.0, 130.0)


def arm_problem(kind: str, coefficients: Any, r0: float | None) -> tuple[str, str, str] | None:
    """Why a moment arm ``kind`` with polynomial ``coefficients`` and ``moment_arm_m`` = ``r0``
    is refused: (field, allowed, hint), or None. A polynomial needs 1 to 5 finite coefficients
    with r(q) > 0 (a magnitude) over :data:`ARM_CHECK_DEG`, and no r0 (its c0 is r(0)); the
    other kinds take no coefficients."""
    allowed = ("1 to 5 finite coefficients c0..c4 (m per rad^i) with r(q) > 0 from "
               f"{ARM_CHECK_DEG[0]:g} to {ARM_CHECK_DEG[1]:g} deg")
    field = "moment_arm_polynomial"
    if kind in ("constant", "geyer"):
        if coefficients is not None:
            return (field, f"no coefficients for moment_arm = {kind!r}",
                    "they are the polynomial's (a published curve has its own)")
        return None
    if r0 is not None:
        return ("moment_arm_m", f"no value with the moment arm {kind!r}",
                "remove it: the polynomial's c0 is r(0)")
    if kind != "polynomial":  # a published curve
        if coefficients is not None:
            return (field, f"no coefficients with the published curve {kind!r}",
                    "it has its own (moment_arm = 'polynomial' takes yours)")
        return None
    if coefficients is None or not 1 <= len(coefficients) <= 5:
        return field, allowed, "moment_arm = 'polynomial' needs them"
    c = np.asarray(coefficients, dtype=float)
    if not np.all(np.isfinite(c)):
        return field, allowed, "a coefficient is not finite"
    q = np.radians(np.linspace(*ARM_CHECK_DEG, 131))
    r = np.polynomial.polynomial.polyval(q, c)
    if r.min() <= 0.0:
        at = float(np.degrees(q[np.argmin(r)]))
        return field, allowed, f"r = {r.min():.4g} m at {at:g} deg"
    return None


#: The force-velocity curves an elastic tendon's fiber can be solved with (De Groote's).
ELASTIC_FV = ("degroote-2016", "degroote-fregly-2016")
#: Millard et al. (2013)'s fiber damping, the default with an elastic tendon (Fmax per v_max).
ELASTIC_DAMPING = 0.1


def tendon_problem(tendon: str, force_velocity: str, fiber_damping: float | None,
                   initial_activation: float) -> tuple[str, str, str] | None:
    """Why an elastic ``tendon`` is refused with these fields (the force-velocity curve
    resolved from the model): (field, allowed, hint), or None. The fiber's velocity is solved
    from De Groote's force-velocity curve, and without fiber damping it needs an activation
    that never reaches zero (OpenSim's explicit mode)."""
    if tendon == "rigid":
        return None
    if force_velocity not in ELASTIC_FV:
        return ("force_velocity", " or ".join(ELASTIC_FV) + " with an elastic tendon",
                "the fiber's velocity is solved from De Groote's curve (model = "
                "'degroote-fregly-2016' sets it)")
    if fiber_damping == 0.0 and not initial_activation > 0.0:
        return ("initial_activation", "> 0 with an elastic tendon and fiber_damping = 0",
                f"the fiber's force then needs a > 0; or keep fiber_damping > 0 (default "
                f"{ELASTIC_DAMPING:g})")
    return None


def _key(default: Any, allowed: str, description: str, **constraints: Any) -> Any:
    """A muscle field: its default, its allowed values in words and as pydantic constraints
    (``gt``, ``ge``, ``lt``, ``le``, ``choices``), and its meaning; the scenario's ``[muscle]``
    table is generated from these (:mod:`limbsim.model.tables`)."""
    return field(default=default, metadata={"allowed": allowed, "description": description,
                                            **constraints})


@dataclass(frozen=True, kw_only=True)
class Muscle:
    """A Hill-type muscle on one joint, SI units; defaults are the course's quadriceps.

    The one declaration of a muscle's parameters: the scenario's ``[muscle]`` and
    ``[[muscles]]`` tables are generated from its fields (names, defaults, allowed ranges,
    meanings) and :meth:`row` writes the compiled row. Fields left None take their model's
    default (see :meth:`__post_init__`). The models are in :mod:`limbsim.physics.terms.muscle`.
    """

    name: str = _key("muscle", "a name of letters, digits and _ (e.g. quadriceps)",
                     "Muscle name: prefixes its states (and columns, among several muscles).",
                     pattern=r"^[a-z][a-z0-9_]*$")
    joint: str = _key("knee", "a joint of the model", "Joint spanned.")
    direction: float = _key(-1, "-1 (extensor) or 1 (flexor)", "Sign of the muscle's joint moment.",
                            choices=(-1, 1))
    fmax_n: float = _key(1800.0, "0 < fmax_n <= 20000 N",
                         "Maximum isometric force, N (course 1800 N).", gt=0.0, le=20000.0)
    optimal_fiber_length_m: float = _key(0.087, "0 to 0.5 m",
                                         "Optimal fiber length l_opt, m (gait2392 vasti).",
                                         gt=0.0, le=0.5)
    vmax_m_s: float | None = _key(None, "0 to 20 m/s (default 10 l_opt/s)",
                                  "Maximum shortening velocity, m/s.", gt=0.0, le=20.0)
    optimal_angle_deg: float = _key(60.0, "-30 to 180 deg",
                                    "Joint angle where the fiber is at l_opt, deg.",
                                    ge=-30.0, le=180.0)
    model: str = _key("course", ", ".join(MODELS),
                      "Musculotendon model: the defaults of the curves and activation below.",
                      choices=tuple(MODELS))
    force_length: str | None = _key(None, ", ".join(FL_KINDS),
                                    "Active force-length curve (default: the model's).",
                                    choices=FL_KINDS)
    force_length_width: float | None = _key(
        None, "0 to 5", "Width of the force-length curve (0.5 parabola and gaussian, 0.56 geyer).",
        gt=0.0, le=5.0)
    force_velocity: str | None = _key(None, ", ".join(FV_KINDS),
                                      "Force-velocity curve (default: the model's).",
                                      choices=FV_KINDS)
    fv_curvature: float = _key(2.5, "0 to 20", "K of the concentric hyperbola (course 2.5).",
                               gt=0.0, le=20.0)
    fv_eccentric_max: float = _key(1.5, "1 to 3", "Eccentric force asymptote N.", ge=1.0, le=3.0)
    moment_arm: str = _key("constant", "constant, geyer, polynomial or a published curve: "
                           + ", ".join(ARM_PRESETS), "Moment-arm model.",
                           choices=ARM_KINDS + tuple(ARM_PRESETS))
    moment_arm_polynomial: list[float] | None = _key(
        None, "1 to 5 coefficients c0..c4 (m per rad^i), r(q) > 0 over 0 to 150 deg",
        "The polynomial r(q) = c0 + c1 q + ... + c4 q^4 of the joint angle q in rad, m "
        "(moment_arm = polynomial; a published curve sets its own).")
    moment_arm_m: float | None = _key(None, "0 to 0.2 m", "r0, m (0.04 constant, 0.06 geyer).",
                                      gt=0.0, le=0.2)
    phi_max_deg: float = _key(165.0, "0 to 360 deg",
                              "Geyer's inner angle of maximum moment arm, deg.", ge=0.0, le=360.0)
    rho: float | None = _key(None, "0 < rho <= 1",
                             "Fiber/tendon length factor (1 constant, 0.7 geyer).", gt=0.0, le=1.0)
    recruitment: str = _key("tanh", "tanh or linear", "Recruitment curve.",
                            choices=RECRUITMENT_KINDS)
    threshold: float = _key(0.1, "0 <= threshold < 1",
                            "Linear recruitment threshold (stimulus units).", ge=0.0, lt=1.0)
    saturation: float = _key(0.9, "threshold < saturation <= 1",
                             "Linear recruitment saturation (stimulus units).", gt=0.0, le=1.0)
    activation: str | None = _key(None, ", ".join(ACTIVATION_PRESETS),
                                  "Activation dynamics: the McLean form with the course's or "
                                  "OpenSim gait2392's time constants, or De Groote's (2016) "
                                  "(default: the model's).", choices=tuple(ACTIVATION_PRESETS))
    activation_smoothing: float = _key(10.0, "0 to 100",
                                       "b of De Groote's activation dynamics (its tanh switch).",
                                       gt=0.0, le=100.0)
    t_rise_s: float | None = _key(None, "0 to 2 s", "Activation time constant t_r, s.",
                                  gt=0.0, le=2.0)
    t_fall_s: float | None = _key(None, "0 to 2 s", "Deactivation time constant t_f, s.",
                                  gt=0.0, le=2.0)
    parallel_elastic: bool = _key(False, "true or false",
                                  "Add the passive parallel element.")
    parallel_elastic_curve: str | None = _key(None, ", ".join(PE_KINDS[1:]),
                                              "Its curve (default: the model's; Thelen 2003 "
                                              "for the course's).", choices=PE_KINDS[1:])
    k_pe: float = _key(4.0, "0 to 20", "Exponential shape k_PE of the parallel element.",
                       gt=0.0, le=20.0)
    strain_pe: float = _key(0.6, "0 to 2", "Strain e0 of the parallel element at Fmax.",
                            gt=0.0, le=2.0)
    tendon: str = _key("rigid", ", ".join(TENDON_KINDS),
                       "Tendon: rigid, or elastic with De Groote et al.'s (2016) published curve "
                       "or OpenSim 4.6's (its normalized force a state; needs a De Groote "
                       "force-velocity curve).",
                       choices=TENDON_KINDS)
    tendon_slack_length_m: float = _key(0.136, "0 < l_Ts <= 1 m",
                                        "Tendon slack length l_Ts, m (gait2392 vas_int_r): the "
                                        "path is l_opt + l_Ts long at the optimal angle.",
                                        gt=0.0, le=1.0)
    tendon_strain: float = _key(0.049, "0 < strain <= 0.2",
                                "Tendon strain at Fmax (De Groote 2016, OpenSim: 0.049).",
                                gt=0.0, le=0.2)
    fiber_damping: float | None = _key(
        None, "0 to 1 (Fmax per v_max)",
        "Fiber damping beta, force beta Fmax v/v_max (default 0.1 with an elastic tendon, "
        "Millard et al. 2013; 0 with a rigid one).", ge=0.0, le=1.0)
    initial_activation: float = _key(0.0, "0 to 1", "Activation a at t = 0.", ge=0.0, le=1.0)
    fatigue: bool = _key(False, "true or false", "Riener & Veltink (1998) fatigue.")
    fitness_min: float = _key(0.2, "0 to 1", "mu_min.", ge=0.0, lt=1.0)
    t_fatigue_s: float = _key(30.0, "> 0 s", "T_fat, s.", gt=0.0)
    t_recovery_s: float = _key(50.0, "> 0 s", "T_rec, s.", gt=0.0)

    def __post_init__(self) -> None:
        """Fill the fields left None with their model's default: the named model's curves and
        activation dynamics, v_max = 10 l_opt/s, the curve's own width, Geyer's r0 = 0.06 m and
        rho = 0.7 (else 0.04 m and 1), the activation preset's time constants."""
        for name, kind in zip(("force_length", "force_velocity", "parallel_elastic_curve",
                               "activation"), MODELS[self.model], strict=True):
            if getattr(self, name) is None:
                object.__setattr__(self, name, kind)
        if self.moment_arm_polynomial is not None:  # frozen: a tuple, as every field
            object.__setattr__(self, "moment_arm_polynomial",
                               tuple(float(v) for v in self.moment_arm_polynomial))
        problem = arm_problem(self.moment_arm, self.moment_arm_polynomial, self.moment_arm_m)
        if problem is not None:
            field, allowed, hint = problem
            raise ValueError(f"{field} = {getattr(self, field)!r}: allowed {allowed} ({hint})")
        if self.arm_kind == "polynomial":
            object.__setattr__(self, "moment_arm_m", self.arm_coefficients()[0])
        if self.fiber_damping is None:
            object.__setattr__(self, "fiber_damping",
                               0.0 if self.tendon == "rigid" else ELASTIC_DAMPING)
        problem = tendon_problem(self.tendon, str(self.force_velocity), self.fiber_damping,
                                 self.initial_activation)
        if problem is not None:
            field, allowed, hint = problem
            raise ValueError(f"{field} = {getattr(self, field)!r}: allowed {allowed} ({hint})")
        geyer = self.moment_arm == "geyer"
        t_r, t_f = ACTIVATION_PRESETS[str(self.activation)]
        for key, value in (
                ("vmax_m_s", 10.0 * self.optimal_fiber_length_m),
                ("force_length_width", {"parabola": 0.5, "gaussian": 0.5, "geyer": 0.56}.get(
                    str(self.force_length), 0.5)),
                ("moment_arm_m", 0.06 if geyer else 0.04), ("rho", 0.7 if geyer else 1.0),
                ("t_rise_s", t_r), ("t_fall_s", t_f)):
            if getattr(self, key) is None:
                object.__setattr__(self, key, value)

    @property
    def arm_kind(self) -> str:
        """The moment arm's kind of :data:`ARM_KINDS` (a published curve is a polynomial)."""
        return "polynomial" if self.moment_arm in ARM_PRESETS else self.moment_arm

    def arm_coefficients(self) -> tuple[float, float, float, float, float]:
        """c0..c4 of a polynomial moment arm (a published curve's, or the given ones padded
        with zeros), m per rad^i."""
        if self.moment_arm in ARM_PRESETS:
            c = ARM_PRESETS[self.moment_arm].coefficients
        elif self.moment_arm_polynomial is None:
            raise ValueError("moment_arm = 'polynomial' needs moment_arm_polynomial (c0..c4)")
        else:
            c = tuple(float(v) for v in self.moment_arm_polynomial)
        c = c + (0.0,) * (5 - len(c))
        return (c[0], c[1], c[2], c[3], c[4])

    def row(self, joint_index: int) -> np.ndarray:
        """The kernel's muscle row (layout M_*)."""
        r = np.zeros(MUSCLE_ROW)
        r[M_JOINT] = joint_index
        r[M_DIR] = self.direction
        r[M_FMAX] = self.fmax_n
        r[M_LOPT] = self.optimal_fiber_length_m
        r[M_VMAX] = self.vmax_m_s
        r[M_QOPT] = _deg(self.optimal_angle_deg)
        assert self.force_length and self.force_velocity and self.parallel_elastic_curve
        r[M_FL_KIND] = FL_KINDS.index(self.force_length)
        r[M_FV_KIND] = FV_KINDS.index(self.force_velocity)
        r[M_ACT_KIND] = ACTIVATION_KINDS.index(
            "degroote-2016" if self.activation == "degroote-2016" else "mclean")
        r[M_ACT_B] = self.activation_smoothing
        r[M_FL_WIDTH] = self.force_length_width
        r[M_FV_K] = self.fv_curvature
        r[M_FV_N] = self.fv_eccentric_max
        r[M_ARM_KIND] = ARM_KINDS.index(self.arm_kind)
        r[M_R0] = self.moment_arm_m
        if self.arm_kind == "polynomial":
            c = self.arm_coefficients()
            r[M_R0], r[M_ARM_C1], r[M_ARM_C2], r[M_ARM_C3], r[M_ARM_C4] = c
        r[M_PHIMAX] = _deg(self.phi_max_deg)
        r[M_RHO] = self.rho
        r[M_REC_KIND] = RECRUITMENT_KINDS.index(self.recruitment)
        r[M_STHR] = self.threshold
        r[M_SSAT] = self.saturation
        r[M_TR] = self.t_rise_s
        r[M_TF] = self.t_fall_s
        r[M_PE_KIND] = PE_KINDS.index(self.parallel_elastic_curve) if self.parallel_elastic else 0
        r[M_KPE] = self.k_pe
        r[M_E0] = self.strain_pe
        r[M_FAT_ON] = 1.0 if self.fatigue else 0.0
        r[M_MUMIN] = self.fitness_min
        r[M_TFAT] = self.t_fatigue_s
        r[M_TREC] = self.t_recovery_s
        r[M_A0] = self.initial_activation
        r[M_TENDON_KIND] = TENDON_KINDS.index(self.tendon)
        r[M_LTS] = self.tendon_slack_length_m
        if self.tendon != "rigid":
            kind = TENDON_KINDS.index(self.tendon)
            r[M_KT] = tendon_stiffness(kind, self.tendon_strain)
            r[M_TC1], r[M_TC2], r[M_TC3] = DEGROOTE_TENDON[kind]
        r[M_BETA] = self.fiber_damping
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
