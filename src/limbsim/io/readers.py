"""Reading time series that other tools write: one reader for every trajectory limbsim reads.

limbsim reads a measured pendulum trace (``limbsim analyze pendulum``, ``limbsim fit
pendulum``, :func:`limbsim.analysis.pendulum.read_trace`), a stimulation profile
(``[stimulation] profile = "csv"``) and a saved run's ``trajectory.csv`` (``limbsim plot``),
all through :func:`read_trajectory` (named columns against time) and :func:`read_angle` (one
angle column in degrees, on top of it).

Files
-----
- **Delimited text** (CSV, TSV, goniometer and spreadsheet exports): the delimiter is sniffed
  (:func:`_sniff`): the first of tab, semicolon and comma that splits the leading lines alike,
  else the first found in the first line, else runs of spaces, else none (one column).
  Wherever commas do not separate the columns (semicolon, tab or space separated, one column)
  a decimal comma (``12,5``) is a decimal point. A header line is optional (a first line of numbers is
  data; the columns are then ``column 1``, ``column 2``, ...); blank lines and lines starting
  with ``#`` are skipped; quoted fields are read as the ``csv`` module reads them. The text is
  UTF-8 (a byte-order mark skipped), UTF-16 with a byte-order mark, or else Windows-1252.
- **OpenSim motion and storage files** (``.mot``, ``.sto``, or any file with an ``endheader``
  line): the header's ``key=value`` lines up to ``endheader`` (``inDegrees=yes|no`` gives the
  angles' unit; ``nRows`` and ``nColumns``, where present, must match the table, ``nColumns``
  counting the time column as OpenSim does), then the column labels and the rows, tab- or
  space-separated. Files written by OpenSim's ``STOFileAdapter`` (version 3) and ``Storage``
  (version 1) and limbsim's own :func:`limbsim.io.export.storage.write_sto` read as they are.
- **C3D** (``.c3d``, motion-capture systems' binary format, read with ``ezc3d``: the ``c3d``
  extra): the 3-D points at the point rate, each as three columns ``<label>_x``, ``_y``, ``_z``
  (the joint angles a Vicon Plug-in Gait model writes are points too: ``RKneeAngles_x`` is the
  right knee's flexion), after a ``time_s`` column from the first frame and the rate; analog
  channels are columns too when sampled at the point rate (others are listed in the error of
  a missing column). An angle is read from the points that ``POINT:ANGLES`` lists, in the unit
  of ``POINT:ANGLE_UNITS`` (degrees when absent, as the C3D standard has it); another point
  (a marker's position) is read as an angle only with the unit given. A gap (a missing marker:
  NaN) is an error where that column is read, never filled, naming the frame as C3D numbers
  them (from the file's first frame).

Columns
-------
A column is chosen by its name (exactly, else ignoring case and surrounding spaces) or by its
number counting from 1 (``"2"`` or ``2``; a column named ``2`` wins). The **time** column is
``time_column`` if given, else the one column named ``time``, ``t`` or ``time ...``
(``time_s``, ``Time (s)``, ``Time [ms]``; a name in ms is converted to s), else, in a file
without a header, column 1; a file without time gives its sampling rate ``rate_hz`` instead.
The **angle** column (:func:`read_angle`) is ``angle_column`` if given, else ``knee_deg``, else
the one column naming the knee that is not a speed, torque, force ..., else the one column
that is none of those, else the only column besides the time.

Units of an angle: ``unit`` (``"deg"`` or ``"rad"``) if given; else, in an OpenSim file, its
``inDegrees``; else the column's name (``_deg``, ``(deg)``, ``[deg]``, ``in degrees``,
``deg``, and the same with ``rad``); else degrees, except in an OpenSim file, where a missing
``inDegrees`` is an error unless ``unit`` is given. ``flexion_negative`` negates the angle, for
goniometers and models whose flexion is negative (OpenSim's ``knee_angle_r``).

Errors
------
Every problem is an :class:`~limbsim.errors.InputError` whose field names the file and, where
there is one, the column and the line (``trace.csv:Time (s), line 7``): a missing or ambiguous
column (listing the columns there are), a cell that is not a number, empty or NaN (never
dropped or read as zero), times that repeat or go back, a row with more or fewer fields than the
header, an empty file, a header that contradicts the table.
"""

