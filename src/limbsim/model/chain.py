"""Models: frozen data describing a limb, built from a subject and an anthropometric table.

A :class:`Chain` is a planar chain of rigid segments hanging from a base joint:

- ``arm``: shoulder -> upper arm -> elbow -> forearm -> wrist -> hand (base vertical, down);
- ``leg``: hip -> thigh -> knee -> shank -> ankle -> foot (base vertical, down);
- ``knee``: the seated knee, the thigh horizontal and fixed, one shank+foot segment.

The state is spoken in clinical joint angles at the edges (flexion positive; ankle dorsiflexion
positive; seated knee flexion 90 deg = shank hanging, 0 deg = shank horizontal) and integrated in
absolute segment angles theta inside (see :mod:`limbsim.physics.dynamics`). The mapping is

    q_i = sigma_i (theta_i - theta_{i-1}),   theta_0 = base_rad,

so the joint-angle Jacobian J = dq/dtheta is constant and joint moments enter as Q = J^T tau.
``sigma`` is +1 where flexion turns the distal segment counter-clockwise (towards anterior):
shoulder, elbow, wrist, hip, ankle; and -1 for the knee, whose flexion turns the shank backwards.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from limbsim.errors import InputError
from limbsim.model.anthropometry import Segment, check_measured, knee_axial_inertia, segments
from limbsim.model.subject import Subject
from limbsim.physics import dynamics
from limbsim.physics.model import joint_angles, segment_angles

#: Standard gravity, m/s^2 (the arm course uses 9.81, the knee course 9.8: pass ``gravity_m_s2``).
STANDARD_GRAVITY = 9.81

#: Model kinds, as named on the command line.
#: Every model kind and its joints (coordinates), proximal to distal: the one list of both.
MODEL_JOINTS: dict[str, tuple[str, ...]] = {
    "knee": ("knee",),
    "knee-spherical": ("theta", "phi"),
    "arm": ("shoulder", "elbow", "wrist"),
    "leg": ("hip", "knee", "ankle"),
}
KINDS = tuple(MODEL_JOINTS)

_LIMB_OF = {"arm": "arm", "leg": "leg", "knee": "knee", "knee-spherical": "knee"}
#: Each chain's joint signs and base angle: q_i = sigma_i (theta_i - theta_{i-1}), theta_0 = base
#: (the seated knee's thigh is horizontal), theta from the downward vertical, counter-clockwise.
JOINT_SIGNS = {"arm": (1.0, 1.0, 1.0), "leg": (1.0, -1.0, 1.0), "knee": (-1.0,)}
BASE_RAD = {"arm": 0.0, "leg": 0.0, "knee": math.pi / 2.0}

Array = NDArray[np.float64]


def _frozen(a: Array) -> Array:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Chain:
    """A planar chain of segments with its closed-form dynamic constants (SI units).

    Attributes
    ----------
    kind
        ``arm``, ``leg`` or ``knee``.
    table
        Name of the anthropometric table the segments came from.
    subject
        The subject the segments were scaled to.
    segments
        Proximal to distal.
    joints
        Joint names, proximal to distal; joint i moves segment i.
    gravity_m_s2
        Gravitational acceleration.
    sigma, base_rad
        Joint-angle mapping q_i = sigma_i (theta_i - theta_{i-1}), theta_0 = base_rad.
    thigh_deg
        The seated knee's thigh angle above the horizontal (base_rad = pi/2 + thigh).
    A, B, Gs, Gk
        Dynamic constants (see :mod:`limbsim.physics.dynamics`); A is the course's K matrix and Gs its G
        vector. Derived from the segments in :func:`chain_constants`.
    """

    kind: str
    table: str
    subject: Subject
    segments: tuple[Segment, ...]
    joints: tuple[str, ...]
    gravity_m_s2: float
    sigma: Array
    base_rad: float
    A: Array = field(repr=False)
    B: Array = field(repr=False)
    Gs: Array = field(repr=False)
    Gk: Array = field(repr=False)
    thigh_deg: float = 0.0

    @property
    def n(self) -> int:
        """Number of segments (= joints = degrees of freedom)."""
        return len(self.segments)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the mechanical state in joint angles: angles then velocities, SI."""
        return tuple(f"{j}_rad" for j in self.joints) + tuple(f"{j}_vel_rad_s" for j in self.joints)

    # -- pure functions of the model and a state, in clinical joint angles -----------------
    def segment_angles(self, q: Array) -> Array:
        """Absolute segment angles theta (rad) for joint angles q (rad), (..., n)."""
        return segment_angles(self.sigma, self.base_rad, q)

    def joint_angles(self, theta: Array) -> Array:
        """Joint angles q (rad) for absolute segment angles theta (rad), (..., n)."""
        return joint_angles(self.sigma, self.base_rad, theta)

    def joint_jacobian(self) -> Array:
        """J = dq/dtheta (constant); joint moments tau act as Q = J^T tau."""
        J = np.zeros((self.n, self.n))
        for i in range(self.n):
            J[i, i] = self.sigma[i]
            if i > 0:
                J[i, i - 1] = -self.sigma[i]
        return J

    def mass_matrix(self, theta: Array) -> Array:
        """M(theta), kg m^2, in segment angles."""
        theta = np.asarray(theta, dtype=np.float64)
        s, c, M = np.empty(self.n), np.empty(self.n), np.empty((self.n, self.n))
        dynamics.sincos(theta, s, c)
        dynamics.mass_matrix_sc(self.A, self.B, s, c, M)
        return M

    def bias(self, theta: Array, thetadot: Array) -> tuple[Array, Array]:
        """(V, G): velocity-product and gravity terms, N m, in segment angles."""
        theta = np.asarray(theta, dtype=np.float64)
        thetadot = np.asarray(thetadot, dtype=np.float64)
        s, c = np.empty(self.n), np.empty(self.n)
        dynamics.sincos(theta, s, c)
        G = np.empty(self.n)
        dynamics.bias_sc(self.A, self.B, self.Gs, self.Gk, s, c, np.zeros(self.n), G)
        VG = np.empty(self.n)
        dynamics.bias_sc(self.A, self.B, self.Gs, self.Gk, s, c, thetadot, VG)
        return VG - G, G

    def accelerations(self, theta: Array, thetadot: Array, Q: Array) -> Array:
        """thetaddot = M^-1 (Q - V - G), rad/s^2."""
        V, G = self.bias(theta, thetadot)
        out = np.empty(self.n)
        if not dynamics.solve_spd(self.mass_matrix(theta), np.asarray(Q, float) - V - G, out):
            raise InputError("state", list(theta), "a configuration with a positive definite M")
        return out

    def kinetic_energy(self, theta: Array, thetadot: Array) -> float:
        """T, J."""
        return float(dynamics.kinetic_energy(self.A, self.B, np.asarray(theta, float),
                                             np.asarray(thetadot, float)))

    def potential_energy(self, theta: Array) -> float:
        """Gravitational V, J, zero with every COM at the base joint's height."""
        return float(dynamics.potential_energy(self.Gs, self.Gk, np.asarray(theta, float)))

    def com_positions(self, theta: Array) -> Array:
        """COM positions (n, 2), m, x anterior and y up, origin at the base joint."""
        theta = np.asarray(theta, dtype=np.float64)
        out = np.empty((self.n, 2))
        joint = np.zeros(2)
        for i, seg in enumerate(self.segments):
            u = np.array([math.sin(theta[i]), -math.cos(theta[i])])
            nrm = np.array([math.cos(theta[i]), math.sin(theta[i])])
            out[i] = joint + seg.com_m * u + seg.com_offset_m * nrm
            joint = joint + seg.length_m * u
        return out

    def joint_positions(self, theta: Array) -> Array:
        """Positions (n + 1, 2) of the base joint, the distal joints and the end point, m."""
        theta = np.asarray(theta, dtype=np.float64)
        pts = np.zeros((self.n + 1, 2))
        for i, seg in enumerate(self.segments):
            pts[i + 1] = pts[i] + seg.length_m * np.array([math.sin(theta[i]), -math.cos(theta[i])])
        return pts


