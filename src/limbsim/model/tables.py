"""The tables of a scenario: one pydantic model per TOML table, with its keys, defaults and ranges.

:mod:`limbsim.model.scenario` assembles them into :class:`~limbsim.model.scenario.Scenario` (and
documents the format). The tables of the joint terms other than passive and active are generated
from the force-term registry (:data:`JOINT_TABLES`), the muscle tables from the fields of
:class:`limbsim.model.muscles.Muscle`. Every table forbids unknown keys, and every field states its
allowed values in words (:func:`_field`); validators raise :class:`~limbsim.model.input_errors._Invalid`,
which :mod:`limbsim.model.input_errors` turns into an :class:`~limbsim.errors.InputError` naming the
dotted key.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from typing import TYPE_CHECKING, Any, Literal, get_args, get_type_hints

from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator, model_validator

from limbsim.errors import InputError
from limbsim.model import anthropometry
from limbsim.model.chain import MODEL_JOINTS
from limbsim.model.input_errors import _MISSING, _allowed_of, _did_you_mean, _Invalid
from limbsim.model.passive_sets import COUPLED_PASSIVE_MODELS, PASSIVE_SETS, PassiveParams
from limbsim.model.subject import MeasuredSegment, check_height_m, check_mass_kg
from limbsim.physics.methods import INTEGRATORS
from limbsim.physics.terms import JOINT_TERMS

#: Largest number of steps (duration_s / dt_s) a scenario may ask for.
MAX_STEPS = 50_000_000

# the types of three keys, spelt out for the type checker; their owners are MODEL_JOINTS
# (limbsim.model.chain), INTEGRATORS (limbsim.sim.solvers) and the coupled term's MODELS
ModelName = Literal["arm", "leg", "knee", "knee-spherical"]
Integrator = Literal["rk4", "semi-implicit-euler", "DOP853", "Radau", "LSODA"]
CoupledModel = Literal["none", "riener-edrich-1999"]
for _alias, _owner in ((ModelName, MODEL_JOINTS), (Integrator, INTEGRATORS),
                       (CoupledModel, COUPLED_PASSIVE_MODELS)):
    if set(get_args(_alias)) != set(_owner):
        raise ImportError(f"limbsim.model.tables: {_alias} differs from {sorted(_owner)}")

_PASSIVE_KEYS = ("c", "k1", "k2", "k3", "k4", "phi1_deg", "phi2_deg")


def _field(default: Any = ..., *, allowed: str, description: str, **constraints: Any) -> Any:
    """A pydantic field whose allowed values are also stated in words (for error messages)."""
    if "default_factory" in constraints:
        return Field(description=description, json_schema_extra={"allowed": allowed}, **constraints)
    return Field(default, description=description, json_schema_extra={"allowed": allowed},
                 **constraints)


def _finite(default: Any = ..., *, allowed: str, description: str, **constraints: Any) -> Any:
    """A float field that rejects NaN and infinity."""
    return _field(default, allowed=allowed, description=description, allow_inf_nan=False,
                  **constraints)


class _Table(BaseModel):
    """Base of every scenario table: unknown keys are errors, values are immutable, no coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class SegmentConfig(_Table):
    """``[[subject.segment]]``: one segment's measured or scaled parameters, replacing the
    table's (:class:`limbsim.model.subject.MeasuredSegment`; an omitted key keeps the table's
    proportions)."""

    name: str = _field(allowed="a segment of the model: upper_arm, forearm, hand (arm); thigh, "
                       "shank, foot (leg); shank_foot (knee)", description="Which segment.")
    mass_kg: float | None = _finite(None, allowed="more than 0 kg", description="Segment mass, kg.")
    length_m: float | None = _finite(None, allowed="more than 0 m",
                                     description="Proximal joint to distal joint (or landmark), m.")
    com_m: float | None = _finite(None, allowed="0 m or more, at most length_m",
                                  description="COM along the axis from the proximal joint, m.")
    com_offset_m: float | None = _finite(None, allowed="a finite number, m",
                                         description="COM off the axis, anterior positive, m.")
    inertia_kg_m2: float | None = _finite(None, allowed="more than 0 kg m^2",
                                          description="Moment of inertia about the COM (flexion axis).")

    def build(self, index: int) -> MeasuredSegment:
        """The :class:`~limbsim.model.subject.MeasuredSegment` (its errors name
        ``subject.segment.<index>``)."""
        return MeasuredSegment(field=f"subject.segment.{index}",
                               **self.model_dump(exclude_none=True))

    @model_validator(mode="after")
    def _values(self) -> SegmentConfig:
        try:
            self.build(0)
        except InputError as exc:  # the key relative to this table
            raise _Invalid(exc.field.rpartition(".")[2] if exc.field != "subject.segment.0"
                           else "", exc.value, exc.allowed, exc.hint) from None
        return self


