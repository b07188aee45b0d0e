"""OpenSim model (``.osim``) export of a limbsim planar chain.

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

from limbsim.errors import InputError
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
                  default_qd_rad_s: Sequence[float] | None = None) -> str:
    """The OpenSim model text of ``chain``: its coordinates are limbsim's clinical joint angles.

    Parameters
    ----------
    chain
        An ``arm``, ``leg`` or seated ``knee`` chain from :func:`limbsim.model.chain.build_chain`.
        (The course's two-angle ``knee-spherical`` model is not a chain of rigid bodies: see
        :mod:`limbsim.io.export.cli_export`.)
    passive
        Optional ``{joint: params}`` as for :func:`limbsim.sim.simulation.simulate` (objects with
        ``c, k1, k2, k3, k4, phi1_deg, phi2_deg, exponent_unit``): each joint with a non-zero
        parameter gets an ``ExpressionBasedCoordinateForce`` named ``<joint>_passive`` with the
        damping and the double exponential (see the module docstring).
    default_q_rad, default_qd_rad_s
        Optional default coordinate values (rad) and speeds (rad/s), joint order: the posture the
        model opens in (e.g. a scenario's initial state). Default 0.

    Returns
    -------
    str
        The ``.osim`` document (UTF-8 text, indented), loadable with ``opensim.Model(path)``.
        Bodies are named after the segments, joints and coordinates after ``chain.joints``,
        proximal to distal.

    Raises
    ------
    InputError
        For defaults of the wrong length or non-finite values.
    """
    q0 = _defaults(chain, default_q_rad, "default_q_rad")
    qd0 = _defaults(chain, default_qd_rad_s, "default_qd_rad_s")
    rows = term_table(chain, "passive", passive)

    doc = ET.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    model = ET.SubElement(doc, "Model", name=f"limbsim-{chain.kind}-{chain.table}")
    model.append(ET.Comment(
        f" limbsim {chain.kind} chain, table {chain.table}, subject {_num(chain.subject.mass_kg)} "
        f"kg, {_num(chain.subject.height_m)} m, g {_num(chain.gravity_m_s2)} m/s^2. Ground: x "
        f"anterior, y up, z right; planar motion about z. Coordinates = clinical joint angles in "
        f"rad (flexion positive, ankle dorsiflexion positive). Each body frame: origin at its "
        f"proximal joint, -y along the segment, +x anterior at zero segment angle. Inertia about "
        f"the mass center: Izz is the flexion moment; Ixx and Iyy do not enter planar motion. "
        f"Written by limbsim.io.export.osim.chain_to_osim. "))
    _text(model, "gravity", _vec(0.0, -chain.gravity_m_s2, 0.0))

    bodyset = ET.SubElement(model, "BodySet", name="bodyset")
    bodies = ET.SubElement(bodyset, "objects")
    for seg in chain.segments:
        body = ET.SubElement(bodies, "Body", name=seg.name)
        components = ET.SubElement(body, "components")
        display = _offset_frame(components, f"{seg.name}_display", "..",
                                (0.0, -0.5 * seg.length_m, 0.0), (0.0, 0.0, 0.0))
        geometry = ET.SubElement(display, "attached_geometry")
        cylinder = ET.SubElement(geometry, "Cylinder", name=f"{seg.name}_cylinder")
        _text(cylinder, "radius", _num(DISPLAY_RADIUS_M))
        _text(cylinder, "half_height", _num(0.5 * seg.length_m))
        _text(body, "mass", _num(seg.mass_kg))
        _text(body, "mass_center", _vec(seg.com_offset_m, -seg.com_m, 0.0))
        inertia = seg.inertia_kg_m2
        _text(body, "inertia", _vec(inertia, LONG_AXIS_INERTIA_RATIO * inertia, inertia,
                                    0.0, 0.0, 0.0))

    jointset = ET.SubElement(model, "JointSet", name="jointset")
    joints = ET.SubElement(jointset, "objects")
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
        pin = ET.SubElement(joints, "PinJoint", name=joint)
        _text(pin, "socket_parent_frame", f"{parent_name}_offset")
        _text(pin, "socket_child_frame", f"{seg.name}_offset")
        coords = ET.SubElement(pin, "coordinates")
        coord = ET.SubElement(coords, "Coordinate", name=joint)
        _text(coord, "default_value", _num(q0[i]))
        _text(coord, "default_speed_value", _num(qd0[i]))
        _text(coord, "range", _vec(*COORDINATE_RANGE_RAD))
        _text(coord, "clamped", "false")
        _text(coord, "locked", "false")
        frames = ET.SubElement(pin, "frames")
        _offset_frame(frames, f"{parent_name}_offset", parent_path, translation, orientation)
        _offset_frame(frames, f"{seg.name}_offset", f"/bodyset/{seg.name}", (0.0, 0.0, 0.0),
                      (flip, 0.0, 0.0))

    forceset = ET.SubElement(model, "ForceSet", name="forceset")
    forces = ET.SubElement(forceset, "objects")
    for i, joint in enumerate(chain.joints):
        c, k1, k2, k3, k4, phi1, phi2 = (float(v) for v in rows[i])
        if c == 0.0 and k1 == 0.0 and k3 == 0.0:
            continue
        force = ET.SubElement(forces, "ExpressionBasedCoordinateForce",
                              name=f"{joint}{PASSIVE_FORCE_SUFFIX}")
        force.append(ET.Comment(
            f" limbsim passive moment of {joint}: tau = -c qdot + k1 exp(-k2 (q - phi1)) - k3 "
            f"exp(-k4 (phi2 - q)) N m, q in rad, with c = {_num(c)} N m s/rad, k1 = {_num(k1)} "
            f"N m, k2 = {_num(k2)} 1/rad, k3 = {_num(k3)} N m, k4 = {_num(k4)} 1/rad, "
            f"phi1 = {_num(phi1)} rad, phi2 = {_num(phi2)} rad. "))
        _text(force, "coordinate", joint)
        _text(force, "expression", passive_expression(c, k1, k2, k3, k4, phi1, phi2))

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
