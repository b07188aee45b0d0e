"""Anthropometric tables: from a subject's mass and height to segment parameters.

Each table is a named model (``course``, ``winter``, ``de-leva-male``, ...) with its source,
equations and units in its docstring. A table turns a :class:`~limbsim.model.subject.Subject` into
:class:`Segment` objects for a limb:

- ``arm``: upper arm, forearm, hand (shoulder -> elbow -> wrist);
- ``leg``: thigh, shank, foot (hip -> knee -> ankle);
- ``knee``: one shank+foot segment swinging about the knee (the seated knee).

:data:`TABLES` holds every table by name, in the order :func:`table_names` lists them. Each table
has a ``name``, a one-line ``reference``, the ``limbs`` it defines and one method per limb.

Segment frames. Every segment has a long axis from its proximal joint to its distal joint; its
centre of mass (COM) lies ``com_m`` along that axis and ``com_offset_m`` perpendicular to it,
positive anterior when the limb hangs in its neutral posture. Only the foot (and a shank+foot
segment built with :func:`combine_segments`) has an offset: the foot's axis at neutral ankle
continues the shank's axis (so the ankle joint angle is zero), and its COM lies in front of and
below the ankle.

Foot geometry (all tables). Tables give the foot's length heel to toe and its COM as a fraction
of that length from the heel. limbsim places the ankle above the sole at the Drillis & Contini
ankle height ``FOOT_ANKLE_HEIGHT`` x H and a fraction ``FOOT_ANKLE_FROM_HEEL`` of the foot length
in front of the heel, and the COM at half the ankle height above the sole. These two placements
are approximations (documented, not from a table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal, Protocol

from limbsim.errors import InputError
from limbsim.model.subject import Subject

#: Ankle-joint height above the sole as a fraction of body height (Drillis & Contini via Winter
#: Fig. 4.1: 0.039 H).
FOOT_ANKLE_HEIGHT = 0.039
#: Ankle position in front of the heel as a fraction of the heel-to-toe foot length (assumed).
FOOT_ANKLE_FROM_HEEL = 0.25
#: Head of the second metatarsal in front of the heel as a fraction of the heel-to-toe foot length
#: (assumed; with the ankle at 0.25 it puts Winter's foot COM, midway between the malleolus and the
#: MT2 head, at 0.5 of the foot length).
FOOT_MT2_FROM_HEEL = 0.75
#: Winter's (Dempster's) foot radius of gyration about the COM, 0.475 of *his* foot length (lateral
#: malleolus to MT2 head), restated as a fraction of the heel-to-toe length that
#: :func:`foot_segment` takes: 0.475 x (0.75 - 0.25) = 0.2375. See :class:`SegmentsWinter`.
WINTER_FOOT_RADIUS_HEEL_TOE = 0.475 * (FOOT_MT2_FROM_HEEL - FOOT_ANKLE_FROM_HEEL)

LIMBS = ("arm", "leg", "knee")
#: The segments of each limb, proximal to distal (the names of ``[[subject.segment]]``).
SEGMENT_NAMES = {"arm": ("upper_arm", "forearm", "hand"), "leg": ("thigh", "shank", "foot"),
                 "knee": ("shank_foot",)}


@dataclass(frozen=True)
class Segment:
    """One rigid body segment, SI units.

    Attributes
    ----------
    name
        ``upper_arm``, ``forearm``, ``hand``, ``thigh``, ``shank``, ``foot`` or ``shank_foot``.
    mass_kg
        Segment mass.
    length_m
        Proximal joint to distal joint (for the hand and foot: to the distal landmark).
    com_m
        COM distance from the proximal joint along the segment axis.
    com_offset_m
        COM distance perpendicular to the axis, anterior positive (non-zero for the foot and for
        a ``shank_foot`` built by :func:`combine_segments`).
    inertia_kg_m2
        Moment of inertia about the COM, about the medio-lateral (flexion) axis.
    """

    name: str
    mass_kg: float
    length_m: float
    com_m: float
    com_offset_m: float
    inertia_kg_m2: float


def foot_segment(height_m: float, mass_kg: float, length_m: float, com_from_heel: float,
                 radius_of_gyration: float) -> Segment:
    """The foot as a :class:`Segment` in the shank's neutral frame (see the module docstring).

    ``length_m`` is heel to toe, ``com_from_heel`` the COM as a fraction of it, and
    ``radius_of_gyration`` about the COM as a fraction of it.
    """
    ankle_height = FOOT_ANKLE_HEIGHT * height_m
    return Segment(
        name="foot",
        mass_kg=mass_kg,
        length_m=length_m,
        com_m=ankle_height / 2.0,
        com_offset_m=(com_from_heel - FOOT_ANKLE_FROM_HEEL) * length_m,
        inertia_kg_m2=mass_kg * (radius_of_gyration * length_m) ** 2,
    )


def combine_segments(proximal: Segment, distal: Segment, name: str = "shank_foot") -> Segment:
    """Two segments rigidly joined at neutral posture, as one :class:`Segment`.

    The distal segment hangs from the proximal one's distal joint with its axis continuing the
    proximal axis (the foot at neutral ankle, placed by :func:`foot_segment`). In the proximal
    frame (x along the axis from the proximal joint, y perpendicular, anterior positive) the COMs
    are r_p = (a_p, b_p) and r_d = (l_p + a_d, b_d). The result, exactly (planar rigid body):

        m = m_p + m_d
        r_c = (m_p r_p + m_d r_d) / m
        I_c = I_p + m_p |r_p - r_c|^2 + I_d + m_d |r_d - r_c|^2   (parallel-axis theorem)

    Its length is the proximal segment's (for the seated knee: knee to ankle), so a chain's
    distal joint stays where it was. Units are those of the segments (SI).
    """
    m_p, m_d = proximal.mass_kg, distal.mass_kg
    mass = m_p + m_d
    xp, yp = proximal.com_m, proximal.com_offset_m
    xd, yd = proximal.length_m + distal.com_m, distal.com_offset_m
    xc = (m_p * xp + m_d * xd) / mass
    yc = (m_p * yp + m_d * yd) / mass
    inertia = (proximal.inertia_kg_m2 + m_p * ((xp - xc) ** 2 + (yp - yc) ** 2)
               + distal.inertia_kg_m2 + m_d * ((xd - xc) ** 2 + (yd - yc) ** 2))
    return Segment(name, mass, proximal.length_m, xc, yc, inertia)


def _straight(name: str, mass: float, length: float, com_fraction: float,
              radius_fraction: float) -> Segment:
    """A segment with its COM on its axis and I = m (r l)^2."""
    return Segment(name, mass, length, com_fraction * length, 0.0,
                   mass * (radius_fraction * length) ** 2)


class SegmentTable(Protocol):
    """What every entry of :data:`TABLES` provides."""

    @property
    def name(self) -> str:
        """The table's name, as given to :func:`segments` (``winter``)."""

    @property
    def reference(self) -> str:
        """One-line source reference (printed by the CLI)."""

    @property
    def limbs(self) -> tuple[str, ...]:
        """The limbs of :data:`LIMBS` the table defines."""

    def arm(self, s: Subject) -> tuple[Segment, ...]: ...

    def leg(self, s: Subject) -> tuple[Segment, ...]: ...

    def knee(self, s: Subject) -> tuple[Segment, ...]: ...