from __future__ import annotations

import csv
import logging
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from limbsim.errors import InputError

Array = NDArray[np.float64]
_log = logging.getLogger("limbsim")

#: Suffixes of OpenSim's motion and storage files.
STORAGE_SUFFIXES = (".mot", ".sto")

#: Delimiters tried, in this order (``" "`` stands for runs of spaces).
DELIMITERS = ("\t", ";", ",", " ")

#: Lines looked at to sniff the delimiter.
SNIFF_LINES = 20

#: Words that mark a column as something other than an angle (a speed, a moment, ...), lower case.
NOT_ANGLE_WORDS = ("vel", "speed", "torque", "moment", "force", "power", "acc", "work", "energy",
                   "stimul", "activation", "emg", "length")

_UNIT_NAMES = {"deg": r"deg(?:ree)?s?", "rad": r"rad(?:ian)?s?"}
_UNIT_PATTERNS = {
    unit: re.compile(rf"(?:^|[_(\[\s])(?:in\s+)?{word}(?:$|[_)\]\s])", re.IGNORECASE)
    for unit, word in _UNIT_NAMES.items()}
_TIME_NAME = re.compile(r"^(?:time|t)(?:$|[_\s(\[])", re.IGNORECASE)
_MILLISECONDS = re.compile(r"(?:^|[_(\[\s])ms(?:$|[_)\]\s])", re.IGNORECASE)


