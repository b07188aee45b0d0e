"""The moving limb: a stick-figure animation of a run, segments to scale, in real time.

The figure is drawn from the run's joint-angle columns and the model's geometry: the chain is
rebuilt from the run's ``model`` record (kind, table, subject, gravity) with
:func:`limbsim.model.chain.build_chain`, the joint angles are interpolated at each frame's time and
turned into segment angles and joint positions by the chain itself
(:meth:`~limbsim.model.chain.Chain.segment_angles`, :meth:`~limbsim.model.chain.Chain.joint_positions`),
so the drawing is the model's forward kinematics, x anterior and y up, in metres.

What is drawn besides the chain:

- seated ``knee``: the fixed horizontal thigh from the hip to the knee (the table's thigh length,
  or 0.245 H, Drillis & Contini, when the table has no leg) and the foot at the end of the shank;
- ``leg``: the foot from the ankle, in the foot segment's frame (:mod:`limbsim.model.anthropometry`):
  the sole ``FOOT_ANKLE_HEIGHT`` x H below the ankle along the foot's axis, from the heel
  (``FOOT_ANKLE_FROM_HEEL`` of the foot length behind the ankle) to the toe;
- ``arm``: the hand to its distal landmark (the chain's end point);
- ``knee-spherical`` (the two-angle knee, not a planar chain): the shank seen from the
  side and from above (:func:`spherical_frame_points`), with the ankle's recent path.

Frames are taken every ``speed / fps`` seconds of simulated time from the first sample, so a
run of duration D gives ``round(D fps / speed)`` frames and plays in real time at ``speed = 1``.
GIF is written with Pillow, MP4 with ffmpeg (which must be installed).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.errors import InputError, LimbsimError
from limbsim.model.anthropometry import FOOT_ANKLE_FROM_HEEL, FOOT_ANKLE_HEIGHT
from limbsim.model.chain import STANDARD_GRAVITY, Chain, SphericalKnee, build_chain, build_spherical_knee
from limbsim.model.subject import MeasuredSegment, Subject
from limbsim.progress import Progress

#: Thigh length as a fraction of body height when the table has no leg (Drillis & Contini via
#: Winter Fig. 4.1: hip 0.530 H - knee 0.285 H).
THIGH_FRACTION = 0.245
#: Foot length (heel to toe) as a fraction of body height when the table has no leg (Drillis &
#: Contini via Winter Fig. 4.1).
FOOT_FRACTION = 0.152
#: Animation formats and the tools that write them.
ANIMATION_FORMATS = ("gif", "mp4")

#: Spacing of the background grid, m (the figure has no tick labels).
GRID_M = 0.1

_SEGMENT_COLOURS = ("tab:blue", "tab:orange", "tab:green")


@dataclass(frozen=True)
class LimbGeometry:
    """Lengths drawn beside the chain, m.

    Attributes
    ----------
    thigh_m
        Hip to knee (drawn fixed and horizontal for the seated knee).
    foot_m
        Heel to toe.
    ankle_height_m
        Ankle above the sole.
    ankle_from_heel
        Ankle in front of the heel, as a fraction of ``foot_m``.
    """

    thigh_m: float
    foot_m: float
    ankle_height_m: float
    ankle_from_heel: float


@functools.lru_cache(maxsize=32)
def _geometry(kind: str, table: str, subject: Subject, gravity: float) -> LimbGeometry:
    height = subject.height_m
    thigh, foot = THIGH_FRACTION * height, FOOT_FRACTION * height
    if kind in ("knee", "leg"):
        # the seated knee's drawn thigh is the table's (its measured segment is the shank+foot)
        leg_subject = subject if kind == "leg" else dataclasses.replace(subject, measured=())
        try:
            leg = build_chain("leg", leg_subject, table, gravity)
        except InputError:  # a table without a leg: Drillis & Contini proportions
            leg = None
        if leg is not None:
            thigh, foot = leg.segments[0].length_m, leg.segments[2].length_m
    return LimbGeometry(thigh, foot, FOOT_ANKLE_HEIGHT * height, FOOT_ANKLE_FROM_HEEL)


def limb_geometry(chain: Chain) -> LimbGeometry:
    """Thigh and foot dimensions for drawing ``chain`` (from the same table's leg)."""
    return _geometry(chain.kind, chain.table, chain.subject, chain.gravity_m_s2)


def model_from_info(model_info: Mapping[str, Any]) -> Chain | SphericalKnee:
    """The model of a run's ``model`` record (``Result.extra['model']``, ``summary.json``): the
    subject's sex and measured segments too, where the record has them."""
    try:
        kind = str(model_info["kind"])
        measured = tuple(MeasuredSegment(**m) for m in model_info.get("measured", ()))
        subject = Subject(float(model_info["mass_kg"]), float(model_info["height_m"]),
                          model_info.get("sex", "unspecified"), measured)
    except KeyError as exc:
        raise InputError("model_info", dict(model_info), "kind, mass_kg and height_m "
                         f"(missing {exc.args[0]!r})") from None
    if kind not in ("arm", "leg", "knee", "knee-spherical"):
        raise InputError("model_info.kind", kind, "arm, leg, knee or knee-spherical")
    table = str(model_info.get("table", "winter"))
    gravity = float(model_info.get("gravity_m_s2", STANDARD_GRAVITY))
    if kind == "knee-spherical":
        return build_spherical_knee(subject, table, gravity)
    return build_chain(kind, subject, table, gravity, float(model_info.get("thigh_deg", 0.0)))


def chain_from_model(model_info: Mapping[str, Any]) -> Chain:
    """The planar chain of a run's ``model`` record (arm, leg or seated knee)."""
    model = model_from_info(model_info)
    if not isinstance(model, Chain):
        raise InputError("model_info.kind", model_info["kind"], "arm, leg or knee (planar chains)")
    return model


def joint_angles_at(columns: Mapping[str, np.ndarray], chain: Chain, t: float) -> np.ndarray:
    """Joint angles (rad) of ``chain`` at time ``t``, linearly interpolated between samples
    (held at the ends)."""
    time = np.asarray(columns["time_s"], dtype=float)
    missing = [j for j in chain.joints if f"{j}_deg" not in columns]
    if missing:
        raise InputError("columns", ", ".join(list(columns)[:6]),
                         "the joint angles " + ", ".join(f"{j}_deg" for j in chain.joints))
    return np.radians([np.interp(t, time, np.asarray(columns[f"{j}_deg"], dtype=float))
                       for j in chain.joints])


def frame_points(columns: Mapping[str, np.ndarray], chain: Chain, t: float
                 ) -> dict[str, np.ndarray]:
    """The stick figure at time ``t``: named point arrays (k, 2), m, x anterior, y up.

    Returns
    -------
    dict
        ``chain``: :meth:`Chain.joint_positions` of the interpolated state (base joint, distal
        joints, end point); ``limb``: the polyline drawn for the moving segments (for the leg it
        stops at the ankle, the foot being drawn as ``foot``); ``foot`` (knee, leg): ankle,
        heel, toe, ankle; ``thigh`` (knee): hip, knee; ``com``: the segments' centres of mass.
    """
    theta = chain.segment_angles(joint_angles_at(columns, chain, t))
    pts = chain.joint_positions(theta)
    out: dict[str, np.ndarray] = {"chain": pts, "com": chain.com_positions(theta)}
    if chain.kind == "arm":
        out["limb"] = pts.copy()
        return out
    geo = limb_geometry(chain)
    if chain.kind == "leg":
        out["limb"] = pts[:3].copy()
        ankle, foot_theta = pts[2], theta[2]
    else:
        out["limb"] = pts.copy()
        tilt = math.radians(chain.thigh_deg)  # hip to knee, exactly horizontal at 0
        along = np.array([math.cos(tilt), math.sin(tilt)])
        out["thigh"] = np.array([-geo.thigh_m * along, [0.0, 0.0]])
        ankle, foot_theta = pts[1], theta[0]
    axis = np.array([math.sin(foot_theta), -math.cos(foot_theta)])
    anterior = np.array([math.cos(foot_theta), math.sin(foot_theta)])
    sole = ankle + geo.ankle_height_m * axis
    heel = sole - geo.ankle_from_heel * geo.foot_m * anterior
    toe = sole + (1.0 - geo.ankle_from_heel) * geo.foot_m * anterior
    out["foot"] = np.array([ankle, heel, toe, ankle])
    return out


def spherical_frame_points(columns: Mapping[str, np.ndarray], model: SphericalKnee, t: float
                           ) -> dict[str, np.ndarray]:
    """The two-angle knee at time ``t`` in two projections, m.

    The knee is at the origin with the thigh horizontal behind it; the shank's direction is
    d = (sin theta cos phi, sin theta sin phi, -cos theta) (x anterior, y lateral, z up: phi = 0
    swings in the sagittal plane). ``side``: hip, knee, ankle in (x, z); ``top``: knee, ankle in
    (x, y); ``ankle``: the ankle in (x, y, z).
    """
    time = np.asarray(columns["time_s"], dtype=float)
    th, ph = (math.radians(float(np.interp(t, time, np.asarray(columns[c], dtype=float))))
              for c in ("theta_deg", "phi_deg"))
    length = model.segment.length_m
    ankle = length * np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph),
                               -math.cos(th)])
    thigh = _geometry("knee", model.table, model.subject, model.gravity_m_s2).thigh_m
    return {"ankle": ankle,
            "side": np.array([[-thigh, 0.0], [0.0, 0.0], [ankle[0], ankle[2]]]),
            "top": np.array([[-thigh, 0.0], [0.0, 0.0], [ankle[0], ankle[1]]])}


