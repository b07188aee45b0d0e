"""Named passive joint-moment parameter sets, each named after its source.

Every set uses the one passive form of limbsim (DESIGN.md, "Physics conventions"): the moment,
positive in the direction of increasing clinical joint angle q (flexion positive; ankle
dorsiflexion positive), is

    tau_p = -c qdot + k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q))

with q, phi1, phi2 in rad; k2, k4 in 1/rad; k1, k3 in N m; c in N m s/rad. The second term pushes
the joint back into its range below the lower limit phi1 (towards flexion), the third pushes it
back above the upper limit phi2 (towards extension); between the limits the moment is nearly zero.

A set whose ``exponent_unit`` is ``"deg"`` reproduces the course's arm program, which evaluated
the exponents with the angle in degrees: ``exp(-k2 (q_deg - phi1_deg))`` with k2 in 1/deg. The
damping term always uses qdot in rad/s (as that program did).

:data:`PASSIVE_SETS` maps a set name to ``{joint name: PassiveParams}``:

=============================== =========================== =====================================
set                             joints                      source
=============================== =========================== =====================================
``course-table-1.1``            hip, knee, ankle            course assignment 3, Table 1.1
``davy-audu-1987``              hip, knee, ankle            Davy & Audu (1987), via SIMM code
``audu-1985``                   hip, knee                   Audu (1985) PhD thesis, Table 2.4
``course-arm-passive-normal``   shoulder, elbow, wrist      course arm program, BitBtnPassiveClick
``course-arm-passive-underdamped`` shoulder, elbow, wrist   course "Underdamped" table
``course-arm-passive-overdamped``  shoulder, elbow, wrist   course "Overdamped" table
``course-arm-active-1`` .. ``-3``  shoulder, elbow, wrist   course active "Condition 1/2/3" tables
=============================== =========================== =====================================

Riener & Edrich (1999) is not a per-joint set: its hip, knee and ankle moments each depend on the
neighbouring joint angles. It is the coupled model ``"riener-edrich-1999"`` of a scenario's
``[coupled_passive]`` table (:data:`COUPLED_PASSIVE_MODELS`), implemented with the dynamics.

References
----------
- Course: "Assignment 3: upper limb and knee extension" (Biomodelling, ITS), in
  ``shared/seeds/assignment-3-upper-limb-and-knee-extension.txt``.
- Davy DT, Audu ML (1987). A dynamic optimization technique for predicting muscle forces in the
  swing phase of gait. J Biomech 20:187-201 (journal details unchecked; the numbers are from the
  SIMM/SD-FAST "Dynamics Pipeline" walking code that cites it; literature.md section 1a).
- Audu ML (1985). Optimal control modeling of lower extremity musculoskeletal motion. PhD
  thesis, Case Western Reserve University; Table 2.4 and the equation on p. 55 (via a public
  MATLAB transcription; literature.md section 1a).
- Riener R, Edrich T (1999). Identification of passive elastic joint moments in the lower
  extremities. J Biomech 32:539-544 (literature.md section 1b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from limbsim.physics.terms import coupled

ExponentUnit = Literal["rad", "deg"]

#: Units the exponent of a passive set may be evaluated in.
EXPONENT_UNITS: tuple[str, ...] = ("rad", "deg")

#: Names of the coupled (multi-joint) passive models a scenario's ``[coupled_passive] model``
#: may name. ``"none"`` switches coupling off.
COUPLED_PASSIVE_MODELS: tuple[str, ...] = coupled.MODELS


@dataclass(frozen=True)
class PassiveParams:
    """Parameters of the passive moment of one joint (see the module docstring for the form).

    Attributes
    ----------
    c
        Viscous damping, N m s/rad (>= 0).
    k1, k3
        Amplitudes of the lower-limit (extension) and upper-limit (flexion) exponentials, N m.
    k2, k4
        Their exponential rates: 1/rad, or 1/deg when ``exponent_unit == "deg"``.
    phi1_deg, phi2_deg
        Lower and upper limit angles, deg (clinical joint angle; phi1 < phi2).
    exponent_unit
        ``"rad"`` (published sets) or ``"deg"`` (the course arm program).
    """

    c: float
    k1: float
    k2: float
    k3: float
    k4: float
    phi1_deg: float
    phi2_deg: float
    exponent_unit: ExponentUnit = "rad"

    @property
    def phi1_rad(self) -> float:
        """Lower limit, rad."""
        return math.radians(self.phi1_deg)

    @property
    def phi2_rad(self) -> float:
        """Upper limit, rad."""
        return math.radians(self.phi2_deg)

    def moment(self, q_rad: ArrayLike, qdot_rad_s: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Reference evaluation of tau_p, N m, at joint angle ``q_rad`` and speed ``qdot_rad_s``.

        Plain NumPy, for tests, tables and plots; the simulator has its own compiled kernel.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        qd = np.asarray(qdot_rad_s, dtype=np.float64)
        if self.exponent_unit == "deg":
            x, lo, hi = np.degrees(q), self.phi1_deg, self.phi2_deg
        else:
            x, lo, hi = q, self.phi1_rad, self.phi2_rad
        result: NDArray[np.float64] = (-self.c * qd + self.k1 * np.exp(-self.k2 * (x - lo))
                                       - self.k3 * np.exp(-self.k4 * (hi - x)))
        return result


def _rad(*, c: float, k1: float, k2: float, phi1_rad: float, k3: float, k4: float,
         phi2_rad: float) -> PassiveParams:
    """A set published with its limits in radians."""
    return PassiveParams(c=c, k1=k1, k2=k2, k3=k3, k4=k4, phi1_deg=math.degrees(phi1_rad),
                         phi2_deg=math.degrees(phi2_rad), exponent_unit="rad")


def _arm(row: tuple[float, float, float, float, float, float, float]) -> PassiveParams:
    """A course arm row in the order the course's tables print it: c k1 k2 phi1 k3 k4 phi2."""
    c, k1, k2, phi1, k3, k4, phi2 = row
    return PassiveParams(c=c, k1=k1, k2=k2, k3=k3, k4=k4, phi1_deg=phi1, phi2_deg=phi2,
                         exponent_unit="deg")