@dataclass(frozen=True)
class Table:
    """A parsed file: column names and the text of its cells, before any number is read.

    Attributes
    ----------
    path
        The file.
    names
        Column names, in the file's order (``column K`` where the file has no header or an empty
        name).
    rows
        The cells of each data row (as many as ``names``).
    lines
        The file's line number (from 1) of each data row.
    delimiter
        ``"\\t"``, ``";"``, ``","``, ``" "`` (runs of spaces) or ``""`` (one column).
    has_header
        Whether the first line named the columns.
    storage
        Whether it is an OpenSim motion or storage file.
    metadata
        The ``key=value`` header of an OpenSim file (empty for a delimited file).
    numbers
        For a binary file (C3D), its cells as numbers (rows x columns); ``rows`` then shows
        them as text only where a message quotes a cell.
    """

    path: Path
    names: tuple[str, ...]
    rows: Sequence[list[str]]
    lines: list[int]
    delimiter: str
    has_header: bool
    storage: bool
    metadata: dict[str, str]
    numbers: Array | None = None

    @property
    def in_degrees(self) -> bool | None:
        """The OpenSim header's ``inDegrees`` (None without one)."""
        value = self.metadata.get("inDegrees")
        return None if value is None else value.strip().lower() == "yes"

    def where(self, column: str | None = None, line: int | None = None) -> str:
        """The field of an error: ``path``, ``path:column``, ``path:column, line N``."""
        text = str(self.path) + (f":{column}" if column is not None else "")
        row = "frame" if self.path.suffix.lower() == ".c3d" else "line"
        return text + (f", {row} {line}" if line is not None else "")

    def column(self, key: str | int, what: str = "column") -> str:
        """The name of the column ``key`` names (a name, or a number counting from 1)."""
        if isinstance(key, str):
            if key in self.names:
                return self._unique(key, what)
            folded = [n for n in self.names if n.strip().casefold() == key.strip().casefold()]
            if len(set(folded)) == 1:
                return self._unique(folded[0], what)
            number = int(key) if key.strip().isdigit() else None
        else:
            number = int(key) if isinstance(key, int | np.integer) else None
        if number is not None and 1 <= number <= len(self.names):
            return self._unique(self.names[number - 1], what)
        raise InputError(self.where(str(key)), key,
                         f"one of the columns {_listing(self.names)}, or a column number 1 to "
                         f"{len(self.names)}", f"no {what} of that name or number in the file"
                         + (f"; {self.metadata['analog_not_read']}"
                            if "analog_not_read" in self.metadata else ""))

    def _unique(self, name: str, what: str) -> str:
        if self.names.count(name) > 1:
            numbers = [str(k + 1) for k, n in enumerate(self.names) if n == name]
            raise InputError(self.where(name), name, f"a column named once; choose the {what} "
                             f"by its number ({' or '.join(numbers)})")
        return name

    def values(self, name: str) -> Array:
        """The column ``name`` as numbers, every cell a finite number (else an InputError
        naming the line and the column)."""
        j = self.names.index(name)
        out: Array | None
        if self.numbers is not None:
            out, cells = self.numbers[:, j].copy(), []
        else:
            cells = [row[j].strip() for row in self.rows]
            if _decimal_comma(self.delimiter):
                cells = [c.replace(",", ".") for c in cells]
            try:
                out = np.array(cells, dtype=np.float64)
            except ValueError:
                out = None
        if out is not None:
            bad = np.flatnonzero(~np.isfinite(out))
            if not bad.size:
                return out
            k = int(bad[0])
            raise InputError(self.where(name, self.lines[k]), self.rows[k][j].strip(),
                             "a finite number", "a NaN or infinite cell is no measurement; "
                             "remove the row or fill the gap (limbsim neither drops nor zeroes it)")
        for k, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                text = self.rows[k][j].strip()
                hint = None
                if not text:
                    hint = "an empty cell; limbsim neither drops nor zeroes it"
                elif "," in text and not _decimal_comma(self.delimiter):
                    hint = "decimal commas are read where commas do not separate the columns"
                raise InputError(self.where(name, self.lines[k]), text, "a number",
                                 hint) from None
        raise AssertionError("unreachable")  # pragma: no cover

    def unit(self, name: str) -> str | None:
        """``"deg"`` or ``"rad"`` as the column's name says, else None."""
        found = [u for u, pattern in _UNIT_PATTERNS.items() if pattern.search(name)]
        if "°" in name:
            found.append("deg")
        if len(set(found)) > 1:
            raise InputError(self.where(name), name, "a column name with one angle unit",
                             "it names both deg and rad; pass unit= (--unit deg|rad)")
        return found[0] if found else None


@dataclass(frozen=True)
class Trajectory:
    """Columns of a file against time (:func:`read_trajectory`).

    Attributes
    ----------
    table
        The parsed file (names, lines, delimiter, OpenSim metadata).
    time_s
        Times, s, strictly increasing (from the time column, or ``k / rate_hz``).
    time_column
        The time column's name, or None where the times come from ``rate_hz``.
    columns
        The columns read, by name, in the file's units (the time column excluded).
    """

    table: Table
    time_s: Array
    time_column: str | None
    columns: dict[str, Array]

    @property
    def path(self) -> Path:
        return self.table.path


@dataclass(frozen=True)
class AngleTrace:
    """One angle column against time (:func:`read_angle`).

    Attributes
    ----------
    path
        The file.
    time_s
        Times, s.
    angle_deg
        The angle, deg, negated if ``flexion_negative``.
    values
        The same in the file's unit (negated too): what the file holds, for messages.
    unit
        The file's unit, ``"deg"`` or ``"rad"``.
    unit_from
        Where the unit came from: ``"unit"`` (given), ``"inDegrees"``, ``"column name"`` or
        ``"default"``.
    time_column, angle_column
        The columns read (``time_column`` None where the times come from ``rate_hz``).
    """

    path: Path
    time_s: Array
    angle_deg: Array
    values: Array
    unit: str
    unit_from: str
    time_column: str | None
    angle_column: str