class CourseTable:
    """``course``: exactly the formulas of the course documents (``../shared/seeds``).

    Arm (assignment 3, CalculateAnthropometry), BW in kg and BH in m:

    ====== ========= =========== ============ ==========================
    link   mass      length l    COM a        radius of gyration (COM)
    ====== ========= =========== ============ ==========================
    1 arm  0.028 BW  0.172 BH    0.436 l      0.322 l
    2 fore 0.016 BW  0.157 BH    0.430 l      0.303 l
    3 hand 0.006 BW  0.0575 BH   0.494 l      0.297 l
    ====== ========= =========== ============ ==========================

    with I = m (r l)^2 about the COM (Winter's radii, as the assignment says).

    Seated knee (knee-joint-matrix-form): L = 0.407 BH_cm/160 m, m = 2.76 BW/60 kg, COM at L/2,
    I = m L^2/3 and the equation's inertia D = I + m L^2/4. I = m L^2/3 is already the rod's
    inertia about its end, so D counts the parallel-axis term twice (D = 7/12 m L^2 instead of
    1/3 m L^2). limbsim keeps the double count here, on purpose, so that every printed number of
    the course is reproduced (D = 0.3595658293 kg m^2 for BW 70 kg, BH 172 cm): the segment's
    inertia about its COM is set to the course's I. Use ``winter`` or ``de-leva-*`` for a
    physically consistent shank.

    Leg (thigh, shank, foot): masses from the seed's Table 1.2 (0.100, 0.0465, 0.0145 BW),
    lengths from Table 1.4 (23.20, 24.70, 14.84 % BH), COM from Table 1.5, Dempster column
    (43.3, 43.3, 42.9 % from the proximal end; the foot's from the heel). The seed has no radii
    of gyration for the leg; like the arm, limbsim uses Winter's Table 4.1 (0.323, 0.302, and 0.475 for the
    foot, rescaled to the heel-to-toe length as WINTER_FOOT_RADIUS_HEEL_TOE).
    """

    name = "course"
    reference = "Course assignment 3 (Biomodelling, ITS) and its knee matrix form; see DESIGN.md"
    limbs = LIMBS

    def arm(self, s: Subject) -> tuple[Segment, ...]:
        rows = (("upper_arm", 0.028, 0.172, 0.436, 0.322),
                ("forearm", 0.016, 0.157, 0.430, 0.303),
                ("hand", 0.006, 0.0575, 0.494, 0.297))
        return tuple(_straight(name, m * s.mass_kg, f * s.height_m, com, r)
                     for name, m, f, com, r in rows)

    def leg(self, s: Subject) -> tuple[Segment, ...]:
        return (
            _straight("thigh", 0.100 * s.mass_kg, 0.2320 * s.height_m, 0.433, 0.323),
            _straight("shank", 0.0465 * s.mass_kg, 0.2470 * s.height_m, 0.433, 0.302),
            foot_segment(s.height_m, 0.0145 * s.mass_kg, 0.1484 * s.height_m, 0.429,
                         WINTER_FOOT_RADIUS_HEEL_TOE),
        )

    def knee(self, s: Subject) -> tuple[Segment, ...]:
        length = 0.407 * (100.0 * s.height_m) / 160.0
        mass = 2.76 * s.mass_kg / 60.0
        return (Segment("shank_foot", mass, length, length / 2.0, 0.0, mass * length**2 / 3.0),)


