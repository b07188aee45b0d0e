"""The ``limbsim`` command line.

    limbsim model {knee,knee-spherical,arm,leg} --height M --mass KG [--segments TABLE]
                  [--gravity G] [--sex male|female] [--json | --latex] [--digits N] [--verify]

Structure. Each subcommand is a :class:`Command`: a function that adds its arguments to its
parser and a function that runs it and returns the exit code. :data:`COMMANDS` registers them
in one place; adding a subcommand is writing those two functions and adding one line there.
Subcommands import their heavy modules (NumPy models, SymPy, matplotlib) inside their run
function, so that ``limbsim --help`` stays quick.

Errors. A user mistake (:class:`~limbsim.errors.InputError`, e.g. ``--height 172``, an unknown
table, or an argparse error such as an unknown model) prints one line
``limbsim: error: <message>`` to stderr, naming the option, what is allowed and, where it can
guess, what was meant; the exit code is 2 and there is no traceback. Other deliberate limbsim
errors (:class:`~limbsim.errors.LimbsimError`) exit with 1, also in one line.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NoReturn

from limbsim.errors import InputError, LimbsimError
from limbsim.io.export import cli_export  # standard library only at import; see its docstring

PROG = "limbsim"

#: Model kinds (kept equal to :data:`limbsim.model.chain.KINDS`, which imports NumPy and numba).
MODEL_KINDS = ("knee", "knee-spherical", "arm", "leg")

#: Input fields of the library, as the options that set them on the command line.
_OPTION_OF_FIELD = {
    "subject.height_m": "--height",
    "subject.mass_kg": "--mass",
    "subject.sex": "--sex",
    "subject.segments": "--segments",
    "environment.gravity_m_s2": "--gravity",
    "model": "MODEL",
}


class UsageError(Exception):
    """An argparse error (unknown option, bad choice), reported in one line by :func:`main`."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are raised, not printed with the usage and exited."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


@dataclass(frozen=True)
class Command:
    """A subcommand.

    Attributes
    ----------
    name
        As typed after ``limbsim``.
    help
        One line for ``limbsim --help``.
    description
        The text at the top of ``limbsim NAME --help``.
    add_arguments
        Adds the subcommand's options to its parser.
    run
        Runs it with the parsed arguments and returns the exit code.
    """

    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# --------------------------------------------------------------------------------------------
# limbsim model
# --------------------------------------------------------------------------------------------
def _table_names() -> str:
    from limbsim.model.anthropometry import TABLES

    return ", ".join(TABLES)


def _add_body_arguments(p: argparse.ArgumentParser) -> None:
    """--height, --mass, --segments: the subject and its anthropometric table."""
    p.add_argument("--height", type=float, required=True, metavar="M",
                   help="body height in metres, e.g. 1.72 (not centimetres)")
    p.add_argument("--mass", type=float, required=True, metavar="KG",
                   help="body mass in kilograms, e.g. 70")
    p.add_argument("--segments", default="winter", metavar="TABLE",
                   help=f"anthropometric table (available: {_table_names()}; default: winter); "
                        "'course' reproduces the course documents' numbers")


def _add_subject_arguments(p: argparse.ArgumentParser) -> None:
    """--height, --mass, --segments, --gravity, --sex: the inputs of a subject-specific model."""
    _add_body_arguments(p)
    p.add_argument("--gravity", type=float, default=9.81, metavar="G",
                   help="gravitational acceleration in m/s^2 (default: 9.81; the course's knee "
                        "uses 9.8)")
    p.add_argument("--sex", choices=("male", "female"), default=None,
                   help="subject's sex, used by sex-specific tables (default: unspecified)")


def _add_model_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=MODEL_KINDS, metavar="MODEL",
                   help="knee (seated knee, one segment), knee-spherical (the two-angle "
                        "knee: the course's equations, or the rigid shank on a ball joint), "
                        "arm (shoulder-elbow-wrist) or leg (hip-knee-ankle)")
    _add_subject_arguments(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true",
                     help="print a JSON object (segments, 'constants' map in SI units, matrix "
                          "form, joint mapping) instead of text")
    fmt.add_argument("--latex", action="store_true",
                     help="print LaTeX (amsmath bmatrix) to paste into a report")
    p.add_argument("--digits", type=int, default=None, metavar="N",
                   help="significant digits of the numbers inside the matrices (default: 4 for "
                        "text and LaTeX, 10 for JSON; the constants are always full precision "
                        "in JSON)")
    p.add_argument("--verify", action="store_true",
                   help="also derive the equations with SymPy from the segment geometry and "
                        "report the largest relative difference from the closed form on random "
                        "states (takes about a second; exit code 1 if above 1e-12)")


