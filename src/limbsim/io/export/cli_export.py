"""``limbsim export``: a model or a scenario as a MuJoCo (MJCF) or OpenSim (``.osim``) file.

    limbsim export MODEL --height M --mass KG [--segments TABLE] [--gravity G] [--sex S]
                   --format mjcf|osim --out FILE
    limbsim export SCENARIO [--set KEY=VALUE ...] --format mjcf|osim --out FILE

The first argument is a model kind if it is one of ``knee``, ``arm``, ``leg`` or
``knee-spherical`` (then ``--height`` and ``--mass`` are required), and otherwise a built-in
scenario name or a scenario TOML file (whose ``[subject]`` and ``[environment]`` give the subject
and gravity; ``--set`` overrides its keys as for ``limbsim run``). ``--format`` may be left out
when ``--out`` ends in ``.osim`` (OpenSim) or ``.xml``/``.mjcf`` (MuJoCo).

What is carried along. The segments (masses, COMs, inertias), the joints (coordinates = clinical
joint angles in rad, or the two-angle knee's ball joint), gravity and, for a scenario, each
joint's passive moment and its initial state:

- MuJoCo (:func:`limbsim.io.export.mjcf.chain_to_mjcf`, ``<compiler angle="radian"/>``): the
  damping c as joint ``damping``; the elastic double exponential, which MJCF cannot express, as
  a comment and a ``<numeric>`` field per joint to apply in an ``mjcb_passive`` callback
  (:func:`limbsim.io.export.mjcf.mujoco_passive_callback`); ``<option timestep>`` = the scenario's
  ``dt_s`` (1e-4 s for a bare model) with MuJoCo's RK4; a non-zero initial state as the keyframe
  ``initial`` (``mujoco.mj_resetDataKeyframe(model, data, 0)``; a start at rest in the zero
  posture needs none).
- OpenSim (:func:`limbsim.io.export.osim.chain_to_osim`): pin joints and one
  ``ExpressionBasedCoordinateForce`` per joint with the damping and the double exponential; the
  initial state as the coordinates' default values and speeds; each muscle of the
  ``degroote-fregly-2016`` model as a ``DeGrooteFregly2016Muscle`` with its excitation in a
  ``PrescribedController`` (what such a muscle must be: the osim module's docstring).

The two-angle knee (``knee-spherical``, a model kind or a scenario such as
``knee-spherical-swing``): with a rigid table (every table but ``course``; the model kind's default
is ``winter``) the shank is one body on a ball joint (:mod:`limbsim.io.export.ball`):
:func:`limbsim.io.export.mjcf.spherical_to_mjcf` (qpos the orientation's quaternion, qvel the
body-frame angular velocity, the initial state as the keyframe ``initial``) and
:func:`limbsim.io.export.osim.spherical_to_osim` (a ``BallJoint``, the initial state as its
coordinates' defaults). The damping c of ``[joints.theta.passive]`` and ``[joints.phi.passive]``
(which must be equal) is the ball joint's damping, exact at zero spin (a non-zero
``initial.spin_deg_s`` with a damping is refused); the cone limit on theta has no element and is
noted. The ``course`` table is refused with an :class:`~limbsim.errors.InputError` naming
``--segments`` or ``subject.segments``: the course's two-angle knee is not a rigid body, its
M = diag(D, J sin^2 theta) has the rigid polar inertia D = I + m d^2 with a point mass's azimuthal
inertia J = m d^2, which no body on a ball joint has, so an export would silently be a different
model.

What is not. PD controllers (``[joints.<joint>.active]``), the other joint terms, the coupled
Riener & Edrich passive moments (``[coupled_passive]``), every muscle in MJCF and, in OpenSim,
a muscle OpenSim's DeGroote muscle cannot be (another model's curves, fatigue, a PID stimulus,
...; the reason is given) have no equivalent element; they are listed in a comment at the top
of the file and printed.

This module imports only the standard library at import time (the command line builds its parser
from it); the models and writers are imported when a file is written.
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from limbsim.errors import InputError

#: Model kinds the first argument may name (the same as :data:`limbsim.model.chain.KINDS`).
MODEL_KINDS = ("knee", "knee-spherical", "arm", "leg")

#: Output formats, and the file suffixes from which ``--format`` is inferred.
FORMATS = ("mjcf", "osim")
_SUFFIX_FORMAT = {".osim": "osim", ".xml": "mjcf", ".mjcf": "mjcf"}

#: MuJoCo time step of a bare model (a scenario uses its own ``simulation.dt_s``), s.
DEFAULT_MJCF_TIMESTEP_S = 1e-4

@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_file` wrote.

    Attributes
    ----------
    path
        The file written.
    fmt
        ``mjcf`` or ``osim``.
    model
        The model kind exported (``knee``, ``arm``, ``leg`` or ``knee-spherical``).
    not_exported
        One line per scenario element the format cannot express (PD control, muscle,
        stimulation, coupled passive moments); empty for a bare model.
    needs_callback
        MJCF: the joints whose passive elastic moments MuJoCo applies only through limbsim's
        ``mjcb_passive`` callback (:func:`limbsim.io.export.mjcf.callback_warning`).
    """

    path: Path
    fmt: str
    model: str
    not_exported: tuple[str, ...] = field(default_factory=tuple)
    needs_callback: tuple[str, ...] = ()