# -- the reader -----------------------------------------------------------------------------
def read_trajectory(path: str | os.PathLike[str], columns: Sequence[str | int] | None = None, *,
                    time_column: str | int | None = None, rate_hz: float | None = None,
                    field: str = "path") -> Trajectory:
    """Read columns of a delimited text or OpenSim file against time (see the module docstring).

    Parameters
    ----------
    path
        The file.
    columns
        The columns to read (names or numbers from 1); None: every column besides the time.
    time_column
        The time column; default: the column named time (``time_s``, ``Time (s)``, ...), or
        column 1 of a file without a header.
    rate_hz
        The sampling rate of a file without a time column: sample k is at k / rate_hz s.
    field
        The input that named the file, for errors about the file as a whole (missing,
        unreadable), e.g. ``"stimulation.csv_path"``.

    Raises
    ------
    InputError
        See the module docstring.
    """
    table = read_table(path, field=field)
    time_name, time_s = _time(table, time_column, rate_hz)
    if columns is None:
        names = [n for n in table.names if n != time_name]
    else:
        names = [table.column(c) for c in columns]
    return Trajectory(table, time_s, time_name, {n: table.values(n) for n in names})


def read_angle(path: str | os.PathLike[str], angle_column: str | int | None = None, *,
               time_column: str | int | None = None, rate_hz: float | None = None,
               unit: str | None = None, flexion_negative: bool = False,
               field: str = "path") -> AngleTrace:
    """Read one angle column against time, in degrees (see the module docstring).

    Parameters
    ----------
    path, time_column, rate_hz, field
        As for :func:`read_trajectory`.
    angle_column
        The angle column (name or number from 1); default: ``knee_deg``, the column naming the
        knee, or the only angle-like column.
    unit
        ``"deg"`` or ``"rad"``: the file's unit, overriding its header; default: the OpenSim
        header's ``inDegrees``, else the column's name, else deg.
    flexion_negative
        Negate the angle (a goniometer or model whose flexion is negative).

    Raises
    ------
    InputError
        See the module docstring; also for an OpenSim file without ``inDegrees`` whose column
        name has no unit when ``unit`` is not given.
    """
    if unit is not None and unit not in ("deg", "rad"):
        raise InputError("unit (--unit)", unit, "deg or rad")
    table = read_table(path, field=field)
    time_name, time_s = _time(table, time_column, rate_hz)
    name = (table.column(angle_column, "angle column") if angle_column is not None
            else _default_angle(table, time_name))
    if name == time_name:
        raise InputError(table.where(name), name, "an angle column other than the time column")
    unit, unit_from = _angle_unit(table, name, unit)
    values = table.values(name)
    if flexion_negative:
        values = -values
    angle = values if unit == "deg" else values * (180.0 / math.pi)
    _log.debug("read %s: %d samples, time %s, angle %r in %s (from the %s)%s", table.path,
               time_s.size, time_name or "from the rate", name, unit, unit_from,
               ", negated" if flexion_negative else "")
    return AngleTrace(table.path, time_s, angle, values, unit, unit_from, time_name, name)


