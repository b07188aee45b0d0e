"""``limbsim import model.osim``: measured segments from an OpenSim model, as a scenario.

An OpenSim model holds the segments a lab measured or scaled (mass, centre of mass, inertia, joint
centres). :func:`segments_from_osim` reduces the bodies between the model's chosen joints to
limbsim's planar segments (:class:`~limbsim.model.subject.MeasuredSegment`), and
:func:`scenario_dict` (``limbsim import``) is a scenario whose ``[[subject.segment]]`` tables
hold them, so that the model's dynamics run in limbsim.

The reduction is read in the model's zero pose (every coordinate 0), through OpenSim's own API
(``pip install limbsim[peers]``), so any joint type and frame layout is followed:

- Joints. The chosen joints (``--joints``; by default the model's single-coordinate joints from
  the ground outwards, as many as the limbsim model has) are limbsim's joints, proximal to
  distal. Segment i is every body that moves with joint i but not with joint i+1, welded in the
  zero pose: a femur, or a tibia with its talus, calcaneus and toes for the seated knee.
- The plane. limbsim's sagittal plane is the ground's x-y plane (OpenSim's convention: x
  anterior, y up, z to the right), viewed from the right so that a counter-clockwise angle is
  positive, as limbsim draws it. Gravity must point along -y, and each joint must turn its
  segment about the ground's z axis (within :data:`MAX_TILT_DEG`; measured by turning each
  coordinate a little, :attr:`OsimImport.axis_tilt_deg`), else the chain is refused. Joint
  centres and COMs are projected onto the plane; the largest out-of-plane distance is reported
  (:attr:`OsimImport.out_of_plane_m`). A custom joint that translates its centre with its
  coordinate (the knee of OpenSim's gait models) is read in its zero pose; the translation per
  rad is reported (:attr:`OsimImport.centre_travel_m_rad`).
- A segment's axis runs from its joint's centre to the next joint's. The last segment's axis
  continues the previous one (limbsim's hand and foot continue the forearm and shank at
  clinical zero); the seated knee's (one segment) runs to the one joint out of it (the ankle),
  else along its body's -y axis (OpenSim's convention for a body's long axis; limbsim's exports
  do the same). ``length_m`` is the distance between the joint centres (the last segment's
  length is left to the anthropometric table: no joint marks its end, and it does not enter
  the dynamics).
- The clinical zero. In the zero pose the chain need not be straight: each joint's clinical
  angle there (:attr:`OsimImport.zero_pose_deg`: the angle between its segment's axis and the
  previous one, the first against limbsim's base, the trunk vertical or, for the seated knee,
  the thigh from the hip to the knee) is the offset of the mapping below.
- Mass properties. Mass and COM are the segment's bodies' total and centre; the inertia about the
  COM and the ground z axis adds each body's (rotated to the ground) and its parallel-axis term
  in the plane. ``com_offset_m`` is the COM's distance from the axis, anterior (z x axis)
  positive.
- Signs. A coordinate whose positive direction is not limbsim's clinical one (OpenSim's gait
  models flex the knee negatively) maps with a minus sign (:attr:`OsimImport.signs`): the
  clinical angle is sign x coordinate + zero_pose_deg; the scenario's initial angles are the
  model's default coordinate values mapped so.

Passive forces, muscles and contacts are not imported: the scenario holds the segments, gravity
and the initial pose; add its moments as for any scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from limbsim._extras import require
from limbsim.errors import InputError
from limbsim.model.anthropometry import SEGMENT_NAMES
from limbsim.model.chain import BASE_RAD, JOINT_SIGNS, MODEL_JOINTS
from limbsim.model.subject import MeasuredSegment

#: Turn used to measure a coordinate's direction and axis, rad.
_PROBE_RAD = 1e-3
#: Largest tilt of gravity from -y, and of a joint's axis from z, for a planar chain, deg.
MAX_TILT_DEG = 1.0


@dataclass(frozen=True)
class OsimImport:
    """What :func:`segments_from_osim` read.

    Attributes
    ----------
    model
        limbsim's model kind (``arm``, ``leg`` or ``knee``).
    joints, coordinates
        The file's joints and their coordinates, proximal to distal (one per limbsim joint).
    segments
        The measured segments, proximal to distal.
    signs, zero_pose_deg
        Per joint: clinical angle (deg) = sign x the file's coordinate (deg) + zero_pose_deg.
    initial_deg
        The file's default coordinate values as limbsim's clinical angles, deg.
    gravity_m_s2
        The magnitude of the file's gravity (along -y).
    total_mass_kg
        The mass of every body of the file (``limbsim import``'s default body mass).
    out_of_plane_m
        The largest distance along z between a segment's joint centre and its COM or the next
        joint's centre, or between the COMs of its bodies.
    axis_tilt_deg, centre_travel_m_rad
        Per joint, how far its rotation axis is from the ground's z in the zero pose, and how
        far its centre moves per rad of its coordinate (0 for a pin).
    """

    model: str
    joints: tuple[str, ...]
    coordinates: tuple[str, ...]
    segments: tuple[MeasuredSegment, ...]
    signs: tuple[int, ...]
    zero_pose_deg: tuple[float, ...]
    initial_deg: tuple[float, ...]
    gravity_m_s2: float
    total_mass_kg: float
    out_of_plane_m: float
    axis_tilt_deg: tuple[float, ...]
    centre_travel_m_rad: tuple[float, ...]


def _opensim() -> Any:
    opensim = require("opensim", "limbsim import (reading an OpenSim model)")
    opensim.Logger.setLevelString("error")
    return opensim


def _vec(v: Any) -> np.ndarray:
    return np.array([v.get(0), v.get(1), v.get(2)])


def segments_from_osim(path: str | Path, model: str, joints: tuple[str, ...] = ()) -> OsimImport:
    """Reduce the OpenSim model at ``path`` to the segments of limbsim's ``model`` (module
    docstring). Raises :class:`InputError` naming ``--joints`` or the file when the chain does not
    match, is not planar, or its gravity is not along -y."""
    if model not in JOINT_SIGNS:
        raise InputError("--model", model, "arm, leg or knee")
    osim = _opensim()
    path = Path(path)
    if not path.is_file():
        raise InputError("MODEL.osim", str(path), "an existing .osim file")
    try:
        m = osim.Model(str(path))
        state = m.initSystem()
    except RuntimeError as exc:
        raise InputError("MODEL.osim", str(path), "a model OpenSim can load",
                         str(exc).strip().splitlines()[0][:200]) from None
    g = _vec(m.getGravity())
    gravity = float(np.linalg.norm(g))
    if gravity > 0.0 and math.degrees(math.acos(min(1.0, -g[1] / gravity))) > MAX_TILT_DEG:
        raise InputError(f"{path.name}: gravity", tuple(g), "along the ground's -y axis (OpenSim's "
                         "convention, y up)", "limbsim's chains hang in the x-y plane under it")
    n = len(MODEL_JOINTS[model])
    by_name = {j.getName(): j for j in m.getJointSet()}
    child_of = {j.getName(): j.getChildFrame().findBaseFrame().getName() for j in by_name.values()}
    parent_of = {j.getName(): j.getParentFrame().findBaseFrame().getName() for j in by_name.values()}
    chosen = tuple(joints) or _default_joints(by_name, child_of, parent_of, n, model)
    if len(chosen) != n:
        raise InputError("--joints", ",".join(chosen),
                         f"{n} joint(s) for the {model} model ({', '.join(MODEL_JOINTS[model])})",
                         "the file's joints: " + ", ".join(by_name))
    for name in chosen:
        if name not in by_name:
            raise InputError("--joints", name, "a joint of the file: " + ", ".join(by_name))
        if by_name[name].numCoordinates() != 1:
            raise InputError("--joints", name, "a joint with one coordinate (a pin, or a custom "
                             "joint driven by one)",
                             f"it has {by_name[name].numCoordinates()}")
    for a, b in zip(chosen, chosen[1:], strict=False):
        if parent_of[b] not in _welded(child_of[a], by_name, child_of, parent_of):
            raise InputError("--joints", ",".join(chosen), "a chain, each joint on the body the "
                             "previous one moves", f"{b} hangs on {parent_of[b]}, {a} moves {child_of[a]}")
    coords = [by_name[name].get_coordinates(0) for name in chosen]
    defaults = [c.getDefaultValue() for c in coords]
    for c in m.getCoordinateSet():
        c.setValue(state, 0.0, False)
    m.realizePosition(state)

    subtree = _subtrees(child_of, parent_of, chosen)
    bodies = {b.getName(): b for b in m.getBodySet()}

    def centre(joint: str) -> np.ndarray:
        return _vec(by_name[joint].getChildFrame().getPositionInGround(state))

    centres = [centre(name) for name in chosen]
    sigma = JOINT_SIGNS[model]
    # the axis before the first segment: the seated knee's thigh (its parent body's own joint to
    # the knee), else limbsim's base (the trunk vertical; the seated knee's thigh horizontal)
    parent_joint = next((j for j, c in child_of.items() if c == parent_of[chosen[0]]), None)
    before = BASE_RAD[model]
    if model == "knee" and parent_joint is not None and parent_of[parent_joint] != "ground":
        before = _angle(centres[0] - centre(parent_joint))
    # the last segment's axis: the one joint out of it, for the seated knee (its ankle); else the
    # previous segment's (limbsim's hand and foot continue the forearm and shank at clinical 0);
    # else its body's -y axis (OpenSim's convention for a body's long axis)
    last_bodies = _welded(child_of[chosen[-1]], by_name, child_of, parent_of)
    beyond = [j for j, p in parent_of.items() if p in last_bodies and by_name[j].numCoordinates()]
    thetas: list[float] = []
    out_of_plane, segments = 0.0, []
    for i in range(n):
        p = centres[i]
        length: float | None = None
        if i + 1 < n:
            d = centres[i + 1]
            length = float(np.hypot(*(d - p)[:2]))
            theta = _angle(d - p)
            out_of_plane = max(out_of_plane, abs(float(d[2] - p[2])))
        elif n > 1:
            theta = thetas[-1]
        elif len(beyond) == 1:
            theta = _angle(centre(beyond[0]) - p)
        else:
            rot = bodies[child_of[chosen[-1]]].getTransformInGround(state).R()
            theta = _angle(-np.array([rot.get(0, 1), rot.get(1, 1), rot.get(2, 1)]))
        thetas.append(theta)
        mass, com, inertia, off = _mass_properties(bodies, subtree[i], state)
        out_of_plane = max(out_of_plane, off, abs(float(com[2] - p[2])))
        u = np.array([math.sin(theta), -math.cos(theta)])  # from the downward vertical
        r = (com - p)[:2]
        anterior = np.array([-u[1], u[0]])  # z x u in the plane
        segments.append(MeasuredSegment(
            name=SEGMENT_NAMES[model][i], mass_kg=mass, length_m=length, com_m=float(r @ u),
            com_offset_m=float(r @ anterior) + 0.0, inertia_kg_m2=inertia,
            field=f"{path.name}: {chosen[i]}'s segment"))
    zero = tuple(math.degrees(sigma[i] * math.remainder(thetas[i] - (thetas[i - 1] if i else before),
                                                        2 * math.pi)) + 0.0 for i in range(n))
    probes = [_probe(m, state, coords[i], bodies, subtree[i], centres[i], sigma[i])
              for i in range(n)]
    signs = tuple(sign for sign, _, _ in probes)
    for name, (_, tilt, _) in zip(chosen, probes, strict=True):
        if tilt > MAX_TILT_DEG:
            raise InputError("--joints", name, f"a joint turning about the ground's z axis (within "
                             f"{MAX_TILT_DEG:g} deg) in the zero pose",
                             f"its axis is {tilt:.3g} deg off z: the chain is not planar")
    total = float(sum(b.getMass() for b in bodies.values()))
    initial = tuple(math.degrees(s * v) + z + 0.0
                    for s, v, z in zip(signs, defaults, zero, strict=True))
    return OsimImport(model=model, joints=chosen, coordinates=tuple(c.getName() for c in coords),
                      segments=tuple(segments), signs=signs, zero_pose_deg=zero,
                      initial_deg=initial, gravity_m_s2=gravity, total_mass_kg=total,
                      out_of_plane_m=out_of_plane,
                      axis_tilt_deg=tuple(tilt for _, tilt, _ in probes),
                      centre_travel_m_rad=tuple(travel for _, _, travel in probes))


def _angle(v: np.ndarray) -> float:
    """The angle of ``v`` in the x-y plane from the downward vertical, counter-clockwise, rad."""
    if float(np.hypot(v[0], v[1])) == 0.0:
        raise InputError("MODEL.osim", "a segment of zero length", "joint centres apart in the x-y plane")
    return math.atan2(float(v[0]), float(-v[1]))


def _default_joints(by_name: dict[str, Any], child_of: dict[str, str], parent_of: dict[str, str],
                    n: int, model: str) -> tuple[str, ...]:
    """The file's one-coordinate joints from the ground outwards, if there are exactly ``n``
    (else ``--joints`` must choose them)."""
    def depth(joint: str) -> int:
        body, k = parent_of[joint], 0
        while body != "ground":
            body = parent_of[next(j for j, c in child_of.items() if c == body)]
            k += 1
        return k

    chain = sorted((j for j in by_name if by_name[j].numCoordinates() == 1), key=depth)
    if len(chain) != n:
        raise InputError("--joints", None, f"the {n} joint(s) of the {model} model, proximal to "
                         "distal", "the file's one-coordinate joints: " + (", ".join(chain) or "none"))
    return tuple(chain)


def _welded(body: str, by_name: dict[str, Any], child_of: dict[str, str],
            parent_of: dict[str, str]) -> set[str]:
    """``body`` and the bodies welded to it (joints without coordinates, outwards)."""
    out, todo = set(), [body]
    while todo:
        b = todo.pop()
        out.add(b)
        todo += [child_of[j] for j, p in parent_of.items()
                 if p == b and by_name[j].numCoordinates() == 0]
    return out


def _subtrees(child_of: dict[str, str], parent_of: dict[str, str],
              chosen: tuple[str, ...]) -> list[set[str]]:
    """The bodies of each chosen joint's segment: those it moves that the next does not."""
    def below(joint: str) -> set[str]:
        out, todo = set(), [child_of[joint]]
        while todo:
            body = todo.pop()
            out.add(body)
            todo += [child_of[j] for j, p in parent_of.items() if p == body]
        return out

    trees = [below(j) for j in chosen]
    return [trees[i] - (trees[i + 1] if i + 1 < len(trees) else set()) for i in range(len(trees))]