def _run_model(args: argparse.Namespace) -> int:
    """``limbsim model``: print the model's segments, constants and matrix equation."""
    import json

    from limbsim.analysis import matrix_form
    from limbsim.model.chain import build_model
    from limbsim.model.subject import Subject

    if args.digits is not None and not 1 <= args.digits <= 17:
        raise InputError("--digits", args.digits, "1 to 17")
    subject = Subject(mass_kg=args.mass, height_m=args.height, sex=args.sex or "unspecified")
    model = build_model(args.kind, subject, table=args.segments, gravity_m_s2=args.gravity)

    check: dict[str, float] | None = None
    if args.verify:
        from limbsim.analysis import symbolic as derive

        check = derive.compare(model)
    ok = check is None or max(check.values()) <= 1e-12

    if args.json:
        data = matrix_form.to_dict(model, digits=args.digits or 10)
        if check is not None:
            data["sympy_check"] = {"max_relative_difference": check, "tolerance": 1e-12, "ok": ok}
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
    elif args.latex:
        sys.stdout.write(matrix_form.render_latex(model, digits=args.digits or 4))
        if check is not None:
            sys.stdout.write(f"% SymPy check: {_check_line(check)}\n")
    else:
        sys.stdout.write(matrix_form.render_text(model, digits=args.digits or 4))
        if check is not None:
            sys.stdout.write(f"\nSymPy derivation vs closed form: {_check_line(check)}\n")
    if not ok:
        print(f"{PROG}: error: the SymPy derivation differs from the closed form "
              f"({_check_line(check or {})})", file=sys.stderr)
        return 1
    return 0


def _check_line(check: dict[str, float]) -> str:
    parts = ", ".join(f"{k} {v:.1e}" for k, v in check.items())
    return f"largest relative difference on 50 random states: {parts}"


# --------------------------------------------------------------------------------------------
# limbsim scenarios, run, demo, plot
# --------------------------------------------------------------------------------------------
def _add_scenarios_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="print this built-in scenario's TOML (to copy and edit) instead of the list")


def _run_scenarios(args: argparse.Namespace) -> int:
    """``limbsim scenarios [NAME]``: list the built-ins, or print one as TOML."""
    from limbsim.model.scenario import builtin_scenarios, builtin_toml

    if args.name:
        sys.stdout.write(builtin_toml(args.name))
        return 0
    listing = builtin_scenarios()
    width = max(len(n) for n in listing)
    for name, description in listing.items():
        print(f"{name:<{width}}  {description}")
    return 0


def _formats(text: str) -> tuple[str, ...]:
    allowed = ("csv", "sto", "png", "svg", "pdf")
    items = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    for f in items:
        if f not in allowed:
            raise InputError("--format", f, ", ".join(allowed) + " (comma separated)")
    return items


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO",
                   help="a built-in scenario name (see 'limbsim scenarios') or a TOML file")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory (created): trajectory.csv, summary.json, figures")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set simulation.dt_s=0.0005 "
                        "--set joints.knee.passive.c=2 (repeatable)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (faster)")
    p.add_argument("--format", default="csv,png", metavar="LIST",
                   help="outputs among csv, sto (OpenSim storage), png, svg, pdf "
                        "(default: csv,png; trajectory.csv is always written)")
    p.add_argument("--animate", nargs="?", const="gif", choices=("gif", "mp4"), default=None,
                   help="also write an animation of the moving limb (gif default; mp4 needs ffmpeg)")
    p.add_argument("--fps", type=int, default=30, metavar="N",
                   help="animation frames per second (default 30; real time)")


def _run_run(args: argparse.Namespace) -> int:
    """``limbsim run``: simulate a scenario and write its outputs; a diverged run is written too."""
    from limbsim.io.outputs import write_run
    from limbsim.sim.simulation import run

    formats = _formats(args.format)
    if not 1 <= args.fps <= 240:
        raise InputError("--fps", args.fps, "1 to 240")
    result = run(args.scenario, args.overrides, raise_on_divergence=False)
    files = write_run(result, args.out, figures=not args.no_figures, formats=formats,
                      animate=args.animate, fps=args.fps, progress=not args.quiet)
    _print_run(result, files)
    if not result.ok:
        print(f"{PROG}: error: {result.message}", file=sys.stderr)
        return 1
    return 0


def _print_run(result: Any, files: Sequence[Any]) -> None:
    stats = result.stats
    if "output_interval_s" in stats:  # adaptive: steps are the solver's, dt the output spacing
        print(f"{result.status}: {stats['integrator']}, {stats['rhs_evaluations']} right-hand "
              f"sides, output every {stats['output_interval_s']:g} s, in "
              f"{stats['wall_time_s'] * 1e3:.1f} ms")
    else:
        print(f"{result.status}: {stats['steps']} steps of {stats['integrator']} "
              f"(dt {stats['dt_s']:g} s) in {stats['wall_time_s'] * 1e3:.1f} ms")
    final = result.final_state()
    print("final state: " + ", ".join(f"{k} {v:.6g}" for k, v in final.items()))
    if result.settle_time_s is not None:
        print(f"settled at t = {result.settle_time_s:.3f} s")
    pend = result.extra.get("pendulum")
    if isinstance(pend, dict) and "relaxation_index" in pend:
        # a metric the trace does not have (an overdamped knee has no flexion peak) is None
        def shown(key: str, form: str) -> str:
            value = pend.get(key)
            return "none" if value is None else format(value, form)

        print(f"pendulum: first flexion peak {shown('first_flexion_peak_deg', '.1f')} deg, "
              f"relaxation index {shown('relaxation_index', '.2f')}")
    for f in files:
        print(f"wrote {f}")