COURSE_TABLE_1_1: dict[str, PassiveParams] = {
    "hip": PassiveParams(c=3.09, k1=2.6, k2=5.8, k3=8.7, k4=1.3, phi1_deg=-10.0, phi2_deg=10.0),
    "knee": PassiveParams(c=10.0, k1=6.1, k2=5.9, k3=10.5, k4=21.8, phi1_deg=10.0, phi2_deg=67.0),
    "ankle": PassiveParams(c=0.943, k1=2.0, k2=5.0, k3=2.0, k4=5.0, phi1_deg=-15.0, phi2_deg=25.0),
}
"""``course-table-1.1``: the course's Table 1.1, exactly as printed (exponent in 1/rad).

Kept so that a user can reproduce the assignment. Warnings:

- The printed form ``tau_p = -c thetadot + k1 e^{-k2(theta - phi1)} + k3 e^{k4(theta - phi2)}``
  has the wrong sign on the third term: it pushes the joint further past phi2. limbsim uses the
  restoring form ``- k3 e^{-k4(phi2 - q)}`` (DESIGN.md, "Where the course documents are wrong" 4).
- The values differ from Davy & Audu (1987), the nearest published source (literature.md 1a):
  hip c 3.09 vs 1.09; knee c 10.0 vs 1.0, k1 6.1 vs 3.1 and k4 21.8 vs 11.8, with the stiffness
  pairs attached to the opposite limits; ankle k3 2.0 vs 9.0; every phi differs (hip -10/10 vs
  10/110 deg, knee 10/67 vs 5.7/110 deg, ankle -15/25 vs -30/20 deg). They look like
  transcription errors (unconfirmed).
- The knee row cannot let a seated shank hang at 90 deg: its flexion limit (k3 10.5 N m,
  k4 21.8 /rad at 67 deg) already resists -1477 N m at 80 deg, so the shank rests near 63 deg
  (the root of tau_p(q) + m g d cos q = 0 for any shank with m g d of 5-9 N m).
"""

