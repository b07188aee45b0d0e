"""Scenarios: one validated description of a simulation, shared by the CLI, the API, the GUI and sweeps.

A scenario is a TOML file (or a built-in name). Every table is a pydantic model with
``extra="forbid"``, so a misspelt key is an error, and every value is range-checked. A mistake
raises one :class:`~limbsim.errors.InputError` naming the dotted key (``joints.elbow.passive.k2``),
the value and what is allowed. The keys of DESIGN.md ("Interfaces") are a user contract.

Layout, with defaults (angles in degrees at the edges, SI inside the simulator)::

    model = "knee"                  # arm | leg | knee | knee-spherical (required)
    description = ""                # one line

    [subject]
    mass_kg = 70.0                  # required, 10 to 250 kg
    height_m = 1.72                 # required, 0.5 to 2.5 m
    segments = "winter"             # anthropometric table (limbsim.model.anthropometry.TABLES)
    sex = "unspecified"             # male | female | unspecified (de Leva tables)

    [[subject.segment]]             # optional, one per measured segment: its values replace the
    name = "shank_foot"             # table's (a key left out keeps the table's proportions:
                                    # COM and radius of gyration per length); the names are
    mass_kg = 3.6                   # upper_arm, forearm, hand | thigh, shank, foot | shank_foot
    length_m = 0.52                 # proximal joint to distal joint, m
    com_m = 0.25                    # COM from the proximal joint along the axis, m
    com_offset_m = 0.0              # COM off the axis, anterior positive, m
    inertia_kg_m2 = 0.065           # about the COM, flexion axis (limbsim import model.osim
                                    # writes these from an OpenSim model)

    [environment]
    gravity_m_s2 = 9.81             # 0 to 30 m/s^2
    thigh_deg = 0.0                 # seated knee: the thigh's angle above the horizontal (knee
                                    # higher than hip positive), -60 to 60; the shank then
                                    # hangs at 90 + thigh_deg of flexion

    [initial]                       # <joint>_deg, <joint>_vel_deg_s for the model's joints
    knee_deg = 0.0                  # -180 to 180 deg (seated knee model: -30 to 180 deg)
    knee_vel_deg_s = 0.0            # |v| <= 5000 deg/s; missing joints start at 0
                                    # knee-spherical: theta_deg, phi_deg, their rates and
                                    # spin_deg_s (the rigid shank's rotation about its axis)

    [joints.knee.passive]           # optional; no table = no passive moment at that joint
    preset = "davy-audu-1987"       # a set of limbsim.model.passive_sets.PASSIVE_SETS, or omit it and
    c = 1.0                         # give c and the springs that are on (k1 with k2, phi1_deg;
    k1 = 10.5                       # k3 with k4, phi2_deg; a spring omitted or 0 is off, so
                                    # c alone is a damping-only joint); explicit keys override
                                    # the preset's values
    k2 = 11.8
    k3 = 3.1
    k4 = 5.9
    phi1_deg = 5.73
    phi2_deg = 110.0
    exponent_unit = "rad"           # rad | deg (the course arm program's exponent in degrees)

    [joints.knee.active]            # optional PD tracking of a sinusoid
    kp = 30.0                       # N m/rad, required
    kd = 3.0                        # N m s/rad
    offset_deg = 20.0               # tau = kp (q_t - q) + kd (qd_t - qd),
    amplitude_deg = 20.0            # q_t = offset + amplitude sin(2 pi f t + phase)
    frequency_hz = 0.5
    phase_deg = 0.0
    torque_limit_n_m = 50.0         # optional; omitted = no limit (saturation is recorded)

    [joints.knee.tone]              # optional: a constant baseline torque (muscle tone), N m,
    torque_n_m = -3.0               # positive towards flexion; -200 to 200 (its work: tone_work_j)
                                    # (generated from limbsim.physics.terms.tone's declaration)

    [coupled_passive]               # optional
    model = "none"                  # none | riener-edrich-1999 (leg and knee models)
    hip_deg = 90.0                  # fixed angles for joints the model lacks
    ankle_deg = 0.0                 # (seated knee: hip 90, ankle 0)

    [muscle]                        # optional: one stimulated muscle (keys: MuscleConfig), and
    [stimulation]                   # its stimulus (profile step | ramp | trapezoid | csv | pid)

    [[muscles]]                     # or several muscles, each with its own channel (not with
    name = "quadriceps"             # [muscle]); states and columns are prefixed with the name
    joint = "knee"                  # (quadriceps_activation, quadriceps_muscle_force_n)
    [muscles.stimulation]
    profile = "step"

    [simulation]
    duration_s = 10.0
    dt_s = 0.001                    # fixed step of rk4 / semi-implicit-euler; for the adaptive
                                    # integrators the output sampling interval
    integrator = "rk4"              # rk4 | semi-implicit-euler | DOP853 | Radau | LSODA
    save_every = 1                  # keep every k-th step in the trajectory
    rtol = 1e-9                     # adaptive integrators only
    atol = 1e-11
    settle = false                  # stop once every joint speed stays below
    settle_velocity_deg_s = 0.5     # settle_velocity_deg_s for settle_time_s
    settle_time_s = 0.5             # (the course program's StopIfSettled)
    energy_check = true             # stop with an error if mechanical energy grows without a source

Limits, and why: dt_s <= duration_s and at most :data:`~limbsim.model.tables.MAX_STEPS`
(50 million) steps, so that a typo (dt 1e-9) cannot hang a machine. The seated knee model's angle
is restricted to -30 to 180 deg because beyond 30 deg of hyperextension or a full turn of flexion
there is no posture to simulate (the shank would pass through the thigh). Multi-joint models only
check that angles are within one turn (-180 to 180 deg).

Built-in scenarios (``src/limbsim/model/scenarios/<name>.toml``; each file's header says its source and
choices):

========================== ===== ======================================================================
name                       model what
========================== ===== ======================================================================
arm-passive-normal         arm   course passive test, BitBtnPassiveClick parameters, joint 35/20/10 deg
arm-passive-underdamped    arm   the same with the course's damping / 10 (energy nearly conserved)
arm-passive-overdamped     arm   the same with the course's heavy damping (stiff: RK4 at dt 0.1 ms)
arm-active-1, -2, -3       arm   course active Conditions 1-3, PD tracking of a 0.5 Hz reaching motion
leg-passive                leg   passive swing from a raised thigh (hip 45 deg), course Table 1.1
knee-pendulum              knee  pendulum test: passive knee (Davy & Audu 1987) released from extension
knee-extension             knee  active FES knee extension: stimulated quadriceps (course muscle chain)
knee-extension-course      knee  the course GUI's active test values (c 6, k 5/9.8/11/21.8) with fixed physics
knee-extension-opensim     knee  the FES extension with OpenSim's own muscle (.osim round trip)
knee-hold                  knee  closed-loop FES: PID on the knee angle holds 30 deg
knee-cocontraction         knee  two channels: quadriceps, then hamstrings co-contracting (De Groote)
elbow-fes-flexion          arm   two channels: biceps flexes the elbow, then triceps co-contracts
knee-spherical-swing       knee-spherical  the course's two-angle knee swinging with an azimuthal rate
                                           (any table but course: the rigid shank on a ball joint)
========================== ===== ======================================================================

Extending the schema. A new table is a new :class:`~limbsim.model.tables._Table` subclass in
:mod:`limbsim.model.tables` and one field of :class:`Scenario` (``None`` by default when the table
is optional); checks that involve several tables go into :meth:`Scenario._check_cross_fields`.
Every numeric field declares its allowed range in words with :func:`~limbsim.model.tables._field`,
which the error messages (:mod:`limbsim.model.input_errors`) use.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import Field, ValidationError, model_validator

from limbsim.errors import InputError
from limbsim.model import anthropometry
from limbsim.model.chain import MODEL_JOINTS, spherical_passive_problem
from limbsim.model.input_errors import _did_you_mean, _input_error, _Invalid
from limbsim.model.passive_sets import PASSIVE_SETS, PassiveParams, sets_with_joint
from limbsim.model.subject import Subject
from limbsim.model.tables import (
    JOINT_TABLES,
    ActiveConfig,
    CoupledPassiveConfig,
    EnvironmentConfig,
    JointConfig,
    ModelName,
    MuscleChannelConfig,
    MuscleConfig,
    SimulationConfig,
    StimulationConfig,
    SubjectConfig,
    _field,
    _Table,
)
from limbsim.physics.methods import INTEGRATORS

__all__ = [
    "INTEGRATORS",
    "JOINT_TABLES",
    "MODEL_JOINTS",
    "Scenario",
    "apply_overrides",
    "builtin_scenarios",
    "builtin_toml",
    "load_scenario",
    "resolved_passive",
    "scenario_from_dict",
    "scenario_to_dict",
    "scenario_to_toml",
    "with_overrides",
]

#: Largest initial joint speed, deg/s (about 14 turns per second).
MAX_INITIAL_SPEED_DEG_S = 5000.0
#: Allowed initial joint angle, deg: every model, and the seated knee model.
ANGLE_RANGE_DEG = (-180.0, 180.0)
KNEE_MODEL_ANGLE_RANGE_DEG = (-30.0, 180.0)


class Scenario(_Table):
    """A validated scenario (frozen). Build one with :func:`load_scenario` or :func:`scenario_from_dict`.

    ``initial`` always holds ``<joint>_deg`` and ``<joint>_vel_deg_s`` for every joint of the model,
    in joint order (missing ones are filled with 0 when the scenario is validated).
    """

    model: ModelName = _field(allowed="arm, leg, knee or knee-spherical",
                              description="Which limb model.")
    description: str = _field("", allowed="a string", description="One line.")
    subject: SubjectConfig = _field(allowed="a table", description="The person.")
    environment: EnvironmentConfig = Field(default_factory=EnvironmentConfig)
    initial: dict[str, float] = _field(
        default_factory=dict, allowed="<joint>_deg and <joint>_vel_deg_s keys",
        description="Initial joint angles (deg) and speeds (deg/s).")
    joints: dict[str, JointConfig] = _field(default_factory=dict, allowed="tables named after joints",
                                            description="Moments per joint.")
    coupled_passive: CoupledPassiveConfig | None = _field(None, allowed="a table",
                                                          description="Coupled passive model.")
    muscle: MuscleConfig | None = _field(None, allowed="a table",
                                         description="Stimulated Hill-type muscle.")
    stimulation: StimulationConfig | None = _field(None, allowed="a table",
                                                   description="Stimulus profile of the muscle.")
    muscles: list[MuscleChannelConfig] | None = _field(
        None, allowed="an array of tables ([[muscles]])",
        description="Several muscles, each with its own stimulation channel.")
    simulation: SimulationConfig = Field(default_factory=SimulationConfig)

    # -- validation across tables ----------------------------------------------------------
    @model_validator(mode="before")
    @classmethod
    def _check_joint_keys(cls, data: Any) -> Any:
        """Name the offending key when ``[initial]`` or ``[joints]`` speaks of another model's joint."""
        if not isinstance(data, Mapping) or data.get("model") not in MODEL_JOINTS:
            return data
        model = data["model"]
        joints = MODEL_JOINTS[model]
        which = f"joints of the {model} model: {', '.join(joints)}"
        initial = data.get("initial", {})
        if isinstance(initial, Mapping):
            keys = [f"{j}_deg" for j in joints] + [f"{j}_vel_deg_s" for j in joints]
            if model == "knee-spherical":
                keys.append("spin_deg_s")  # the rigid shank's rotation about its own axis
            for key in initial:
                if key not in keys:
                    close = _did_you_mean(str(key), keys)
                    raise _Invalid(f"initial.{key}", initial[key], "the keys " + ", ".join(keys),
                                   which + (f"; {close}" if close else ""))
            data = {**data, "initial": {k: initial.get(k, 0.0) for k in keys}}
        joint_tables = data.get("joints", {})
        if isinstance(joint_tables, Mapping):
            for key in joint_tables:
                if key not in joints:
                    raise _Invalid(f"joints.{key}", joint_tables[key], which,
                                   _did_you_mean(str(key), joints))
        return data

    def _check_spherical(self) -> None:
        """The two-angle knee (theta polar angle from the downward vertical, phi azimuth): gravity,
        and passive damping and a cone limit on theta (see :mod:`limbsim.physics.spherical`)."""
        given: tuple[tuple[object, str], ...] = (
            (self.muscle, "muscle"), (self.muscles, "muscles"),
            (self.coupled_passive, "coupled_passive"))
        for extra, key in given:
            if extra:
                raise _Invalid(key, "a table", "no muscles or coupled moments for knee-spherical",
                               "the two-angle knee has gravity and passive moments")
        for joint, table in self.joints.items():
            for name in type(table).model_fields:
                if name != "passive" and getattr(table, name) is not None:
                    raise _Invalid(f"joints.{joint}.{name}", "a table", "only passive for knee-spherical",
                                   "the two-angle knee has no joint torques")
        passive = {joint: table.passive.resolve(joint) for joint, table in self.joints.items()
                   if table.passive is not None}
        problem = spherical_passive_problem(passive, rigid=self.subject.segments != "course")
        if problem is not None:
            where, value, allowed, hint = problem
            joint, _, key = where.partition(".")
            raise _Invalid(f"joints.{joint}.passive.{key}", value, allowed, hint)
        if self.simulation.settle:
            raise _Invalid("simulation.settle", True, "false for knee-spherical",
                           "settle detection is for the chain models")
        if not self.simulation.energy_check:
            raise _Invalid("simulation.energy_check", False, "true for knee-spherical",
                           "its energy columns are always written; there is no check to skip")
        theta, spin = self.initial["theta_deg"], self.initial["spin_deg_s"]
        if self.initial["phi_vel_deg_s"] != 0.0 and theta % 180.0 == 0.0:
            raise _Invalid("initial.theta_deg", theta, "not 0 or 180 when phi_vel_deg_s != 0",
                           "on the vertical the azimuth has no rate (give spin_deg_s for a "
                           "rotation of the shank about its axis)")
        if not (math.isfinite(spin) and abs(spin) <= MAX_INITIAL_SPEED_DEG_S):
            raise _Invalid("initial.spin_deg_s", spin,
                           f"-{MAX_INITIAL_SPEED_DEG_S:g} to {MAX_INITIAL_SPEED_DEG_S:g} deg/s")
        if spin and self.subject.segments == "course":
            raise _Invalid("initial.spin_deg_s", spin, "0 with segments = course",
                           "the course's equations have no rotation about the shank's axis")

    @model_validator(mode="after")
    def _check_cross_fields(self) -> Scenario:
        lo, hi = KNEE_MODEL_ANGLE_RANGE_DEG if self.model == "knee" else ANGLE_RANGE_DEG
        for joint in self.joint_names:
            for key, allowed, ok in (
                (f"{joint}_deg", f"{lo:g} to {hi:g} deg", lambda v: lo <= v <= hi),
                (f"{joint}_vel_deg_s", f"-{MAX_INITIAL_SPEED_DEG_S:g} to {MAX_INITIAL_SPEED_DEG_S:g} deg/s",
                 lambda v: abs(v) <= MAX_INITIAL_SPEED_DEG_S),
            ):
                value = self.initial[key]
                if not math.isfinite(value):
                    raise _Invalid(f"initial.{key}", value, allowed + " (a finite number)")
                if not ok(value):
                    raise _Invalid(f"initial.{key}", value, allowed)
        if self.environment.thigh_deg != 0.0 and self.model != "knee":
            raise _Invalid("environment.thigh_deg", self.environment.thigh_deg,
                           "0 for this model (the seated knee's thigh only)",
                           f"the {self.model} model has no thigh to tilt")
        subject = self.to_subject()  # each measured segment once
        anthropometry.check_measured(self.model, subject)
        if subject.measured:  # a measured COM beyond its segment's length is named here
            anthropometry.segments(self.subject.segments, self.model, subject)
        if self.model == "knee-spherical":
            self._check_spherical()
        for joint, table in self.joints.items():
            if table.passive is None:
                continue
            where = f"joints.{joint}.passive"
            preset = table.passive.preset
            if preset is not None and joint not in PASSIVE_SETS[preset]:
                raise _Invalid(f"{where}.preset", preset,
                               f"a set with a {joint} row: " + ", ".join(sets_with_joint(joint)),
                               f"{preset} has rows for {', '.join(PASSIVE_SETS[preset])}")
            p = table.passive.resolve(joint)
            if p.k1 and p.k3 and not p.phi1_deg < p.phi2_deg:  # both springs on
                raise _Invalid(f"{where}.phi1_deg", p.phi1_deg,
                               f"less than phi2_deg = {p.phi2_deg:g} deg (the lower limit must lie "
                               "below the upper limit)")
        if self.muscle is not None and self.muscle.joint not in self.joint_names:
            raise _Invalid("muscle.joint", self.muscle.joint,
                           f"a joint of the {self.model} model: {', '.join(self.joint_names)}")
        if self.stimulation is not None and self.muscle is None:
            raise _Invalid("stimulation", "a table", "a [muscle] table to stimulate",
                           "add [muscle] (defaults: the course's quadriceps) or remove [stimulation]")
        if self.muscles is not None:
            if self.muscle is not None:
                raise _Invalid("muscles", "an array", "either [muscle] or [[muscles]], not both",
                               "list the single muscle as one [[muscles]] table")
            seen: set[str] = set()
            for k, m in enumerate(self.muscles):
                if m.joint not in self.joint_names:
                    raise _Invalid(f"muscles.{k}.joint", m.joint,
                                   f"a joint of the {self.model} model: {', '.join(self.joint_names)}")
                if m.name in seen:
                    raise _Invalid(f"muscles.{k}.name", m.name, "a name not used by another muscle")
                seen.add(m.name)
        coupled = self.coupled_model
        if coupled != "none" and self.model not in ("leg", "knee"):
            raise _Invalid("coupled_passive.model", coupled,
                           "none for the arm model",
                           f"{coupled} couples hip, knee and ankle: leg and knee models only")
        return self

    # -- conveniences for the simulator ----------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joints of the model, proximal to distal."""
        return MODEL_JOINTS[self.model]

    @property
    def initial_angles_rad(self) -> tuple[float, ...]:
        """Initial joint angles q0, rad, in joint order."""
        return tuple(math.radians(self.initial[f"{j}_deg"]) for j in self.joint_names)

    @property
    def initial_velocities_rad_s(self) -> tuple[float, ...]:
        """Initial joint speeds qd0, rad/s, in joint order."""
        return tuple(math.radians(self.initial[f"{j}_vel_deg_s"]) for j in self.joint_names)

    def initial_angles_deg(self) -> dict[str, float]:
        """Initial joint angles, deg, by joint name (joint order)."""
        return {j: self.initial[f"{j}_deg"] for j in self.joint_names}

    def initial_velocities_deg_s(self) -> dict[str, float]:
        """Initial joint speeds, deg/s, by joint name (joint order)."""
        return {j: self.initial[f"{j}_vel_deg_s"] for j in self.joint_names}

    @property
    def coupled_model(self) -> str:
        """The coupled passive model's name, ``"none"`` when there is no ``[coupled_passive]``."""
        return "none" if self.coupled_passive is None else self.coupled_passive.model

    def to_subject(self) -> Subject:
        """The :class:`~limbsim.model.subject.Subject` of ``[subject]``."""
        return Subject(mass_kg=self.subject.mass_kg, height_m=self.subject.height_m,
                       sex=self.subject.sex,
                       measured=tuple(seg.build(i) for i, seg in enumerate(self.subject.segment or ())))

    def to_model(self) -> Any:
        """The model of the scenario: the :class:`~limbsim.model.chain.Chain` of an arm, leg or
        knee scenario (its subject with measured segments, table, gravity and thigh angle), or
        the :class:`~limbsim.model.chain.SphericalKnee` of a knee-spherical one."""
        from limbsim.model.chain import build_chain, build_spherical_knee

        if self.model == "knee-spherical":
            return build_spherical_knee(self.to_subject(), self.subject.segments,
                                        self.environment.gravity_m_s2)
        return build_chain(self.model, self.to_subject(), self.subject.segments,
                           self.environment.gravity_m_s2, self.environment.thigh_deg)

    def to_chain(self) -> Any:
        """:meth:`to_model` of an arm, leg or knee scenario (an InputError for knee-spherical)."""
        if self.model == "knee-spherical":
            raise InputError("model", self.model, "arm, leg or knee (a planar chain)")
        return self.to_model()

    def muscle_tables(self) -> list[Any]:
        """The muscle tables, ``[muscle]`` or each of ``[[muscles]]`` (their ``build()`` is the
        :class:`~limbsim.model.muscles.Muscle`; no stimulation is built, no file read)."""
        return [self.muscle] if self.muscle is not None else list(self.muscles or ())

    def muscle_channels(self) -> list[tuple[Any, Any]]:
        """The (:class:`~limbsim.model.muscles.Muscle`, :class:`~limbsim.model.muscles.Stimulation`
        or None) pairs of ``[muscle]`` + ``[stimulation]`` or of ``[[muscles]]``."""
        if self.muscle is not None:
            stim = self.stimulation.build() if self.stimulation is not None else None
            return [(self.muscle.build(), stim)]
        return [(m.build(), m.stimulation.build(f"muscles.{k}.stimulation")
                 if m.stimulation is not None else None) for k, m in enumerate(self.muscles or ())]

    def resolved_passive(self) -> dict[str, PassiveParams | None]:
        """See :func:`resolved_passive`."""
        return resolved_passive(self)

    def active(self, joint: str) -> ActiveConfig | None:
        """The PD controller of ``joint``, or None."""
        table = self.joints.get(joint)
        return None if table is None else table.active