def frame_times(time_s: np.ndarray, fps: float, speed: float = 1.0) -> np.ndarray:
    """Simulated times of the frames: every ``speed / fps`` s from the first sample,
    ``round(duration fps / speed)`` frames (at least one)."""
    t0, t1 = float(time_s[0]), float(time_s[-1])
    count = max(1, int(round((t1 - t0) * fps / speed)))
    times: np.ndarray = t0 + np.arange(count) * (speed / fps)
    return times


def animate(columns: Mapping[str, np.ndarray], model_info: Mapping[str, Any],
            out_path: str | Path, *, fmt: str = "gif", fps: int = 30, speed: float = 1.0,
            dpi: int = 80, size_in: float = 5.0, progress: bool = False) -> Path:
    """Write a stick-figure animation of a run.

    Parameters
    ----------
    columns
        The run's columns (``time_s`` and ``<joint>_deg`` are used).
    model_info
        The run's model record: ``kind``, ``table``, ``mass_kg``, ``height_m``, ``gravity_m_s2``
        (``Result.extra['model']`` or the ``model`` entry of ``summary.json``).
    out_path
        File to write, or a folder (then ``animation.<fmt>`` inside it).
    fmt
        ``gif`` (Pillow) or ``mp4`` (ffmpeg, which must be on the PATH).
    fps
        Frames per second of the animation.
    speed
        Simulated seconds per second of playback (1 = real time, 0.5 = slow motion).
    dpi, size_in
        Resolution and side of the square frame, inches.
    progress
        Show a progress bar of the frames on stderr (``limbsim run --animate`` does).

    Returns
    -------
    Path
        The file written: ``round(duration fps / speed)`` frames.
    """
    if fmt not in ANIMATION_FORMATS:
        raise InputError("fmt", fmt, ", ".join(ANIMATION_FORMATS))
    if not (isinstance(fps, int | np.integer) and 1 <= fps <= 240):
        raise InputError("fps", fps, "an integer 1 to 240")
    if not (math.isfinite(speed) and speed > 0.0):
        raise InputError("speed", speed, "a positive number (1 = real time)")
    if fmt == "mp4" and shutil.which("ffmpeg") is None:
        raise LimbsimError("writing an MP4 animation needs the ffmpeg program, which is not on the "
                           "PATH; install ffmpeg (e.g. apt-get install ffmpeg) or write a GIF instead "
                           "(fmt='gif'; on the command line --animate gif)")
    path = Path(out_path)
    if path.is_dir():
        path = path / f"animation.{fmt}"
    path.parent.mkdir(parents=True, exist_ok=True)
    model = model_from_info(model_info)
    times = frame_times(np.asarray(columns["time_s"], dtype=float), fps, speed)
    bar = Progress(times.size, f"animation ({fmt})", unit="frames", enabled=progress)
    if isinstance(model, SphericalKnee):
        _animate_spherical(columns, model, path, times, fmt, fps, dpi, size_in, bar)
        return path
    chain = model
    frames = [frame_points(columns, chain, float(t)) for t in times]

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_in, size_in), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.05, 0.07, 0.9, 0.75))
    _scaled_axes(ax, *_extent(frames), "anterior ->")
    subject = chain.subject
    fig.suptitle(f"{_KIND_TITLE[chain.kind]}: {subject.mass_kg:g} kg, {subject.height_m:g} m, "
                 f"table {chain.table}", fontsize=10, y=0.985)
    base = frames[0]["thigh"][0] if "thigh" in frames[0] else frames[0]["chain"][0]
    ax.plot([base[0]], [base[1]], marker="s", ms=10, color="0.3", ls="none")
    if "thigh" in frames[0]:
        thigh = frames[0]["thigh"]
        ax.plot(thigh[:, 0], thigh[:, 1], color="0.45", lw=7, solid_capstyle="round")
    segs = [ax.plot([], [], color=_SEGMENT_COLOURS[i % 3], lw=6, solid_capstyle="round")[0]
            for i in range(len(frames[0]["limb"]) - 1)]
    foot = ax.plot([], [], color="tab:green", lw=4, solid_joinstyle="round")[0]
    joints = ax.plot([], [], "o", color="black", ms=7, zorder=5)[0]
    coms = ax.plot([], [], "x", color="crimson", ms=6, zorder=6)[0]
    label = fig.text(0.5, 0.935, "", ha="center", va="top", family="monospace", fontsize=8)
    time_s = np.asarray(columns["time_s"], dtype=float)
    angles = {j: np.asarray(columns[f"{j}_deg"], dtype=float) for j in chain.joints}

    writer = _writer(fmt, fps)
    with writer.saving(fig, str(path), dpi), bar:
        for t, pts in zip(times, frames, strict=True):
            limb = pts["limb"]
            for i, line in enumerate(segs):
                line.set_data(limb[i:i + 2, 0], limb[i:i + 2, 1])
            if "foot" in pts:
                foot.set_data(pts["foot"][:, 0], pts["foot"][:, 1])
            joints.set_data(limb[:, 0], limb[:, 1])
            coms.set_data(pts["com"][:, 0], pts["com"][:, 1])
            state = ", ".join(f"{j} {np.interp(t, time_s, angles[j]):6.1f}"
                              for j in chain.joints)
            label.set_text(f"t = {t:6.3f} s\n{state} deg")
            writer.grab_frame()
            bar.update(1)
    return path


