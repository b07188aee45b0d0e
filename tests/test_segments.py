"""Measured segments (``[[subject.segment]]``) and ``limbsim import model.osim``.

The import is checked against OpenSim's own mass matrix (``calcM``) on a gait-style leg built
with OpenSim's API, not by limbsim's exporter: welded bodies, body frames turned against the
joint frames, COMs off the axis, and a knee that flexes negatively as in OpenSim's gait models.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from limbsim.cli.main import main as cli_main
from limbsim.errors import InputError
from limbsim.io.export.osim import chain_to_osim
from limbsim.io.osim_import import segments_from_osim
from limbsim.model.chain import build_chain
from limbsim.model.scenario import load_scenario, scenario_from_dict
from limbsim.model.subject import MeasuredSegment, Subject
from validation.cases import joint_mass_matrix, random_configurations
from validation.peers import import_opensim

SUBJECT = Subject(80.0, 1.8)


def _scenario(segment: dict[str, Any], model: str = "knee") -> Any:
    return scenario_from_dict({"model": model, "subject": {"mass_kg": 80.0, "height_m": 1.8,
                                                           "segment": [segment]}})


def test_measured_values_replace_the_table_and_keep_its_proportions() -> None:
    """Given values are used as they are; a measured mass keeps the table's radius of gyration,
    a measured length scales the COM and the radius of gyration with it."""
    (table,) = build_chain("knee", SUBJECT).segments
    full = {"mass_kg": 3.1, "length_m": 0.41, "com_m": 0.2, "com_offset_m": 0.01,
            "inertia_kg_m2": 0.04}
    (seg,) = build_chain("knee", _scenario({"name": "shank_foot", **full}).to_subject()).segments
    assert (seg.mass_kg, seg.length_m, seg.com_m, seg.com_offset_m, seg.inertia_kg_m2) == tuple(
        full.values())
    (mass_only,) = build_chain("knee", Subject(80.0, 1.8, measured=(
        MeasuredSegment("shank_foot", mass_kg=2.0),))).segments
    assert mass_only.inertia_kg_m2 == pytest.approx(table.inertia_kg_m2 * 2.0 / table.mass_kg,
                                                    rel=1e-14)
    assert (mass_only.length_m, mass_only.com_m) == (table.length_m, table.com_m)
    (longer,) = build_chain("knee", Subject(80.0, 1.8, measured=(
        MeasuredSegment("shank_foot", length_m=1.1 * table.length_m),))).segments
    assert longer.com_m == pytest.approx(1.1 * table.com_m, rel=1e-14)
    assert longer.inertia_kg_m2 == pytest.approx(1.21 * table.inertia_kg_m2, rel=1e-14)
    # and the dynamics follow: the knee's gravity constant is m g d
    chain = build_chain("knee", _scenario({"name": "shank_foot", **full}).to_subject())
    assert chain.Gs[0] == pytest.approx(3.1 * 9.81 * 0.2, rel=1e-14)


@pytest.mark.parametrize(("segment", "model", "field", "allowed"), [
    ({"name": "thigh", "mass_kg": 7.0}, "knee", "subject.segment.0.name", "shank_foot"),
    ({"name": "shank_foot", "mass_kg": -1.0}, "knee", "subject.segment.0.mass_kg", "more than 0"),
    ({"name": "shank_foot", "com_m": 2.0}, "knee", "subject.segment.0.com_m", "at most"),
    ({"name": "shank_foot", "inertia_kg_m2": math.nan}, "knee", "subject.segment.0.inertia_kg_m2",
     "finite"),
    ({"name": "shank_foot"}, "knee", "subject.segment.0", "at least one"),
    ({"name": "shank_foot", "mass_kg": 3.0}, "knee-spherical", "subject.segment.0.name",
     "no measured segments"),
])
def test_bad_segments_are_named(segment: dict[str, Any], model: str, field: str,
                                allowed: str) -> None:
    with pytest.raises(InputError) as info:
        _scenario(segment, model)
    assert info.value.field == field
    assert allowed in info.value.allowed


def test_a_segment_given_twice_is_named() -> None:
    with pytest.raises(InputError, match="subject.segment.1.name"):
        scenario_from_dict({"model": "arm", "subject": {"mass_kg": 80.0, "height_m": 1.8, "segment": [
            {"name": "hand", "mass_kg": 0.5}, {"name": "hand", "mass_kg": 0.6}]}})


@pytest.mark.parametrize("kind", ["arm", "leg", "knee"])
def test_import_of_an_export_gives_the_same_chain(tmp_path: Path, kind: str) -> None:
    """Exported, imported and built again: the same segments and M(q) to rounding; the last
    segment's length (no joint marks it) is the table's."""
    pytest.importorskip("opensim")
    chain = build_chain(kind, SUBJECT, "de-leva-male")
    path = tmp_path / f"{kind}.osim"
    path.write_text(chain_to_osim(chain, default_q_rad=[math.radians(10.0)] * chain.n))
    imp = segments_from_osim(path, kind)
    assert imp.signs == (1,) * chain.n and imp.out_of_plane_m < 1e-15
    assert imp.zero_pose_deg == pytest.approx((0.0,) * chain.n, abs=1e-12)
    assert imp.initial_deg == pytest.approx((10.0,) * chain.n, rel=1e-12)
    subject = Subject(80.0, 1.8, measured=imp.segments)
    again = build_chain(kind, subject, "winter")
    for a, b in zip(again.segments, chain.segments, strict=True):
        fields = ("mass_kg", "length_m", "com_m", "com_offset_m", "inertia_kg_m2")
        if b is chain.segments[-1]:
            fields = fields[:1] + fields[2:]
        for name in fields:
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-15), name
    for q in random_configurations(chain, count=5):
        np.testing.assert_allclose(joint_mass_matrix(again, q), joint_mass_matrix(chain, q),
                                   rtol=1e-12, atol=1e-15)


def _gait_leg(osim: Any, knee_bend_deg: float = 0.0, ankle_tilt_deg: float = 0.0,
              gravity: tuple[float, float, float] = (0.0, -9.80665, 0.0)) -> Any:
    """A right leg as OpenSim's gait models build it: pelvis welded 1 m up, hip and ankle pins
    about +z, a knee pin whose positive coordinate extends (flexion negative), a patella welded
    to the tibia, talus + calcaneus + toes (two welds), body frames turned against their joint
    frames, COMs off the segment axes. ``knee_bend_deg`` flexes the tibia in the zero pose (the
    ankle placed behind the knee's line), ``ankle_tilt_deg`` turns the ankle's axis out of z."""
    m = osim.Model()
    m.setGravity(osim.Vec3(*gravity))

    def body(name: str, mass: float, com: tuple[float, float, float],
             inertia: tuple[float, ...]) -> Any:
        b = osim.Body(name, mass, osim.Vec3(*com), osim.Inertia(*inertia))
        m.addBody(b)
        return b

    def rz(a: float, v: tuple[float, float]) -> tuple[float, float, float]:
        # v given in the ground's axes; its coordinates in a frame turned by a about z
        c, s = math.cos(a), math.sin(a)
        return (c * v[0] + s * v[1], -s * v[0] + c * v[1], 0.0)

    a_femur, a_tibia = 0.2, -0.35  # each body frame is the ground's turned by a (zero pose)
    pelvis = body("pelvis", 11.0, (-0.07, 0.0, 0.0), (0.1, 0.09, 0.06, 0, 0, 0))
    femur = body("femur", 8.5, rz(a_femur, (0.012, -0.17)), (0.15, 0.04, 0.16, 0.01, 0.0, 0.0))
    tibia = body("tibia", 3.4, rz(a_tibia, (-0.004, -0.18)), (0.05, 0.006, 0.051, 0.002, 0.0, 0.0))
    patella = body("patella", 0.09, (0.0, 0.0, 0.0), (1e-5, 1e-5, 1e-5, 0, 0, 0))
    talus = body("talus", 0.1, (0.0, 0.0, 0.0), (1e-4, 1e-4, 1e-4, 0, 0, 0))
    calcn = body("calcn", 1.2, (0.1, 0.03, 0.0), (0.0014, 0.0039, 0.0041, 0, 0, 0))
    toes = body("toes", 0.2, (0.035, 0.006, 0.0), (1e-4, 2e-4, 1e-4, 0, 0, 0))
    hip_in_pelvis, knee_in_femur = (-0.07, -0.08, 0.0), rz(a_femur, (0.0, -0.41))
    bend = math.radians(knee_bend_deg)  # flexion turns the shank backwards: ankle to -x
    ankle_in_tibia = rz(a_tibia, (-0.43 * math.sin(bend), -0.43 * math.cos(bend)))

    def pin(name: str, parent: Any, at: tuple[float, float, float], child: Any, turn: float,
            coord: str, tilt: float = 0.0) -> None:
        # the child's joint frame is turned by `turn` in the child body: body = parent frame - turn
        j = osim.PinJoint(name, parent, osim.Vec3(*at), osim.Vec3(tilt, 0, 0), child,
                          osim.Vec3(0, 0, 0), osim.Vec3(tilt, 0, turn))
        j.upd_coordinates(0).setName(coord)
        m.addJoint(j)

    m.addJoint(osim.WeldJoint("ground_pelvis", m.getGround(), osim.Vec3(0, 1.0, 0), osim.Vec3(0, 0, 0),
                              pelvis, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0)))
    pin("hip_r", pelvis, hip_in_pelvis, femur, -a_femur, "hip_flexion_r")
    pin("knee_r", femur, knee_in_femur, tibia, a_femur - a_tibia, "knee_angle_r")
    m.addJoint(osim.WeldJoint("patellofemoral_r", tibia, osim.Vec3(*rz(a_tibia, (0.05, -0.02))),
                              osim.Vec3(0, 0, 0), patella, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0)))
    pin("ankle_r", tibia, ankle_in_tibia, talus, a_tibia, "ankle_angle_r",
        math.radians(ankle_tilt_deg))
    m.addJoint(osim.WeldJoint("subtalar_r", talus, osim.Vec3(-0.05, -0.04, 0), osim.Vec3(0, 0, 0),
                              calcn, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0)))
    m.addJoint(osim.WeldJoint("mtp_r", calcn, osim.Vec3(0.18, -0.002, 0), osim.Vec3(0, 0, 0),
                              toes, osim.Vec3(0, 0, 0), osim.Vec3(0, 0, 0)))
    m.finalizeConnections()
    return m


@pytest.mark.parametrize("bend_deg", [0.0, 7.0])
def test_import_matches_opensims_dynamics_of_a_gait_style_leg(tmp_path: Path,
                                                              bend_deg: float) -> None:
    """limbsim's M(q) and gravity moments of the imported leg equal OpenSim's (calcM, and the
    inverse dynamics at rest) of the file, with the coordinates mapped by their signs (the
    knee's -1) and zero-pose offsets (a knee bent in the zero pose), to 1e-12 relative, on
    random configurations."""
    pytest.importorskip("opensim")
    osim = import_opensim()
    path = tmp_path / "gait_leg.osim"
    _gait_leg(osim, knee_bend_deg=bend_deg).printToXML(str(path))
    imp = segments_from_osim(path, "leg", ("hip_r", "knee_r", "ankle_r"))
    assert imp.signs == (1, -1, 1)
    assert imp.zero_pose_deg == pytest.approx((0.0, bend_deg, 0.0), abs=1e-9)  # the foot: by definition
    assert imp.gravity_m_s2 == 9.80665 and max(imp.axis_tilt_deg) < 1e-9
    assert imp.segments[1].mass_kg == pytest.approx(3.49, rel=1e-14)  # the patella's mass too
    chain = build_chain("leg", Subject(80.0, 1.8, measured=imp.segments), "winter",
                        imp.gravity_m_s2)
    model = osim.Model(str(path))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(c) for c in imp.coordinates]
    signs, zero = np.array(imp.signs, dtype=float), np.radians(imp.zero_pose_deg)
    S = np.diag(signs)
    solver = osim.InverseDynamicsSolver(model)
    for q in random_configurations(chain, count=6, seed=5):
        for c, v in zip(coords, signs * (q - zero), strict=True):  # clinical -> coordinate
            c.setValue(state, float(v), False)
            c.setSpeedValue(state, 0.0)
        model.realizePosition(state)
        M = osim.Matrix()
        model.getMatterSubsystem().calcM(state, M)
        got = np.array([[M.get(i, j) for j in range(3)] for i in range(3)])
        expected = S @ joint_mass_matrix(chain, q) @ S
        assert np.abs(got - expected).max() <= 1e-12 * np.abs(expected).max(), (got, expected)
        model.realizeVelocity(state)
        held = solver.solve(state, osim.Vector(3, 0.0))  # the moments that hold q at rest
        theta = chain.segment_angles(q)
        _, G = chain.bias(theta, np.zeros(3))
        tau = np.linalg.solve(chain.joint_jacobian().T, G)  # J^T tau = G at rest
        np.testing.assert_allclose([held.get(i) for i in range(3)], S @ tau, rtol=1e-12,
                                   atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize(("kwargs", "joints", "field", "words"), [
    ({"ankle_tilt_deg": 5.0}, ("hip_r", "knee_r", "ankle_r"), "--joints", "not planar"),
    ({"gravity": (0.0, 0.0, -9.81)}, ("hip_r", "knee_r", "ankle_r"), "gravity", "-y"),
    ({}, (), "--joints", "hip_r, knee_r, ankle_r"),  # the knee model: which of three joints?
])
def test_an_import_that_limbsim_cannot_represent_is_refused(tmp_path: Path, kwargs: dict[str, Any],
                                                            joints: tuple[str, ...], field: str,
                                                            words: str) -> None:
    pytest.importorskip("opensim")
    path = tmp_path / "leg.osim"
    _gait_leg(import_opensim(), **kwargs).printToXML(str(path))
    with pytest.raises(InputError) as info:
        segments_from_osim(path, "leg" if joints else "knee", joints)
    assert field in info.value.field and words in str(info.value)


def test_cli_import_writes_a_scenario_that_runs(tmp_path: Path, capsys: Any) -> None:
    pytest.importorskip("opensim")
    osim = import_opensim()
    path = tmp_path / "gait_leg.osim"
    _gait_leg(osim).printToXML(str(path))
    out = tmp_path / "knee.toml"
    # the seated knee of the gait leg: tibia, patella, talus, calcaneus and toes in one segment
    assert cli_main(["import", str(path), "--model", "knee", "--joints", "knee_r", "--height", "1.8",
                     "--mass", "80", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    row = next(line.split() for line in text.splitlines() if line.startswith("knee_r"))
    assert row[1:4] == ["knee_angle_r", "-1", "0.00"]  # coordinate, sign, zero-pose angle
    assert "body mass: 80 kg" not in text
    sc = load_scenario(str(out))
    (seg,) = build_chain("knee", sc.to_subject()).segments
    assert seg.mass_kg == pytest.approx(3.4 + 0.09 + 0.1 + 1.2 + 0.2, rel=1e-14)
    assert sc.environment.gravity_m_s2 == 9.80665
    assert cli_main(["run", str(out), "--out", str(tmp_path / "run"), "--no-figures",
                     "--set", "simulation.duration_s=0.2", "--set", "initial.knee_deg=60"]) == 0
    assert cli_main(["import", str(path), "--model", "knee", "--joints", "ankle_q", "--height",
                     "1.8", "--mass", "80", "--out", str(out)]) == 2
    assert "ankle_q" in capsys.readouterr().err
