"""Anthropometric tables: numbers pinned to the seeds and the papers, and the combining rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from limbsim.errors import InputError
from limbsim.model.anthropometry import (
    FOOT_ANKLE_FROM_HEEL,
    FOOT_ANKLE_HEIGHT,
    LIMBS,
    TABLE_FOR_SEX,
    TABLES,
    WINTER_FOOT_RADIUS_HEEL_TOE,
    Segment,
    combine_segments,
    foot_segment,
    segments,
    table_names,
)
from limbsim.model.chain import build_chain, build_spherical_knee, chain_constants
from limbsim.model.subject import Subject

BW, BH = 70.0, 1.72
SUBJECT = Subject(mass_kg=BW, height_m=BH)

subjects = st.builds(Subject, mass_kg=st.floats(10.0, 250.0), height_m=st.floats(0.5, 2.5))


def by_name(segs: tuple[Segment, ...]) -> dict[str, Segment]:
    return {s.name: s for s in segs}


def same(a: Segment, b: Segment) -> bool:
    """Equal names and numbers to rounding."""
    fields = ("mass_kg", "length_m", "com_m", "com_offset_m", "inertia_kg_m2")
    return a.name == b.name and all(
        getattr(a, f) == pytest.approx(getattr(b, f), rel=1e-12, abs=1e-15) for f in fields)


def k_prox(seg: Segment) -> float:
    """Radius of gyration about the proximal joint as a fraction of the length."""
    d2 = seg.com_m**2 + seg.com_offset_m**2
    return math.sqrt((seg.inertia_kg_m2 + seg.mass_kg * d2) / seg.mass_kg) / seg.length_m


# -- registry ----------------------------------------------------------------------------------
def test_table_names_in_order_and_consistent() -> None:
    assert table_names() == ("course", "winter", "de-leva-male", "de-leva-female", "harless",
                             "braune-fischer", "fischer", "dempster", "clauser", "hall")
    for name, table in TABLES.items():
        assert table.name == name
        assert table.reference and "\n" not in table.reference and len(table.reference) < 110
        doc = type(table).__doc__ or ""
        assert doc.startswith(f"``{name}``") or name.startswith("de-leva")
        assert "References" in doc or name == "course"
    assert "fischer" not in table_names("arm")
    assert table_names("leg") == table_names() == table_names("knee")


def test_unknown_table_lists_every_choice() -> None:
    with pytest.raises(InputError) as err:
        segments("dempster1955", "arm", SUBJECT)
    for name in table_names():
        assert name in str(err.value)
    assert err.value.field == "subject.segments"


def test_unknown_limb() -> None:
    with pytest.raises(InputError, match="arm, leg, knee"):
        segments("winter", "neck", SUBJECT)


def test_limb_shapes() -> None:
    for name in table_names():
        if "arm" in TABLES[name].limbs:
            assert [s.name for s in segments(name, "arm", SUBJECT)] == ["upper_arm", "forearm", "hand"]
        assert [s.name for s in segments(name, "leg", SUBJECT)] == ["thigh", "shank", "foot"]
        assert [s.name for s in segments(name, "knee", SUBJECT)] == ["shank_foot"]


def test_table_for_sex() -> None:
    assert TABLE_FOR_SEX == {"male": "de-leva-male", "female": "de-leva-female"}
    assert all(t in TABLES for t in TABLE_FOR_SEX.values())


# -- course: every printed number --------------------------------------------------------------
def test_course_arm_numbers() -> None:
    upper, fore, hand = segments("course", "arm", SUBJECT)
    l1 = 0.29584
    assert upper.length_m == pytest.approx(l1, rel=1e-12)
    assert upper.mass_kg == pytest.approx(1.96, rel=1e-12)
    assert upper.com_m == pytest.approx(0.436 * l1, rel=1e-12)
    assert upper.inertia_kg_m2 == pytest.approx(1.96 * (0.322 * l1) ** 2, rel=1e-12)
    assert upper.inertia_kg_m2 == pytest.approx(0.0178, abs=5e-5)  # as printed
    assert (fore.length_m, fore.mass_kg) == pytest.approx((0.157 * BH, 1.12))
    assert fore.inertia_kg_m2 == pytest.approx(0.0075, abs=5e-5)
    assert (hand.length_m, hand.mass_kg, hand.com_m) == pytest.approx((0.0989, 0.42, 0.0488), abs=1e-4)
    assert hand.inertia_kg_m2 == pytest.approx(0.00036, abs=5e-6)


def test_course_knee_numbers() -> None:
    (knee,) = segments("course", "knee", SUBJECT)
    assert knee.length_m == pytest.approx(0.437525, rel=1e-12)
    assert knee.mass_kg == pytest.approx(3.22, rel=1e-12)
    assert knee.com_m == pytest.approx(0.437525 / 2, rel=1e-12)
    assert knee.inertia_kg_m2 == pytest.approx(0.2054661882, rel=1e-9)
    # the course's D = I + m L^2/4 (the double-counted parallel axis, kept on purpose)
    D = knee.inertia_kg_m2 + knee.mass_kg * knee.com_m**2
    assert D == pytest.approx(0.3595658293, rel=1e-9)


# -- winter ------------------------------------------------------------------------------------
WINTER_ROWS = {  # mass/BW, length/H, COM from proximal, k_COM (Winter Table 4.1, Fig. 4.1)
    "upper_arm": (0.028, 0.186, 0.436, 0.322),
    "forearm": (0.016, 0.146, 0.430, 0.303),
    "hand": (0.006, 0.108, 0.506, 0.297),
    "thigh": (0.100, 0.245, 0.433, 0.323),
    "shank": (0.0465, 0.246, 0.433, 0.302),
}


@pytest.mark.parametrize("name", list(WINTER_ROWS))
def test_winter_rows(name: str) -> None:
    seg = by_name(segments("winter", "arm", SUBJECT) + segments("winter", "leg", SUBJECT))[name]
    fm, fl, fa, k = WINTER_ROWS[name]
    length = fl * BH
    assert seg.mass_kg == pytest.approx(fm * BW, rel=1e-12)
    assert seg.length_m == pytest.approx(length, rel=1e-12)
    assert seg.com_m == pytest.approx(fa * length, rel=1e-12)
    assert seg.com_offset_m == 0.0
    assert seg.inertia_kg_m2 == pytest.approx(fm * BW * (k * length) ** 2, rel=1e-12)


def test_winter_upper_arm_pinned() -> None:
    upper = segments("winter", "arm", SUBJECT)[0]
    assert upper.mass_kg == pytest.approx(0.028 * 70)
    assert upper.length_m == pytest.approx(0.186 * 1.72)
    assert upper.inertia_kg_m2 == pytest.approx(1.96 * (0.322 * 0.186 * 1.72) ** 2)


def test_winter_foot() -> None:
    foot = segments("winter", "leg", SUBJECT)[2]
    length = 0.152 * BH
    assert foot.mass_kg == pytest.approx(0.0145 * BW)
    assert foot.length_m == pytest.approx(length)
    assert foot.com_m == pytest.approx(FOOT_ANKLE_HEIGHT * BH / 2)
    assert foot.com_offset_m == pytest.approx((0.5 - FOOT_ANKLE_FROM_HEEL) * length)
    # Winter's 0.475 of malleolus-to-MT2 (= 0.5 of heel-to-toe here)
    assert WINTER_FOOT_RADIUS_HEEL_TOE == pytest.approx(0.2375)
    assert foot.inertia_kg_m2 == pytest.approx(0.0145 * BW * (0.2375 * length) ** 2)


def test_winter_knee_is_the_foot_plus_leg_row() -> None:
    (knee,) = segments("winter", "knee", SUBJECT)
    L = 0.246 * BH
    assert knee.name == "shank_foot"
    assert knee.mass_kg == pytest.approx(0.061 * BW)
    assert knee.length_m == pytest.approx(L)
    assert knee.com_m == pytest.approx(0.606 * L)
    assert knee.com_offset_m == 0.0
    assert knee.inertia_kg_m2 == pytest.approx(0.061 * BW * (0.416 * L) ** 2)
    assert round(k_prox(knee), 3) == 0.735  # Table 4.1's k_prox of the foot + leg row


def test_winter_knee_literature_example() -> None:
    """literature.md section 3: 160 cm, 60 kg: L 0.3936 m, m 3.66 kg, d 0.2385 m, I_knee 0.306."""
    (knee,) = segments("winter", "knee", Subject(60.0, 1.60))
    assert knee.length_m == pytest.approx(0.3936, abs=5e-5)
    assert knee.mass_kg == pytest.approx(3.66)
    assert knee.com_m == pytest.approx(0.2385, abs=5e-5)
    assert knee.inertia_kg_m2 + knee.mass_kg * knee.com_m**2 == pytest.approx(0.306, abs=5e-4)


# -- de Leva 1996 ------------------------------------------------------------------------------
def test_de_leva_male_thigh() -> None:
    thigh = segments("de-leva-male", "leg", Subject(BW, 1.741))[0]
    assert thigh.mass_kg == pytest.approx(0.1416 * BW)
    assert thigh.length_m == pytest.approx(0.4222)
    assert thigh.com_m == pytest.approx(0.4095 * 0.4222)
    assert thigh.inertia_kg_m2 == pytest.approx(0.1416 * BW * (0.329 * 0.4222) ** 2)


def test_de_leva_female_rows_at_reference_stature() -> None:
    s = Subject(61.9, 1.735)
    upper, fore, hand = segments("de-leva-female", "arm", s)
    thigh, shank, foot = segments("de-leva-female", "leg", s)
    assert upper.length_m == pytest.approx(0.2751)
    assert upper.com_m == pytest.approx(0.5754 * 0.2751)
    assert fore.mass_kg == pytest.approx(0.0138 * 61.9)
    assert hand.length_m == pytest.approx(0.0780)  # WJC-MET3 row
    assert hand.inertia_kg_m2 == pytest.approx(0.0056 * 61.9 * (0.531 * 0.0780) ** 2)
    assert thigh.mass_kg == pytest.approx(0.1478 * 61.9)
    assert shank.length_m == pytest.approx(0.4323)
    assert shank.inertia_kg_m2 == pytest.approx(0.0481 * 61.9 * (0.271 * 0.4323) ** 2)
    assert same(foot, foot_segment(1.735, 0.0129 * 61.9, 0.2283, 0.4014, 0.299))


def test_de_leva_male_foot_goes_through_foot_segment() -> None:
    foot = segments("de-leva-male", "leg", SUBJECT)[2]
    assert same(foot, foot_segment(BH, 0.0137 * BW, 0.2581 * BH / 1.741, 0.4415, 0.257))


@given(h=st.floats(0.5, 2.5), bw=st.floats(10.0, 250.0))
@settings(max_examples=25, deadline=None)
def test_de_leva_scales_lengths_with_height(h: float, bw: float) -> None:
    for table, ref in (("de-leva-male", 1.741), ("de-leva-female", 1.735)):
        base = segments(table, "arm", Subject(bw, ref)) + segments(table, "leg", Subject(bw, ref))
        scaled = segments(table, "arm", Subject(bw, h)) + segments(table, "leg", Subject(bw, h))
        for b, s in zip(base, scaled, strict=True):
            assert s.length_m == pytest.approx(b.length_m * h / ref, rel=1e-12)
            assert s.mass_kg == pytest.approx(b.mass_kg, rel=1e-12)


def test_de_leva_ignores_subject_sex() -> None:
    for sex in ("male", "female", "unspecified"):
        s = Subject(BW, BH, sex=sex)  # type: ignore[arg-type]
        for limb in LIMBS:
            assert segments("de-leva-female", limb, s) == segments("de-leva-female", limb, SUBJECT)


def test_de_leva_knee_combines_shank_and_foot() -> None:
    _, shank, foot = segments("de-leva-male", "leg", SUBJECT)
    (knee,) = segments("de-leva-male", "knee", SUBJECT)
    assert knee == combine_segments(shank, foot)
    assert knee.mass_kg == pytest.approx((0.0433 + 0.0137) * BW)
    assert knee.length_m == shank.length_m
    assert knee.com_offset_m > 0.0  # the foot's COM is anterior of the shank axis


# -- the seed's Table 1.3 investigators --------------------------------------------------------
TABLE_1_3 = {  # % BW: upper arm, lower arm, hand, thigh, calf, foot
    "harless": (3.2, 1.7, 0.9, 11.9, 4.6, 2.0),
    "braune-fischer": (3.3, 2.1, 0.8, 10.7, 4.8, 1.7),
    "fischer": (2.8, None, None, 11.0, 4.5, 2.1),
    "dempster": (2.8, 1.6, 0.6, 9.9, 4.6, 1.4),
    "clauser": (2.6, 1.6, 0.7, 10.3, 4.3, 1.5),
    "hall": (3.25, 1.8, 0.65, 10.5, 4.75, 1.43),
}
TABLE_1_4 = (17.20, 15.70, 5.75, 23.20, 24.70, 14.84)
TABLE_1_5 = {"Dempster": (43.6, 43.0, 49.4, 43.3, 43.3, 42.9), "Hall": (43.6, 43.0, 46.8, 43.3, 43.4, 50.0)}
WINTER_K = (0.322, 0.303, 0.297, 0.323, 0.302)


@pytest.mark.parametrize("table", list(TABLE_1_3))
def test_seed_tables(table: str) -> None:
    masses = TABLE_1_3[table]
    com = TABLE_1_5["Hall" if table == "hall" else "Dempster"]
    segs = segments(table, "leg", SUBJECT)
    if masses[1] is not None:
        segs = segments(table, "arm", SUBJECT) + segs
        rows = range(6)
    else:
        rows = range(3, 6)
    for seg, i in zip(segs, rows, strict=True):
        w = masses[i]
        assert w is not None
        length = TABLE_1_4[i] / 100 * BH
        assert seg.mass_kg == pytest.approx(w / 100 * BW, rel=1e-12)
        assert seg.length_m == pytest.approx(length, rel=1e-12)
        if seg.name == "foot":
            assert same(seg, foot_segment(BH, w / 100 * BW, length, com[i] / 100, 0.2375))
        else:
            assert seg.com_m == pytest.approx(com[i] / 100 * length, rel=1e-12)
            assert seg.inertia_kg_m2 == pytest.approx(seg.mass_kg * (WINTER_K[i] * length) ** 2)
    _, shank, foot = segments(table, "leg", SUBJECT)
    assert segments(table, "knee", SUBJECT) == (combine_segments(shank, foot),)


def test_fischer_arm_error_names_the_gap_and_the_alternatives() -> None:
    with pytest.raises(InputError) as err:
        segments("fischer", "arm", SUBJECT)
    msg = str(err.value)
    assert "Fischer gives no value for the lower arm and hand" in msg
    for name in ("winter", "de-leva-male", "dempster", "hall", "harless", "braune-fischer"):
        assert name in msg.split("allowed:")[1]
    assert "'fischer'" not in msg.split("allowed:")[1].split("(")[0]
    assert err.value.field == "subject.segments"
    # the leg and knee work
    assert len(segments("fischer", "leg", SUBJECT)) == 3
    assert len(segments("fischer", "knee", SUBJECT)) == 1


# -- combining ---------------------------------------------------------------------------------
segments_st = st.builds(
    Segment, name=st.just("x"), mass_kg=st.floats(0.1, 20.0), length_m=st.floats(0.05, 1.0),
    com_m=st.floats(-0.2, 0.8), com_offset_m=st.floats(-0.2, 0.2), inertia_kg_m2=st.floats(0.0, 0.5))


def _about_proximal_joint(proximal: Segment, distal: Segment) -> float:
    """Rigid-body inertia of the pair about the proximal joint, from model.chain_constants.

    With both segments at the same angle, T = 1/2 w^2 (1^T M 1): an independent route through the
    chain's mass matrix (M = A at equal angles; B's sine terms vanish).
    """
    A, B, _, _ = chain_constants((proximal, distal), 9.81)
    return float(np.ones(2) @ A @ np.ones(2))


@given(p=segments_st, d=segments_st)
@settings(max_examples=60, deadline=None)
def test_combine_preserves_mass_moment_and_inertia(p: Segment, d: Segment) -> None:
    c = combine_segments(p, d)
    assert c.mass_kg == pytest.approx(p.mass_kg + d.mass_kg)
    assert c.length_m == p.length_m
    # first moment about the proximal joint, both components
    assert c.mass_kg * c.com_m == pytest.approx(p.mass_kg * p.com_m + d.mass_kg * (p.length_m + d.com_m))
    assert c.mass_kg * c.com_offset_m == pytest.approx(
        p.mass_kg * p.com_offset_m + d.mass_kg * d.com_offset_m, abs=1e-12)
    # inertia about the proximal joint equals the chain's, and about the COM it is never less
    I_joint = c.inertia_kg_m2 + c.mass_kg * (c.com_m**2 + c.com_offset_m**2)
    assert I_joint == pytest.approx(_about_proximal_joint(p, d), rel=1e-9)
    assert c.inertia_kg_m2 >= p.inertia_kg_m2 + d.inertia_kg_m2 - 1e-12


def test_combine_two_point_masses() -> None:
    """Two point masses 1 kg at 0.1 m and 3 kg at 0.5 m: COM 0.4 m, I = 1*0.09 + 3*0.01 = 0.12."""
    p = Segment("p", 1.0, 0.4, 0.1, 0.0, 0.0)
    d = Segment("d", 3.0, 0.2, 0.1, 0.0, 0.0)
    c = combine_segments(p, d)
    assert (c.mass_kg, c.com_m, c.com_offset_m) == pytest.approx((4.0, 0.4, 0.0))
    assert c.inertia_kg_m2 == pytest.approx(0.12)
    assert c.name == "shank_foot"


# -- every table, every subject ----------------------------------------------------------------
@given(s=subjects)
@settings(max_examples=30, deadline=None)
def test_every_table_positive(s: Subject) -> None:
    for name, table in TABLES.items():
        for limb in table.limbs:
            for seg in segments(name, limb, s):
                assert seg.mass_kg > 0 and seg.length_m > 0 and seg.inertia_kg_m2 > 0, (name, seg)
                assert 0 < seg.com_m < seg.length_m or seg.name == "foot", (name, seg)
                assert math.isfinite(seg.com_offset_m)


def test_mass_fractions_are_plausible() -> None:
    """Sanity: limb masses are fractions of body mass within the spread of the tables."""
    bounds = {"arm": (0.04, 0.07), "leg": (0.15, 0.22), "knee": (0.045, 0.07)}
    for name, table in TABLES.items():
        for limb in table.limbs:
            total = sum(seg.mass_kg for seg in segments(name, limb, SUBJECT)) / BW
            lo, hi = bounds[limb]
            assert lo <= total <= hi, (name, limb, total)


@pytest.mark.parametrize("table", table_names())
def test_models_build_with_every_table(table: str) -> None:
    for kind in ("arm", "leg", "knee"):
        if kind in TABLES[table].limbs:
            chain = build_chain(kind, SUBJECT, table=table)
            assert np.all(np.linalg.eigvalsh(chain.mass_matrix(np.zeros(chain.n))) > 0)
    assert build_spherical_knee(SUBJECT, table=table).D > 0