def chain_constants(segs: tuple[Segment, ...], g: float) -> tuple[Array, Array, Array, Array]:
    """The constants A, B, Gs, Gk of :mod:`limbsim.physics.dynamics` from segments.

    With m_i, l_i, I_i, COM a_i along and b_i across segment i, and mu_i = sum_{k>i} m_k:

        A_ii = I_i + m_i (a_i^2 + b_i^2) + mu_i l_i^2
        A_ij = l_i (m_j a_j + mu_j l_j),  B_ij = l_i m_j b_j  (i < j),  B_ji = -B_ij
        Gs_i = g (m_i a_i + mu_i l_i),    Gk_i = g m_i b_i

    For the arm these are the course's K11..K33 and G1..G3.
    """
    n = len(segs)
    m = np.array([s.mass_kg for s in segs])
    l = np.array([s.length_m for s in segs])
    a = np.array([s.com_m for s in segs])
    b = np.array([s.com_offset_m for s in segs])
    inertia = np.array([s.inertia_kg_m2 for s in segs])
    mu = np.array([m[i + 1:].sum() for i in range(n)])
    A = np.zeros((n, n))
    B = np.zeros((n, n))
    for i in range(n):
        A[i, i] = inertia[i] + m[i] * (a[i] ** 2 + b[i] ** 2) + mu[i] * l[i] ** 2
        for j in range(i + 1, n):
            A[i, j] = A[j, i] = l[i] * (m[j] * a[j] + mu[j] * l[j])
            B[i, j] = l[i] * m[j] * b[j]
            B[j, i] = -B[i, j]
    Gs = g * (m * a + mu * l)
    Gk = g * m * b
    return A, B, Gs, Gk