def resolved_passive(sc: Scenario) -> dict[str, PassiveParams | None]:
    """Passive parameters of every joint of ``sc``, presets applied and explicit keys put over them.

    Joints without a ``[joints.<joint>.passive]`` table map to None (no passive moment).
    """
    out: dict[str, PassiveParams | None] = {}
    for joint in sc.joint_names:
        table = sc.joints.get(joint)
        out[joint] = None if table is None or table.passive is None else table.passive.resolve(joint)
    return out


# -- building, loading, writing ---------------------------------------------------------------
def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """Validate a scenario given as nested mappings (parsed TOML or JSON); raise :class:`InputError`."""
    if not isinstance(data, Mapping):
        raise InputError("scenario", data, "a table of keys (model, subject, ...)")
    try:
        return Scenario.model_validate(dict(data))
    except ValidationError as exc:
        raise _input_error(exc, Scenario) from None


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The scenario as plain nested dicts (absent optional keys left out); the inverse of
    :func:`scenario_from_dict`, and what ``summary.json`` echoes."""
    return sc.model_dump(mode="python", exclude_none=True)


def scenario_to_toml(sc: Scenario) -> str:
    """The scenario as TOML; ``load_scenario`` of it gives back an equal scenario."""
    header = "# limbsim scenario, written by limbsim.model.scenario.scenario_to_toml\n"
    return header + tomli_w.dumps(scenario_to_dict(sc))


def _scenario_files() -> dict[str, Any]:
    folder = resources.files("limbsim.model") / "scenarios"
    return {entry.name[:-5]: entry for entry in folder.iterdir() if entry.name.endswith(".toml")}


def builtin_toml(name: str) -> str:
    """The TOML text of built-in scenario ``name`` (with its explanatory comments)."""
    files = _scenario_files()
    if name not in files:
        raise InputError("scenario", name, "a built-in scenario: " + ", ".join(sorted(files)),
                         _did_you_mean(name, files))
    text: str = files[name].read_text(encoding="utf-8")
    return text


def builtin_scenarios() -> dict[str, str]:
    """Built-in scenario names, sorted, each with its one-line description."""
    out = {}
    for name in sorted(_scenario_files()):
        out[name] = str(tomllib.loads(builtin_toml(name)).get("description", ""))
    return out


def _parse_toml(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("scenario", source, "a valid TOML file", str(exc)) from None


def _parse_override(item: str | tuple[str, Any]) -> dict[str, Any]:
    """``"a.b.c=value"`` (or ``("a.b.c", value)``) as the nested dict ``{"a": {"b": {"c": value}}}``.

    A text value is read as a TOML literal (number, boolean, string in quotes, array, nan, inf)
    and otherwise taken as a bare string (``subject.segments=winter``); a pair's value is taken
    as it is.
    """
    if isinstance(item, tuple):
        key, value = item
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise InputError("override", key, "a dotted key, e.g. joints.knee.passive.c "
                             "(joints__knee__passive__c as a keyword)")
        nested: dict[str, Any] = {}
        *tables, last = key.split(".")
        here = nested
        for part in tables:
            here = here.setdefault(part, {})
        here[last] = value
        return nested
    key, sep, raw = item.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise InputError("--set", item, "key=value, e.g. simulation.dt_s=0.0005")
    try:
        tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise InputError("--set", item, "a dotted key of letters, digits, _ and -, "
                         "e.g. joints.knee.passive.c") from None
    try:
        return tomllib.loads(f"{key} = {raw}")
    except tomllib.TOMLDecodeError:
        return tomllib.loads(f"{key} = {tomli_w.dumps({'v': raw})[4:]}")


def _override(item: str | tuple[str, Any]) -> tuple[str, Any]:
    """The field and value an override's error names: ``--set`` and its text, or for a
    ``(key, value)`` pair the key (``limbsim.run``'s keyword, dots for ``__``) and the value."""
    if isinstance(item, tuple):
        return f"override {item[0]}", item[1]
    return "--set", item


def _merge(base: dict[str, Any], extra: Mapping[str, Any], path: str, item: Any) -> None:
    for k, v in extra.items():
        here = f"{path}.{k}" if path else k
        if isinstance(v, Mapping):
            current = base.get(k)
            if isinstance(current, list):  # an array of tables by index: muscles.1.fmax_n
                for index, entry in v.items():
                    if not (index.isdigit() and int(index) < len(current)
                            and isinstance(entry, Mapping)
                            and isinstance(current[int(index)], dict)):
                        raise InputError(*_override(item), f"{here}.<index>.<key> with an index of "
                                         f"the {len(current)} [[{here}]] tables, 0 to "
                                         f"{len(current) - 1}")
                    _merge(current[int(index)], entry, f"{here}.{index}", item)
                continue
            if current is None:
                current = base[k] = {}
            elif not isinstance(current, dict):
                raise InputError(*_override(item), f"a key inside a table; {here} is a value, not a table")
            _merge(current, v, here, item)
        else:
            if isinstance(base.get(k), dict):
                raise InputError(*_override(item), f"a value for a key; {here} is a table")
            base[k] = v


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str | tuple[str, Any]]
                    ) -> dict[str, Any]:
    """A deep copy of ``data`` with ``key=value`` (or ``(key, value)``) overrides applied
    (tables created as needed)."""
    out = _deep_copy(data)
    for item in overrides:
        _merge(out, _parse_override(item), "", item)
    return out