def _add_demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out/demo", metavar="DIR",
                   help="output directory (default out/demo); one folder per scenario")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")


#: The demo: the seeds' two experiments on the seated knee.
DEMO_SCENARIOS = ("knee-extension", "knee-pendulum")


def _run_demo(args: argparse.Namespace) -> int:
    """``limbsim demo``: the active knee extension and the pendulum test, with their outputs."""
    from pathlib import Path

    from limbsim.io.outputs import write_run
    from limbsim.sim.simulation import run

    code = 0
    for name in DEMO_SCENARIOS:
        print(f"== {name}")
        result = run(name, raise_on_divergence=False)
        files = write_run(result, Path(args.out) / name, figures=not args.no_figures)
        _print_run(result, files)
        if not result.ok:
            print(f"{PROG}: error: {name}: {result.message}", file=sys.stderr)
            code = 1
    print(f"outputs in {args.out}/: trajectory.csv (time series), summary.json (status, metrics), "
          "*.png (figures)")
    return code


def _add_analyze_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=("pendulum",), metavar="pendulum",
                   help="the analysis: 'pendulum' (the Wartenberg pendulum test)")
    p.add_argument("file", metavar="FILE",
                   help="a knee angle trace: CSV/TSV with any delimiter (decimal commas if "
                        "';'), a time column or --rate, deg or rad as the header says or --unit, "
                        "or an OpenSim .mot/.sto; a run's trajectory.csv or .sto works")
    _add_trace_arguments(p)
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--figure", default=None, metavar="PNG",
                   help="also draw the trace with its metrics marked into this file")


def _add_trace_arguments(p: argparse.ArgumentParser) -> None:
    """How a measured trace is read (limbsim.analysis.pendulum.read_trace, through
    limbsim.io.readers.read_angle)."""
    p.add_argument("--time-column", default=None, metavar="NAME|N",
                   help="the time column, by name or number from 1 (default: the column named "
                        "time, time_s, 'Time (s)', ...; a name in ms is converted; column 1 of a "
                        "file without a header)")
    p.add_argument("--angle-column", default=None, metavar="NAME|N",
                   help="the knee angle column, by name or number from 1 (default: knee_deg, "
                        "else the one column naming the knee, else the only other column)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="the sampling rate of a file without a time column")
    p.add_argument("--unit", choices=("deg", "rad"), default=None,
                   help="the angle's unit (default: a .mot/.sto's inDegrees, else the column "
                        "name's _deg, (deg), _rad, (rad), 'in degrees' ..., else deg)")
    p.add_argument("--flexion-negative", action="store_true",
                   help="the file's flexion is negative (some goniometers; OpenSim's "
                        "knee_angle_r): the angles are negated")


def read_trace_of(args: argparse.Namespace) -> Any:
    """The trace that the arguments of :func:`_add_trace_arguments` name: (time_s, knee_deg)."""
    from limbsim.analysis.pendulum import read_trace

    return read_trace(args.file, args.angle_column, time_column=args.time_column,
                      rate_hz=args.rate, unit=args.unit, flexion_negative=args.flexion_negative)


def _run_analyze(args: argparse.Namespace) -> int:
    """``limbsim analyze pendulum``: pendulum-test metrics of a measured or simulated trace."""
    import json

    from limbsim.analysis.pendulum import pendulum_metrics

    t, angle = read_trace_of(args)
    metrics = pendulum_metrics(t, angle)
    data = metrics.to_dict()
    if args.json:
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
    else:
        for key, value in data.items():
            if isinstance(value, float):
                print(f"{key:32s} {value:.4g}")
            elif isinstance(value, list) and value and isinstance(value[0], float):
                print(f"{key:32s} " + ", ".join(f"{v:.4g}" for v in value))
            elif not isinstance(value, list):
                print(f"{key:32s} {value}")
    if args.figure:
        from limbsim.views.pendulum import pendulum_trace_figure

        fig = pendulum_trace_figure(t, angle, metrics)
        fig.savefig(args.figure, dpi=120)
        print(f"wrote {args.figure}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _add_plot_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", metavar="DIR_OR_CSV",
                   help="a run directory (with trajectory.csv) or a trajectory CSV file")


def _run_plot(args: argparse.Namespace) -> int:
    """``limbsim plot``: re-draw a saved run's figures without simulating."""
    from limbsim.views.saved import plot_saved_run

    for f in plot_saved_run(args.path):
        print(f"wrote {f}")
    return 0


def _add_gui_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", metavar="HOST",
                   help="address to listen on (default 127.0.0.1, this machine only; the app has "
                        "no authentication)")
    p.add_argument("--port", type=int, default=8050, metavar="PORT",
                   help="TCP port (default 8050)")
    p.add_argument("--open", action="store_true", help="open the page in the web browser")
    p.add_argument("--time-budget-s", type=float, default=None, metavar="S",
                   help="wall time one request may take from its arrival to its answer, waiting "
                        "for a turn included (default 30); an adaptive run past it is stopped")