def check_gravity(g: float) -> float:
    """Gravity must be finite and between 0 (no gravity) and 30 m/s^2."""
    try:
        g = float(g)
    except (TypeError, ValueError):
        raise InputError("environment.gravity_m_s2", g, "0 to 30 m/s^2") from None
    if not (math.isfinite(g) and 0.0 <= g <= 30.0):
        raise InputError("environment.gravity_m_s2", g, "0 to 30 m/s^2")
    return g


def build_chain(kind: str, subject: Subject, table: str = "winter",
                gravity_m_s2: float = STANDARD_GRAVITY, thigh_deg: float = 0.0) -> Chain:
    """The ``arm``, ``leg`` or seated ``knee`` chain of ``subject`` from ``table``.

    ``thigh_deg`` tilts the seated knee's thigh above the horizontal (knee higher than hip
    positive): its base angle is then pi/2 + thigh, and the shank hangs at 90 + thigh_deg of
    flexion. The arm and leg hang from a vertical trunk (thigh_deg 0)."""
    if kind not in MODEL_JOINTS or kind == "knee-spherical":
        raise InputError("model", kind, "arm, leg, knee (knee-spherical: build_spherical_knee)")
    if not (math.isfinite(thigh_deg) and -60.0 <= thigh_deg <= 60.0) or (
            kind != "knee" and thigh_deg != 0.0):
        raise InputError("environment.thigh_deg", thigh_deg,
                         "-60 to 60 deg for the seated knee, 0 for the arm and leg")
    g = check_gravity(gravity_m_s2)
    check_measured(kind, subject)
    segs = segments(table, kind, subject)
    A, B, Gs, Gk = chain_constants(segs, g)
    return Chain(kind=kind, table=table, subject=subject, segments=segs, joints=MODEL_JOINTS[kind],
                 gravity_m_s2=g, sigma=_frozen(np.array(JOINT_SIGNS[kind])),
                 base_rad=BASE_RAD[kind] + math.radians(thigh_deg),
                 A=_frozen(A), B=_frozen(B), Gs=_frozen(Gs), Gk=_frozen(Gk),
                 thigh_deg=float(thigh_deg))