def read_angles(path: str | os.PathLike[str], joints: Sequence[str],
                columns: Mapping[str, str | int] | None = None, *,
                time_column: str | int | None = None, rate_hz: float | None = None,
                unit: str | None = None, field: str = "path") -> tuple[Array, Array]:
    """Read one angle column per joint against time: (time_s, angles (N, len(joints)) in deg).

    ``columns`` maps a joint to its column (name or number from 1); a joint not in it takes the
    column named ``<joint>_deg``, ``<joint>`` (an OpenSim coordinate of limbsim's exported
    model) or ``/jointset/<joint>/<joint>/value`` (limbsim's ``.sto``). ``unit`` as for
    :func:`read_angle`, for every column; ``path``, ``time_column``, ``rate_hz``, ``field`` as
    for :func:`read_trajectory`."""
    if unit is not None and unit not in ("deg", "rad"):
        raise InputError("unit (--unit)", unit, "deg or rad")
    table = read_table(path, field=field)
    time_name, time_s = _time(table, time_column, rate_hz)
    extra = sorted(set(columns or {}) - set(joints))
    if extra:
        raise InputError("columns (--column)", extra[0], "a joint of the model: "
                         + ", ".join(joints))
    angles = np.empty((time_s.shape[0], len(joints)))
    for j, joint in enumerate(joints):
        if columns and joint in columns:
            name = table.column(columns[joint], f"{joint} column")
        else:
            found = [n for n in (f"{joint}_deg", joint, f"/jointset/{joint}/{joint}/value")
                     if n in table.names]
            if not found:
                raise InputError(table.where(), f"no column for the {joint}",
                                 f"a column {joint}_deg or {joint}, or one named by "
                                 f"--column {joint}=NAME; columns: {_listing(table.names)}")
            name = found[0]
        if name == time_name:
            raise InputError(table.where(name), name, "an angle column other than the time column")
        joint_unit, unit_from = _angle_unit(table, name, unit)
        values = table.values(name)
        angles[:, j] = values if joint_unit == "deg" else values * (180.0 / math.pi)
        _log.debug("read %s: the %s from %r in %s (from the %s)", table.path, joint, name,
                   joint_unit, unit_from)
    return time_s, angles


def _angle_unit(table: Table, name: str, unit: str | None) -> tuple[str, str]:
    """The unit of angle column ``name`` and where it came from: ``unit`` if given, else the
    OpenSim header's ``inDegrees``, else the column's name, else deg (an OpenSim file without
    ``inDegrees`` whose column name has no unit is refused)."""
    if unit is not None:
        return unit, "unit"
    if "c3d_angle_unit" in table.metadata:  # a C3D file: the angle points' unit
        if name in table.metadata["c3d_angles"].split("\t"):
            return table.metadata["c3d_angle_unit"], "POINT:ANGLE_UNITS"
        raise InputError(table.where(name), name, "a column of a point in POINT:ANGLES ("
                         + (table.metadata["c3d_angles"].replace("\t", ", ") or "none") + "), or "
                         "the unit given (--unit deg|rad)", "the other points are positions, not "
                         "angles")
    if table.in_degrees is not None:
        return ("deg" if table.in_degrees else "rad"), "inDegrees"
    if (named := table.unit(name)) is not None:
        return named, "column name"
    if table.storage:
        raise InputError(table.where("inDegrees"), None, "inDegrees=yes or no in the header, "
                         "or the unit given: unit='deg' or 'rad' (--unit deg|rad)",
                         "an OpenSim file without inDegrees leaves the angles' unit unknown")
    return "deg", "default"


# -- parsing --------------------------------------------------------------------------------
def read_table(path: str | os.PathLike[str], *, field: str = "path") -> Table:
    """Parse a delimited text or OpenSim file into a :class:`Table` (no number read yet)."""
    p = Path(path)
    if p.suffix.lower() == ".c3d":
        return _c3d_table(p, field)
    lines = _text_lines(p, field)
    if _is_storage(p, lines):
        return _storage_table(p, lines)
    content = [(k, line) for k, line in enumerate(lines, start=1)
               if line.strip() and not line.lstrip().startswith("#")]
    if not content:
        raise InputError(str(p), "an empty file", "a table: a header line (optional) and rows "
                         "of numbers (CSV, TSV, .mot or .sto)")
    delimiter = _sniff([line for _, line in content[:SNIFF_LINES]])
    split = [_split(line, delimiter) for _, line in content]
    first = split[0]
    has_header = not all(_is_number(c, delimiter) for c in first)
    if has_header:
        names = _names(first)
        header_line = content[0][0]
        rows, numbers = split[1:], [k for k, _ in content[1:]]
    else:
        names = tuple(f"column {k}" for k in range(1, len(first) + 1))
        header_line = None
        rows, numbers = split, [k for k, _ in content]
    table = Table(p, names, rows, numbers, delimiter, has_header, False, {})
    _check_rows(table, header_line)
    return table