DAVY_AUDU_1987: dict[str, PassiveParams] = {
    "hip": _rad(c=1.09, k1=2.6, k2=5.8, phi1_rad=0.1745, k3=8.7, k4=1.3, phi2_rad=1.92),
    "knee": _rad(c=1.0, k1=10.5, k2=11.8, phi1_rad=0.1, k3=3.1, k4=5.9, phi2_rad=1.92),
    "ankle": _rad(c=0.943, k1=2.0, k2=5.0, phi1_rad=-0.5236, k3=9.0, k4=5.0, phi2_rad=0.3491),
}
"""``davy-audu-1987``: Davy & Audu (1987), from the SIMM/SD-FAST walking code that cites it.

The code's lines (literature.md 1a), in SIMM conventions with angles in rad, moments positive in
the direction of increasing SIMM angle:

- hip (flexion positive): ``2.6*exp(-5.8*(q-0.1745)) - 8.7*exp(-1.3*(1.92-q)) - 1.09*qdot``
- knee (SIMM knee angle negative in flexion):
  ``3.1*exp(-5.9*(q+1.92)) - 10.5*exp(-11.8*(-0.1-q)) - 1.0*qdot``
- ankle (dorsiflexion positive): ``2.0*exp(-5.0*(q+0.5236)) - 9.0*exp(-5.0*(0.3491-q)) - 0.943*qdot``

The hip and ankle lines already have limbsim's form and sign convention: phi1 = 0.1745 rad
(10.0 deg), phi2 = 1.92 rad (110.0 deg) at the hip; phi1 = -0.5236 rad (-30.0 deg), phi2 =
0.3491 rad (20.0 deg) at the ankle. For the knee, substitute the clinical flexion angle
q = -q_simm (so qdot = -qdot_simm) and take the moment in the flexion direction,
tau = -tau_simm:

    tau_simm = 3.1 exp(-5.9 (1.92 - q)) - 10.5 exp(-11.8 (q - 0.1)) + 1.0 qdot
    tau      = -1.0 qdot + 10.5 exp(-11.8 (q - 0.1)) - 3.1 exp(-5.9 (1.92 - q))

i.e. k1 = 10.5 N m, k2 = 11.8 /rad, phi1 = 0.1 rad (5.73 deg); k3 = 3.1 N m, k4 = 5.9 /rad,
phi2 = 1.92 rad (110.0 deg); c = 1.0 N m s/rad. The limits are stored as the exact radian values
converted to degrees. Units: k in N m and 1/rad, c in N m s/rad.
"""

AUDU_1985: dict[str, PassiveParams] = {
    "hip": _rad(c=0.0, k1=2.6, k2=5.8, phi1_rad=0.1744, k3=8.7, k4=1.3, phi2_rad=0.95),
    "knee": _rad(c=0.0, k1=10.5, k2=11.8, phi1_rad=0.09, k3=3.1, k4=5.9, phi2_rad=1.218),
}
"""``audu-1985``: Audu (1985) thesis, Table 2.4 and the equation for Mp on p. 55.

Knee, flexion a > 0 (as transcribed): ``t = -3.1 e^{-5.9(-a + 1.218)} + 10.5 e^{-11.8(a - 0.09)}``,
i.e. 10.5 N m / 11.8 /rad at the 0.09 rad (5.16 deg) extension limit and 3.1 N m / 5.9 /rad at
the 1.218 rad (69.8 deg) flexion limit. Hip: 2.6 / 5.8 at 0.1744 rad (9.99 deg) and 8.7 / 1.3 at
0.95 rad (54.4 deg); the transcription does not state the hip's sign convention, flexion
positive is assumed. No ankle row and **no damping was published: c = 0** (add one with an
explicit ``c`` in the scenario). The moments were measured with the hip extended; they do not
transfer to sitting (literature.md 1a).
"""

COURSE_ARM_PASSIVE_NORMAL: dict[str, PassiveParams] = {
    "shoulder": _arm((0.2, 2.5, 0.25, -20.0, 2.0, 0.20, 150.0)),
    "elbow": _arm((0.3, 3.0, 0.35, -5.0, 7.0, 0.45, 150.0)),
    "wrist": _arm((0.10, 1.8, 0.30, 0.0, 1.8, 0.30, 80.0)),
}
"""``course-arm-passive-normal``: the course arm program's passive test (BitBtnPassiveClick).

Exponent in degrees (k2, k4 in 1/deg), c in N m s/rad. The report's printed "Normal" table is
garbled (its columns are shifted); these are the values the program's code assigns.
"""

COURSE_ARM_PASSIVE_UNDERDAMPED: dict[str, PassiveParams] = {
    "shoulder": _arm((0.02, 2.5, 0.25, -20.0, 2.0, 0.2, 150.0)),
    "elbow": _arm((0.03, 3.0, 0.35, -5.0, 7.0, 0.45, 150.0)),
    "wrist": _arm((0.01, 1.8, 0.3, 0.0, 1.8, 0.3, 80.0)),
}
"""``course-arm-passive-underdamped``: the course's "Underdamped" table (damping / 10).

The course reports unbounded growth for this case; that is its integrator and clamps, not
physics (DESIGN.md, "Where the course documents are wrong" 7).
"""