def infer_format(fmt: str | None, out: str | Path) -> str:
    """``fmt`` if given (checked), else the format implied by the suffix of ``out``."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise InputError("--format", fmt, " or ".join(FORMATS))
        return fmt
    suffix = Path(out).suffix.lower()
    if suffix in _SUFFIX_FORMAT:
        return _SUFFIX_FORMAT[suffix]
    raise InputError("--format", None, "mjcf or osim",
                     f"cannot tell from --out {str(out)!r}; give --format or end the file name in "
                     ".osim (OpenSim) or .xml (MuJoCo)")


def export_file(target: str, fmt: str | None, out: str | Path, *, height_m: float | None = None,
                mass_kg: float | None = None, segments: str | None = None,
                gravity_m_s2: float | None = None, sex: Literal["male", "female"] | None = None,
                overrides: Sequence[str] = ()) -> ExportReport:
    """Write the model or scenario ``target`` as a MuJoCo or OpenSim file (the Python API of
    ``limbsim export``).

    Parameters
    ----------
    target
        A model kind (:data:`MODEL_KINDS`) or a built-in scenario name or TOML path.
    fmt
        ``"mjcf"``, ``"osim"`` or None (inferred from the suffix of ``out``).
    out
        The file to write; its directory is created if missing.
    height_m, mass_kg, segments, gravity_m_s2, sex
        The subject, for a model kind (height and mass required; table default ``winter``,
        gravity 9.81 m/s^2). Not allowed with a scenario, whose ``[subject]`` gives them.
    overrides
        ``key=value`` scenario overrides (as ``limbsim run --set``); scenario only.

    Returns
    -------
    ExportReport
        The path, format, model kind and what was not exported.

    Raises
    ------
    InputError
        For ``knee-spherical`` with the ``course`` table or a damping the ball joint cannot
        carry (see the module docstring), a missing or misplaced subject option, an unknown
        format, scenario or table, or any invalid scenario value.
    """
    fmt = infer_format(fmt, out)
    if target in MODEL_KINDS:
        source = _from_model(target, height_m, mass_kg, segments, gravity_m_s2, sex, overrides)
    else:
        given = {"--height": height_m, "--mass": mass_kg, "--segments": segments,
                 "--gravity": gravity_m_s2, "--sex": sex}
        for option, value in given.items():
            if value is not None:
                raise InputError(option, value, f"no {option} with a scenario",
                                 "the scenario's [subject] and [environment] set it; use "
                                 "--set (e.g. --set subject.height_m=1.8)")
        source = _from_scenario(target, overrides)
    muscles, muscle_notes = source.split_muscles(fmt)
    notes = [*source.notes, *muscle_notes]
    text = _annotate(_write(source, fmt, muscles), notes, declaration=fmt == "osim")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    needs_callback: tuple[str, ...] = ()
    if fmt == "mjcf" and source.kind != "knee-spherical":
        from limbsim.io.export.mjcf import elastic_joints

        needs_callback = elastic_joints(source.model, source.passive)
    return ExportReport(path=path, fmt=fmt, model=source.kind, not_exported=tuple(notes),
                        needs_callback=needs_callback)


@dataclass(frozen=True)
class _Source:
    """What :func:`export_file` writes: a chain with its passive moments and initial joint angles
    and speeds (rad, rad/s), or the rigid two-angle knee with its initial state (a scenario's
    ``[initial]``) and damping c; the MuJoCo time step (s) and the notes of what is left out."""

    model: Any
    kind: str
    dt: float
    notes: list[str]
    passive: Any = None
    q0: Sequence[float] = ()
    qd0: Sequence[float] = ()
    initial: Mapping[str, float] | None = None
    damping: float | None = None
    muscles: tuple[tuple[Any, Any], ...] = ()
    muscles_table: str = "[[muscles]]"

    def split_muscles(self, fmt: str) -> tuple[list[tuple[Any, Any]], list[str]]:
        """The muscles the format carries (OpenSim: those
        :func:`limbsim.io.export.osim.muscle_export_problem` accepts; MuJoCo: none) and the
        notes of the others."""
        from limbsim.io.export.osim import muscle_export_problem

        carried: list[tuple[Any, Any]] = []
        notes: list[str] = []
        for muscle, stimulation in self.muscles:
            first = carried[0][0] if carried else None
            problem = (muscle_export_problem(muscle, stimulation, first) if fmt == "osim"
                       else "MJCF has no Hill-type muscle of these curves")
            if problem is None:
                carried.append((muscle, stimulation))
                continue
            profile = stimulation.profile if stimulation is not None else "none"
            notes.append(f"stimulated muscle {muscle.name} at {muscle.joint}, stimulation "
                         f"profile {profile} ({self.muscles_table}): {problem}")
        return carried, notes


def _write(source: _Source, fmt: str, muscles: Sequence[tuple[Any, Any]] = ()) -> str:
    """The file's text, before :func:`_annotate`."""
    if source.kind == "knee-spherical":
        if fmt == "osim":
            from limbsim.io.export.osim import spherical_to_osim

            return spherical_to_osim(source.model, initial=source.initial, damping=source.damping)
        from limbsim.io.export.mjcf import spherical_to_mjcf

        return spherical_to_mjcf(source.model, initial=source.initial, damping=source.damping,
                                 timestep=source.dt, integrator="RK4")
    if fmt == "osim":
        from limbsim.io.export.osim import chain_to_osim

        return chain_to_osim(source.model, passive=source.passive, default_q_rad=source.q0,
                             default_qd_rad_s=source.qd0, muscles=muscles)
    from limbsim.io.export.mjcf import add_keyframe, chain_to_mjcf

    text = chain_to_mjcf(source.model, passive=source.passive, timestep=source.dt,
                         integrator="RK4")
    if not any(v != 0.0 for v in (*source.q0, *source.qd0)):
        return text  # a start at rest in the zero posture needs no keyframe
    root = _parse(text)
    add_keyframe(root, source.q0, source.qd0)
    return _serialize(root, declaration=False)