def _c3d_table(p: Path, field: str) -> Table:
    """A C3D file's points (and analog channels at the point rate) as a table (module docstring)."""
    from limbsim._extras import require

    ezc3d = require("ezc3d", "reading a .c3d file")
    where = str(p) if field == "path" else f"{field}: {p}"
    if not p.is_file():
        raise InputError(where, "no such file", "an existing .c3d file")
    try:
        c3d = ezc3d.c3d(str(p))
    except (RuntimeError, OSError, ValueError) as exc:
        raise InputError(where, "an unreadable file", "a C3D file ezc3d can read",
                         str(exc).strip()[:200]) from None
    header, params = c3d["header"]["points"], c3d["parameters"]

    def value(group: str, name: str) -> list[Any]:
        return list(params.get(group, {}).get(name, {}).get("value", []))

    rate = float(header["frame_rate"])
    if not rate > 0.0:
        raise InputError(f"{where}:POINT:RATE", rate, "a positive rate, Hz")
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)
    n = points.shape[2]
    t = (int(header["first_frame"]) + np.arange(n)) / rate
    names, columns, angles = ["time_s"], [t], []
    angle_points = {a.strip() for a in value("POINT", "ANGLES")}
    # more than 255 labels continue in LABELS2, LABELS3, ... (the C3D standard's parameter limit)
    labels = value("POINT", "LABELS")
    for k in range(2, 100):
        more = value("POINT", f"LABELS{k}")
        if not more:
            break
        labels += more
    for k, label in enumerate(labels[:points.shape[1]]):
        for axis, row in zip("xyz", points[:3, k], strict=True):
            names.append(f"{label.strip()}_{axis}")
            columns.append(row)
            if label.strip() in angle_points:
                angles.append(names[-1])
    analogs = np.asarray(c3d["data"]["analogs"], dtype=np.float64)
    analog_rate = float(c3d["header"]["analogs"]["frame_rate"] or 0.0)
    others = []
    for k, label in enumerate(value("ANALOG", "LABELS")[:analogs.shape[1]]):
        if analog_rate == rate and analogs.shape[2] == n:
            names.append(label.strip())
            columns.append(analogs[0, k])
        else:
            others.append(label.strip())
    units = [u.strip().lower() for u in value("POINT", "ANGLE_UNITS")] or ["deg"]
    unit = {"deg": "deg", "degree": "deg", "degrees": "deg", "rad": "rad", "radian": "rad",
            "radians": "rad"}.get(units[0])
    if unit is None:
        raise InputError(f"{where}:POINT:ANGLE_UNITS", units[0], "deg or rad")
    metadata = {"c3d_angle_unit": unit, "c3d_angles": "\t".join(angles)}
    if others:
        metadata["analog_not_read"] = (f"analog channels at {analog_rate:g} Hz (points at "
                                       f"{rate:g} Hz): " + ", ".join(others))
    data = np.column_stack(columns)
    frames = [int(header["first_frame"]) + k + 1 for k in range(n)]  # as C3D numbers them, from 1
    return Table(p, _names(names), _TextRows(data), frames, "", True, False, metadata, data)


class _TextRows(Sequence[list[str]]):
    """The rows of a numeric table as text, made when a message quotes one."""

    def __init__(self, data: Array) -> None:
        self.data = data

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def __getitem__(self, k: Any) -> Any:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        return [repr(float(v)) for v in self.data[k]]


def _text_lines(p: Path, field: str) -> list[str]:
    """The file's lines: UTF-8 (a BOM skipped), UTF-16 with a BOM, else Windows-1252."""
    where = str(p) if field == "path" else f"{field}: {p}"  # the path in full, never cut
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(where, exc.strerror or str(exc),
                         "a readable CSV, TSV, .mot or .sto file") from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        text = raw.decode("utf-16")
    elif b"\0" in raw[:4096]:
        raise InputError(where, "a binary file", "a text table (CSV, TSV, .mot or .sto)",
                         "export it as CSV")
    else:
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            text = raw.decode("cp1252", errors="replace")
    return text.splitlines()


