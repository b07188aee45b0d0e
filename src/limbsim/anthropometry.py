"""Anthropometric tables: from a subject's mass and height to segment parameters.

Each table is a named model (``course``, ``winter``, ``de-leva-male``, ...) with its source,
equations and units in its docstring. A table turns a :class:`~limbsim.subject.Subject` into
:class:`Segment` objects for a limb:

- ``arm``: upper arm, forearm, hand (shoulder -> elbow -> wrist);
- ``leg``: thigh, shank, foot (hip -> knee -> ankle);
- ``knee``: one shank+foot segment swinging about the knee (the seated knee).

Segment frames. Every segment has a long axis from its proximal joint to its distal joint; its
centre of mass (COM) lies ``com_m`` along that axis and ``com_offset_m`` perpendicular to it,
positive anterior when the limb hangs in its neutral posture. Only the foot has an offset: its
axis at neutral ankle continues the shank's axis (so the ankle joint angle is zero), and its COM
lies in front of and below the ankle.

Foot geometry (all tables). Tables give the foot's length heel to toe and its COM as a fraction
of that length from the heel. limbsim places the ankle above the sole at the Drillis & Contini
ankle height ``FOOT_ANKLE_HEIGHT`` x H and a fraction ``FOOT_ANKLE_FROM_HEEL`` of the foot length
in front of the heel, and the COM at half the ankle height above the sole. These two placements
are approximations (documented, not from a table).
"""

from __future__ import annotations

from dataclasses import dataclass

from limbsim.errors import InputError
from limbsim.subject import Subject

#: Ankle-joint height above the sole as a fraction of body height (Drillis & Contini via Winter
#: Fig. 4.1: 0.039 H).
FOOT_ANKLE_HEIGHT = 0.039
#: Ankle position in front of the heel as a fraction of the heel-to-toe foot length (assumed).
FOOT_ANKLE_FROM_HEEL = 0.25

LIMBS = ("arm", "leg", "knee")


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
        COM distance perpendicular to the axis, anterior positive (non-zero for the foot).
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
    of gyration for the leg; like the arm, limbsim uses Winter's Table 4.1 (0.323, 0.302, 0.475).
    """

    name = "course"
    reference = "Course assignment 3 (Biomodelling, ITS) and its knee matrix form; see DESIGN.md"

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
            foot_segment(s.height_m, 0.0145 * s.mass_kg, 0.1484 * s.height_m, 0.429, 0.475),
        )

    def knee(self, s: Subject) -> tuple[Segment, ...]:
        length = 0.407 * (100.0 * s.height_m) / 160.0
        mass = 2.76 * s.mass_kg / 60.0
        return (Segment("shank_foot", mass, length, length / 2.0, 0.0, mass * length**2 / 3.0),)


def _straight(name: str, mass: float, length: float, com_fraction: float,
              radius_fraction: float) -> Segment:
    """A segment with its COM on its axis and I = m (r l)^2."""
    return Segment(name, mass, length, com_fraction * length, 0.0,
                   mass * (radius_fraction * length) ** 2)


TABLES: dict[str, object] = {"course": CourseTable()}


def segments(table: str, limb: str, subject: Subject) -> tuple[Segment, ...]:
    """Segments of ``limb`` (``arm``, ``leg`` or ``knee``) for ``subject`` from ``table``.

    Raises :class:`InputError` naming the choices for an unknown table or limb.
    """
    if limb not in LIMBS:
        raise InputError("limb", limb, ", ".join(LIMBS))
    try:
        source = TABLES[table]
    except KeyError:
        raise InputError("subject.segments", table, ", ".join(TABLES)) from None
    result: tuple[Segment, ...] = getattr(source, limb)(subject)
    return result
