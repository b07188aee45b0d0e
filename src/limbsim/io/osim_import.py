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
  positive, as limbsim draws it. Joint centres and COMs are projected onto it; the largest
  out-of-plane distance within a segment is reported (:attr:`OsimImport.out_of_plane_m`).
- A segment's axis runs from its joint's centre to the next joint's; the last segment's axis
  (the seated knee's only one) is its body's -y axis, OpenSim's convention for a body's long
  axis (y up in the default standing pose; limbsim's exports do the same). ``length_m`` is the
  distance between the joint centres (the last segment's length is left to the anthropometric
  table: no joint marks its end, and it does not enter the dynamics).
  The angle between consecutive axes in the zero pose, which limbsim's straight chain cannot
  represent, is reported (:attr:`OsimImport.zero_pose_bend_deg`).
- Mass properties. Mass and COM are the segment's bodies' total and centre; the inertia about the
  COM and the ground z axis adds each body's (rotated to the ground) and its parallel-axis term
  in the plane. ``com_offset_m`` is the COM's distance from the axis, anterior (z x axis)
  positive.
- Signs. A coordinate whose positive direction is not limbsim's clinical one (OpenSim's gait
  models flex the knee negatively) maps to the clinical angle with a minus sign
  (:attr:`OsimImport.signs`, measured by turning each coordinate a little); the scenario's
  initial angles are the model's default coordinate values mapped so.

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
from limbsim.model.chain import MODEL_JOINTS
from limbsim.model.subject import MeasuredSegment

#: limbsim's sign of each joint of each model: q_i = sigma_i (theta_i - theta_{i-1}).
_SIGMA = {"arm": (1, 1, 1), "leg": (1, -1, 1), "knee": (-1,)}
#: Turn used to measure a coordinate's direction, rad.
_PROBE_RAD = 1e-3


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
    signs
        +1 or -1 per joint: clinical angle = sign x the file's coordinate.
    initial_deg
        The file's default coordinate values as limbsim's clinical angles, deg.
    gravity_m_s2
        The magnitude of the file's gravity.
    total_mass_kg
        The mass of every body of the file.
    out_of_plane_m
        The largest distance of a joint centre or COM from its segment's plane.
    zero_pose_bend_deg
        Per joint after the first, the angle between the axes of its segment and the previous
        one in the zero pose (0 for a chain limbsim represents exactly).
    """

    model: str
    joints: tuple[str, ...]
    coordinates: tuple[str, ...]
    segments: tuple[MeasuredSegment, ...]
    signs: tuple[int, ...]
    initial_deg: tuple[float, ...]
    gravity_m_s2: float
    total_mass_kg: float
    out_of_plane_m: float
    zero_pose_bend_deg: tuple[float, ...]


def _opensim() -> Any:
    opensim = require("opensim", "limbsim import (reading an OpenSim model)")
    opensim.Logger.setLevelString("error")
    return opensim


def _vec(v: Any) -> np.ndarray:
    return np.array([v.get(0), v.get(1), v.get(2)])


def segments_from_osim(path: str | Path, model: str, joints: tuple[str, ...] = ()) -> OsimImport:
    """Reduce the OpenSim model at ``path`` to the segments of limbsim's ``model`` (module
    docstring). Raises :class:`InputError` naming ``--joints`` or the file when the chain does not
    match."""
    if model not in _SIGMA:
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
    n = len(MODEL_JOINTS[model])
    by_name = {j.getName(): j for j in m.getJointSet()}
    child_of = {j.getName(): j.getChildFrame().findBaseFrame().getName() for j in by_name.values()}
    parent_of = {j.getName(): j.getParentFrame().findBaseFrame().getName() for j in by_name.values()}
    chosen = tuple(joints) or _default_joints(by_name, child_of, parent_of, n)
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
        if parent_of[b] != child_of[a]:
            raise InputError("--joints", ",".join(chosen), "a chain, each joint on the body the "
                             "previous one moves", f"{b} hangs on {parent_of[b]}, {a} moves {child_of[a]}")
    coords = [by_name[name].get_coordinates(0) for name in chosen]
    defaults = [c.getDefaultValue() for c in coords]
    for c in m.getCoordinateSet():
        c.setValue(state, 0.0, False)
    m.realizePosition(state)

    subtree = _subtrees(child_of, parent_of, chosen)
    bodies = {b.getName(): b for b in m.getBodySet()}
    centres = [_vec(by_name[name].getChildFrame().getPositionInGround(state)) for name in chosen]
    # the last segment's axis: its body's -y axis (OpenSim's bodies have y along the segment)
    last = bodies[child_of[chosen[-1]]].getTransformInGround(state).R()
    last_axis = -np.array([last.get(0, 1), last.get(1, 1), last.get(2, 1)])
    axes: list[np.ndarray] = []
    out_of_plane, segments = 0.0, []
    names = SEGMENT_NAMES[model]
    for i in range(n):
        p = centres[i]
        if i + 1 < n:
            d = centres[i + 1]
            length: float | None = float(np.hypot(*(d - p)[:2]))
        else:
            d = p + last_axis
            length = None
        u = _unit(d - p)
        axes.append(u)
        mass, com, inertia, off = _mass_properties(bodies, subtree[i], state)
        out_of_plane = max(out_of_plane, off, abs(float(d[2] - p[2])) if length is not None else 0.0)
        r = com - p
        anterior = np.array([-u[1], u[0]])  # z x u in the plane
        segments.append(MeasuredSegment(
            name=names[i], mass_kg=mass, length_m=length, com_m=float(r[:2] @ u[:2]),
            com_offset_m=float(r[:2] @ anterior), inertia_kg_m2=inertia,
            field=f"{path.name}: {chosen[i]}'s segment"))
    bends = tuple(math.degrees(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))
                  for a, b in zip(axes, axes[1:], strict=False))
    signs = tuple(_sign(m, state, coords[i], bodies, subtree[i], centres[i], _SIGMA[model][i])
                  for i in range(n))
    gravity = float(np.linalg.norm(_vec(m.getGravity())))
    total = float(sum(b.getMass() for b in bodies.values()))
    return OsimImport(model=model, joints=chosen, coordinates=tuple(c.getName() for c in coords),
                      segments=tuple(segments), signs=signs,
                      initial_deg=tuple(math.degrees(s * v) for s, v in zip(signs, defaults, strict=True)),
                      gravity_m_s2=gravity, total_mass_kg=total, out_of_plane_m=out_of_plane,
                      zero_pose_bend_deg=bends)


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.array([v[0], v[1], 0.0])
    norm = float(np.hypot(v[0], v[1]))
    if norm == 0.0:
        raise InputError("MODEL.osim", "a segment of zero length", "joint centres apart in the x-y plane")
    return v / norm


def _default_joints(by_name: dict[str, Any], child_of: dict[str, str], parent_of: dict[str, str],
                    n: int) -> tuple[str, ...]:
    """The first ``n`` one-coordinate joints on the path out from the ground (the only path:
    a file with branches needs ``--joints``)."""
    chain: list[str] = []
    body = "ground"
    while True:
        nxt = [j for j, p in parent_of.items() if p == body]
        if len(nxt) != 1:
            if len(nxt) > 1 and len(chain) < n:
                raise InputError("--joints", None, f"the {n} joint(s) to import, proximal to distal",
                                 f"the file branches at {body}: {', '.join(nxt)}")
            break
        body = child_of[nxt[0]]
        if by_name[nxt[0]].numCoordinates() == 1:
            chain.append(nxt[0])
        elif by_name[nxt[0]].numCoordinates() > 1 or chain:
            break  # a free or ball joint before the chain, or a weld ends it
    return tuple(chain[:n])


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


def _sign(m: Any, state: Any, coord: Any, bodies: dict[str, Any], names: set[str],
          centre: np.ndarray, sigma: int) -> int:
    """+1 if turning ``coord`` up turns its segment the way limbsim's clinical angle does."""
    probe = max(names, key=lambda name: bodies[name].getMass())
    b = bodies[probe]

    def angle() -> float:
        m.realizePosition(state)
        c = _vec(b.findStationLocationInGround(state, b.getMassCenter())) - centre
        return math.atan2(c[1], c[0])

    a0 = angle()
    coord.setValue(state, _PROBE_RAD, False)
    a1 = angle()
    coord.setValue(state, 0.0, False)
    m.realizePosition(state)
    turn = math.remainder(a1 - a0, 2 * math.pi)
    if abs(turn) < 0.5 * _PROBE_RAD:
        raise InputError("--joints", coord.getName(), "a coordinate that turns its segment in the "
                         "x-y plane", f"it turned it by {turn:.2g} rad for {_PROBE_RAD} rad")
    return sigma if turn > 0 else -sigma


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