def _is_storage(p: Path, lines: list[str]) -> bool:
    if p.suffix.lower() in STORAGE_SUFFIXES:
        return True
    return any(line.strip().lower() == "endheader" for line in lines[:200])


def _storage_table(p: Path, lines: list[str]) -> Table:
    """An OpenSim .mot/.sto file: the header up to endheader, the labels, the rows."""
    end = next((k for k, line in enumerate(lines) if line.strip().lower() == "endheader"), None)
    if end is None:
        raise InputError(str(p), "no 'endheader' line",
                         "an OpenSim motion or storage file: a header ended by 'endheader', "
                         "the column labels, the rows")
    metadata: dict[str, str] = {}
    for line in lines[:end]:
        if "=" in line:
            key, value = line.split("=", 1)
            metadata[key.strip()] = value.strip()
    degrees = metadata.get("inDegrees")
    if degrees is not None and degrees.strip().lower() not in ("yes", "no"):
        raise InputError(f"{p}:inDegrees", degrees, "yes or no")
    body = [(k, line) for k, line in enumerate(lines[end + 1:], start=end + 2) if line.strip()]
    if not body:
        raise InputError(str(p), "a header and no column labels", "the column labels after "
                         "'endheader', then the rows")
    delimiter = "\t" if "\t" in body[0][1] else " "
    names = _names(_split(body[0][1], delimiter))
    rows = [_split(line, delimiter) for _, line in body[1:]]
    table = Table(p, names, rows, [k for k, _ in body[1:]], delimiter, True, True, metadata)
    _check_rows(table, body[0][0])
    for key, have, what in (("nColumns", len(names), "columns (time included)"),
                            ("nRows", len(rows), "data rows")):
        if key in metadata:
            try:
                said = int(metadata[key])
            except ValueError:
                raise InputError(f"{p}:{key}", metadata[key], "a whole number") from None
            if said != have:
                raise InputError(f"{p}:{key}", said, f"the table's {have} {what}",
                                 "the file is cut short or its header is wrong")
    return table


def _sniff(sample: list[str]) -> str:
    """The delimiter of the leading lines ``sample``: the first of tab, semicolon and comma that
    splits every one of them into the same number (> 1) of fields (so a ';' inside a comma
    file's header name does not win); else the first that splits the first line (a row that
    disagrees is then an error that names its line); else spaces, if they split the lines after
    the first alike into more than one field; else none (one column, whose header may hold
    spaces)."""
    for d in DELIMITERS[:3]:
        counts = {len(_split(line, d)) for line in sample}
        if len(counts) == 1 and counts.pop() > 1:
            return d
    for d in DELIMITERS[:3]:
        if len(_split(sample[0], d)) > 1:
            return d
    rest = sample[1:] or sample
    counts = {len(_split(line, " ")) for line in rest}
    return " " if len(counts) == 1 and counts.pop() > 1 else ""


def _decimal_comma(delimiter: str) -> bool:
    """Whether a comma in a number is a decimal comma: wherever commas do not separate columns
    (semicolon, tab or space separated files, and files of one column)."""
    return delimiter != ","


def _split(line: str, delimiter: str) -> list[str]:
    if delimiter == " ":
        return line.split()
    if not delimiter:
        return [line]
    return next(csv.reader([line], delimiter=delimiter), [])


def _is_number(cell: str, delimiter: str) -> bool:
    text = cell.strip().replace(",", ".") if _decimal_comma(delimiter) else cell.strip()
    try:
        float(text)
    except ValueError:
        return False
    return True


def _names(cells: list[str]) -> tuple[str, ...]:
    return tuple(c.strip() or f"column {k}" for k, c in enumerate(cells, start=1))