@dataclass(frozen=True)
class SphericalKnee:
    """The two-angle knee (``knee-spherical``): the shank swinging about the knee in 3-D.

    theta is the polar angle of the shank's knee-to-COM axis from the downward vertical, phi its
    azimuth; the equations are in :mod:`limbsim.physics.spherical`. Two models:

    - ``rigid`` (every table but ``course``): an axisymmetric rigid body on a ball joint. In the
      Euler angles q = (theta, phi, psi), psi the twist about the shank's axis:

          M(q) = [[D, 0, 0], [0, D sin^2 th + I_a cos^2 th, I_a cos th], [0, I_a cos th, I_a]]

      with D = I + m d^2 (the table's I about the COM, d the COM's distance from the knee) and
      I_a (:func:`limbsim.model.anthropometry.knee_axial_inertia`) about the shank's axis. J = D is
      the azimuthal coefficient at zero spin (the axis then moves as a spherical pendulum).
    - the course's equations (``course``; knee-joint-matrix-form.txt), q = (theta, phi):

          M(q) = [[D, 0], [0, J sin^2 theta]],  C(q, qd) = [-J sin th cos th phid^2,
                                                            2 J sin th cos th thd phid]
          G(q) = [mgd sin theta, 0],  tau = [tau, 0]

      with J = m d^2, a point mass's azimuthal inertia while D is a rigid body's (no rigid body
      has this M; the course's I = m L^2/3 also makes D double count, see
      :class:`limbsim.model.anthropometry.CourseTable`). The seed's printed
      phiddot = -2 thd phi cot(th) is a misprint for phid.
    """

    table: str
    subject: Subject
    segment: Segment
    gravity_m_s2: float
    D: float
    J: float
    mgd: float
    rigid: bool
    axial_inertia_kg_m2: float

    @property
    def mass_kg(self) -> float:
        return self.segment.mass_kg

    @property
    def com_distance_m(self) -> float:
        """d, the COM's distance from the knee (along the model's axis), m."""
        return math.hypot(self.segment.com_m, self.segment.com_offset_m)

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The generalized coordinates of :meth:`mass_matrix` and :meth:`bias`."""
        return ("theta", "phi", "psi") if self.rigid else ("theta", "phi")

    def mass_matrix(self, theta: float) -> Array:
        s, c = math.sin(theta), math.cos(theta)
        if not self.rigid:
            return np.array([[self.D, 0.0], [0.0, self.J * s * s]])
        ia = self.axial_inertia_kg_m2
        return np.array([[self.D, 0.0, 0.0], [0.0, self.D * s * s + ia * c * c, ia * c],
                         [0.0, ia * c, ia]])

    def bias(self, theta: float, qd: Any) -> tuple[Array, Array]:
        """(C, G): the velocity products and gravity of M qdd + C + G = Q, N m, at the rates qd
        of :attr:`coordinates`."""
        s, c = math.sin(theta), math.cos(theta)
        G = np.zeros(len(self.coordinates))
        G[0] = self.mgd * s
        if not self.rigid:
            thd, phd = qd
            return np.array([-self.J * s * c * phd**2, 2.0 * self.J * s * c * thd * phd]), G
        thd, phd, psd = qd
        D, ia = self.D, self.axial_inertia_kg_m2
        return np.array([-(D - ia) * s * c * phd**2 + ia * s * phd * psd,
                         2.0 * (D - ia) * s * c * thd * phd - ia * s * thd * psd,
                         -ia * s * thd * phd]), G

    def accelerations(self, theta: float, qd: Any, Q: Any = None) -> Array:
        """qdd = M^-1 (Q - C - G) at the rates qd of :attr:`coordinates` (Q defaults to 0)."""
        C, G = self.bias(theta, qd)
        rhs = -C - G if Q is None else np.asarray(Q, float) - C - G
        if math.sin(theta) == 0.0:
            # these Euler angles are singular on the vertical (the course's M, and the rigid
            # shank's phi and psi axes coincide): only the planar limit has accelerations there
            if qd[1] != 0.0:
                raise InputError("state", {"theta_rad": theta, "phi_rate_rad_s": qd[1]},
                                 "phi's rate 0 on the vertical (sin theta = 0)",
                                 "the azimuth has no rate there; the rigid shank's run uses its "
                                 "axis and angular velocity instead of these angles")
            out = np.zeros(len(self.coordinates))
            out[0] = rhs[0] / self.D
            return out
        return np.asarray(np.linalg.solve(self.mass_matrix(theta), rhs))

    def kinetic_energy(self, theta: Any, qd: Any) -> Any:
        """T = 1/2 qd^T M(theta) qd, J (floats or arrays; qd a sequence of the rates)."""
        s2, c = np.sin(theta) ** 2, np.cos(theta)
        if not self.rigid:
            thd, phd = qd
            return 0.5 * self.D * thd**2 + 0.5 * self.J * s2 * phd**2
        thd, phd, psd = qd
        return 0.5 * self.D * (thd**2 + s2 * phd**2) + 0.5 * self.axial_inertia_kg_m2 * (psd + c * phd) ** 2

    def potential_energy(self, theta: Any) -> Any:
        """m g d (1 - cos theta), J (zero hanging, as in the seed; floats or arrays)."""
        return self.mgd * (1.0 - np.cos(theta))

    def parameters(self, c_theta: float = 0.0, c_phi: float = 0.0, k3: float = 0.0, k4: float = 0.0,
                   theta2_rad: float = math.pi) -> Array:
        """The kernel's parameter vector (:mod:`limbsim.physics.spherical`) with these passive
        moments (damping on theta and on the axis's azimuthal speed, the cone limit)."""
        return np.array([self.D, self.J, self.axial_inertia_kg_m2, self.mgd, c_theta, c_phi, k3, k4,
                         theta2_rad])


def spherical_passive_problem(passive: Mapping[str, Any], rigid: bool
                              ) -> tuple[str, Any, str, str] | None:
    """What the two-angle knee's passive moments cannot be, as (field under the passive map,
    value, allowed, why), or None: see :mod:`limbsim.physics.spherical`. ``passive`` maps
    ``theta`` and ``phi`` to parameter sets (or None)."""
    for joint in passive:
        if joint not in ("theta", "phi"):
            return (joint, "a table", "theta or phi", "the two-angle knee's coordinates")
    theta, phi = passive.get("theta"), passive.get("phi")
    for joint, p in (("theta", theta), ("phi", phi)):
        if p is not None and p.k1:
            return (f"{joint}.k1", p.k1, "0 for knee-spherical",
                    "theta >= 0 is the angle from the vertical: it has no lower limit; k3, k4 "
                    "and phi2_deg of theta give the cone limit")
    if phi is not None and phi.k3:
        return ("phi.k3", phi.k3, "0 for phi", "phi has damping c only")
    if theta is not None and theta.k3 and not 0.0 < theta.phi2_deg <= 180.0:
        return ("theta.phi2_deg", theta.phi2_deg, "0 < phi2_deg <= 180 (the cone limit)", "")
    c_theta = theta.c if theta is not None else 0.0
    c_phi = phi.c if phi is not None else 0.0
    if rigid and c_theta != c_phi:
        return ("phi.c", c_phi, f"{c_theta!r} (theta's c) for the rigid shank",
                "its damping is one, -c omega_perp: unequal ones on theta and phi would depend "
                "on the azimuth's direction, which the vertical does not have")
    return None


def build_spherical_knee(subject: Subject, table: str = "winter",
                         gravity_m_s2: float = STANDARD_GRAVITY) -> SphericalKnee:
    """The two-angle knee for ``subject`` (segment from ``table``'s knee): the rigid shank on a
    ball joint, or the course's equations for ``course``."""
    g = check_gravity(gravity_m_s2)
    check_measured("knee-spherical", subject)
    (seg,) = segments(table, "knee", subject)
    d2 = seg.com_m**2 + seg.com_offset_m**2
    D = seg.inertia_kg_m2 + seg.mass_kg * d2
    rigid = table != "course"
    return SphericalKnee(table=table, subject=subject, segment=seg, gravity_m_s2=g, D=D,
                         J=D if rigid else seg.mass_kg * d2, mgd=seg.mass_kg * g * math.sqrt(d2),
                         rigid=rigid,
                         axial_inertia_kg_m2=knee_axial_inertia(table, subject) if rigid else 0.0)


def build_model(kind: str, subject: Subject, table: str = "winter",
                gravity_m_s2: float = STANDARD_GRAVITY) -> Chain | SphericalKnee:
    """Any model of :data:`KINDS` by name."""
    if kind == "knee-spherical":
        return build_spherical_knee(subject, table, gravity_m_s2)
    if kind not in KINDS:
        raise InputError("model", kind, ", ".join(KINDS))
    return build_chain(kind, subject, table, gravity_m_s2)