def _mass_properties(bodies: dict[str, Any], names: set[str],
                     state: Any) -> tuple[float, np.ndarray, float, float]:
    """Mass, COM in the ground, inertia about the COM and ground z, and the largest out-of-plane
    distance of a body's COM from the segment's COM."""
    masses, coms, izz = [], [], []
    for name in sorted(names):
        b = bodies[name]
        masses.append(b.getMass())
        coms.append(_vec(b.findStationLocationInGround(state, b.getMassCenter())))
        inertia = b.getInertia()
        mo, pr = _vec(inertia.getMoments()), _vec(inertia.getProducts())
        local = np.array([[mo[0], pr[0], pr[1]], [pr[0], mo[1], pr[2]], [pr[1], pr[2], mo[2]]])
        rot = b.getTransformInGround(state).R()
        R = np.array([[rot.get(i, j) for j in range(3)] for i in range(3)])
        izz.append(float((R @ local @ R.T)[2, 2]))
    mass = float(sum(masses))
    if mass <= 0.0:
        raise InputError("MODEL.osim", ", ".join(sorted(names)), "bodies with mass")
    com = sum(mi * ci for mi, ci in zip(masses, coms, strict=True)) / mass
    inertia = sum(I + mi * float(np.sum((ci - com)[:2] ** 2))
                  for I, mi, ci in zip(izz, masses, coms, strict=True))
    off = max(abs(float(ci[2] - com[2])) for ci in coms)
    return mass, com, float(inertia), off


