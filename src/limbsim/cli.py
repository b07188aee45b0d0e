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
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NoReturn

from limbsim.errors import InputError, LimbsimError

PROG = "limbsim"

#: Model kinds (kept equal to :data:`limbsim.model.KINDS`, which imports NumPy and numba).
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
    from limbsim.anthropometry import TABLES

    return ", ".join(TABLES)


def _add_subject_arguments(p: argparse.ArgumentParser) -> None:
    """--height, --mass, --segments, --gravity, --sex: the inputs of a subject-specific model."""
    p.add_argument("--height", type=float, required=True, metavar="M",
                   help="body height in metres, e.g. 1.72 (not centimetres)")
    p.add_argument("--mass", type=float, required=True, metavar="KG",
                   help="body mass in kilograms, e.g. 70")
    p.add_argument("--segments", default="winter", metavar="TABLE",
                   help=f"anthropometric table (available: {_table_names()}; default: winter); "
                        "'course' reproduces the course documents' numbers")
    p.add_argument("--gravity", type=float, default=9.81, metavar="G",
                   help="gravitational acceleration in m/s^2 (default: 9.81; the course's knee "
                        "uses 9.8)")
    p.add_argument("--sex", choices=("male", "female"), default=None,
                   help="subject's sex, used by sex-specific tables (default: unspecified)")


def _add_model_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("kind", choices=MODEL_KINDS, metavar="MODEL",
                   help="knee (seated knee, one segment), knee-spherical (the course's two-angle "
                        "knee), arm (shoulder-elbow-wrist) or leg (hip-knee-ankle)")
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

    from limbsim import matrix_form
    from limbsim.model import build_model
    from limbsim.subject import Subject

    if args.digits is not None and not 1 <= args.digits <= 17:
        raise InputError("--digits", args.digits, "1 to 17")
    subject = Subject(mass_kg=args.mass, height_m=args.height, sex=args.sex or "unspecified")
    model = build_model(args.kind, subject, table=args.segments, gravity_m_s2=args.gravity)

    check: dict[str, float] | None = None
    if args.verify:
        from limbsim import derive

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
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    from limbsim import __version__

    parser = _Parser(prog=PROG, description=(
        "Subject-specific human limb models (arm, leg, seated knee) from body mass and height. "
        "SI units inside; angles in degrees only where an option's name says so."))
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        cmd.add_arguments(p)
        p.set_defaults(_run=cmd.run)
    return parser


def _message(exc: InputError) -> str:
    """The error's message with library field names replaced by the options that set them."""
    option = _OPTION_OF_FIELD.get(exc.field)
    if option is None:
        return str(exc)
    return str(InputError(option, exc.value, exc.allowed, exc.hint))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``limbsim`` command with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    0 on success (and for ``--help``), 2 for a user mistake (one line on stderr), 1 for another
    limbsim error.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help and --version print and exit(0)
        return exc.code if isinstance(exc.code, int) else 0
    try:
        code: int = args._run(args)
    except InputError as exc:
        print(f"{PROG}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except LimbsimError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    return code