class SegmentsWinter:
    """``winter``: Dempster's segment parameters as tabulated by Winter, with Drillis & Contini lengths.

    For each segment, with BW the body mass (kg) and H the body height (m):

        m = f_m BW,   l = f_l H,   a = f_a l (from the proximal joint),   I = m (k l)^2

    I is about the COM, kg m^2; f_m, f_a and k (= k_COM) from Winter's Table 4.1, f_l from his
    Fig. 4.1 (Drillis & Contini; landmark heights as fractions of H):

    ========== ======= ======= ======= ======= =========================================
    segment    f_m     f_l     f_a     k       Table 4.1 endpoints
    ========== ======= ======= ======= ======= =========================================
    upper arm  0.028   0.186   0.436   0.322   glenohumeral axis to elbow axis
    forearm    0.016   0.146   0.430   0.303   elbow axis to ulnar styloid
    hand       0.006   0.108   0.506   0.297   wrist axis to knuckle II, middle finger
    thigh      0.100   0.245   0.433   0.323   greater trochanter to femoral condyles
    shank      0.0465  0.246   0.433   0.302   femoral condyles to medial malleolus
    foot       0.0145  0.152   0.50    0.475   lateral malleolus to head of metatarsal II
    foot+leg   0.061   0.246   0.606   0.416   femoral condyles to medial malleolus
    ========== ======= ======= ======= ======= =========================================

    Thigh 0.245 = 0.530 - 0.285 (hip to knee height), leg 0.246 = 0.285 - 0.039 (knee to ankle
    height). Fig. 4.1's hand length (wrist to fingertip) is longer than Table 4.1's hand segment
    (wrist to knuckle II), so the hand's COM and radius, as fractions of 0.108 H, sit somewhat
    further from the wrist than Dempster measured; the hand is the chain's last link, so only its
    own COM and inertia are affected.

    Foot. :func:`foot_segment` takes the heel-to-toe length 0.152 H. Winter's foot COM lies midway
    between the lateral malleolus and the MT2 head; with the ankle at ``FOOT_ANKLE_FROM_HEEL`` =
    0.25 and the MT2 head at ``FOOT_MT2_FROM_HEEL`` = 0.75 of the foot length from the heel, that
    is 0.5 of the heel-to-toe length. Winter's k = 0.475 is a fraction of his own foot length
    (malleolus to MT2 head, here 0.5 of heel to toe), so the radius is
    ``WINTER_FOOT_RADIUS_HEEL_TOE`` = 0.475 x 0.5 = 0.2375 of the heel-to-toe length. (0.475 of
    the whole foot would be 95 % of the largest radius any mass spread over the foot's length can
    have; de Leva's foot has 0.257 male, 0.299 female.)

    Seated knee: Winter's own "foot + leg" row, one segment from the knee, its length the leg's
    (0.246 H), mass 0.061 BW, COM 0.606 l on the axis and I = m (0.416 l)^2 about the COM. The
    row's k_prox = 0.735 agrees: sqrt(0.416^2 + 0.606^2) = 0.735.

    The same fractions also appear in the course seed's Table 1.2.

    References
    ----------
    Winter DA, *Biomechanics and Motor Control of Human Movement*, Wiley, ch. 4: Table 4.1 (after
    Dempster 1955) and Fig. 4.1 (after Drillis & Contini 1966).
    """

    name = "winter"
    reference = "Winter, Biomechanics and Motor Control of Human Movement, Table 4.1 (Dempster) and Fig. 4.1"
    limbs = LIMBS

    def arm(self, s: Subject) -> tuple[Segment, ...]:
        rows = (("upper_arm", 0.028, 0.186, 0.436, 0.322),
                ("forearm", 0.016, 0.146, 0.430, 0.303),
                ("hand", 0.006, 0.108, 0.506, 0.297))
        return tuple(_straight(name, m * s.mass_kg, f * s.height_m, com, r)
                     for name, m, f, com, r in rows)

    def leg(self, s: Subject) -> tuple[Segment, ...]:
        return (
            _straight("thigh", 0.100 * s.mass_kg, 0.245 * s.height_m, 0.433, 0.323),
            _straight("shank", 0.0465 * s.mass_kg, 0.246 * s.height_m, 0.433, 0.302),
            foot_segment(s.height_m, 0.0145 * s.mass_kg, 0.152 * s.height_m, 0.50,
                         WINTER_FOOT_RADIUS_HEEL_TOE),
        )

    def knee(self, s: Subject) -> tuple[Segment, ...]:
        return (_straight("shank_foot", 0.061 * s.mass_kg, 0.246 * s.height_m, 0.606, 0.416),)


