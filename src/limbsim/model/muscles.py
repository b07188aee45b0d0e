"""The configuration of stimulated muscles: :class:`Muscle` and its :class:`Stimulation`.

The models, their equations, units and references are in :mod:`limbsim.physics.terms.muscle`,
which also holds the compiled row layouts these classes fill (``M_*`` and ``S_*``).
"""

from __future__ import annotations

import numpy as np

from limbsim.physics.terms.muscle import (
    ARM_KINDS,
    FL_KINDS,
    M_ARM_KIND,
    M_DIR,
    M_E0,
    M_FAT_ON,
    M_FL_KIND,
    M_FL_WIDTH,
    M_FMAX,
    M_FV_K,
    M_FV_N,
    M_JOINT,
    M_KPE,
    M_LOPT,
    M_MUMIN,
    M_ON,
    M_PE_ON,
    M_PHIMAX,
    M_QOPT,
    M_R0,
    M_REC_KIND,
    M_RHO,
    M_SSAT,
    M_STHR,
    M_TF,
    M_TFAT,
    M_TR,
    M_TREC,
    M_VMAX,
    MUSCLE_ROW,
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
)

#: Activation time constants (rise, fall), s: the course's and OpenSim gait2392's.
ACTIVATION_PRESETS = {"course": (0.100, 0.150), "opensim": (0.010, 0.040)}


def _deg(x: float) -> float:
    return float(np.radians(x))


class Muscle:
    """A Hill-type muscle on one joint, SI units; defaults are the course's quadriceps.

    Parameters (keyword only; see :mod:`limbsim.physics.terms.muscle` for the models)
    ----------
    name : str
        The muscle's name: its states and, in a model with several muscles, its columns are
        prefixed with it (``quadriceps_activation``).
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

    def __init__(self, *, name: str = "muscle", joint: str = "knee", direction: float = -1.0,
                 fmax_n: float = 1800.0,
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
        self.name = name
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
