"""MuJoCo export: a :class:`~limbsim.model.chain.Chain` as an MJCF model, and its passive moments;
the rigid two-angle knee on a ball joint (:func:`spherical_to_mjcf`, described there).

:func:`chain_to_mjcf` writes the chain as nested bodies with one hinge per joint, in the x-z
plane of MuJoCo's world (x anterior, z up, y lateral), so that

    qpos_i = q_i    (limbsim's clinical joint angle, rad: flexion positive, ankle dorsiflexion
                     positive; seated knee 0 = shank horizontal, pi/2 = shank hanging)

and MuJoCo's equations of motion in qpos are limbsim's M(q) qdd + C + G = tau exactly (the test
``tests/test_mujoco.py`` checks the mass matrix to 1e-12 and 5 s trajectories to 1e-8 rad).

Frames. limbsim's segment angle theta (from the downward vertical, counter-clockwise positive
with x anterior and z up) is a rotation about MuJoCo's -y axis. Every body frame has its origin at
the segment's proximal joint, its -z axis along the segment towards the distal joint and its +x
axis anterior at theta = 0, i.e. it is rotated by theta about -y from the world. At qpos = 0 each
body is aligned with its parent except the first, which carries the base orientation theta_0 =
``chain.base_rad`` (0 for the hanging arm and leg; pi/2 for the seated knee, whose shank then
points anterior). With q_i = sigma_i (theta_i - theta_{i-1}) the hinge axis of joint i is
``(0, -sigma_i, 0)``: (0, -1, 0) for flexion turning the segment anterior, (0, 1, 0) for the
knee (sigma = -1).

Inertia. Each body's ``<inertial>`` has the segment mass, its COM at ``(com_offset_m, 0,
-com_m)`` (across and along the axis) and principal moments ``(I, I, r I)`` about the body x, y,
z axes, with I the segment's flexion-axis moment (about y) and r = :data:`LONG_AXIS_INERTIA_RATIO`.
In a planar chain of y-hinges the angular velocity of every body is along y, a principal axis, so
omega x (I omega) = 0 and only the y moment enters the dynamics; the x and z moments are chosen to
satisfy MuJoCo's triangle inequality (a slender segment: ab-adduction moment equal to the flexion
moment, a small long-axis moment) and cannot change planar motion. Geoms are display-only (mass
0, no contacts, ``inertiafromgeom="false"``); there is no armature, friction loss, joint spring
or joint limit.

Passive moments. The viscous part -c qdot is MJCF joint ``damping`` (MuJoCo's RK4 evaluates it
explicitly at every stage, as limbsim does; its Euler integrator would treat it implicitly). The
elastic double exponential k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q)) has no MJCF element: the
file carries its parameters in a comment and in ``<numeric name="limbsim_passive_<joint>" data="k1
k2 k3 k4 phi1 phi2"/>`` (SI, exponents per rad), and :func:`mujoco_passive_callback` applies it as
MuJoCo's ``mjcb_passive``, which MuJoCo calls at every integrator stage. Writing the moment into
``qfrc_applied`` once before each ``mj_step`` would hold it constant over the four RK4 stages: a
different, first-order-in-the-force scheme. MuJoCo's own joint limits cannot stand in: they are
soft constraints beyond a range, not a moment acting everywhere. So a file with elastic moments
opens with a warning (:func:`callback_warning`), which ``limbsim export`` also prints on stderr:
without the callback MuJoCo's knee-pendulum reaches 122.4 deg at 2 s where limbsim and MuJoCo
with it reach 56.68 deg.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import NDArray

from limbsim._extras import require
from limbsim.errors import InputError
from limbsim.io.export.ball import ball_of
from limbsim.model.chain import Chain
from limbsim.sim.simulation import term_table

#: Long-axis (body z) principal moment as a fraction of the flexion-axis (y) moment. It does not
#: enter planar motion (see the module docstring); it only has to satisfy the triangle inequality.
LONG_AXIS_INERTIA_RATIO = 0.1

#: Integrators of MuJoCo's ``<option integrator=...>``.
MUJOCO_INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")

#: Radius of the display capsules and of the COM marker spheres, m.
DISPLAY_RADIUS_M = 0.02
COM_MARKER_RADIUS_M = 0.015

#: Name prefix of the ``<numeric>`` fields holding a joint's elastic passive parameters.
NUMERIC_PREFIX = "limbsim_passive_"

#: Name of the keyframe holding an exported initial state.
KEYFRAME = "initial"

#: Name of the rigid two-angle knee's ball joint (:func:`spherical_to_mjcf`).
BALL_JOINT = "knee"

Array = NDArray[np.float64]


def _num(x: float) -> str:
    """A float as the shortest string that reads back to the same double."""
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _elastic_rows(chain: Chain, passive: Mapping[str, Any] | None) -> Array:
    """Rows [c, k1, k2, k3, k4, phi1, phi2] per joint in SI with exponents per rad."""
    return term_table(chain, "passive", passive)


def _has_elastic(row: Array) -> bool:
    return bool(row[1] != 0.0 or row[3] != 0.0)


def _elastic_comment(joint: str, row: Array) -> str:
    _, k1, k2, k3, k4, phi1, phi2 = (float(v) for v in row)
    return (f" passive elastic moment of {joint} (no MJCF element for it): "
            f"tau = k1 exp(-k2 (q - phi1)) - k3 exp(-k4 (phi2 - q)) N m, q = qpos in rad, with "
            f"k1 = {_num(k1)} N m, k2 = {_num(k2)} 1/rad, k3 = {_num(k3)} N m, "
            f"k4 = {_num(k4)} 1/rad, phi1 = {_num(phi1)} rad, phi2 = {_num(phi2)} rad "
            f"(also <numeric name=\"{NUMERIC_PREFIX}{joint}\">). Apply it in an mjcb_passive "
            f"callback, called at every RK4 stage "
            f"(limbsim.io.export.mjcf.mujoco_passive_callback); qfrc_applied set once per mj_step "
            f"holds it constant over the step and integrates a different scheme. ")


def elastic_joints(chain: Chain, passive: Mapping[str, Any] | None) -> tuple[str, ...]:
    """The joints of ``chain`` whose passive moment has an elastic part (k1 or k3 nonzero):
    the ones :func:`chain_to_mjcf` cannot express and :func:`mujoco_passive_callback` applies."""
    rows = _elastic_rows(chain, passive)
    return tuple(j for i, j in enumerate(chain.joints) if _has_elastic(rows[i]))


def callback_warning(joints: Sequence[str]) -> str:
    """The warning of an MJCF whose ``joints`` have elastic passive moments: MuJoCo alone
    simulates the model without them."""
    return (f"WARNING: MuJoCo alone simulates this model WITHOUT the passive elastic moments "
            f"of {', '.join(joints)} (exponential limits: no MJCF element expresses them). Apply "
            "them with limbsim's mjcb_passive callback (limbsim.io.export.mjcf."
            "mujoco_passive_callback, installed_passive_callback); their parameters are the "
            "<numeric> fields. Without it the motion differs (for example, the exported "
            "knee-pendulum reaches 122 deg at 2 s where limbsim gives 56.7 deg).")


def chain_to_mjcf(chain: Chain, *, passive: Mapping[str, Any] | None = None,
                  timestep: float = 1e-4, integrator: str = "RK4") -> str:
    """The MJCF text of ``chain``: MuJoCo's ``qpos`` equals limbsim's clinical joint angles.

    Parameters
    ----------
    chain
        An ``arm``, ``leg`` or seated ``knee`` chain from :func:`limbsim.model.chain.build_chain`.
    passive
        Optional ``{joint: params}`` as for :func:`limbsim.sim.simulation.simulate` (objects with
        ``c, k1, k2, k3, k4, phi1_deg, phi2_deg, exponent_unit``). ``c`` becomes the joint
        ``damping``; the elastic terms, which MJCF cannot express, are written as a comment and
        a ``<numeric>`` field per joint and need :func:`mujoco_passive_callback` at run time.
    timestep
        ``<option timestep>``, s.
    integrator
        ``<option integrator>``, one of :data:`MUJOCO_INTEGRATORS`. Only ``RK4`` integrates the
        same scheme as limbsim's ``rk4``; MuJoCo's ``Euler`` treats joint damping implicitly.

    Returns
    -------
    str
        The MJCF document (UTF-8 text, indented), loadable with
        ``mujoco.MjModel.from_xml_string``. Bodies are named after the segments, hinge joints
        after ``chain.joints``, proximal to distal (so qpos index i is joint i).

    Raises
    ------
    InputError
        For a non-positive or non-finite ``timestep`` or an unknown ``integrator``.
    """
    root = _document(
        f"limbsim-{chain.kind}-{chain.table}",
        f" limbsim {chain.kind} chain, table {chain.table}, subject "
        f"{_num(chain.subject.mass_kg)} kg, {_num(chain.subject.height_m)} m. "
        f"x anterior, z up; qpos = clinical joint angles in rad (flexion positive, ankle "
        f"dorsiflexion positive). Each body frame: origin at its proximal joint, -z along the "
        f"segment, +x anterior at zero segment angle. Inertials: flexion moment about y; the x "
        f"and z moments do not enter planar motion. Geoms are display-only (no mass, no "
        f"contacts). ", chain.gravity_m_s2, timestep, integrator, "hinge")
    rows = _elastic_rows(chain, passive)

    elastic = [(j, rows[i]) for i, j in enumerate(chain.joints) if _has_elastic(rows[i])]
    if elastic:
        root.insert(0, ET.Comment(" " + callback_warning([j for j, _ in elastic]) + " "))
        custom = ET.SubElement(root, "custom")
        for joint, row in elastic:
            ET.SubElement(custom, "numeric", name=f"{NUMERIC_PREFIX}{joint}",
                          data=_vec(*row[1:]))

    parent = ET.SubElement(root, "worldbody")
    for i, (seg, joint) in enumerate(zip(chain.segments, chain.joints, strict=True)):
        attrs = {"name": seg.name,
                 "pos": _vec(0.0, 0.0, 0.0 if i == 0 else -chain.segments[i - 1].length_m)}
        if i == 0 and chain.base_rad != 0.0:
            # base orientation theta_0: a rotation by base_rad about -y
            half = 0.5 * chain.base_rad
            attrs["quat"] = _vec(math.cos(half), 0.0, -math.sin(half), 0.0)
        body = ET.SubElement(parent, "body", attrs)
        if _has_elastic(rows[i]):
            body.append(ET.Comment(_elastic_comment(joint, rows[i])))
        ET.SubElement(body, "joint", name=joint, axis=_vec(0.0, -float(chain.sigma[i]), 0.0),
                      damping=_num(rows[i, 0]))
        inertia = seg.inertia_kg_m2
        ET.SubElement(body, "inertial", pos=_vec(seg.com_offset_m, 0.0, -seg.com_m),
                      mass=_num(seg.mass_kg),
                      diaginertia=_vec(inertia, inertia, LONG_AXIS_INERTIA_RATIO * inertia))
        _display(body, seg.name, seg.length_m, (seg.com_offset_m, 0.0, -seg.com_m))
        parent = body
    return _text(root)


def _document(name: str, comment: str, gravity_m_s2: float, timestep: float, integrator: str,
              joint_type: str) -> ET.Element:
    """The ``<mujoco>`` element with its comment, compiler, option and defaults (``joint_type``
    joints with no limit, armature, friction, spring or damping; massless geoms without
    contacts), after checking ``timestep`` and ``integrator``."""
    if not (isinstance(timestep, int | float) and math.isfinite(timestep) and timestep > 0.0):
        raise InputError("timestep", timestep, "a finite step > 0 s")
    if integrator not in MUJOCO_INTEGRATORS:
        raise InputError("integrator", integrator, ", ".join(MUJOCO_INTEGRATORS))
    root = ET.Element("mujoco", model=name)
    root.append(ET.Comment(comment))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", gravity=_vec(0.0, 0.0, -gravity_m_s2),
                  timestep=_num(timestep), integrator=integrator)
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", type=joint_type, limited="false", armature="0",
                  frictionloss="0", stiffness="0", damping="0")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", mass="0", density="0",
                  rgba="0.8 0.6 0.4 1")
    return root


def _display(body: ET.Element, name: str, length_m: float, com: Sequence[float]) -> None:
    """A body's display geoms: a capsule along its -z axis and a sphere at its COM."""
    ET.SubElement(body, "geom", name=name, type="capsule", size=_num(DISPLAY_RADIUS_M),
                  fromto=_vec(0.0, 0.0, 0.0, 0.0, 0.0, -length_m))
    ET.SubElement(body, "geom", name=f"{name}_com", type="sphere",
                  size=_num(COM_MARKER_RADIUS_M), pos=_vec(*com), rgba="0.2 0.2 0.8 1")