@dataclass(frozen=True)
class _DeLevaRow:
    length_mm: float
    mass_percent: float
    com_percent: float
    r_sag_percent: float


class SegmentsDeLeva1996:
    """``de-leva-male`` and ``de-leva-female``: de Leva (1996), Table 4 (adjusted Zatsiorsky-Seluyanov).

    For each segment, with BW the body mass (kg), H the body height (m) and H_ref the table's
    reference stature (1.741 m male, 1.735 m female):

        l = l_ref H / H_ref,   m = (mass %/100) BW,   a = (CM %/100) l,   I = m (r_sag/100 l)^2

    l_ref in mm at H_ref; the CM is measured from the first endpoint; I is about the CM, about the
    sagittal-plane normal (flexion) axis. Values female / male:

    ========= ============ ============== ============= ============= ===========
    segment   endpoints    l_ref (mm)     mass %        CM %          r_sag %
    ========= ============ ============== ============= ============= ===========
    upper arm SJC to EJC   275.1 / 281.7  2.55 / 2.71   57.54 / 57.72 27.8 / 28.5
    forearm   EJC to WJC   264.3 / 268.9  1.38 / 1.62   45.59 / 45.74 26.1 / 27.6
    hand      WJC to MET3  78.0 / 86.2    0.56 / 0.61   74.74 / 79.00 53.1 / 62.8
    thigh     HJC to KJC   368.5 / 422.2  14.78 / 14.16 36.12 / 40.95 36.9 / 32.9
    shank     KJC to LMAL  432.3 / 434.0  4.81 / 4.33   44.16 / 44.59 27.1 / 25.5
    foot      HEEL to TTIP 228.3 / 258.1  1.29 / 1.37   40.14 / 44.15 29.9 / 25.7
    ========= ============ ============== ============= ============= ===========

    (SJC, EJC, WJC, HJC, KJC: shoulder, elbow, wrist, hip, knee joint centres; MET3: third
    metacarpale; LMAL: lateral malleolus; TTIP: tip of the longest toe.)

    Choices. The hand is the WJC-MET3 row because it is the one with a tabulated length; its CM
    and radius are fractions of that short wrist-to-knuckle distance, so ``length_m`` of the hand
    ends at the third metacarpal head, not the fingertip. The foot is the HEEL-TTIP row, whose CM
    is from the heel: it goes straight into :func:`foot_segment`. The shank is KJC-LMAL; its
    distal end is taken as the ankle joint.

    Seated knee: one segment, shank and foot at neutral ankle combined exactly by
    :func:`combine_segments` (total mass, mass-weighted COM, parallel-axis inertia); its COM lies
    slightly anterior of the shank axis because the foot's does.

    The table name chooses the sex; the subject's ``sex`` is not consulted.

    References
    ----------
    de Leva P (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters.
    J Biomech 29(9):1223-1230, Table 4.
    """

    _ROWS: ClassVar[dict[str, dict[str, _DeLevaRow]]] = {
        "female": {
            "upper_arm": _DeLevaRow(275.1, 2.55, 57.54, 27.8),
            "forearm": _DeLevaRow(264.3, 1.38, 45.59, 26.1),
            "hand": _DeLevaRow(78.0, 0.56, 74.74, 53.1),
            "thigh": _DeLevaRow(368.5, 14.78, 36.12, 36.9),
            "shank": _DeLevaRow(432.3, 4.81, 44.16, 27.1),
            "foot": _DeLevaRow(228.3, 1.29, 40.14, 29.9),
        },
        "male": {
            "upper_arm": _DeLevaRow(281.7, 2.71, 57.72, 28.5),
            "forearm": _DeLevaRow(268.9, 1.62, 45.74, 27.6),
            "hand": _DeLevaRow(86.2, 0.61, 79.00, 62.8),
            "thigh": _DeLevaRow(422.2, 14.16, 40.95, 32.9),
            "shank": _DeLevaRow(434.0, 4.33, 44.59, 25.5),
            "foot": _DeLevaRow(258.1, 1.37, 44.15, 25.7),
        },
    }
    #: Reference statures of Table 4, mm.
    REFERENCE_STATURE_MM: ClassVar[dict[str, float]] = {"female": 1735.0, "male": 1741.0}

    limbs = LIMBS

    def __init__(self, sex: Literal["male", "female"]) -> None:
        if sex not in self._ROWS:
            raise InputError("de Leva sex", sex, "male or female")
        self.sex = sex
        self.name = f"de-leva-{sex}"
        self.reference = (f"de Leva P (1996) J Biomech 29:1223-1230, Table 4, {sex} "
                          f"(reference stature {self.REFERENCE_STATURE_MM[sex]:g} mm)")

    def _segment(self, name: str, s: Subject) -> Segment:
        row = self._ROWS[self.sex][name]
        length = row.length_mm * s.height_m / self.REFERENCE_STATURE_MM[self.sex]
        mass = row.mass_percent / 100.0 * s.mass_kg
        if name == "foot":
            return foot_segment(s.height_m, mass, length, row.com_percent / 100.0,
                                row.r_sag_percent / 100.0)
        return _straight(name, mass, length, row.com_percent / 100.0, row.r_sag_percent / 100.0)

    def arm(self, s: Subject) -> tuple[Segment, ...]:
        return tuple(self._segment(name, s) for name in ("upper_arm", "forearm", "hand"))

    def leg(self, s: Subject) -> tuple[Segment, ...]:
        return tuple(self._segment(name, s) for name in ("thigh", "shank", "foot"))

    def knee(self, s: Subject) -> tuple[Segment, ...]:
        return (combine_segments(self._segment("shank", s), self._segment("foot", s)),)