def _probe(m: Any, state: Any, coord: Any, bodies: dict[str, Any], names: set[str],
           centre: np.ndarray, sigma: float) -> tuple[int, float, float]:
    """Turn ``coord`` a little from the zero pose: (+1 if that turns its segment the way
    limbsim's clinical angle does, else -1; the tilt of its rotation axis from the ground's z,
    deg; how far its joint centre moves per rad, m/rad)."""
    probe = max(names, key=lambda name: bodies[name].getMass())
    b = bodies[probe]

    def pose() -> tuple[np.ndarray, np.ndarray]:
        m.realizePosition(state)
        rot = b.getTransformInGround(state).R()
        origin = _vec(b.getTransformInGround(state).p())
        return np.array([[rot.get(i, j) for j in range(3)] for i in range(3)]), origin

    R0, p0 = pose()
    coord.setValue(state, _PROBE_RAD, False)
    R1, p1 = pose()
    coord.setValue(state, 0.0, False)
    m.realizePosition(state)
    dR = R1 @ R0.T  # a rotation by about _PROBE_RAD about the joint's axis, in the ground
    axis = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2.0
    turn = float(np.linalg.norm(axis))
    if turn < 0.5 * _PROBE_RAD:
        raise InputError("--joints", coord.getName(), "a coordinate that turns its segment",
                         f"it turned it by {turn:.2g} rad for {_PROBE_RAD} rad")
    tilt = math.degrees(math.acos(min(1.0, abs(axis[2]) / turn)))
    # the joint centre is fixed in the parent; a custom joint may translate it with the angle
    travel = float(np.linalg.norm(p1 - R1 @ R0.T @ (p0 - centre) - centre)) / _PROBE_RAD
    return (int(sigma) if axis[2] > 0 else -int(sigma)), tilt, travel


def scenario_dict(imp: OsimImport, *, mass_kg: float, height_m: float, table: str,
                  source: str) -> dict[str, Any]:
    """The scenario (as for :func:`limbsim.model.scenario.scenario_from_dict`) of an import."""
    joints = MODEL_JOINTS[imp.model]
    return {
        "model": imp.model,
        "description": f"segments imported from {source}",
        "subject": {"mass_kg": mass_kg, "height_m": height_m, "segments": table,
                    "segment": [{"name": s.name, **s.given()} for s in imp.segments]},
        "environment": {"gravity_m_s2": imp.gravity_m_s2},
        "initial": {f"{j}_deg": v for j, v in zip(joints, imp.initial_deg, strict=True)},
    }