class SubjectConfig(_Table):
    """``[subject]``: the person (see :class:`limbsim.model.subject.Subject`)."""

    mass_kg: float = _field(allowed="10 to 250 kg", description="Body mass (BW), kg.")
    height_m: float = _field(allowed="0.5 to 2.5 m", description="Body height (BH), m.")
    segments: str = _field("winter", allowed="a table of limbsim.model.anthropometry.TABLES",
                           description="Anthropometric table name.")
    sex: Literal["male", "female", "unspecified"] = _field(
        "unspecified", allowed="male, female or unspecified",
        description="Used by the sex-specific tables only.")
    segment: list[SegmentConfig] | None = _field(
        None, allowed="an array of tables ([[subject.segment]])",
        description="Measured segments, replacing the table's values for those segments.")

    @field_validator("mass_kg")
    @classmethod
    def _mass(cls, v: float) -> float:
        return check_mass_kg(v)

    @field_validator("height_m")
    @classmethod
    def _height(cls, v: float) -> float:
        return check_height_m(v)

    @field_validator("segments")
    @classmethod
    def _segments(cls, v: str) -> str:
        tables = tuple(anthropometry.TABLES)
        if v not in tables:
            raise _Invalid("", v, ", ".join(tables), _did_you_mean(v, tables))
        return v


class EnvironmentConfig(_Table):
    """``[environment]``."""

    gravity_m_s2: float = _finite(9.81, ge=0.0, le=30.0, allowed="0 to 30 m/s^2",
                                  description="Gravitational acceleration, m/s^2.")
    thigh_deg: float = _finite(0.0, ge=-60.0, le=60.0, allowed="-60 to 60 deg (seated knee only)",
                               description="The seated knee's thigh angle above the horizontal "
                                           "(knee higher than hip positive): a tilted seat or a "
                                           "supported thigh; the shank then hangs at 90 + "
                                           "thigh_deg of flexion.")