# -- the seed's Table 1.3 investigators ------------------------------------------------------
#: Segment order of the Table 1.3 tables below, the seed's words for them, and each limb's rows.
_SEED_SEGMENTS = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
_SEED_WORDS = {"upper_arm": "upper arm", "forearm": "lower arm", "hand": "hand", "thigh": "thigh",
               "shank": "calf", "foot": "foot"}
_SEED_INDEX = {"arm": (0, 1, 2), "leg": (3, 4, 5), "knee": (4, 5)}
#: Seed Table 1.4, segment lengths, % of body height (foot: heel to toe).
SEED_LENGTH_PERCENT_BH = (17.20, 15.70, 5.75, 23.20, 24.70, 14.84)
#: Seed Table 1.5, COM from the proximal end, % of segment length (foot: from the heel).
SEED_COM_PERCENT = {"Dempster": (43.6, 43.0, 49.4, 43.3, 43.3, 42.9),
                    "Hall": (43.6, 43.0, 46.8, 43.3, 43.4, 50.0)}
#: Winter Table 4.1 k_COM as fractions of the segment length (the foot's restated for its
#: heel-to-toe length, see :data:`WINTER_FOOT_RADIUS_HEEL_TOE`).
WINTER_RADIUS = (0.322, 0.303, 0.297, 0.323, 0.302, WINTER_FOOT_RADIUS_HEEL_TOE)


