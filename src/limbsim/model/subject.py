"""The subject: body mass and height, the only inputs of a subject-specific model."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

from limbsim.errors import InputError

#: Accepted body mass, kg. Wide enough for children and heavy adults, narrow enough to catch
#: grams or pounds typed as kilograms.
MASS_RANGE_KG = (10.0, 250.0)
#: Accepted body height, m. Catches centimetres typed as metres (172 for 1.72).
HEIGHT_RANGE_M = (0.5, 2.5)

Sex = Literal["male", "female", "unspecified"]


def check_mass_kg(value: float, field: str = "subject.mass_kg") -> float:
    """Return ``value`` as float if it is a human body mass in kg, else raise :class:`InputError`."""
    lo, hi = MASS_RANGE_KG
    value = _finite(value, field, f"{lo:g} to {hi:g} kg")
    if not lo <= value <= hi:
        hint = None
        if lo * 1000 <= value <= hi * 1000:
            hint = f"this looks like grams; did you mean {value / 1000:g} kg?"
        elif value > hi and lo <= value / 2.20462 <= hi:
            hint = f"if this is in pounds, it is {value / 2.20462:.1f} kg"
        raise InputError(field, value, f"{lo:g} to {hi:g} kg", hint)
    return value


def check_height_m(value: float, field: str = "subject.height_m") -> float:
    """Return ``value`` as float if it is a human body height in m, else raise :class:`InputError`."""
    lo, hi = HEIGHT_RANGE_M
    value = _finite(value, field, f"{lo:g} to {hi:g} m")
    if not lo <= value <= hi:
        hint = None
        if lo * 100 <= value <= hi * 100:
            hint = f"this looks like centimetres; did you mean {value / 100:g} m?"
        elif lo * 1000 <= value <= hi * 1000:
            hint = f"this looks like millimetres; did you mean {value / 1000:g} m?"
        raise InputError(field, value, f"{lo:g} to {hi:g} m", hint)
    return value


def _finite(value: float, field: str, allowed: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, allowed) from None
    if not math.isfinite(value):
        raise InputError(field, value, allowed + " (a finite number)")
    return value


#: The measured fields of a segment (``[[subject.segment]]``), in the order they are written.
MEASURED_FIELDS = ("mass_kg", "length_m", "com_m", "com_offset_m", "inertia_kg_m2")


@dataclass(frozen=True)
class MeasuredSegment:
    """Measured (or scaled) parameters of one segment, replacing the anthropometric table's.

    A field left None keeps the table's proportions for this subject, so a weighed shank can be
    given by its mass alone (its inertia then keeps the table's radius of gyration; see
    :func:`limbsim.model.anthropometry.segments`). Units and frames are those of
    :class:`limbsim.model.anthropometry.Segment`: ``com_m`` along the segment's axis from its
    proximal joint, ``com_offset_m`` perpendicular to it (anterior positive), ``inertia_kg_m2``
    about the COM and the flexion axis. ``name`` is the segment's (``upper_arm``, ``forearm``,
    ``hand``; ``thigh``, ``shank``, ``foot``; ``shank_foot`` for the seated knee); ``field``
    prefixes the names in error messages (the scenario's ``subject.segment.<i>``).
    """

    name: str
    mass_kg: float | None = None
    length_m: float | None = None
    com_m: float | None = None
    com_offset_m: float | None = None
    inertia_kg_m2: float | None = None
    field: str = "subject.segment"

    def __post_init__(self) -> None:
        limits = {"mass_kg": ("more than 0 kg", lambda v: v > 0.0),
                  "length_m": ("more than 0 m", lambda v: v > 0.0),
                  "com_m": ("0 m or more (from the proximal joint)", lambda v: v >= 0.0),
                  "com_offset_m": ("a finite number, m", lambda v: True),
                  "inertia_kg_m2": ("more than 0 kg m^2 (about the COM)", lambda v: v > 0.0)}
        for name, (allowed, ok) in limits.items():
            value = getattr(self, name)
            if value is not None:
                value = _finite(value, f"{self.field}.{name}", allowed)
                object.__setattr__(self, name, value)
                if not ok(value):
                    raise InputError(f"{self.field}.{name}", value, allowed)
        if all(getattr(self, name) is None for name in MEASURED_FIELDS):
            raise InputError(f"{self.field}", self.name, "at least one of " + ", ".join(MEASURED_FIELDS),
                             "a measured segment with no measured value")

    def given(self) -> dict[str, float]:
        """The measured fields that are set."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name in MEASURED_FIELDS and getattr(self, f.name) is not None}


@dataclass(frozen=True)
class Subject:
    """A person, by body mass and height.

    Attributes
    ----------
    mass_kg
        Body mass (the seeds' BW), kg.
    height_m
        Body height (the seeds' BH), m. The course's knee formula uses BH in cm; limbsim converts.
    sex
        Used by the sex-specific de Leva tables, and for the rigid two-angle knee's axial
        inertia (:func:`limbsim.model.anthropometry.knee_axial_inertia`).
    measured
        :class:`MeasuredSegment` values that replace the table's for those segments
        (:func:`limbsim.model.anthropometry.segments`); at most one per segment name.
    """

    mass_kg: float
    height_m: float
    sex: Sex = "unspecified"
    measured: tuple[MeasuredSegment, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_kg", check_mass_kg(self.mass_kg))
        object.__setattr__(self, "height_m", check_height_m(self.height_m))
        if self.sex not in ("male", "female", "unspecified"):
            raise InputError("subject.sex", self.sex, "male, female or unspecified")
        object.__setattr__(self, "measured", tuple(self.measured))
        seen: set[str] = set()
        for m in self.measured:
            if m.name in seen:
                raise InputError(f"{m.field}.name", m.name, "each segment once",
                                 "an earlier measured table names this segment")
            seen.add(m.name)