class PassiveConfig(_Table):
    """``[joints.<joint>.passive]``: a named preset, explicit values, or a preset with overrides.

    Without a preset, give the damping ``c`` and/or the springs that are on: a spring whose
    amplitude (``k1``, ``k3``) is omitted or 0 is off, and then its rate and limit do not matter
    and may be omitted (a damping-only joint is ``c`` alone); a spring that is on needs its rate
    and limit (k1 with k2 and phi1_deg, k3 with k4 and phi2_deg). Omitted values are 0.
    exponent_unit defaults to ``"rad"``. See :mod:`limbsim.model.passive_sets` for the form and
    the units.
    """

    preset: str | None = _field(None, allowed="a set of limbsim.model.passive_sets.PASSIVE_SETS",
                                description="Name of a passive parameter set.")
    c: float | None = _finite(None, ge=0.0, le=1e3, allowed="0 to 1000 N m s/rad",
                              description="Damping.")
    k1: float | None = _finite(None, ge=0.0, le=1e4, allowed="0 to 10000 N m",
                               description="Lower-limit amplitude.")
    k2: float | None = _finite(None, ge=0.0, le=1e3,
                               allowed="0 to 1000 (1/rad, or 1/deg with exponent_unit deg)",
                               description="Lower-limit exponential rate.")
    k3: float | None = _finite(None, ge=0.0, le=1e4, allowed="0 to 10000 N m",
                               description="Upper-limit amplitude.")
    k4: float | None = _finite(None, ge=0.0, le=1e3,
                               allowed="0 to 1000 (1/rad, or 1/deg with exponent_unit deg)",
                               description="Upper-limit exponential rate.")
    phi1_deg: float | None = _finite(None, allowed="a finite angle in deg, below phi2_deg",
                                     description="Lower limit, deg.")
    phi2_deg: float | None = _finite(None, allowed="a finite angle in deg, above phi1_deg",
                                     description="Upper limit, deg.")
    exponent_unit: Literal["rad", "deg"] | None = _field(
        None, allowed="rad or deg", description="Unit of the angle in the exponents.")

    @model_validator(mode="after")
    def _complete(self) -> PassiveConfig:
        if self.preset is None:
            if all(getattr(self, key) is None for key in ("c", "k1", "k3")):
                raise _Invalid("c", _MISSING, _allowed_of(type(self).model_fields["c"]) or "",
                               "give c (damping) and/or a spring (k1 with k2 and phi1_deg, k3 "
                               "with k4 and phi2_deg), or set preset = one of "
                               + ", ".join(PASSIVE_SETS))
            for amplitude, rate, limit in (("k1", "k2", "phi1_deg"), ("k3", "k4", "phi2_deg")):
                if not getattr(self, amplitude):
                    continue  # the spring is off: its rate and limit do not matter
                for key in (rate, limit):
                    if getattr(self, key) is None:
                        info = type(self).model_fields[key]
                        raise _Invalid(key, _MISSING, _allowed_of(info) or "a number",
                                       f"required when {amplitude} > 0 (the spring is on) and "
                                       "no preset is given")
        elif self.preset not in PASSIVE_SETS:
            hint = _did_you_mean(self.preset, tuple(PASSIVE_SETS))
            if self.preset in COUPLED_PASSIVE_MODELS:
                hint = (f"{self.preset} couples hip, knee and ankle: set [coupled_passive] "
                        f'model = "{self.preset}" instead')
            raise _Invalid("preset", self.preset, ", ".join(PASSIVE_SETS), hint)
        return self

    def resolve(self, joint: str) -> PassiveParams:
        """The preset's row for ``joint`` with the explicit values put over it."""
        explicit = {k: getattr(self, k) for k in (*_PASSIVE_KEYS, "exponent_unit")
                    if getattr(self, k) is not None}
        if self.preset is None:
            return PassiveParams(**({k: 0.0 for k in _PASSIVE_KEYS} | explicit))
        return dataclasses.replace(PASSIVE_SETS[self.preset][joint], **explicit)


class ActiveConfig(_Table):
    """``[joints.<joint>.active]``: PD tracking of a sinusoidal target.

    tau = kp (q_t - q) + kd (qd_t - qd),  q_t = offset + amplitude sin(2 pi f t + phase),
    qd_t its time derivative; saturated at +-torque_limit_n_m when one is given.
    """

    kp: float = _finite(ge=0.0, le=1e5, allowed="0 to 100000 N m/rad",
                        description="Proportional gain, N m/rad.")
    kd: float = _finite(0.0, ge=0.0, le=1e4, allowed="0 to 10000 N m s/rad",
                        description="Derivative gain.")
    offset_deg: float = _finite(0.0, ge=-180.0, le=180.0, allowed="-180 to 180 deg",
                                description="Target offset, deg.")
    amplitude_deg: float = _finite(0.0, ge=0.0, le=180.0, allowed="0 to 180 deg",
                                   description="Target amplitude, deg.")
    frequency_hz: float = _finite(0.0, ge=0.0, allowed=">= 0 Hz", description="Target frequency, Hz.")
    phase_deg: float = _finite(0.0, ge=-360.0, le=360.0, allowed="-360 to 360 deg",
                               description="Target phase at t = 0, deg.")
    torque_limit_n_m: float | None = _finite(None, gt=0.0, allowed="> 0 N m (omit for no limit)",
                                             description="Saturation of the PD torque, N m.")