def add_keyframe(root: ET.Element, qpos: Sequence[float] | Array, qvel: Sequence[float] | Array
                 ) -> None:
    """Append the keyframe ``initial`` (the state ``mujoco.mj_resetDataKeyframe(model, data,
    0)`` loads) to the ``<mujoco>`` element ``root``."""
    frames = ET.SubElement(root, "keyframe")
    ET.SubElement(frames, "key", name=KEYFRAME, qpos=_vec(*qpos), qvel=_vec(*qvel))


def _text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def spherical_to_mjcf(model: Any, *, initial: Mapping[str, float] | None = None,
                      damping: float | None = None, timestep: float = 1e-4,
                      integrator: str = "RK4") -> str:
    """The MJCF text of the rigid two-angle knee: one body on a ball joint at the knee.

    MuJoCo's world is limbsim's frame (x anterior, y lateral, z up, the knee at the origin). The
    body frame has its z axis up the shank (see :mod:`limbsim.io.export.ball`): the COM is at
    (0, 0, -d), the inertia about it diag(I_t, I_t, I_a), and the ball joint's

        qpos = the quaternion of R (qpos (1, 0, 0, 0): hanging), R = Rz(phi) Ry(-theta) Rz(psi),
        qvel = R^T omega, the angular velocity in the body frame,

    so the shank's axis is e = -(third column of R): theta = atan2(hypot(e_x, e_y), -e_z) and
    phi = atan2(e_y, e_x). MuJoCo's RK4 integrates the quaternion without a chart, through the
    pole as limbsim does (``tests/test_mujoco.py`` checks 5 s runs to 1e-8 rad).

    Parameters
    ----------
    model
        A :class:`~limbsim.model.chain.SphericalKnee` with ``rigid`` True (every table but
        ``course``).
    initial
        Optional initial state (:data:`limbsim.io.export.ball.INITIAL_KEYS`, deg and deg/s;
        missing keys 0), e.g. a scenario's ``[initial]``: written as the keyframe ``initial``
        unless it is the hanging rest state (``mujoco.mj_resetDataKeyframe(model, data, 0)``).
    damping
        Optional c, N m s/rad: the ball joint's ``damping``, the torque -c omega; limbsim's
        -c omega_perp (c on theta and on phi) at zero spin, so a non-zero initial spin is refused
        with it.
    timestep, integrator
        As for :func:`chain_to_mjcf`.

    Returns
    -------
    str
        The MJCF document: body named after the segment, ball joint :data:`BALL_JOINT`.

    Raises
    ------
    InputError
        For the ``course`` table (not a rigid body, see :data:`limbsim.io.export.ball.COURSE_WHY`),
        a bad initial state, damping, ``timestep`` or ``integrator``.
    """
    ball = ball_of(model, initial, damping)
    sub = model.subject
    root = _document(
        f"limbsim-knee-spherical-{model.table}",
        f" limbsim rigid two-angle knee (knee-spherical), table {model.table}, subject "
        f"{_num(sub.mass_kg)} kg, {_num(sub.height_m)} m: the shank on a ball joint at the knee. "
        f"World: x anterior, y lateral, z up. Body frame: origin at the knee, z up the shank's "
        f"knee-to-COM axis e; qpos = quaternion of R = Rz(phi) Ry(-theta) (twist 0), qvel = the "
        f"body-frame angular velocity; e = -(third column of R), theta = polar angle of e from "
        f"the downward vertical, phi = its azimuth. Inertial: diag(I_t, I_t, I_a) about the COM. "
        f"Damping: -c omega, limbsim's -c omega_perp at zero spin. Geoms are display-only. ",
        ball.gravity_m_s2, timestep, integrator, "ball")
    worldbody = ET.SubElement(root, "worldbody")
    body = ET.SubElement(worldbody, "body", name=ball.name, pos=_vec(0.0, 0.0, 0.0))
    ET.SubElement(body, "joint", name=BALL_JOINT, damping=_num(ball.damping))
    ET.SubElement(body, "inertial", pos=_vec(0.0, 0.0, -ball.com_distance_m),
                  mass=_num(ball.mass_kg),
                  diaginertia=_vec(ball.transverse_inertia_kg_m2, ball.transverse_inertia_kg_m2,
                                   ball.axial_inertia_kg_m2))
    _display(body, ball.name, ball.length_m, (0.0, 0.0, -ball.com_distance_m))
    if not ball.at_rest_hanging:
        add_keyframe(root, ball.quaternion, ball.body_omega)
    return _text(root)