def _deep_copy(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {k: _deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):  # arrays of tables ([[muscles]]) too: overrides edit them
        return [_deep_copy(v) for v in data]
    return data


def with_overrides(sc: Scenario, overrides: Iterable[str | tuple[str, Any]]) -> Scenario:
    """``sc`` with ``key=value`` overrides applied and validated again (for sweeps)."""
    return scenario_from_dict(apply_overrides(scenario_to_dict(sc), overrides))


def load_scenario(name_or_path: str | Path, overrides: Iterable[str | tuple[str, Any]] = ()
                  ) -> Scenario:
    """Load a built-in scenario by name, or a TOML file, apply ``--set`` overrides, validate.

    Parameters
    ----------
    name_or_path
        A name of :func:`builtin_scenarios` or the path of a ``.toml`` file.
    overrides
        ``"dotted.key=value"`` strings, e.g. ``"simulation.dt_s=0.0005"``,
        ``"joints.knee.passive.c=2"``, ``"subject.segments=winter"``, or ``(key, value)``
        pairs whose value is used as it is.

    Raises
    ------
    InputError
        Unknown name, missing or malformed file, or any invalid key or value.
    """
    builtins = _scenario_files()
    if isinstance(name_or_path, str) and name_or_path in builtins:
        data = _parse_toml(builtin_toml(name_or_path), name_or_path)
    else:
        path = Path(name_or_path)
        if path.is_dir():
            raise InputError("scenario", str(name_or_path), "a .toml file or a built-in name",
                             "this is a folder")
        if not path.is_file():
            looks_like_path = (isinstance(name_or_path, Path) or path.suffix == ".toml"
                               or len(path.parts) > 1)
            if looks_like_path:
                raise InputError("scenario", str(name_or_path), "an existing .toml file",
                                 "file not found")
            raise InputError("scenario", str(name_or_path),
                             "a built-in scenario (" + ", ".join(sorted(builtins))
                             + ") or the path of a .toml file",
                             _did_you_mean(str(name_or_path), builtins))
        try:
            text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is no statement
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("scenario", str(path), "a readable UTF-8 TOML file", str(exc)) from None
        data = _next_to(_parse_toml(text, str(path)), path.parent)
    return scenario_from_dict(apply_overrides(data, overrides))


def _next_to(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with each relative stimulus ``csv_path`` that names a file in the scenario
    file's ``folder`` made that file's path (a scenario and its tables move together); a
    relative path found only from the working directory is left as it is."""
    stims: list[Any] = [data.get("stimulation")] + [
        m.get("stimulation") for m in data.get("muscles") or () if isinstance(m, dict)]
    for stim in stims:
        csv = stim.get("csv_path") if isinstance(stim, dict) else None
        if isinstance(csv, str) and csv and not Path(csv).is_absolute() and (
                folder / csv).is_file():
            stim["csv_path"] = str(folder / csv)
    return data