def _term_table(term: Any) -> type[_Table]:
    """The scenario table of a registered joint term, generated from its declared parameters
    (name, unit, default, allowed range, meaning)."""
    fields: dict[str, Any] = {
        p.name: (float, _finite(p.default, ge=p.lo, le=p.hi, allowed=p.allowed,
                                description=f"{p.doc[:1].upper()}{p.doc[1:]}, {p.unit}."))
        for p in term.params}
    about = term.__doc__ or sys.modules[type(term).__module__].__doc__
    name = f"{term.name.title()}Config"
    table: type[_Table] = create_model(name, __base__=_Table, __module__=__name__,
                                       __doc__=f"``[joints.<joint>.{term.name}]``: {about}",
                                       **fields)
    globals()[name] = table  # a module attribute, so that scenarios pickle (sweep workers)
    return table


#: The table of each joint term under ``[joints.<joint>]``: hand-written for passive (presets,
#: degrees) and active (degrees, Hz), generated from the declaration for every other term of
#: the registry (:mod:`limbsim.physics.terms`).
JOINT_TABLES: dict[str, type[_Table]] = {"passive": PassiveConfig, "active": ActiveConfig}
JOINT_TABLES |= {t.name: _term_table(t) for t in JOINT_TERMS if t.name not in JOINT_TABLES}


class _JointTables(_Table):
    """``[joints.<joint>]``: the moments acting at one joint, a table per joint term."""

    passive: PassiveConfig | None = _field(None, allowed="a table", description="Passive moment.")
    active: ActiveConfig | None = _field(None, allowed="a table", description="PD tracking torque.")

    @model_validator(mode="after")
    def _needs(self) -> _JointTables:
        """A term that reads another term at its joint (``Term.needs``) comes with it."""
        for term in JOINT_TERMS:
            if getattr(self, term.name, None) is None:
                continue
            for need in term.needs:
                if getattr(self, need, None) is None:
                    raise _Invalid(need, _MISSING, f"a [{need}] table where [{term.name}] is "
                                   f"set (the {term.name} term reads its values)")
        return self


if TYPE_CHECKING:
    JointConfig = _JointTables
else:
    JointConfig = create_model(
        "JointConfig", __base__=_JointTables, __doc__=_JointTables.__doc__, __module__=__name__,
        **{name: (table | None, _field(None, allowed="a table",
                                       description=f"The {name} term at this joint."))
           for name, table in JOINT_TABLES.items() if name not in _JointTables.model_fields})


class CoupledPassiveConfig(_Table):
    """``[coupled_passive]``: a passive model coupling several joints (Riener & Edrich 1999).

    It adds to any per-joint passive moment (R&E has no damping; a per-joint table may add one).
    """

    model: CoupledModel = _field("none", allowed=" or ".join(COUPLED_PASSIVE_MODELS),
                                 description="Coupled passive model.")
    hip_deg: float = _finite(90.0, ge=-180.0, le=180.0, allowed="-180 to 180 deg",
                             description="Hip angle used when the model has no hip, deg.")
    ankle_deg: float = _finite(0.0, ge=-180.0, le=180.0, allowed="-180 to 180 deg",
                               description="Ankle angle used when the model has no ankle, deg.")