def _check_rows(table: Table, header_line: int | None) -> None:
    """Every row has the header's number of fields; there is at least one."""
    if not table.rows:
        raise InputError(str(table.path), "a header and no data rows",
                         f"rows of numbers under the header {_listing(table.names)}")
    n = len(table.names)
    for row, line in zip(table.rows, table.lines, strict=True):
        if len(row) != n:
            source = f"the header (line {header_line})" if header_line else "the first row"
            hint = None
            if len(row) == 2 * n and table.delimiter == ",":  # every number cut in two
                hint = ("decimal commas? a file with decimal commas separates its columns "
                        "with ';'")
            raise InputError(table.where(line=line), f"{len(row)} fields",
                             f"{n} fields, as {source} has", hint)


def _time(table: Table, time_column: str | int | None, rate_hz: float | None
          ) -> tuple[str | None, Array]:
    """(time column or None, times in s), checked: finite and strictly increasing."""
    if rate_hz is not None:
        if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and rate_hz > 0):
            raise InputError("rate_hz (--rate)", rate_hz, "a sampling rate above 0 Hz")
        if time_column is not None:
            raise InputError("rate_hz (--rate)", rate_hz, "either a time column or a rate",
                             f"time_column (--time-column) {time_column!r} is given too")
        found = _time_names(table)
        if found:
            raise InputError("rate_hz (--rate)", rate_hz, "a rate for a file without a time "
                             f"column; this one has {_listing(found)}",
                             "drop the rate, or name another time column (--time-column)")
        return None, np.arange(len(table.rows)) / float(rate_hz)
    if time_column is not None:
        name = table.column(time_column, "time column")
    else:
        found = _time_names(table)
        if len(found) > 1:
            exact = [n for n in found if n.lower() in ("time", "time_s", "t")]
            found = exact if len(exact) == 1 else found
        if len(found) == 1:
            name = found[0]
        elif not found and not table.has_header and len(table.names) > 1:
            name = table.names[0]
        else:
            value = f"several: {_listing(found)}" if found else \
                f"none among {_listing(table.names)}"
            raise InputError(table.where("time column"), value,
                             "one column named time (time_s, Time (s), ...), the time column "
                             "named (time_column=..., --time-column NAME|NUMBER), or the "
                             "sampling rate of a file without time (rate_hz=..., --rate HZ)")
    t = table.values(name)
    if _MILLISECONDS.search(name):
        t = t / 1000.0
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        what = "repeats" if step[k - 1] == 0.0 else "goes back from"
        raise InputError(table.where(name, table.lines[k]), table.rows[k][table.names.index(name)]
                         .strip(), "times that increase from row to row",
                         f"it {what} {table.rows[k - 1][table.names.index(name)].strip()} on "
                         f"line {table.lines[k - 1]}")
    return name, t


def _time_names(table: Table) -> list[str]:
    return [n for n in table.names if _TIME_NAME.match(n.strip())] if table.has_header else []


def _default_angle(table: Table, time_name: str | None) -> str:
    """The angle column of :func:`read_angle` when none is named (see the module docstring)."""
    others = [n for n in table.names if n != time_name]
    if "knee_deg" in others:
        return table._unique("knee_deg", "angle column")
    angles = [n for n in others if not any(w in n.lower() for w in NOT_ANGLE_WORDS)]
    knee = [n for n in angles if "knee" in n.lower()]
    for group in (knee, angles, others):
        if len(group) == 1:
            return table._unique(group[0], "angle column")
    raise InputError(table.where("angle column"),
                     f"several could be: {_listing(others)}" if others else
                     "none besides the time", "one angle column, or the angle column named "
                     "(angle_column=..., --angle-column NAME|NUMBER)")


def _listing(names: Sequence[str], limit: int = 400) -> str:
    """Column names for a message, cut to about ``limit`` characters."""
    text = ", ".join(names) if names else "(none)"
    return text if len(text) <= limit else text[:limit] + f"... ({len(names)} columns)"