COURSE_ARM_PASSIVE_OVERDAMPED: dict[str, PassiveParams] = {
    "shoulder": _arm((2.0, 2.5, 0.25, -20.0, 2.0, 0.2, 150.0)),
    "elbow": _arm((3.0, 3.0, 0.35, -5.0, 7.0, 0.45, 150.0)),
    "wrist": _arm((10.0, 1.8, 0.3, 0.0, 1.8, 0.3, 80.0)),
}
"""``course-arm-passive-overdamped``: the course's "Overdamped" table.

The wrist's c = 10 N m s/rad on a hand of ~1.4e-3 kg m^2 gives a damping rate c/I of ~1.7e4 1/s:
a stiff problem (explicit RK4 needs dt below ~0.16 ms, or use an implicit integrator).
"""

COURSE_ARM_ACTIVE_1: dict[str, PassiveParams] = {
    "shoulder": _arm((0.5, 0.1, 0.5, -45.0, 0.1, 0.5, 120.0)),
    "elbow": _arm((0.2, 0.1, 0.5, 0.0, 0.1, 0.5, 140.0)),
    "wrist": _arm((0.05, 0.01, 0.5, 0.0, 0.01, 0.5, 60.0)),
}
"""``course-arm-active-1``: the passive parameters of the course's active "Condition 1" table."""

COURSE_ARM_ACTIVE_2: dict[str, PassiveParams] = {
    "shoulder": _arm((0.8, 0.1, 0.5, -45.0, 0.1, 0.5, 120.0)),
    "elbow": _arm((0.5, 0.1, 0.5, 0.0, 0.1, 0.5, 280.0)),
    "wrist": _arm((0.35, 0.01, 0.5, 0.0, 0.01, 0.5, 120.0)),
}
"""``course-arm-active-2``: the passive parameters of the course's active "Condition 2" table."""

COURSE_ARM_ACTIVE_3: dict[str, PassiveParams] = {
    "shoulder": _arm((0.8, 0.1, 0.5, -45.0, 0.1, 0.5, 220.0)),
    "elbow": _arm((0.5, 0.1, 0.5, 0.0, 0.1, 0.5, 280.0)),
    "wrist": _arm((0.35, 0.01, 0.5, 0.0, 0.01, 0.5, 120.0)),
}
"""``course-arm-active-3``: the passive parameters of the course's active "Condition 3" table.

As Condition 2 but with the shoulder's upper limit at 220 deg. (The report's text under this
table repeats the Condition 2 discussion.)
"""

#: Every named set: ``PASSIVE_SETS[set_name][joint_name]``.
PASSIVE_SETS: dict[str, dict[str, PassiveParams]] = {
    "course-table-1.1": COURSE_TABLE_1_1,
    "davy-audu-1987": DAVY_AUDU_1987,
    "audu-1985": AUDU_1985,
    "course-arm-passive-normal": COURSE_ARM_PASSIVE_NORMAL,
    "course-arm-passive-underdamped": COURSE_ARM_PASSIVE_UNDERDAMPED,
    "course-arm-passive-overdamped": COURSE_ARM_PASSIVE_OVERDAMPED,
    "course-arm-active-1": COURSE_ARM_ACTIVE_1,
    "course-arm-active-2": COURSE_ARM_ACTIVE_2,
    "course-arm-active-3": COURSE_ARM_ACTIVE_3,
}

#: One line per set: where its numbers come from (for listings in the CLI and the GUI).
PASSIVE_SET_SOURCES: dict[str, str] = {
    "course-table-1.1": "Course assignment 3, Table 1.1 as printed (sign fixed; differs from "
                        "Davy & Audu 1987)",
    "davy-audu-1987": "Davy & Audu 1987, J Biomech 20:187-201, via the SIMM Dynamics Pipeline code",
    "audu-1985": "Audu 1985 PhD thesis, Table 2.4 (no damping published: c = 0)",
    "course-arm-passive-normal": "Course arm program, BitBtnPassiveClick (exponent in degrees)",
    "course-arm-passive-underdamped": "Course arm report, passive test 'Underdamped' table",
    "course-arm-passive-overdamped": "Course arm report, passive test 'Overdamped' table",
    "course-arm-active-1": "Course arm report, active test 'Condition 1' table",
    "course-arm-active-2": "Course arm report, active test 'Condition 2' table",
    "course-arm-active-3": "Course arm report, active test 'Condition 3' table",
}


def sets_with_joint(joint: str) -> tuple[str, ...]:
    """Names of the sets that have a row for ``joint``."""
    return tuple(name for name, rows in PASSIVE_SETS.items() if joint in rows)