class _SegmentWeightsTable:
    """Shared equations of the seed's Table 1.3 tables (see :class:`SegmentsDempster`)."""

    name: ClassVar[str]
    reference: ClassVar[str]
    investigator: ClassVar[str]
    #: Table 1.3, % of body weight: upper arm, lower arm, hand, thigh, calf, foot (None: no value).
    mass_percent: ClassVar[tuple[float | None, ...]]
    #: Which column of Table 1.5 gives the COM.
    com_column: ClassVar[str] = "Dempster"

    @property
    def limbs(self) -> tuple[str, ...]:
        return tuple(limb for limb in LIMBS if not self._missing(limb))

    def _missing(self, limb: str) -> tuple[str, ...]:
        return tuple(_SEED_SEGMENTS[i] for i in _SEED_INDEX[limb] if self.mass_percent[i] is None)

    def _segments(self, limb: str, s: Subject) -> list[Segment]:
        missing = self._missing(limb)
        if missing:
            words = " and ".join(_SEED_WORDS[n] for n in missing)
            raise InputError(
                "subject.segments", self.name,
                f"for the {limb}, a table that gives the {words}: {', '.join(table_names(limb))}",
                f"{self.investigator} gives no value for the {words} in the seed's Table 1.3; "
                f"'{self.name}' works for the {' and '.join(self.limbs)}")
        out = []
        for i in _SEED_INDEX[limb]:
            name, mass_percent = _SEED_SEGMENTS[i], self.mass_percent[i] or 0.0
            mass = mass_percent / 100.0 * s.mass_kg
            length = SEED_LENGTH_PERCENT_BH[i] / 100.0 * s.height_m
            com = SEED_COM_PERCENT[self.com_column][i] / 100.0
            if name == "foot":
                out.append(foot_segment(s.height_m, mass, length, com, WINTER_RADIUS[i]))
            else:
                out.append(_straight(name, mass, length, com, WINTER_RADIUS[i]))
        return out

    def arm(self, s: Subject) -> tuple[Segment, ...]:
        return tuple(self._segments("arm", s))

    def leg(self, s: Subject) -> tuple[Segment, ...]:
        return tuple(self._segments("leg", s))

    def knee(self, s: Subject) -> tuple[Segment, ...]:
        shank, foot = self._segments("knee", s)
        return (combine_segments(shank, foot),)


class SegmentsDempster(_SegmentWeightsTable):
    """``dempster``: Dempster's segment weights from the course seed's Table 1.3.

    The seed's Table 1.3 investigators (``harless``, ``braune-fischer``, ``fischer``,
    ``dempster``, ``clauser``, ``hall``) share these equations and differ in their masses. With BW
    the body mass (kg) and H the body height (m), for each segment:

        m = (w/100) BW,   l = (L/100) H,   a = (c/100) l,   I = m (k l)^2 about the COM

    w from Table 1.3 (% of body weight), L from Table 1.4 (% of body height), c from Table 1.5
    (% of the length from the proximal end; the foot's from the heel), k from Winter's Table 4.1
    (the seed gives no radii):

    =========== ======= ============== ========== ======= ===================
    segment     L       c (Dempster)   c (Hall)   k       w (Dempster)
    =========== ======= ============== ========== ======= ===================
    upper arm   17.20   43.6           43.6       0.322   2.8
    lower arm   15.70   43.0           43.0       0.303   1.6
    hand        5.75    49.4           46.8       0.297   0.6
    thigh       23.20   43.3           43.3       0.323   9.9
    calf        24.70   43.3           43.4       0.302   4.6
    foot        14.84   42.9           50.0       0.2375  1.4
    =========== ======= ============== ========== ======= ===================

    Table 1.5 has only a Dempster and a Hall column: ``hall`` uses Hall's, every other
    investigator Dempster's. The foot's k is Winter's 0.475 restated for the heel-to-toe length
    (0.2375, see :class:`SegmentsWinter`); the foot is placed by :func:`foot_segment`. The seated
    knee is the calf and the foot combined by :func:`combine_segments`.

    References
    ----------
    Course seed (assignment 3, upper limb and knee extension), Tables 1.3-1.5; radii from Winter,
    *Biomechanics and Motor Control of Human Movement*, Table 4.1. The investigators' own
    publications were not consulted.
    """

    name = "dempster"
    investigator = "Dempster"
    reference = "Dempster segment weights, course seed Tables 1.3-1.5; radii Winter Table 4.1"
    mass_percent = (2.8, 1.6, 0.6, 9.9, 4.6, 1.4)


class SegmentsHarless(_SegmentWeightsTable):
    """``harless``: Harless's segment weights from the course seed's Table 1.3.

    Masses, % of body weight: upper arm 3.2, lower arm 1.7, hand 0.9, thigh 11.9, calf 4.6,
    foot 2.0. Lengths (Table 1.4), COM (Table 1.5, Dempster column), radii (Winter Table 4.1) and
    equations as in :class:`SegmentsDempster`.

    References
    ----------
    Course seed (assignment 3), Table 1.3, Harless column; see :class:`SegmentsDempster`.
    """

    name = "harless"
    investigator = "Harless"
    reference = "Harless segment weights, course seed Table 1.3; lengths/COM Tables 1.4-1.5"
    mass_percent = (3.2, 1.7, 0.9, 11.9, 4.6, 2.0)