def _run_gui(args: argparse.Namespace) -> int:
    """``limbsim gui``: serve the browser app until Ctrl+C."""
    from limbsim.app.budget import TIME_BUDGET_S
    from limbsim.app.server import serve

    budget = TIME_BUDGET_S if args.time_budget_s is None else args.time_budget_s
    serve(args.host, args.port, open_browser=args.open, time_budget_s=budget)
    return 0


# --------------------------------------------------------------------------------------------
# limbsim fit, sweep (limbsim.analysis.fit, limbsim.sweep)
# --------------------------------------------------------------------------------------------
def _add_fit_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=("pendulum",), metavar="pendulum",
                   help="the test to fit: 'pendulum' (the Wartenberg pendulum test)")
    p.add_argument("file", metavar="DATA",
                   help="a knee flexion trace: CSV/TSV with any delimiter (decimal commas if "
                        "';'), a time column or --rate, deg or rad as the header says or --unit, "
                        "or an OpenSim .mot/.sto; a trace that starts before the drop is cut at "
                        "the release it detects")
    _add_body_arguments(p)
    p.add_argument("--model", default=None, metavar="NAME",
                   help="the model family: passive (damping and exponential limits), tone "
                        "(damping and a baseline torque), tone-srs (and the tone's short-range "
                        "stiffness), reflex-velocity or reflex-force (tone, SRS and a delayed "
                        "stretch reflex on the fibre velocity or force), or auto (default: each, "
                        "keeping the lowest BIC, with a comparison table); the release angle is "
                        "fitted too unless --initial-deg fixes it")
    p.add_argument("--fit", default=None, metavar="LIST",
                   help="instead of --model: the parameters to fit on the base scenario as it "
                        "is, among c, k1, k2, k3, k4, phi1_deg, phi2_deg, tone_n_m, "
                        "srs_gain_per_rad, reflex_velocity_gain, reflex_force_gain, "
                        "reflex_yank_gain, initial_deg")
    p.add_argument("--initial-deg", type=float, default=None, metavar="DEG",
                   help="fix the release angle (deg) instead of fitting it")
    p.add_argument("--base", default="knee-pendulum", metavar="SCENARIO",
                   help="the base knee scenario whose subject is replaced (default: knee-pendulum)")
    _add_trace_arguments(p)
    p.add_argument("--release", default="auto", metavar="auto|first|S",
                   help="where the swing starts: auto (default: detected where the trace leaves "
                        "the held angle), first (the first sample), or a time in s")
    p.add_argument("--offset", action="store_true",
                   help="fit an angle offset of the data too: a goniometer's zero")
    p.add_argument("--thigh-deg", type=float, default=None, metavar="DEG",
                   help="the thigh's angle above the horizontal during the test (a tilted seat; "
                        "default: the base scenario's, 0): the shank hangs at 90 + DEG")
    p.add_argument("--starts", type=int, default=16, metavar="N",
                   help="starting points simulated before refining the best (default 16)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write fit.json, fitted_scenario.toml, fit_trace.csv and fit.png here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _run_fit(args: argparse.Namespace) -> int:
    """``limbsim fit pendulum``: least-squares fit of the pendulum-test models to a trace."""
    from limbsim.analysis.fit import cli_run

    return cli_run(args, *read_trace_of(args))


# --------------------------------------------------------------------------------------------
# limbsim inverse (limbsim.analysis.inverse)
# --------------------------------------------------------------------------------------------
def _add_inverse_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="MOTION",
                   help="the joint angles against time: CSV/TSV with any delimiter or an "
                        "OpenSim .mot/.sto, one column per joint (<joint>_deg, <joint>, or "
                        "named by --column), in degrees unless the header or --unit says rad")
    model = p.add_mutually_exclusive_group(required=True)
    model.add_argument("--scenario", default=None, metavar="NAME|FILE",
                       help="the model, subject and passive joint moments of a scenario "
                            "(built-in name or TOML file)")
    model.add_argument("--model", default=None, choices=("knee", "arm", "leg"),
                       help="a rigid-body model of the subject given by --height and --mass "
                            "(no passive moments)")
    p.add_argument("--height", type=float, default=None, metavar="M",
                   help="with --model: body height in metres")
    p.add_argument("--mass", type=float, default=None, metavar="KG",
                   help="with --model: body mass in kilograms")
    p.add_argument("--segments", default="winter", metavar="TABLE",
                   help=f"with --model: anthropometric table ({_table_names()}; default winter)")
    p.add_argument("--gravity", type=float, default=9.81, metavar="G",
                   help="with --model: gravitational acceleration, m/s^2 (default 9.81)")
    p.add_argument("--column", action="append", default=[], metavar="JOINT=NAME|N",
                   help="the column of a joint's angle (repeat per joint)")
    p.add_argument("--time-column", default=None, metavar="NAME|N",
                   help="the time column (default: the column named time, time_s, ...)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="the sampling rate of a file without a time column")
    p.add_argument("--unit", choices=("deg", "rad"), default=None,
                   help="the angles' unit (default: a .mot/.sto's inDegrees, else the column "
                        "name's, else deg)")
    p.add_argument("--lowpass", type=float, default=None, metavar="HZ",
                   help="low-pass the angles first: zero-lag 4th-order Butterworth at HZ "
                        "(default: none, as OpenSim's tool; measured kinematics want ~6 Hz)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory (created): inverse.csv and inverse.png")
    p.add_argument("--no-figures", action="store_true", help="write inverse.csv only")


def _run_inverse(args: argparse.Namespace) -> int:
    """``limbsim inverse``: the joint moments a motion needs, split into its parts."""
    from pathlib import Path

    import numpy as np

    from limbsim.analysis.inverse import PARTS, inverse_dynamics_of_samples
    from limbsim.io.readers import read_angles
    from limbsim.model.chain import build_chain
    from limbsim.model.subject import Subject

    if args.scenario is not None:
        from limbsim.analysis.inverse import scenario_terms
        from limbsim.model.scenario import load_scenario

        for option, value in (("--height", args.height), ("--mass", args.mass)):
            if value is not None:
                raise InputError(option, value, f"no {option} with --scenario",
                                 "the scenario's [subject] gives it (or use --model)")
        sc = load_scenario(args.scenario)
        if sc.model not in ("knee", "arm", "leg"):
            raise InputError("--scenario", args.scenario, "a scenario of the knee, arm or leg",
                             f"its model is {sc.model}")
        chain, terms = scenario_terms(sc)
        title = f"{args.scenario}: its passive moments (and tone) included"
    else:
        for option, value in (("--height", args.height), ("--mass", args.mass)):
            if value is None:
                raise InputError(option, None, "a value with --model",
                                 "or take the model and subject from --scenario")
        chain = build_chain(args.model, Subject(args.mass, args.height), args.segments,
                            args.gravity)
        terms = {}
        title = f"{args.model}, {args.mass:g} kg, {args.height:g} m ({args.segments}): rigid bodies"
    columns: dict[str, str | int] = {}
    for item in args.column:
        joint, sep, name = item.partition("=")
        if not sep or not name:
            raise InputError("--column", item, "JOINT=NAME or JOINT=N")
        columns[joint] = int(name) if name.isdigit() else name
    t, angles = read_angles(args.file, chain.joints, columns, time_column=args.time_column,
                            rate_hz=args.rate, unit=args.unit, field="MOTION")
    cols = inverse_dynamics_of_samples(chain, t, np.radians(angles), lowpass_hz=args.lowpass,
                                       **terms)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(cols)
    table = np.column_stack([cols[n] for n in names])
    np.savetxt(out / "inverse.csv", table, delimiter=",", header=",".join(names), comments="",
               fmt="%.17g")
    print(f"wrote {out / 'inverse.csv'}")
    if not args.no_figures:
        from limbsim.views.inverse import inverse_figure

        print(f"wrote {inverse_figure(cols, chain.joints, out / 'inverse.png', title)}")
    print(f"{'joint':10s} {'peak |moment|':>14s} " + " ".join(f"{'peak ' + p:>14s}" for p in PARTS)
          + "  (N m)")
    for joint in chain.joints:
        peaks = [np.abs(cols[f"{joint}_{k}_n_m"]).max() for k in ("moment", *PARTS)]
        print(f"{joint:10s} " + " ".join(f"{v:14.4g}" for v in peaks))
    return 0


# --------------------------------------------------------------------------------------------
# limbsim import
# --------------------------------------------------------------------------------------------
def _add_import_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="MODEL.osim", help="an OpenSim model")
    p.add_argument("--model", choices=("knee", "arm", "leg"), required=True,
                   help="limbsim's model of the chain: knee (one joint, the seated knee), arm or "
                        "leg (three joints)")
    p.add_argument("--joints", default="", metavar="J1,J2,...",
                   help="the file's joints for the model's, proximal to distal (default: the "
                        "one-coordinate joints out from the ground), e.g. knee_r for "
                        "OpenSim's gait models")
    p.add_argument("--height", type=float, required=True, metavar="M",
                   help="body height in metres (the subject of the scenario)")
    p.add_argument("--mass", type=float, default=None, metavar="KG",
                   help="body mass in kilograms (default: the mass of every body of the file)")
    p.add_argument("--segments", default="winter", metavar="TABLE",
                   help="anthropometric table for what the file does not give: the last "
                        "segment's length (default: winter)")
    p.add_argument("--out", required=True, metavar="FILE.toml", help="the scenario to write")