def _animate_spherical(columns: Mapping[str, np.ndarray], model: SphericalKnee, path: Path,
                       times: np.ndarray, fmt: str, fps: int, dpi: int, size_in: float,
                       bar: Progress) -> None:
    """The two-angle knee seen from the side (x, z) and from above (x, y)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    for name in ("theta_deg", "phi_deg"):
        if name not in columns:
            raise InputError("columns", ", ".join(list(columns)[:6]), "theta_deg and phi_deg")
    frames = [spherical_frame_points(columns, model, float(t)) for t in times]
    fig = Figure(figsize=(2.0 * size_in, size_in), dpi=dpi)
    FigureCanvasAgg(fig)
    views = {}
    for k, (view, xlabel) in enumerate((("side", "side view: anterior ->, up ^"),
                                        ("top", "top view: anterior ->, lateral ^"))):
        ax = fig.add_axes((0.03 + 0.5 * k, 0.07, 0.44, 0.75))
        drawn = np.vstack([f[view] for f in frames])
        _scaled_axes(ax, *_extent([{"limb": drawn}]), xlabel)
        hip = frames[0][view][0]
        ax.plot([hip[0]], [hip[1]], marker="s", ms=9, color="0.3", ls="none")
        ax.plot(frames[0][view][:2, 0], frames[0][view][:2, 1], color="0.45", lw=6,
                solid_capstyle="round")
        trail = ax.plot([], [], color="tab:purple", lw=0.8, alpha=0.6)[0]
        shank = ax.plot([], [], color="tab:blue", lw=6, solid_capstyle="round")[0]
        dots = ax.plot([], [], "o", color="black", ms=7, zorder=5)[0]
        views[view] = (trail, shank, dots)
    subject = model.subject
    fig.suptitle(f"Two-angle knee: {subject.mass_kg:g} kg, {subject.height_m:g} m, "
                 f"table {model.table}", fontsize=10, y=0.985)
    label = fig.text(0.5, 0.935, "", ha="center", va="top", family="monospace", fontsize=8)
    time_s = np.asarray(columns["time_s"], dtype=float)
    theta = np.asarray(columns["theta_deg"], dtype=float)
    phi = np.asarray(columns["phi_deg"], dtype=float)
    writer = _writer(fmt, fps)
    with writer.saving(fig, str(path), dpi), bar:
        for i, (t, pts) in enumerate(zip(times, frames, strict=True)):
            for view, (trail, shank, dots) in views.items():
                path_pts = np.array([f[view][2] for f in frames[max(0, i - 3 * fps):i + 1]])
                trail.set_data(path_pts[:, 0], path_pts[:, 1])
                shank.set_data(pts[view][1:, 0], pts[view][1:, 1])
                dots.set_data(pts[view][1:, 0], pts[view][1:, 1])
            label.set_text(f"t = {t:6.3f} s\ntheta {np.interp(t, time_s, theta):6.1f}, "
                           f"phi {np.interp(t, time_s, phi):7.1f} deg")
            writer.grab_frame()
            bar.update(1)


def _writer(fmt: str, fps: int) -> Any:
    """matplotlib's Pillow (GIF) or ffmpeg (MP4) movie writer."""
    from matplotlib.animation import FFMpegWriter, PillowWriter

    if fmt == "gif":
        return PillowWriter(fps=fps)
    return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])


def _scaled_axes(ax: Any, lo: np.ndarray, hi: np.ndarray, xlabel: str) -> None:
    """Equal-aspect axes over [lo, hi] with a GRID_M grid instead of tick labels: the drawing
    stays to scale and each frame draws fast."""
    from matplotlib.ticker import MultipleLocator

    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.xaxis.set_major_locator(MultipleLocator(GRID_M))
    ax.yaxis.set_major_locator(MultipleLocator(GRID_M))
    ax.tick_params(labelbottom=False, labelleft=False, length=0)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(f"{xlabel}   (grid {GRID_M * 100:g} cm)", fontsize=9)


_KIND_TITLE = {"arm": "Arm (shoulder, elbow, wrist)", "leg": "Leg (hip, knee, ankle)",
               "knee": "Seated knee"}


def _extent(frames: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Square bounds holding every drawn point of every frame, with a margin."""
    drawn = ("limb", "foot", "thigh", "com")
    allpts = np.vstack([f[k] for f in frames for k in drawn if k in f] + [np.zeros((1, 2))])
    allpts = allpts[np.isfinite(allpts).all(axis=1)]
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.15 + 0.05
    return centre - half, centre + half