class _MuscleTable(_Table):
    """``[muscle]``: one Hill-type muscle driven by electrical stimulation (the seeds' quadriceps).

    Keys, defaults and allowed values are the fields of :class:`limbsim.model.muscles.Muscle`
    (generated from them; equations and references in :mod:`limbsim.physics.terms.muscle`).
    Omit the table for a passive run.
    """

    if TYPE_CHECKING:  # the generated fields the rest of this module reads
        name: str
        joint: str
        recruitment: str
        threshold: float
        saturation: float
        moment_arm: str
        moment_arm_m: float | None
        moment_arm_polynomial: list[float] | None
        model: str
        force_velocity: str | None
        tendon: str
        fiber_damping: float | None
        initial_activation: float

    @model_validator(mode="after")
    def _recruitment_range(self) -> _MuscleTable:
        if self.recruitment == "linear" and not self.threshold < self.saturation:
            raise _Invalid("saturation", self.saturation,
                           f"greater than threshold = {self.threshold:g}")
        return self

    @model_validator(mode="after")
    def _moment_arm_curve(self) -> _MuscleTable:
        from limbsim.model.muscles import arm_problem

        problem = arm_problem(self.moment_arm, self.moment_arm_polynomial, self.moment_arm_m)
        if problem is not None:
            field, allowed, hint = problem
            raise _Invalid(field, getattr(self, field), allowed, hint)
        return self

    @model_validator(mode="after")
    def _tendon(self) -> _MuscleTable:
        from limbsim.model.muscles import MODELS, tendon_problem

        problem = tendon_problem(self.tendon, self.force_velocity or MODELS[self.model][1],
                                 self.fiber_damping, self.initial_activation)
        if problem is not None:
            field, allowed, hint = problem
            raise _Invalid(field, getattr(self, field), allowed, hint)
        return self

    def build(self) -> Any:
        """The :class:`limbsim.model.muscles.Muscle` of this table."""
        from limbsim.model.muscles import Muscle

        keys = {f.name for f in dataclasses.fields(Muscle)}
        return Muscle(**{k: v for k, v in self.model_dump().items() if k in keys})


def _muscle_fields() -> dict[str, Any]:
    """The pydantic fields of the muscle tables, from :class:`limbsim.model.muscles.Muscle`."""
    from limbsim.model.muscles import Muscle

    hints = get_type_hints(Muscle)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(Muscle):
        meta = dict(f.metadata)
        allowed, description = meta.pop("allowed"), meta.pop("description")
        choices = meta.pop("choices", None)
        kind: Any = Literal.__getitem__(tuple(choices)) if choices else hints[f.name]
        make = _finite if kind in (float, float | None) else _field
        out[f.name] = (kind, make(f.default, allowed=allowed, description=description, **meta))
    return out


if TYPE_CHECKING:
    MuscleConfig = _MuscleTable
else:
    MuscleConfig = create_model("MuscleConfig", __base__=_MuscleTable, __module__=__name__,
                                __doc__=_MuscleTable.__doc__, **_muscle_fields())


#: Errors finer than this, deg, are below what a goniometer resolves (about 0.1 deg): a PID
#: gain that saturates the stimulus there makes it an on/off switch (a warning).
ON_OFF_ERROR_DEG = 0.01