class SegmentsBrauneFischer(_SegmentWeightsTable):
    """``braune-fischer``: Braune & Fischer's segment weights from the course seed's Table 1.3.

    Masses, % of body weight: upper arm 3.3, lower arm 2.1, hand 0.8, thigh 10.7, calf 4.8,
    foot 1.7. Lengths (Table 1.4), COM (Table 1.5, Dempster column), radii (Winter Table 4.1) and
    equations as in :class:`SegmentsDempster`.

    References
    ----------
    Course seed (assignment 3), Table 1.3, Braune & Fischer column; see :class:`SegmentsDempster`.
    """

    name = "braune-fischer"
    investigator = "Braune & Fischer"
    reference = "Braune & Fischer segment weights, course seed Table 1.3; lengths/COM Tables 1.4-1.5"
    mass_percent = (3.3, 2.1, 0.8, 10.7, 4.8, 1.7)


class SegmentsFischer(_SegmentWeightsTable):
    """``fischer``: Fischer's segment weights from the course seed's Table 1.3 (leg and knee only).

    Masses, % of body weight: upper arm 2.8, thigh 11.0, calf 4.5, foot 2.1. Fischer gives no
    lower arm and no hand, so the ``arm`` raises :class:`~limbsim.errors.InputError` naming the
    tables that have them. Lengths (Table 1.4), COM (Table 1.5, Dempster column), radii (Winter
    Table 4.1) and equations as in :class:`SegmentsDempster`.

    References
    ----------
    Course seed (assignment 3), Table 1.3, Fischer column; see :class:`SegmentsDempster`.
    """

    name = "fischer"
    investigator = "Fischer"
    reference = "Fischer segment weights (no lower arm, hand), course seed Table 1.3; Tables 1.4-1.5"
    mass_percent = (2.8, None, None, 11.0, 4.5, 2.1)


class SegmentsClauser(_SegmentWeightsTable):
    """``clauser``: Clauser et al.'s segment weights from the course seed's Table 1.3.

    Masses, % of body weight: upper arm 2.6, lower arm 1.6, hand 0.7, thigh 10.3, calf 4.3,
    foot 1.5. Lengths (Table 1.4), COM (Table 1.5, Dempster column), radii (Winter Table 4.1) and
    equations as in :class:`SegmentsDempster`.

    References
    ----------
    Course seed (assignment 3), Table 1.3, Clauser et al. column; see :class:`SegmentsDempster`.
    """

    name = "clauser"
    investigator = "Clauser et al."
    reference = "Clauser et al. segment weights, course seed Table 1.3; lengths/COM Tables 1.4-1.5"
    mass_percent = (2.6, 1.6, 0.7, 10.3, 4.3, 1.5)


class SegmentsHall(_SegmentWeightsTable):
    """``hall``: Hall's segment weights and COM from the course seed's Tables 1.3 and 1.5.

    Masses, % of body weight: upper arm 3.25, lower arm 1.8, hand 0.65, thigh 10.5, calf 4.75,
    foot 1.43. COM from Table 1.5's Hall column (% from the proximal end): 43.6, 43.0, 46.8, 43.3,
    43.4, 50.0 (the foot's from the heel). Lengths (Table 1.4), radii (Winter Table 4.1) and
    equations as in :class:`SegmentsDempster`.

    References
    ----------
    Course seed (assignment 3), Tables 1.3 and 1.5, Hall columns; see :class:`SegmentsDempster`.
    """

    name = "hall"
    investigator = "Hall"
    reference = "Hall segment weights and COM, course seed Tables 1.3 and 1.5; length Table 1.4"
    mass_percent = (3.25, 1.8, 0.65, 10.5, 4.75, 1.43)
    com_column = "Hall"


#: Every table by name, in the order the CLI lists them.
TABLES: dict[str, SegmentTable] = {t.name: t for t in (
    CourseTable(), SegmentsWinter(), SegmentsDeLeva1996("male"), SegmentsDeLeva1996("female"),
    SegmentsHarless(), SegmentsBrauneFischer(), SegmentsFischer(), SegmentsDempster(),
    SegmentsClauser(), SegmentsHall(),
)}

#: The sex-specific table for a subject's sex (``unspecified`` has none; ``winter`` is the default).
TABLE_FOR_SEX: dict[str, str] = {"male": "de-leva-male", "female": "de-leva-female"}


def table_names(limb: str | None = None) -> tuple[str, ...]:
    """Names of the tables in :data:`TABLES`, in order; with ``limb``, only those defining it."""
    if limb is None:
        return tuple(TABLES)
    return tuple(name for name, t in TABLES.items() if limb in t.limbs)