class PassiveElasticMoment:
    """MuJoCo passive callback adding limbsim's elastic joint moments to ``qfrc_passive``.

    For each joint j with parameters (k1, k2, k3, k4, phi1, phi2) (SI, exponents per rad)

        tau_j = k1 exp(-k2 (q_j - phi1)) - k3 exp(-k4 (phi2 - q_j)),   q_j = qpos of joint j,

    the moment of :func:`limbsim.physics.terms.passive.passive_elastic`. Install it with
    ``mujoco.set_mjcb_passive`` (or :func:`installed_passive_callback`): MuJoCo calls it inside
    ``mj_passive`` at every evaluation of the dynamics, hence at every RK4 stage. The viscous
    part belongs in the MJCF joint ``damping`` (:func:`chain_to_mjcf` writes it there).

    Parameters
    ----------
    joints
        Names of the hinge joints (as in the MJCF) that get a moment.
    params
        Shape (len(joints), 6): rows (k1, k2, k3, k4, phi1, phi2).
    """

    def __init__(self, joints: Sequence[str], params: Array) -> None:
        params = np.array(params, dtype=np.float64).reshape(len(joints), 6)
        params.setflags(write=False)
        self.joints = tuple(joints)
        self.params = params
        self._addresses: dict[int, tuple[NDArray[np.intp], NDArray[np.intp]]] = {}

    def moments(self, q: Array) -> Array:
        """Elastic moments (N m) at joint angles ``q`` (rad), ordered as :attr:`joints`."""
        k1, k2, k3, k4, phi1, phi2 = self.params.T
        q = np.asarray(q, dtype=np.float64)
        tau: Array = k1 * np.exp(-k2 * (q - phi1)) - k3 * np.exp(-k4 * (phi2 - q))
        return tau

    def addresses(self, model: Any) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(qpos addresses, dof addresses) of :attr:`joints` in ``model``, cached per model.

        Raises ``KeyError`` for a joint the model lacks and ``ValueError`` for one that is not a
        hinge."""
        key = int(model._address)
        if key not in self._addresses:
            qadr, dadr = [], []
            for name in self.joints:
                jnt = model.joint(name)
                if int(jnt.type[0]) != 3:  # mjJNT_HINGE
                    raise ValueError(f"joint {name!r} of the MuJoCo model is not a hinge")
                qadr.append(int(jnt.qposadr[0]))
                dadr.append(int(jnt.dofadr[0]))
            self._addresses[key] = (np.array(qadr, dtype=np.intp), np.array(dadr, dtype=np.intp))
        return self._addresses[key]

    def __call__(self, model: Any, data: Any) -> None:
        """The ``mjcb_passive`` callback: ``data.qfrc_passive[dof] += tau(qpos)``."""
        if not self.joints:
            return
        qadr, dadr = self.addresses(model)
        data.qfrc_passive[dadr] += self.moments(data.qpos[qadr])


def mujoco_passive_callback(chain: Chain, passive: Mapping[str, Any] | None
                            ) -> PassiveElasticMoment:
    """The elastic part of ``passive`` on ``chain`` as a MuJoCo ``mjcb_passive`` callback.

    Parameters
    ----------
    chain
        The chain exported with :func:`chain_to_mjcf`.
    passive
        ``{joint: params}`` as for :func:`limbsim.sim.simulation.simulate`; ``exponent_unit = "deg"``
        is converted to exponents per rad as the simulator does. Joints without an elastic term
        (k1 = k3 = 0) are left out; ``c`` is ignored here (it is the MJCF joint damping).

    Returns
    -------
    PassiveElasticMoment
        Callable ``(model, data)`` to install with ``mujoco.set_mjcb_passive`` or
        :func:`installed_passive_callback`.
    """
    rows = _elastic_rows(chain, passive)
    keep = [i for i in range(chain.n) if _has_elastic(rows[i])]
    return PassiveElasticMoment([chain.joints[i] for i in keep], rows[keep, 1:])


@contextmanager
def installed_passive_callback(callback: Callable[[Any, Any], None] | None
                               ) -> Iterator[Callable[[Any, Any], None] | None]:
    """Install ``callback`` as MuJoCo's global ``mjcb_passive`` for a ``with`` block.

    The previous callback is restored on exit, also after an exception. MuJoCo's callbacks are
    process-global: every model stepped inside the block gets the callback.
    """
    mujoco = require("mujoco", "installed_passive_callback (MuJoCo)")

    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(callback)
    try:
        yield callback
    finally:
        mujoco.set_mjcb_passive(previous)
