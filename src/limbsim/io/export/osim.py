"""OpenSim model (``.osim``) export of a limbsim planar chain, and of the rigid two-angle knee on a
ball joint (:func:`spherical_to_osim`, described there).

:func:`chain_to_osim` writes an OpenSim 4 model (XML, standard library only) whose generalized
coordinates are limbsim's clinical joint angles, so that a trajectory written by
:func:`limbsim.io.export.storage.write_sto` plays on it and OpenSim's dynamics can be compared
with limbsim's number for number (``tests/test_opensim.py``, ``validation/``).

Frames. OpenSim's ground has x anterior, y up and z to the subject's right, i.e. out of the
sagittal plane towards the viewer of limbsim's figures (x to the right, y up). limbsim's absolute
segment angle theta (from the downward vertical, counter-clockwise positive as drawn) is then a
rotation about ground +z, and gravity is ``(0, -g, 0)``. Every body frame has its origin at the
segment's proximal joint, its -y axis along the segment towards the distal joint and +x anterior
at theta = 0: the body frame is the ground frame rotated by theta about z.

Joints. Each joint is a :class:`PinJoint` (one rotation about the z axis of its parent and child
offset frames, which coincide at coordinate 0). Its coordinate is named after the joint and equals
the clinical angle q_i = sigma_i (theta_i - theta_{i-1}) (flexion positive; ankle dorsiflexion
positive): for sigma = +1 the offset frames are aligned with the bodies; for the knee
(sigma = -1: flexion turns the shank backwards, clockwise) both offset frames are turned by pi
about x, which reverses their z axis, so that a positive knee coordinate is flexion. The first
joint's parent frame in ground carries the base orientation theta_0 = ``chain.base_rad``: 0 for
the hanging arm and leg; pi/2 for the seated knee (thigh horizontal), whose knee coordinate is
then limbsim's clinical knee angle, 0 with the shank horizontal and anterior, pi/2 hanging. With
the knee's flip, the ground offset frame's x-y-z body-fixed orientation is (pi, 0, -theta_0):
Rx(pi) Rz(-theta_0) Rx(pi)^-1 = Rz(theta_0).

Inertia. OpenSim's ``<inertia>`` is about the body's ``mass_center`` (not the body origin), in
the body frame: Izz is the segment's flexion moment (``Segment.inertia_kg_m2``, about its COM);
Ixx equals it (ab-adduction of a slender segment) and the long-axis moment Iyy is
:data:`LONG_AXIS_INERTIA_RATIO` times it. With every joint a z pin, the angular velocity of every
body is along z, a principal axis, so only Izz enters the motion (the same choice as the MJCF
export, :mod:`limbsim.io.export.mjcf`). The ``mass_center`` is ``(com_offset_m, -com_m, 0)``.

Passive moments. OpenSim has no element for limbsim's double exponential, so each joint with a
passive moment gets one ``ExpressionBasedCoordinateForce`` (a generalized force on the coordinate,
positive in the direction of increasing q, which is limbsim's sign convention) with the expression

    -c*qdot + k1*exp(-k2*(q - phi1)) - k3*exp(-k4*(phi2 - q))

in SI with exponents per rad (a set with ``exponent_unit = "deg"`` is converted as the simulator
does: k2, k4 times 180/pi) and the numbers written in full (shortest round-trip) precision.
OpenSim's ``CoordinateLimitForce`` is not used: it is a linear spring beyond each limit with a
smooth transition and damping active only beyond the limits, which cannot represent an
exponential moment or a damping acting everywhere. A joint whose parameters are all zero gets no
force.

Muscles. A muscle of the ``degroote-fregly-2016`` model (:mod:`limbsim.physics.terms.muscle`:
OpenSim's own curves, De Groote's activation dynamics, rigid tendon) is written as a
``DeGrooteFregly2016Muscle`` (no pennation; ``ignore_tendon_compliance`` for a rigid tendon, and
for an elastic one the explicit mode with ``default_normalized_tendon_force`` limbsim's
equilibrium at the default angle) on a ``FunctionBasedPath`` whose length is limbsim's
rigid-tendon fiber length plus the tendon slack length: a ``PolynomialFunction`` of
the joint's coordinate for a constant or polynomial moment arm (the polynomial's integral), a
``Sine`` for Geyer's, so that OpenSim's moment
arm -dL/dq is limbsim's direction times r(q). Its excitation u(s(t)) (the recruitment of the
stimulus) is a ``PrescribedController``: a ``PiecewiseConstantFunction`` for a step, a
``PiecewiseLinearFunction`` through the knots of a ramp, trapezoid or CSV profile (with the
identity recruitment, ``linear`` from 0 to 1, for which u = s). What OpenSim's muscle does not
have is refused by :func:`muscle_export_problem` (the exporter lists such a muscle as not
exported): other curves, fatigue, rho != 1, a parallel element other than k_PE = 4, an elastic tendon with
fiber damping (OpenSim's explicit mode solves the fiber's velocity without it), a PID
stimulus, a ramp, trapezoid or CSV stimulus that jumps (a zero rise or fall time, a repeated
time), or an initial activation of 0 (OpenSim's must be positive). OpenSim 4.6 keeps the
activation time constants and smoothing of the first DeGroote muscle it evaluates for every one
in the process (static locals), so several exported muscles must share them.

Display. Each body carries a massless cylinder along its axis (on an offset frame at
mid-segment) for the OpenSim GUI; geometry has no mass in OpenSim and no contacts are modelled.

References
----------
- Delp SL et al. (2007). OpenSim: open-source software to create and analyze dynamic
  simulations of movement. IEEE Trans Biomed Eng 54:1940-1950.
- Seth A et al. (2018). OpenSim: simulating musculoskeletal dynamics and neuromuscular control
  to study human and animal movement. PLoS Comput Biol 14:e1006223.
- OpenSim API documentation: ``PinJoint``, ``Body`` (inertia about the mass center),
  ``ExpressionBasedCoordinateForce``, ``CoordinateLimitForce`` (simtk.org/api_docs/opensim).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from limbsim.errors import InputError
from limbsim.io.export.ball import ball_of
from limbsim.model.chain import Chain
from limbsim.sim.simulation import term_table

#: Long-axis (body y) principal moment as a fraction of the flexion-axis (z) moment; it does not
#: enter planar motion and only has to satisfy the triangle inequality (as in the MJCF export).
LONG_AXIS_INERTIA_RATIO = 0.1

#: ``OpenSimDocument Version``: the OpenSim 4.0 format (PhysicalOffsetFrames inside joints,
#: sockets), which every OpenSim 4.x reads; later versions log "Updating Model file from 40000 to
#: latest format" at level info (no change to these elements, no warning).
DOCUMENT_VERSION = "40000"

#: Radius of the display cylinders, m.
DISPLAY_RADIUS_M = 0.02

#: Name suffix of a joint's passive-moment force (``<joint>_passive``).
PASSIVE_FORCE_SUFFIX = "_passive"

#: Name of the rigid two-angle knee's ball joint and of its coordinates (:func:`spherical_to_osim`).
BALL_JOINT = "knee"
BALL_COORDINATES = ("knee_rx", "knee_ry", "knee_rz")

#: Orientation (body-fixed x-y-z, rad) of limbsim's frame (x anterior, y left, z up) in OpenSim's
#: ground (x anterior, y up, z right) and of the shank's frame (z up the shank) in its body frame
#: (y up the shank): a turn by -90 deg about x.
LIMBSIM_FRAME_ORIENTATION = (-0.5 * math.pi, 0.0, 0.0)

#: Range written into each coordinate (rad). Coordinates are not clamped, so it only sets the
#: GUI's slider range; it spans the angles limbsim's scenarios allow.
COORDINATE_RANGE_RAD = (-math.pi, math.pi)


def _num(x: float) -> str:
    """A float as the shortest string that reads back to the same double."""
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _text(parent: ET.Element, tag: str, text: str) -> ET.Element:
    el = ET.SubElement(parent, tag)
    el.text = text
    return el


def passive_expression(c: float, k1: float, k2: float, k3: float, k4: float, phi1: float,
                       phi2: float) -> str:
    """The ExpressionBasedCoordinateForce expression of limbsim's passive moment.

    Parameters
    ----------
    c
        Viscous damping, N m s/rad.
    k1, k3
        Amplitudes of the lower- and upper-limit exponentials, N m.
    k2, k4
        Their rates, 1/rad (convert a set with ``exponent_unit = "deg"`` first, as
        :func:`limbsim.sim.simulation.term_table` does).
    phi1, phi2
        Lower and upper limits, rad.

    Returns
    -------
    str
        ``-c*qdot + k1*exp(-k2*(q-phi1)) - k3*exp(-k4*(phi2-q))`` in OpenSim's (Lepton) syntax
        with ``q`` and ``qdot`` the coordinate's value and speed, written without whitespace
        (OpenSim forbids it), every number in shortest round-trip form and in parentheses
        (negative limits), and zero terms left out; ``"0"`` when every term is zero.
    """
    terms = []
    if c != 0.0:
        terms.append(f"-({_num(c)})*qdot")
    if k1 != 0.0:
        terms.append(f"+({_num(k1)})*exp(-({_num(k2)})*(q-({_num(phi1)})))")
    if k3 != 0.0:
        terms.append(f"-({_num(k3)})*exp(-({_num(k4)})*(({_num(phi2)})-q))")
    if not terms:
        return "0"
    text = "".join(terms)
    return text[1:] if text.startswith("+") else text


def _offset_frame(parent: ET.Element, name: str, socket_parent: str, translation: Sequence[float],
                  orientation: Sequence[float]) -> ET.Element:
    frame = ET.SubElement(parent, "PhysicalOffsetFrame", name=name)
    _text(frame, "socket_parent", socket_parent)
    _text(frame, "translation", _vec(*translation))
    _text(frame, "orientation", _vec(*orientation))
    return frame


def chain_to_osim(chain: Chain, *, passive: Mapping[str, Any] | None = None,
                  default_q_rad: Sequence[float] | None = None,
                  default_qd_rad_s: Sequence[float] | None = None,
                  muscles: Sequence[tuple[Any, Any]] = ()) -> str:
    """The OpenSim model text of ``chain``: its coordinates are limbsim's clinical joint angles.

    Parameters
    ----------
    chain
        An ``arm``, ``leg`` or seated ``knee`` chain from :func:`limbsim.model.chain.build_chain`.
        (The two-angle ``knee-spherical`` model: :func:`spherical_to_osim`.)
    passive
        Optional ``{joint: params}`` as for :func:`limbsim.sim.simulation.simulate` (objects with
        ``c, k1, k2, k3, k4, phi1_deg, phi2_deg, exponent_unit``): each joint with a non-zero
        parameter gets an ``ExpressionBasedCoordinateForce`` named ``<joint>_passive`` with the
        damping and the double exponential (see the module docstring).
    default_q_rad, default_qd_rad_s
        Optional default coordinate values (rad) and speeds (rad/s), joint order: the posture the
        model opens in (e.g. a scenario's initial state). Default 0.
    muscles
        (:class:`~limbsim.model.muscles.Muscle`, :class:`~limbsim.model.muscles.Stimulation`)
        pairs, each written as a ``DeGrooteFregly2016Muscle`` with its ``PrescribedController``
        (see the module docstring); each must pass :func:`muscle_export_problem`.

    Returns
    -------
    str
        The ``.osim`` document (UTF-8 text, indented), loadable with ``opensim.Model(path)``.
        Bodies are named after the segments, joints and coordinates after ``chain.joints``,
        proximal to distal.

    Raises
    ------
    InputError
        For defaults of the wrong length or non-finite values, a muscle on a joint the chain
        does not have, or a muscle OpenSim's cannot be.
    """
    for muscle, stimulation in muscles:
        if muscle.joint not in chain.joints:
            raise InputError(f"muscles.{muscle.name}.joint", muscle.joint,
                             f"a joint of the {chain.kind} chain ({', '.join(chain.joints)})")
        problem = muscle_export_problem(muscle, stimulation, muscles[0][0])
        if problem:
            raise InputError(f"muscles.{muscle.name}", muscle.model, "a muscle OpenSim can "
                             "simulate (model degroote-fregly-2016)", problem)
    q0 = _defaults(chain, default_q_rad, "default_q_rad")
    qd0 = _defaults(chain, default_qd_rad_s, "default_qd_rad_s")
    rows = term_table(chain, "passive", passive)

    doc, bodies, joints, forces = _document(
        f"limbsim-{chain.kind}-{chain.table}",
        f" limbsim {chain.kind} chain, table {chain.table}, subject {_num(chain.subject.mass_kg)} "
        f"kg, {_num(chain.subject.height_m)} m, g {_num(chain.gravity_m_s2)} m/s^2. Ground: x "
        f"anterior, y up, z right; planar motion about z. Coordinates = clinical joint angles in "
        f"rad (flexion positive, ankle dorsiflexion positive). Each body frame: origin at its "
        f"proximal joint, -y along the segment, +x anterior at zero segment angle. Inertia about "
        f"the mass center: Izz is the flexion moment; Ixx and Iyy do not enter planar motion. "
        f"Written by limbsim.io.export.osim.chain_to_osim. ", chain.gravity_m_s2)
    for seg in chain.segments:
        inertia = seg.inertia_kg_m2
        _body(bodies, seg.name, seg.length_m, seg.mass_kg, (seg.com_offset_m, -seg.com_m, 0.0),
              (inertia, LONG_AXIS_INERTIA_RATIO * inertia, inertia))

    for i, (seg, joint) in enumerate(zip(chain.segments, chain.joints, strict=True)):
        flip = math.pi if chain.sigma[i] < 0.0 else 0.0
        if i == 0:
            parent_path, parent_name = "/ground", "ground"
            translation = (0.0, 0.0, 0.0)
            base = chain.base_rad
            orientation = (flip, 0.0, -base if flip else base)
        else:
            prev = chain.segments[i - 1]
            parent_path, parent_name = f"/bodyset/{prev.name}", prev.name
            translation = (0.0, -prev.length_m, 0.0)
            orientation = (flip, 0.0, 0.0)
        _joint(joints, "PinJoint", joint, [(joint, q0[i], qd0[i])],
               (parent_name, parent_path, translation, orientation),
               (seg.name, (flip, 0.0, 0.0)))

    for i, joint in enumerate(chain.joints):
        c, k1, k2, k3, k4, phi1, phi2 = (float(v) for v in rows[i])
        if c == 0.0 and k1 == 0.0 and k3 == 0.0:
            continue
        _coordinate_force(
            forces, joint,
            f" limbsim passive moment of {joint}: tau = -c qdot + k1 exp(-k2 (q - phi1)) - k3 "
            f"exp(-k4 (phi2 - q)) N m, q in rad, with c = {_num(c)} N m s/rad, k1 = {_num(k1)} "
            f"N m, k2 = {_num(k2)} 1/rad, k3 = {_num(k3)} N m, k4 = {_num(k4)} 1/rad, "
            f"phi1 = {_num(phi1)} rad, phi2 = {_num(phi2)} rad. ",
            passive_expression(c, k1, k2, k3, k4, phi1, phi2))
    if muscles:
        model_node = doc.find("Model")
        assert model_node is not None
        controllers = ET.SubElement(ET.SubElement(model_node, "ControllerSet",
                                                  name="controllerset"), "objects")
        for muscle, stimulation in muscles:
            j = chain.joints.index(muscle.joint)
            _muscle(forces, controllers, muscle, stimulation, q0[j], qd0[j])
    return _document_text(doc)


def muscle_export_problem(muscle: Any, stimulation: Any, first: Any = None) -> str | None:
    """Why ``muscle`` with ``stimulation`` cannot be an OpenSim ``DeGrooteFregly2016Muscle``
    (None if it can): see the module docstring. ``first``: the file's first exported muscle,
    whose activation constants OpenSim 4.6 uses for all of them."""
    model = "degroote-fregly-2016"
    curves = (muscle.force_length, muscle.force_velocity)
    if curves != (model, model) or muscle.activation != "degroote-2016":
        return (f"only the {model} model's curves and De Groote's activation are OpenSim's "
                f"(this one: {muscle.force_length}, {muscle.force_velocity}, {muscle.activation})")
    if muscle.parallel_elastic and (muscle.parallel_elastic_curve != model or muscle.k_pe != 4.0):
        return f"OpenSim's parallel element is the {model} curve with k_pe = 4"
    if muscle.fatigue:
        return "OpenSim's muscle has no fatigue"
    if muscle.rho != 1.0:
        return "OpenSim's fiber follows its path (rho = 1)"
    if muscle.tendon not in ("rigid", model):
        return f"OpenSim 4.6's tendon curve is the {model} one (this one: {muscle.tendon})"
    if muscle.tendon != "rigid" and muscle.fiber_damping != 0.0:
        return ("OpenSim's explicit tendon mode solves the fiber's velocity without the fiber "
                "damping, so its fiber and tendon forces would differ (give fiber_damping = 0)")
    constants = ("t_rise_s", "t_fall_s", "activation_smoothing")
    if first is not None and any(getattr(muscle, k) != getattr(first, k) for k in constants):
        return (f"OpenSim 4.6 uses the first DeGroote muscle's activation constants ({first.name}'s "
                "t_rise_s, t_fall_s, activation_smoothing) for every one: give them the same")
    if not muscle.initial_activation > 0.0:
        return "OpenSim's default_activation must be positive (give initial_activation > 0)"
    profile = stimulation.profile if stimulation is not None else "none"
    if profile == "pid":
        return "a PID stimulus is a closed loop; OpenSim's PrescribedController is open-loop"
    identity = (muscle.recruitment == "linear" and muscle.threshold == 0.0
                and muscle.saturation == 1.0)
    if profile in ("ramp", "trapezoid", "csv") and not identity:
        return (f"a {profile} stimulus through the {muscle.recruitment} recruitment is not "
                "piecewise linear (use recruitment linear, threshold 0, saturation 1)")
    # a jump inside a PiecewiseLinearFunction's knots would be written as a ramp from the knot
    # before it (the scenario tables already refuse these; the Python API does not)
    if profile in ("ramp", "trapezoid") and not (
            stimulation.rise_s > 0.0 and (profile == "ramp" or stimulation.fall_s > 0.0)):
        return (f"a {profile} stimulus with a zero rise or fall time jumps, which a piecewise "
                "linear excitation cannot (give rise_s > 0 and fall_s > 0, or use a step)")
    times = list(stimulation.times_s) if profile == "csv" else []
    if not all(b > a for a, b in zip(times[:-1], times[1:], strict=True)):
        return "a csv stimulus needs increasing times (a repeated time is a jump)"
    return None


def _excitation(muscle: Any, stimulation: Any) -> tuple[str, list[float], list[float]]:
    """The controller function of the muscle's excitation u(s(t)): (class, x, y)."""
    from limbsim.physics.terms import muscle as terms

    def u(s: float) -> float:
        return float(terms.recruitment(terms.RECRUITMENT_KINDS.index(muscle.recruitment),
                                       muscle.threshold, muscle.saturation, s))

    profile = stimulation.profile if stimulation is not None else "none"
    if profile == "none":
        return "PiecewiseConstantFunction", [0.0], [0.0]
    a, onset = stimulation.amplitude, stimulation.onset_s
    if profile == "step":
        return "PiecewiseConstantFunction", [0.0, onset], [0.0, u(a)]
    if profile == "csv":
        return "PiecewiseLinearFunction", list(stimulation.times_s), list(stimulation.values)
    rise, plateau, fall = stimulation.rise_s, stimulation.plateau_s, stimulation.fall_s
    if profile == "ramp":
        return "PiecewiseLinearFunction", [0.0, onset, onset + rise], [0.0, 0.0, a]
    ends = [onset + rise, onset + rise + plateau, onset + rise + plateau + fall]
    return "PiecewiseLinearFunction", [0.0, onset, *ends], [0.0, 0.0, a, a, 0.0]


def _muscle(forces: ET.Element, controllers: ET.Element, muscle: Any, stimulation: Any,
            q0: float, qd0: float) -> None:
    """One ``DeGrooteFregly2016Muscle`` on a ``FunctionBasedPath`` and its controller; ``q0``,
    ``qd0``: its joint's default angle and velocity (rad, rad/s), where an elastic tendon
    starts in limbsim's equilibrium."""

    joint = muscle.joint
    slack = float(muscle.tendon_slack_length_m)
    direction, r0, l_opt, q_opt = (float(muscle.direction), float(muscle.moment_arm_m),
                                   float(muscle.optimal_fiber_length_m),
                                   math.radians(muscle.optimal_angle_deg))
    node = ET.SubElement(forces, "DeGrooteFregly2016Muscle", name=muscle.name)
    path = ET.SubElement(node, "FunctionBasedPath", name="path")
    _text(path, "coordinate_paths", f"/jointset/{joint}/{joint}")
    length = ET.SubElement(path, "length_function")
    # L(q) = slack + l(q), l(q) = l_opt - direction rho integral_{q_opt}^{q} r (rho = 1)
    if muscle.moment_arm == "constant":
        poly = ET.SubElement(length, "PolynomialFunction")
        _text(poly, "coefficients", _vec(-direction * r0,
                                         slack + l_opt + direction * r0 * q_opt))
    elif muscle.arm_kind == "polynomial":  # -direction times the integral of r, highest first
        c = muscle.arm_coefficients()
        integral = [0.0] + [ci / (i + 1) for i, ci in enumerate(c)]  # P(q), lowest first
        at_opt = sum(p * q_opt ** i for i, p in enumerate(integral))
        lowest = [slack + l_opt + direction * at_opt] + [
            -direction * p for p in integral[1:]]
        poly = ET.SubElement(length, "PolynomialFunction")
        _text(poly, "coefficients", _vec(*reversed(lowest)))
    else:  # Geyer: r = r0 cos(pi - q - phi_max) = -r0 cos(q + phi_max), so
        # integral = -r0 (sin(q + phi_max) - sin(q_opt + phi_max))
        phi_max = math.radians(muscle.phi_max_deg)
        sine = ET.SubElement(length, "Sine")
        _text(sine, "amplitude", _num(direction * r0))
        _text(sine, "omega", _num(1.0))
        _text(sine, "phase", _num(phi_max))
        _text(sine, "offset", _num(slack + l_opt
                                   - direction * r0 * math.sin(q_opt + phi_max)))
    node.insert(0, ET.Comment(
        f" limbsim muscle {muscle.name} ({'extensor' if direction < 0 else 'flexor'} of {joint}, "
        f"model {muscle.model}, tendon {muscle.tendon}): the rigid-tendon fiber length is the "
        "path length - tendon slack length, "
        f"moment arm {muscle.moment_arm} r0 = {_num(r0)} m. "))
    for tag, value in (
            ("max_isometric_force", muscle.fmax_n), ("optimal_fiber_length", l_opt),
            ("tendon_slack_length", slack), ("pennation_angle_at_optimal", 0.0),
            ("max_contraction_velocity", muscle.vmax_m_s / l_opt),
            ("ignore_tendon_compliance", "true" if muscle.tendon == "rigid" else "false"),
            ("tendon_compliance_dynamics_mode", "explicit"),
            ("tendon_strain_at_one_norm_force", muscle.tendon_strain),
            ("ignore_activation_dynamics", "false"),
            ("ignore_passive_fiber_force", "false" if muscle.parallel_elastic else "true"),
            ("passive_fiber_strain_at_one_norm_force", muscle.strain_pe),
            ("activation_time_constant", muscle.t_rise_s),
            ("deactivation_time_constant", muscle.t_fall_s),
            ("default_activation", muscle.initial_activation),
            ("fiber_damping", muscle.fiber_damping),
            ("activation_dynamics_smoothing", muscle.activation_smoothing)):
        _text(node, tag, value if isinstance(value, str) else _num(float(value)))
    if muscle.tendon != "rigid":
        from limbsim.physics.model import initial_muscle_states

        f_t = initial_muscle_states(muscle.row(0)[None, :], (muscle.name,), np.array([q0]),
                                    np.array([qd0]))[f"{muscle.name}_tendon_force_norm"]
        _text(node, "default_normalized_tendon_force", _num(float(f_t)))
    controller = ET.SubElement(controllers, "PrescribedController", name=f"{muscle.name}_excitation")
    _text(controller, "socket_actuators", f"/forceset/{muscle.name}")
    functions = ET.SubElement(ET.SubElement(controller, "FunctionSet", name="ControlFunctions"),
                              "objects")
    kind, x, y = _excitation(muscle, stimulation)
    keep = [i for i in range(len(x)) if i + 1 == len(x) or x[i + 1] > x[i]]  # one knot per time
    x, y = [x[i] for i in keep], [y[i] for i in keep]
    if kind == "PiecewiseLinearFunction":
        # OpenSim extrapolates the end segments' slopes; limbsim holds the end values
        x, y = [x[0] - 1.0, *x, x[-1] + 1.0], [y[0], *y, y[-1]]
    fn = ET.SubElement(functions, kind)
    _text(fn, "x", _vec(*x))
    _text(fn, "y", _vec(*y))


def spherical_to_osim(model: Any, *, initial: Mapping[str, float] | None = None,
                      damping: float | None = None) -> str:
    """The OpenSim model text of the rigid two-angle knee: one body on a ``BallJoint`` to ground.

    Frames. Ground as for :func:`chain_to_osim` (x anterior, y up, z right, gravity (0, -g, 0));
    the body frame has its origin at the knee and -y along the shank's knee-to-COM axis e, so
    the ``mass_center`` is (0, -d, 0) and the inertia about it (I_t, I_a, I_t) (long axis y).
    Both offset frames of the joint are turned by -90 deg about x (``orientation`` -pi/2 0 0): in
    them x is anterior, y lateral (left) and z up, limbsim's frame, and the joint's rotation is
    the body's orientation R of :mod:`limbsim.io.export.ball` (body z up the shank).

    Coordinates and speeds (found with OpenSim 4.6; ``tests/test_opensim.py`` checks them).
    OpenSim integrates a ball joint in body-fixed X-Y-Z Euler angles (Simbody's ``Ball`` with
    Euler angles; the state still has a fourth, unused q). Its three coordinates
    :data:`BALL_COORDINATES` are those angles, R = Rx(a) Ry(b) Rz(c) in limbsim's frame, and its
    three speeds are NOT their rates but the angular velocity omega of the shank expressed in
    the parent (limbsim's world) frame. The Euler chart is singular at b = +-90 deg, where the
    shank's axis is horizontal (theta = 90 deg): far from the hanging pole, which OpenSim passes
    as smoothly as limbsim. The shank's axis is e = -(third column of R).

    Parameters
    ----------
    model
        A :class:`~limbsim.model.chain.SphericalKnee` with ``rigid`` True (every table but
        ``course``).
    initial
        Optional initial state (:data:`limbsim.io.export.ball.INITIAL_KEYS`, deg and deg/s;
        missing keys 0): the coordinates' default values and speeds.
    damping
        Optional c, N m s/rad: one ``ExpressionBasedCoordinateForce`` ``-c*qdot`` per coordinate
        (``<coordinate>_passive``), a torque -c omega since the speeds are omega's components;
        limbsim's -c omega_perp at zero spin (a non-zero initial spin is refused with it). The
        exact -c omega_perp would need the component of omega along e, which one coordinate's
        force cannot see.

    Returns
    -------
    str
        The ``.osim`` document: body named after the segment, ball joint :data:`BALL_JOINT`.

    Raises
    ------
    InputError
        For the ``course`` table (not a rigid body, see :data:`limbsim.io.export.ball.COURSE_WHY`),
        a bad initial state or damping.
    """
    ball = ball_of(model, initial, damping)
    sub = model.subject
    doc, bodies, joints, forces = _document(
        f"limbsim-knee-spherical-{model.table}",
        f" limbsim rigid two-angle knee (knee-spherical), table {model.table}, subject "
        f"{_num(sub.mass_kg)} kg, {_num(sub.height_m)} m, g {_num(ball.gravity_m_s2)} m/s^2: the "
        f"shank on a ball joint at the knee. Ground: x anterior, y up, z right. The joint's "
        f"offset frames are limbsim's frame (x anterior, y left, z up); its coordinates are the "
        f"body-fixed X-Y-Z angles of the shank's orientation R = Rz(phi) Ry(-theta) Rz(psi) in "
        f"it, its speeds the shank's angular velocity in it (not the angles' rates). Body frame: "
        f"origin at the knee, -y along the knee-to-COM axis e; theta = polar angle of e from the "
        f"downward vertical, phi = its azimuth. Written by "
        f"limbsim.io.export.osim.spherical_to_osim. ", ball.gravity_m_s2)
    _body(bodies, ball.name, ball.length_m, ball.mass_kg, (0.0, -ball.com_distance_m, 0.0),
          (ball.transverse_inertia_kg_m2, ball.axial_inertia_kg_m2,
           ball.transverse_inertia_kg_m2))
    coords = list(zip(BALL_COORDINATES, ball.xyz_angles, ball.omega, strict=True))
    _joint(joints, "BallJoint", BALL_JOINT, coords,
           ("ground", "/ground", (0.0, 0.0, 0.0), LIMBSIM_FRAME_ORIENTATION),
           (ball.name, LIMBSIM_FRAME_ORIENTATION))
    if ball.damping:
        for coord in BALL_COORDINATES:
            _coordinate_force(
                forces, coord,
                f" limbsim damping of the two-angle knee: -c times the {coord} speed (a "
                f"component of omega), c = {_num(ball.damping)} N m s/rad. ",
                passive_expression(ball.damping, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return _document_text(doc)


def _document(name: str, comment: str, gravity_m_s2: float
              ) -> tuple[ET.Element, ET.Element, ET.Element, ET.Element]:
    """An OpenSim document with one model: (document, bodies, joints, forces), the last three
    the ``objects`` of the model's BodySet, JointSet and ForceSet."""
    doc = ET.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    model = ET.SubElement(doc, "Model", name=name)
    model.append(ET.Comment(comment))
    _text(model, "gravity", _vec(0.0, -gravity_m_s2, 0.0))
    sets = [ET.SubElement(ET.SubElement(model, tag, name=tag.removesuffix("Set").lower() + "set"),
                          "objects") for tag in ("BodySet", "JointSet", "ForceSet")]
    return doc, sets[0], sets[1], sets[2]


def _body(bodies: ET.Element, name: str, length_m: float, mass_kg: float,
          mass_center: Sequence[float], moments: Sequence[float]) -> None:
    """A body with its display cylinder (along -y, massless), mass, mass center (body frame)
    and principal moments about the mass center."""
    body = ET.SubElement(bodies, "Body", name=name)
    components = ET.SubElement(body, "components")
    display = _offset_frame(components, f"{name}_display", "..", (0.0, -0.5 * length_m, 0.0),
                            (0.0, 0.0, 0.0))
    geometry = ET.SubElement(display, "attached_geometry")
    cylinder = ET.SubElement(geometry, "Cylinder", name=f"{name}_cylinder")
    _text(cylinder, "radius", _num(DISPLAY_RADIUS_M))
    _text(cylinder, "half_height", _num(0.5 * length_m))
    _text(body, "mass", _num(mass_kg))
    _text(body, "mass_center", _vec(*mass_center))
    _text(body, "inertia", _vec(*moments, 0.0, 0.0, 0.0))


def _joint(joints: ET.Element, kind: str, name: str,
           coordinates: Sequence[tuple[str, float, float]],
           parent: tuple[str, str, Sequence[float], Sequence[float]],
           child: tuple[str, Sequence[float]]) -> None:
    """A joint of class ``kind`` with its coordinates (name, default value, default speed) and
    its two offset frames: parent (name, path, translation, orientation) and child (body name,
    orientation; no translation)."""
    parent_name, parent_path, translation, orientation = parent
    child_name, child_orientation = child
    joint = ET.SubElement(joints, kind, name=name)
    _text(joint, "socket_parent_frame", f"{parent_name}_offset")
    _text(joint, "socket_child_frame", f"{child_name}_offset")
    coords = ET.SubElement(joint, "coordinates")
    for coord_name, value, speed in coordinates:
        coord = ET.SubElement(coords, "Coordinate", name=coord_name)
        _text(coord, "default_value", _num(value))
        _text(coord, "default_speed_value", _num(speed))
        _text(coord, "range", _vec(*COORDINATE_RANGE_RAD))
        _text(coord, "clamped", "false")
        _text(coord, "locked", "false")
    frames = ET.SubElement(joint, "frames")
    _offset_frame(frames, f"{parent_name}_offset", parent_path, translation, orientation)
    _offset_frame(frames, f"{child_name}_offset", f"/bodyset/{child_name}", (0.0, 0.0, 0.0),
                  child_orientation)


def _coordinate_force(forces: ET.Element, coordinate: str, comment: str, expression: str) -> None:
    """An ``ExpressionBasedCoordinateForce`` ``<coordinate>_passive`` on ``coordinate``."""
    force = ET.SubElement(forces, "ExpressionBasedCoordinateForce",
                          name=f"{coordinate}{PASSIVE_FORCE_SUFFIX}")
    force.append(ET.Comment(comment))
    _text(force, "coordinate", coordinate)
    _text(force, "expression", expression)


def _document_text(doc: ET.Element) -> str:
    ET.indent(doc, space="  ")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def _defaults(chain: Chain, values: Sequence[float] | None, field: str) -> list[float]:
    if values is None:
        return [0.0] * chain.n
    out = [float(v) for v in values]
    if len(out) != chain.n or not all(math.isfinite(v) for v in out):
        raise InputError(field, list(values), f"{chain.n} finite numbers (one per joint: "
                         f"{', '.join(chain.joints)})")
    return out