def segments(table: str, limb: str, subject: Subject) -> tuple[Segment, ...]:
    """Segments of ``limb`` (``arm``, ``leg`` or ``knee``) for ``subject`` from ``table``.

    Raises :class:`InputError` naming the choices for an unknown table or limb, or the tables
    that define ``limb`` when ``table`` does not (``fischer`` has no arm).
    """
    if limb not in LIMBS:
        raise InputError("limb", limb, ", ".join(LIMBS))
    try:
        source = TABLES[table]
    except KeyError:
        raise InputError("subject.segments", table, ", ".join(TABLES)) from None
    table_segments = (source.arm(subject) if limb == "arm" else source.leg(subject)
                      if limb == "leg" else source.knee(subject))
    return tuple(_measured(seg, subject) for seg in table_segments)


def _measured(seg: Segment, subject: Subject) -> Segment:
    """``seg`` with the subject's measured values for it (``subject.measured``), if any.

    A value left out keeps the table's proportions, as OpenSim's scale tool does: the COM and
    its offset scale with a measured length, the moment of inertia keeps the table's radius of
    gyration as a fraction of the length (I = m (rho L)^2, with a measured mass and length)."""
    for m in subject.measured:
        if m.name == seg.name:
            given = m.given()
            scale = given.get("length_m", seg.length_m) / seg.length_m
            rho2 = seg.inertia_kg_m2 / (seg.mass_kg * seg.length_m**2)
            length = seg.length_m * scale
            proportional: dict[str, Any] = {
                "com_m": seg.com_m * scale, "com_offset_m": seg.com_offset_m * scale,
                "inertia_kg_m2": given.get("mass_kg", seg.mass_kg) * rho2 * length**2}
            out = replace(seg, **{**proportional, **given})
            if out.com_m > out.length_m:
                raise InputError(f"{m.field}.com_m", out.com_m,
                                 f"at most the segment's length, {out.length_m:g} m",
                                 "the COM is measured from the proximal joint along the segment")
            return out
    return seg


def check_measured(model: str, subject: Subject) -> None:
    """Raise :class:`InputError` naming the field if a measured segment of ``subject`` is not
    one of ``model``'s (``knee-spherical`` has none: its axial inertia comes from the table's
    shank and foot)."""
    names = SEGMENT_NAMES.get(model, ())
    for m in subject.measured:
        if m.name not in names:
            allowed = (", ".join(names) + f" (the {model} model's segments)" if names
                       else f"no measured segments for {model}")
            raise InputError(f"{m.field}.name", m.name, allowed)


#: de Leva (1996) Table 4, the shank's (KJC-LMAL) longitudinal radius of gyration about its CM,
#: fraction of its length, by sex; "unspecified" is the mean of the two.
SHANK_LONGITUDINAL_RADIUS = {"male": 0.103, "female": 0.093, "unspecified": 0.098}


def knee_axial_inertia(table: str, subject: Subject) -> float:
    """The seated-knee segment's moment of inertia about its knee-to-COM line, kg m^2.

    The tables give one (flexion-axis) radius of gyration; the rigid two-angle knee
    (:mod:`limbsim.physics.spherical`) also needs the inertia about the segment's own long axis.
    It is estimated from the table's ``leg`` shank and foot, combined as in
    :func:`combine_segments`:

        I_a = m_s (r_long L_s)^2 + I_f + m_s delta_s^2 + m_f delta_f^2

    with r_long the shank's longitudinal radius of gyration of de Leva (1996), Table 4 (0.103 of
    the KJC-LMAL length male, 0.093 female; 0.098 for ``unspecified``; the ``de-leva-*`` tables
    use their own sex), I_f the foot's inertia about its COM taken about the vertical axis equal
    to its flexion-axis value (the foot is long in the anterior direction about both axes), and
    delta the distances of the shank's and the foot's COMs from the knee-to-COM line of the
    table's ``knee`` segment (the model's axis; for ``winter`` its own shank+foot row, whose COM
    lies about 1 cm from that of the leg's shank and foot combined). Documented approximations:
    the shank's axis is taken parallel to that line (their angle is about 5 deg), and the foot's
    breadth is ignored.
    """
    _, shank, foot = segments(table, "leg", subject)
    sex = table.removeprefix("de-leva-") if table.startswith("de-leva-") else subject.sex
    (knee,) = segments(table, "knee", subject)  # the model's segment: its knee-to-COM line
    d = math.hypot(knee.com_m, knee.com_offset_m)
    ux, uy = knee.com_m / d, knee.com_offset_m / d

    def off_line(x: float, y: float) -> float:
        return abs(x * uy - y * ux)

    delta_s = off_line(shank.com_m, shank.com_offset_m)
    delta_f = off_line(shank.length_m + foot.com_m, foot.com_offset_m)
    own = shank.mass_kg * (SHANK_LONGITUDINAL_RADIUS[sex] * shank.length_m) ** 2
    return own + foot.inertia_kg_m2 + shank.mass_kg * delta_s**2 + foot.mass_kg * delta_f**2