def _from_model(kind: str, height_m: float | None, mass_kg: float | None, segments: str | None,
                gravity_m_s2: float | None, sex: Literal["male", "female"] | None,
                overrides: Sequence[str]) -> _Source:
    from limbsim.io.export.ball import require_rigid
    from limbsim.model.chain import STANDARD_GRAVITY, build_chain, build_spherical_knee
    from limbsim.model.subject import Subject

    if overrides:
        raise InputError("--set", list(overrides), "no --set with a model kind",
                         "--set overrides scenario keys; give --height, --mass, --segments and "
                         "--gravity for a model")
    for option, value, what in (("--height", height_m, "body height in m"),
                                ("--mass", mass_kg, "body mass in kg")):
        if value is None:
            raise InputError(option, None, f"a {what}, required with a model kind",
                             "e.g. --height 1.72 --mass 70")
    assert height_m is not None and mass_kg is not None
    subject = Subject(mass_kg=mass_kg, height_m=height_m, sex=sex or "unspecified")
    table, g = segments or "winter", STANDARD_GRAVITY if gravity_m_s2 is None else gravity_m_s2
    if kind == "knee-spherical":
        knee = build_spherical_knee(subject, table, g)
        require_rigid(knee, "--segments")
        return _Source(knee, kind, DEFAULT_MJCF_TIMESTEP_S, [])
    chain = build_chain(kind, subject, table, g)
    zeros = [0.0] * chain.n
    return _Source(chain, kind, DEFAULT_MJCF_TIMESTEP_S, [], q0=zeros, qd0=list(zeros))


def _from_scenario(target: str, overrides: Sequence[str]) -> _Source:
    from limbsim.model.scenario import load_scenario, resolved_passive

    try:
        sc = load_scenario(target, list(overrides))
    except InputError as exc:
        if exc.field != "scenario" or exc.value != target:
            raise
        raise InputError("MODEL_OR_SCENARIO", target,
                         f"a model kind ({', '.join(MODEL_KINDS)}) or {exc.allowed}",
                         exc.hint) from None
    if sc.model == "knee-spherical":
        return _spherical_scenario(sc)
    chain = sc.to_chain()
    from limbsim.physics.terms import JOINT_TERMS

    notes = []  # every term of the scenario the exported model does not carry
    for joint, table in sc.joints.items():
        for term in JOINT_TERMS:
            if term.name != "passive" and getattr(table, term.name, None) is not None:
                notes.append(f"{term.name} term at {joint} ([joints.{joint}.{term.name}])")
    if sc.coupled_model != "none":
        notes.append(f"coupled passive moments {sc.coupled_model} ([coupled_passive])")
    return _Source(chain, sc.model, sc.simulation.dt_s, notes, passive=resolved_passive(sc),
                   q0=list(sc.initial_angles_rad), qd0=list(sc.initial_velocities_rad_s),
                   muscles=tuple(sc.muscle_channels()),
                   muscles_table="[muscle]" if sc.muscle is not None else "[[muscles]]")