def _run_import(args: argparse.Namespace) -> int:
    """``limbsim import``: an OpenSim model's segments as a scenario."""
    from pathlib import Path

    from limbsim.io.osim_import import scenario_dict, segments_from_osim
    from limbsim.model.scenario import scenario_from_dict, scenario_to_toml
    from limbsim.model.subject import check_mass_kg

    joints = tuple(j.strip() for j in args.joints.split(",") if j.strip())
    imp = segments_from_osim(args.file, args.model, joints)
    mass = check_mass_kg(args.mass if args.mass is not None else imp.total_mass_kg, "--mass")
    if args.mass is None:
        print(f"body mass: {mass:.4g} kg, every body of the file (--mass to give another)")
    sc = scenario_from_dict(scenario_dict(imp, mass_kg=mass,
                                          height_m=args.height, table=args.segments,
                                          source=Path(args.file).name))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(scenario_to_toml(sc))
    print(f"wrote {out} ({args.model} model; run it with: limbsim run {out})")
    print("clinical angle = sign x coordinate + zero (deg); the segments, SI units:")
    print(f"{'joint':12s} {'coordinate':16s} {'sign':>4s} {'zero':>7s} {'segment':11s} "
          f"{'mass kg':>8s} {'length m':>9s} {'com m':>8s} {'offset m':>9s} {'I kg m2':>10s}")
    for k, seg in enumerate(imp.segments):
        length = f"{seg.length_m:9.4f}" if seg.length_m is not None else f"{'(table)':>9s}"
        print(f"{imp.joints[k]:12s} {imp.coordinates[k]:16s} {imp.signs[k]:+4d} "
              f"{imp.zero_pose_deg[k]:7.2f} {seg.name:11s} {seg.mass_kg:8.4f} {length} "
              f"{seg.com_m:8.4f} {seg.com_offset_m:9.4f} {seg.inertia_kg_m2:10.5f}")
    travel = ", ".join(f"{j} {v * 1000:.3g} mm/rad" for j, v in
                       zip(imp.joints, imp.centre_travel_m_rad, strict=True) if v > 1e-9)
    print(f"largest out-of-plane distance {imp.out_of_plane_m:.4g} m (projected onto x-y), "
          f"axis tilt {max(imp.axis_tilt_deg):.3g} deg, gravity {imp.gravity_m_s2:g} m/s^2"
          + (f"; joint centres that move with the angle (read in the zero pose): {travel}"
             if travel else ""))
    print("not imported: passive forces, muscles, contacts (add them as for any scenario)")
    return 0