class StimulationConfig(_Table):
    """``[stimulation]``: the normalized stimulus s(t) in 0..1 (see
    :class:`limbsim.model.muscles.Stimulation`).

    ``profile``: none | step | ramp | trapezoid | csv | pid. ``csv_path`` names a CSV with
    ``time_s`` and ``stimulus`` columns (a relative path is looked up beside the scenario file,
    then from the working directory); ``pid`` drives
    the joint to ``target_deg`` with gains kp (1/rad), ki (1/(rad s)), kd (s/rad).
    """

    profile: Literal["none", "step", "ramp", "trapezoid", "csv", "pid"] = _field(
        "none", allowed="none, step, ramp, trapezoid, csv or pid", description="Stimulus profile.")
    amplitude: float = _finite(1.0, ge=0.0, le=1.0, allowed="0 to 1", description="Stimulus level.")
    onset_s: float = _finite(0.0, ge=0.0, allowed=">= 0 s", description="Start of stimulation, s.")
    rise_s: float = _finite(0.0, ge=0.0, allowed=">= 0 s", description="Ramp-up time, s.")
    plateau_s: float = _finite(0.0, ge=0.0, allowed=">= 0 s", description="Plateau time, s.")
    fall_s: float = _finite(0.0, ge=0.0, allowed=">= 0 s", description="Ramp-down time, s.")
    csv_path: str | None = _field(None, allowed="a CSV file with time_s and stimulus columns",
                                  description="Stimulus time series.")
    target_deg: float = _finite(30.0, ge=-30.0, le=180.0, allowed="-30 to 180 deg",
                                description="PID target angle, deg.")
    kp: float = _finite(0.0, ge=0.0, allowed=">= 0 per rad", description="PID proportional gain.")
    ki: float = _finite(0.0, ge=0.0, allowed=">= 0 per rad s", description="PID integral gain.")
    kd: float = _finite(0.0, ge=0.0, allowed=">= 0 s per rad", description="PID derivative gain.")

    @model_validator(mode="after")
    def _profile_needs(self) -> StimulationConfig:
        if self.profile in ("ramp", "trapezoid") and self.rise_s <= 0.0:
            raise _Invalid("rise_s", self.rise_s, f"> 0 s for the {self.profile} profile")
        if self.profile == "trapezoid" and self.fall_s <= 0.0:
            raise _Invalid("fall_s", self.fall_s, "> 0 s for the trapezoid profile")
        if self.profile == "csv" and self.csv_path is None:
            raise _Invalid("csv_path", _MISSING, "a CSV path for the csv profile")
        if self.profile == "pid" and self.kp == 0.0 and self.ki == 0.0:
            raise _Invalid("kp", self.kp, "> 0 (or ki > 0) for the pid profile")
        if self.profile == "pid":
            self._warn_on_off()
        return self

    def _warn_on_off(self) -> None:
        """Warn of PID gains so high that the stimulus is fully on or off at errors finer than
        :data:`ON_OFF_ERROR_DEG` (a goniometer resolves about 0.1 deg): kp saturates s at an
        error of 1/kp rad, kd at an error speed of 1/kd rad/s, ki once the error has been held
        for 1/(ki e) s (judged for 10 ms)."""
        import warnings

        err = math.radians(ON_OFF_ERROR_DEG)
        for name, value, limit, what in (
                ("kp", self.kp, 1.0 / err, f"an error of {ON_OFF_ERROR_DEG:g} deg"),
                ("kd", self.kd, 1.0 / err, f"an error speed of {ON_OFF_ERROR_DEG:g} deg/s"),
                ("ki", self.ki, 1.0 / (err * 0.01),
                 f"an error of {ON_OFF_ERROR_DEG:g} deg held for 10 ms")):
            if value > limit:
                warnings.warn(
                    f"stimulation {name} = {value:g} turns the stimulus fully on at {what} or "
                    f"less (at most {limit:.3g} for a proportional response): the PID acts as "
                    "an on/off switch", stacklevel=2)

    def build(self, table: str = "stimulation") -> Any:
        """The :class:`limbsim.model.muscles.Stimulation` of this table (reads the CSV series)."""
        from limbsim.model.muscles import Stimulation

        times = values = None
        if self.profile == "csv":
            times, values = read_stimulus_csv(self.csv_path or "", f"{table}.csv_path")
        kw = self.model_dump(exclude={"profile", "csv_path"})
        return Stimulation(self.profile, times_s=times, values=values, **kw)