def _spherical_scenario(sc: Any) -> _Source:
    """A ``knee-spherical`` scenario: the rigid knee, its ``[initial]``, and the damping c of
    ``[joints.theta.passive]`` and ``[joints.phi.passive]``, which must be equal (a ball joint's
    damping is isotropic); the cone limit on theta is noted, not exported."""
    from limbsim.io.export.ball import require_rigid
    from limbsim.model.scenario import resolved_passive

    model = sc.to_model()
    require_rigid(model, "subject.segments")
    passive = resolved_passive(sc)
    c = {j: (p.c if p is not None else 0.0) for j, p in passive.items()}
    if c["phi"] != c["theta"]:
        raise InputError("joints.phi.passive.c", c["phi"],
                         f"{c['theta']!r} (joints.theta.passive.c) for export",
                         "a ball joint's damping is isotropic, the torque -c omega_perp: the "
                         "exported files cannot damp theta and phi differently")
    notes = []
    theta = passive["theta"]
    if theta is not None and theta.k3 != 0.0:
        notes.append("cone limit on theta (k3, k4, phi2_deg of [joints.theta.passive]): no "
                     "ball-joint element for it")
    return _Source(model, sc.model, sc.simulation.dt_s, notes, initial=dict(sc.initial),
                   damping=c["theta"])


def _parse(text: str) -> ET.Element:
    return ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))


def _serialize(root: ET.Element, *, declaration: bool) -> str:
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode") + "\n"
    return ('<?xml version="1.0" encoding="UTF-8" ?>\n' + body) if declaration else body


def _annotate(text: str, notes: Sequence[str], *, declaration: bool) -> str:
    """``text`` with a comment listing ``notes`` (``text`` itself if there are none)."""
    if not notes:
        return text
    root = _parse(text)
    root.insert(0, ET.Comment(" not exported (no equivalent element in this format): "
                              + "; ".join(notes) + ". "))
    return _serialize(root, declaration=declaration)


# --------------------------------------------------------------------------------------------
# the command line
# --------------------------------------------------------------------------------------------
DESCRIPTION = ("Write a model (knee, arm, leg, knee-spherical with --height and --mass) or a "
               "scenario (a built-in name or a TOML file, with its passive joint moments and "
               "initial state) as a MuJoCo MJCF or an OpenSim .osim file whose coordinates are "
               "limbsim's clinical joint angles in rad, or for knee-spherical a ball joint. The "
               "course table's two-angle knee cannot be exported: it is not a rigid body.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``limbsim export``."""
    p.add_argument("target", metavar="MODEL_OR_SCENARIO",
                   help="knee, arm, leg or knee-spherical (then --height and --mass), or a "
                        "built-in scenario name (see 'limbsim scenarios') or a scenario TOML "
                        "file")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="mjcf (MuJoCo) or osim (OpenSim); default: from the --out suffix "
                        "(.xml/.mjcf or .osim)")
    p.add_argument("--out", required=True, metavar="FILE", help="the file to write")
    p.add_argument("--height", type=float, default=None, metavar="M",
                   help="body height in metres (model kinds only)")
    p.add_argument("--mass", type=float, default=None, metavar="KG",
                   help="body mass in kilograms (model kinds only)")
    p.add_argument("--segments", default=None, metavar="TABLE",
                   help="anthropometric table (model kinds only; default winter)")
    p.add_argument("--gravity", type=float, default=None, metavar="G",
                   help="gravitational acceleration in m/s^2 (model kinds only; default 9.81)")
    p.add_argument("--sex", choices=("male", "female"), default=None,
                   help="subject's sex for sex-specific tables (model kinds only)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set joints.knee.passive.c=2 "
                        "(scenarios only; repeatable)")


def run(args: argparse.Namespace) -> int:
    """Run ``limbsim export`` with parsed arguments; returns the exit code."""
    for option, value in (("--height", args.height), ("--mass", args.mass),
                          ("--gravity", args.gravity)):
        if value is not None and not math.isfinite(value):
            raise InputError(option, value, "a finite number")
    report = export_file(args.target, args.format, args.out, height_m=args.height,
                         mass_kg=args.mass, segments=args.segments, gravity_m_s2=args.gravity,
                         sex=args.sex, overrides=args.overrides)
    kind = "OpenSim model" if report.fmt == "osim" else "MuJoCo MJCF"
    what = ("rigid two-angle knee on a ball joint" if report.model == "knee-spherical"
            else f"{report.model} chain")
    print(f"wrote {report.path} ({kind} of the {what})")
    for note in report.not_exported:
        print(f"not exported (no equivalent in the {report.fmt} format): {note}", file=sys.stderr)
    if report.needs_callback:
        from limbsim.io.export.mjcf import callback_warning

        print(f"limbsim: {callback_warning(report.needs_callback)}", file=sys.stderr)
    return 0