def _add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.toml",
                   help="the sweep: a base scenario, a [grid] and/or random [sample.<key>] "
                        "draws, [output] (format: the docstring of limbsim.sweep)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: sweep.json and runs/part-*.parquet; an interrupted "
                        "sweep given the same DIR resumes where it stopped")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="cores used in this process (default: all)")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="run the chunks on this dask.distributed scheduler's workers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _run_sweep(args: argparse.Namespace) -> int:
    """``limbsim sweep``: many runs of a scenario, their metrics to Parquet."""
    from limbsim.sweep.run import cli_run

    return cli_run(args)


def _add_optimize_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", metavar="SPEC",
                   help="a built-in spec (--list) or a TOML file: base scenario, controls, "
                        "target, objective weights (format: the docstring of limbsim.optimize)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory: stimulation.csv, scenario.toml, the optimised run "
                        "(trajectory.csv, summary.json, figures), optimize.png, history.csv")
    p.add_argument("--list", action="store_true", help="list the built-in specs")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")


def _run_optimize(args: argparse.Namespace) -> int:
    """``limbsim optimize``: the stimulation that makes the limb follow a target."""
    from limbsim.optimize.solve import cli_run

    return cli_run(args)


def _add_warmup_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="built-in scenario names, TOML files or built-in optimization specs "
                        "(default: every built-in scenario and the Optimise panel's spec)")
    p.add_argument("--batch", action="store_true",
                   help="also compile the batch kernels (sweeps and fits)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                   help="processes compiling at once (default: the number of cores)")


def _run_warmup(args: argparse.Namespace) -> int:
    """``limbsim warmup``: compile the kernels of scenarios ahead of their first run."""
    import time

    from limbsim.model.scenario import builtin_scenarios
    from limbsim.physics.codegen import cache_root
    from limbsim.sim.warmup import SPECS, Warmed, warm

    if args.jobs < 1:
        raise InputError("--jobs", args.jobs, "a whole number >= 1")
    names = args.scenarios or [*builtin_scenarios(), *SPECS]
    print(f"{PROG} warmup: {len(names)} scenarios on {args.jobs} processes, into {cache_root()}",
          flush=True)
    start = time.perf_counter()

    def report(w: Warmed) -> None:
        what = "compiled" if w.compiled else "already cached"
        others = f" (also {', '.join(w.scenarios[1:])})" if len(w.scenarios) > 1 else ""
        print(f"  {w.scenario}{others}: {what}, {w.seconds:.1f} s", flush=True)

    done = warm(names, batch=args.batch, jobs=args.jobs, report=report)
    print(f"{PROG} warmup: {len(done)} models ready in {time.perf_counter() - start:.1f} s")
    return 0


# --------------------------------------------------------------------------------------------
# Registry and entry point
# --------------------------------------------------------------------------------------------
COMMANDS: tuple[Command, ...] = (
    Command(
        name="model",
        help="print a subject-specific model: segments, named constants, matrix equation",
        description=("Build the knee, knee-spherical, arm or leg model of a subject from body "
                     "height (m) and mass (kg) and print its segment parameters (kg, m, kg m^2), "
                     "named constants (the course's K11..K33, G1..G3; L, m, I, D, mgL_2 for the "
                     "knee) and equations of motion in matrix form, with symbols and with "
                     "numbers (SI units, angles in rad)."),
        add_arguments=_add_model_arguments,
        run=_run_model,
    ),
    Command(
        name="scenarios",
        help="list the built-in scenarios, or print one as TOML",
        description=("Without NAME, list the built-in scenarios with a one-line description; "
                     "with NAME, print its TOML (the same format 'limbsim run FILE' reads)."),
        add_arguments=_add_scenarios_arguments,
        run=_run_scenarios,
    ),
    Command(
        name="run",
        help="simulate a scenario and write trajectory.csv, summary.json and figures",
        description=("Run a built-in scenario or a TOML file. DIR gets trajectory.csv (time_s, "
                     "<joint>_deg, <joint>_vel_deg_s, then every torque, muscle and energy "
                     "signal with its unit in its name), summary.json (the scenario as run, "
                     "status, solver statistics, final state, energy account, pendulum metrics) "
                     "and the figures. A run that diverges is written up to where it stopped "
                     "and exits with 1."),
        add_arguments=_add_run_arguments,
        run=_run_run,
    ),
    Command(
        name="demo",
        help="the main job: a knee extension (FES) and a pendulum test, with outputs",
        description=("Run the knee-extension and knee-pendulum scenarios and write their CSV, "
                     "summary and figures under DIR/<scenario>/."),
        add_arguments=_add_demo_arguments,
        run=_run_demo,
    ),
    Command(
        name="analyze",
        help="analyse a measured or simulated trace (pendulum test metrics)",
        description=("limbsim analyze pendulum FILE.csv: start and resting angle, first flexion "
                     "excursion, plateau, relaxation index (and RI/1.6), oscillations, periods, "
                     "peaks, peak velocities and the log-decrement damping ratio."),
        add_arguments=_add_analyze_arguments,
        run=_run_analyze,
    ),
    Command(
        name="plot",
        help="re-draw the figures of a saved run without simulating",
        description="Read DIR/trajectory.csv (and summary.json) or a CSV file and draw its figures.",
        add_arguments=_add_plot_arguments,
        run=_run_plot,
    ),
    Command(
        name="import",
        help="read an OpenSim model's segments (mass, COM, inertia, joint centres) as a scenario",
        description=("Reduce the bodies between the chosen joints of an OpenSim model (.osim) to "
                     "limbsim's planar segments in the model's zero pose, through OpenSim's own "
                     "API, and write a scenario whose [[subject.segment]] tables hold them "
                     "(limbsim.io.osim_import). Coordinates whose positive direction is not the "
                     "clinical one are mapped with a minus sign, which is printed."),
        add_arguments=_add_import_arguments,
        run=_run_import,
    ),
    Command(
        name="export",
        help="write a model or a scenario as a MuJoCo (MJCF) or OpenSim (.osim) model file",
        description=cli_export.DESCRIPTION,
        add_arguments=cli_export.add_arguments,
        run=cli_export.run,
    ),
    Command(
        name="gui",
        help="the browser app: edit every parameter, run, watch the limb move with linked charts",
        description=("Serve the browser app (FastAPI under uvicorn) at http://HOST:PORT/: pick "
                     "the knee, arm or leg, edit the anthropometry, passive, initial, active and "
                     "simulation parameters, run the passive or active test and watch the limb "
                     "(2D and 3D) with linked charts, M(q) and the matrix form; download the CSV "
                     "and the scenario TOML. The JSON API is documented at /docs."),
        add_arguments=_add_gui_arguments,
        run=_run_gui,
    ),
    Command(
        name="fit",
        help="fit passive knee parameters to a measured pendulum test (least squares)",
        description=("limbsim fit pendulum DATA.csv --height M --mass KG: fit the models of the "
                     "pendulum test (passive limits, tone, tone with short-range stiffness; "
                     "--model) with this subject to the trace, and keep the one of lowest BIC; "
                     "prints the comparison, the values with standard errors, the RMS residual "
                     "and the pendulum metrics of data and fit; --out writes fit.json, the "
                     "fitted scenario TOML, the trace CSV and an overlay figure."),
        add_arguments=_add_fit_arguments,
        run=_run_fit,
    ),
    Command(
        name="inverse",
        help="the joint moments a measured or prescribed motion needs (inverse dynamics)",
        description=("limbsim inverse MOTION --scenario NAME (or --model KIND --height M --mass "
                     "KG): spline the joint angles (quintic, through every sample; --lowpass to "
                     "filter first), differentiate, and write DIR/inverse.csv: time_s, "
                     "<joint>_moment_n_m (what muscles or actuators must add to the passive "
                     "moments), then <joint>_inertial_n_m, <joint>_gravity_n_m and "
                     "<joint>_passive_n_m; and inverse.png. Equations in "
                     "limbsim.analysis.inverse."),
        add_arguments=_add_inverse_arguments,
        run=_run_inverse,
    ),
    Command(
        name="warmup",
        help="compile the kernels of scenarios ahead of their first run (make setup does)",
        description=("Each model structure's compiled kernels are built on its first run on a "
                     "machine (several seconds) and cached. Warm them up ahead: every built-in "
                     "scenario (or those named), one per structure, JOBS at once; --batch adds "
                     "the batch kernels of sweeps and fits."),
        add_arguments=_add_warmup_arguments,
        run=_run_warmup,
    ),
    Command(
        name="sweep",
        help="run a grid or a random population of a scenario; metrics to Parquet",
        description=("Run every combination of a grid and/or random draws over any scenario "
                     "keys, in this process on all cores or on a dask.distributed cluster, and "
                     "write each run's parameters and metrics (final state, pendulum metrics, "
                     "peak torques, settle time, status) to DIR/runs/*.parquet in chunks; an "
                     "interrupted sweep resumes without redoing finished chunks."),
        add_arguments=_add_sweep_arguments,
        run=_run_sweep,
    ),
    Command(
        name="optimize",
        help="find the stimulation that makes the limb follow a target (FES design)",
        description=("Optimise each stimulated channel's stimulus (piecewise-linear knots) to "
                     "track a target (reach and hold, a sine or a CSV trajectory) with the "
                     "least stimulation and fatigue: bounded Gauss-Newton with the Jacobian from "
                     "one batch run per iteration. Writes the stimulus as CSV, the scenario "
                     "that reads it, the optimised run with its figures, and the comparison "
                     "with a PID run; a line per iteration on stderr (limbsim -q: none); --list "
                     "shows the built-in specs."),
        add_arguments=_add_optimize_arguments,
        run=_run_optimize,
    ),
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    from limbsim import __version__

    parser = _Parser(prog=PROG, description=(
        "Subject-specific human limb models (arm, leg, seated knee) from body mass and height. "
        "SI units inside; angles in degrees only where an option's name says so."))
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    noise = parser.add_mutually_exclusive_group()
    noise.add_argument("-q", "--quiet", action="store_true",
                       help="no notices on stderr (compiling, progress); errors still show")
    noise.add_argument("-v", "--verbose", action="store_true",
                       help="also say what is read and run: the columns and units taken from a "
                            "file, each run's model, step and kernel cache (before the command, "
                            "like -q)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        cmd.add_arguments(p)
        p.set_defaults(_run=cmd.run)
    return parser


#: Commands whose subject comes from --height/--mass/... options rather than a scenario file.
_SUBJECT_OPTION_COMMANDS = ("model", "export", "fit")


def _message(exc: InputError, args: argparse.Namespace) -> str:
    """The error's message; for commands that take the subject as options, the library's field
    names are replaced by those options (``subject.height_m`` -> ``--height``). Scenarios keep
    their own key names (``limbsim export SCENARIO`` too: its subject is the scenario's)."""
    command = getattr(args, "command", None)
    from_options = command in _SUBJECT_OPTION_COMMANDS and (
        command != "export" or getattr(args, "target", None) in MODEL_KINDS)
    option = _OPTION_OF_FIELD.get(exc.field) if from_options else None
    if option is None:
        return str(exc)
    return str(InputError(option, exc.value, exc.allowed, exc.hint))


def _show_notices(show: bool, verbose: bool = False) -> None:
    """limbsim's INFO log lines (a first run's "compiling ...") on stderr as ``limbsim: ...``;
    its DEBUG lines too with ``verbose``."""
    import logging

    class Stderr(logging.Handler):
        """Writes to the sys.stderr of the moment (a test or a caller may have replaced it)."""

        def emit(self, record: logging.LogRecord) -> None:
            print(f"{PROG}: {record.getMessage()}", file=sys.stderr, flush=True)

    log = logging.getLogger(PROG)
    if not any(type(h).__name__ == "Stderr" for h in log.handlers):
        log.addHandler(Stderr())
    log.setLevel(logging.DEBUG if verbose else logging.INFO if show else logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``limbsim`` command with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    0 on success (and for ``--help``), 2 for a user mistake (one line on stderr), 1 for another
    limbsim error, 130 when interrupted (Ctrl+C). No traceback reaches the user: an unexpected
    error is one line too, and ``LIMBSIM_DEBUG=1`` shows its traceback.
    """
    parser = build_parser()
    # a warning is one line for the user, like an error (not Python's file:line form)
    warnings.formatwarning = lambda message, *_, **__: f"{PROG}: warning: {message}\n"
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help and --version print and exit(0)
        return exc.code if isinstance(exc.code, int) else 0
    _show_notices(not args.quiet, args.verbose)
    try:
        code: int = args._run(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's last flush
    except InputError as exc:
        print(f"{PROG}: error: {_message(exc, args)}", file=sys.stderr)
        return 2
    except LimbsimError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader of stdout left early (limbsim run ... | head)
        # the outputs are written before anything is printed; only the rest of the report
        # goes, to /dev/null so that the interpreter's last flush does not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # an output or input path the user gave cannot be used
        where = f" {exc.filename}" if exc.filename else ""
        print(f"{PROG}: error: cannot use the path{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # a sweep's finished chunks and a run's old folder are kept
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line for the user, the traceback on request
        if os.environ.get("LIMBSIM_DEBUG"):
            raise
        print(f"{PROG}: internal error: {type(exc).__name__}: {exc} (a limbsim bug; "
              "LIMBSIM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    return code