class MuscleChannelConfig(MuscleConfig):  # type: ignore[valid-type, misc]
    """``[[muscles]]``: one of several muscles, each with its own stimulation channel
    (``[muscles.stimulation]``, the keys of ``[stimulation]``; none: the muscle stays passive).
    The keys of ``[muscle]``; its ``name`` is required, and prefixes its states and columns."""

    name: str = _field(allowed="a name of letters, digits and _ (e.g. quadriceps)",
                       description="Muscle name.", pattern=r"^[a-z][a-z0-9_]*$")
    stimulation: StimulationConfig | None = _field(None, allowed="a table",
                                                   description="The muscle's stimulus profile.")


def read_stimulus_csv(path: str, field: str = "stimulation.csv_path") -> tuple[Any, Any]:
    """The time and ``stimulus`` columns of a table (:func:`limbsim.io.readers.read_trajectory`:
    CSV or TSV, a ``time_s`` column or another named time), checked: at least 2 increasing
    finite times, every stimulus finite and within 0..1."""
    from limbsim.io.readers import read_trajectory

    # every error names the scenario key (``field``) with the file as its value; what in the
    # file is wrong (column, line, cell) is the hint
    try:
        trace = read_trajectory(path, ["stimulus"])
    except InputError as exc:
        inside = f"{exc.field} = {exc.value!r}" + (f": {exc.hint}" if exc.hint else "")
        raise InputError(field, path, f"a stimulus table ({exc.allowed})", inside) from None
    t, s = trace.time_s, trace.columns[trace.table.column("stimulus")]
    if t.size < 2:
        raise InputError(field, path, "a stimulus table of at least 2 rows (increasing times)",
                         f"{trace.time_column} has {t.size} row")
    if s.min() < 0.0 or s.max() > 1.0:
        raise InputError(field, path, "a stimulus table with values in 0..1",
                         f"its stimulus column runs from {s.min():g} to {s.max():g}")
    return t, s


class SimulationConfig(_Table):
    """``[simulation]``: integration and stopping."""

    duration_s: float = _finite(10.0, gt=0.0, allowed="> 0 s", description="Simulated time, s.")
    dt_s: float = _finite(0.001, gt=0.0, allowed="0 < dt_s <= duration_s",
                          description="Fixed step (rk4, semi-implicit-euler) or output interval, s.")
    integrator: Integrator = _field("rk4", allowed=", ".join(INTEGRATORS), description="Integrator.")
    save_every: int = _field(1, ge=1, allowed="an integer >= 1",
                             description="Keep every k-th step in the trajectory.")
    rtol: float = _finite(1e-9, gt=0.0, lt=1.0, allowed="0 < rtol < 1",
                          description="Relative tolerance (adaptive integrators).")
    atol: float = _finite(1e-11, gt=0.0, allowed="> 0", description="Absolute tolerance (adaptive).")
    settle: bool = _field(False, allowed="true or false",
                          description="Stop once the motion has died out.")
    settle_velocity_deg_s: float = _finite(0.5, gt=0.0, allowed="> 0 deg/s",
                                           description="Settled: every joint speed below this.")
    settle_time_s: float = _finite(0.5, gt=0.0, allowed="> 0 s", description="...for this long, s.")
    energy_check: bool = _field(True, allowed="true or false",
                                description="Stop with an error if energy grows without a source.")

    @model_validator(mode="after")
    def _steps(self) -> SimulationConfig:
        if self.dt_s > self.duration_s:
            raise _Invalid("dt_s", self.dt_s, f"0 < dt_s <= duration_s = {self.duration_s:g} s")
        steps = self.duration_s / self.dt_s
        if steps > MAX_STEPS:
            raise _Invalid(
                "dt_s", self.dt_s, f"dt_s >= duration_s / {MAX_STEPS:,} = {self.duration_s / MAX_STEPS:g} s",
                f"{self.duration_s:g} s / {self.dt_s:g} s is {steps:,.0f} steps; the limit is "
                f"{MAX_STEPS:,}")
        return self

    @property
    def n_steps(self) -> int:
        """Number of steps of size dt_s in duration_s (the last one may be shorter)."""
        return math.ceil(self.duration_s / self.dt_s - 1e-9)
