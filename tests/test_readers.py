"""limbsim.io.readers: the one trajectory reader, on files written by OpenSim itself, by limbsim,
and as goniometers and spreadsheets export them; every error names the file, column and line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from limbsim.analysis.pendulum import pendulum_metrics, read_trace
from limbsim.cli.main import main
from limbsim.errors import InputError
from limbsim.io.readers import read_angle, read_trajectory
from limbsim.model.tables import read_stimulus_csv

RATE_HZ = 100.0


def swing() -> tuple[np.ndarray, np.ndarray]:
    """A pendulum-test-like knee flexion trace, deg: released near extension, settling at 90."""
    t = np.arange(0.0, 8.0, 1.0 / RATE_HZ)
    return t, 90.0 - 85.0 * np.exp(-0.3 * t) * np.cos(2.0 * math.pi * t / 1.3)


def write(path, text: str, encoding: str = "utf-8"):
    path.write_bytes(text.encode(encoding))
    return path


def lines(t, y, fmt="{:.10g},{:.10g}") -> str:
    return "".join(fmt.format(float(a), float(b)) + "\n" for a, b in zip(t, y, strict=True))


# -- files written by OpenSim ---------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".sto", ".mot"])
@pytest.mark.parametrize("degrees", [True, False])
def test_a_table_written_by_opensims_adapter_reads_in_its_unit(tmp_path, suffix, degrees):
    """OpenSim's STOFileAdapter (version 3, no nRows): knee_angle_r, negative in flexion, in
    degrees or radians as inDegrees says."""
    opensim = pytest.importorskip("opensim")
    t, y = swing()
    table = opensim.TimeSeriesTable()
    table.setColumnLabels(["hip_flexion_r", "knee_angle_r", "knee_angle_r_speed"])
    for ti, yi in zip(t, y, strict=True):
        angle = -yi if degrees else -math.radians(yi)
        table.appendRow(float(ti), opensim.RowVector([0.0, float(angle), 1.0]))
    table.addTableMetaDataString("inDegrees", "yes" if degrees else "no")
    path = tmp_path / f"pendulum{suffix}"
    opensim.STOFileAdapter.write(table, str(path))
    trace = read_angle(path, flexion_negative=True)  # the knee angle, not its speed
    assert (trace.time_column, trace.angle_column) == ("time", "knee_angle_r")
    assert (trace.unit, trace.unit_from) == ("deg" if degrees else "rad", "inDegrees")
    np.testing.assert_allclose(trace.time_s, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trace.angle_deg, y, rtol=0, atol=1e-9)
    t2, y2 = read_trace(path, "knee_angle_r", flexion_negative=True)
    assert np.array_equal(t2, trace.time_s) and np.array_equal(y2, trace.angle_deg)


@pytest.mark.parametrize("degrees", [True, False])
def test_a_motion_file_written_by_an_opensim_storage_reads_with_its_header_checked(tmp_path,
                                                                                  degrees):
    """OpenSim's Storage (version 1: a name line, nRows, nColumns, inDegrees; padded cells)."""
    opensim = pytest.importorskip("opensim")
    t, y = swing()
    storage = opensim.Storage()
    labels = opensim.ArrayStr()
    for label in ("time", "knee_angle_r"):
        labels.append(label)
    storage.setColumnLabels(labels)
    for ti, yi in zip(t, y, strict=True):
        row = opensim.ArrayDouble()
        row.append(float(-yi if degrees else -math.radians(yi)))
        storage.append(float(ti), row)
    storage.setInDegrees(degrees)
    storage.setName("pendulum")
    path = tmp_path / "pendulum.mot"
    storage.printToFile(str(path), "w")
    head = path.read_text().split("endheader")[0]
    assert f"nRows={t.size}" in head and "nColumns=2" in head
    trace = read_angle(path, flexion_negative=True)
    assert trace.unit == ("deg" if degrees else "rad")
    np.testing.assert_allclose(trace.time_s, t, rtol=0, atol=1e-8)
    np.testing.assert_allclose(trace.angle_deg, y, rtol=0, atol=1e-6)  # 8 decimals in the file


def test_limbsims_own_sto_and_csv_read_back_as_the_run(tmp_path):
    """The one simulation here: limbsim's trajectory.sto (angle and speed columns, inDegrees)
    and trajectory.csv read back as the run's knee angle; the figures' reader takes every
    column of the CSV."""
    import limbsim
    from limbsim.io.export.storage import write_sto
    from limbsim.views.saved import read_trajectory as read_saved

    res = limbsim.run("knee-pendulum", ["simulation.duration_s=3"])
    sto = write_sto(res, tmp_path / "trajectory.sto")
    csv = res.write_csv(tmp_path / "trajectory.csv")
    trace = read_angle(sto)
    assert trace.angle_column == "/jointset/knee/knee/value" and trace.unit_from == "inDegrees"
    np.testing.assert_allclose(trace.time_s, res.t, rtol=1e-11, atol=0)
    np.testing.assert_allclose(trace.angle_deg, res["knee_deg"], rtol=1e-11, atol=1e-10)
    t, q = read_trace(csv)
    assert np.array_equal(t, res.t) and np.array_equal(q, res["knee_deg"])
    columns = read_saved(csv)
    assert list(columns) == list(res.columns)
    assert all(np.array_equal(columns[c], res[c]) for c in columns)
    speeds = read_trajectory(sto, ["/jointset/knee/knee/speed"])
    np.testing.assert_allclose(speeds.columns["/jointset/knee/knee/speed"], res["knee_vel_deg_s"],
                               rtol=1e-11, atol=1e-9)


# -- what goniometers and spreadsheets export -----------------------------------------------
def test_a_goniometer_csv_with_units_in_its_header(tmp_path):
    """`Time (s),Knee Flexion (deg)`, as a Windows program writes it (BOM, CRLF), with a
    comment line and a blank one."""
    t, y = swing()
    text = "# Goniometer export\r\nTime (s),Knee Flexion (deg)\r\n\r\n" + lines(t, y).replace(
        "\n", "\r\n")
    path = write(tmp_path / "gonio.csv", "\ufeff" + text)
    trace = read_angle(path)
    assert (trace.time_column, trace.angle_column) == ("Time (s)", "Knee Flexion (deg)")
    assert (trace.unit, trace.unit_from) == ("deg", "column name")
    np.testing.assert_allclose(trace.time_s, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trace.angle_deg, y, rtol=0, atol=1e-7)


def test_semicolons_with_decimal_commas(tmp_path):
    t, y = swing()
    body = lines(t, y, "{:.4f};{:.6f}").replace(".", ",")
    path = write(tmp_path / "excel.csv", "Time (s);Knee angle (deg);Marker\n"
                 + body.replace("\n", ";x\n"), encoding="cp1252")
    t2, y2 = read_trace(path)  # the text column is never read
    np.testing.assert_allclose(t2, t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y2, y, rtol=0, atol=1e-6)


def test_tab_separated_in_radians_with_spaces_in_the_names(tmp_path):
    t, y = swing()
    path = write(tmp_path / "trace.tsv", "time\tknee angle in radians\thip angle in radians\n"
                 + lines(t, np.radians(y), "{:.10g}\t{!r}\t0"))
    trace = read_angle(path, "knee angle in radians")
    assert trace.unit == "rad"
    np.testing.assert_allclose(trace.angle_deg, y, rtol=1e-14, atol=1e-12)


def test_whitespace_separated_without_a_header_and_columns_by_number(tmp_path):
    """No header: column 1 is the time; the angle is chosen by its number from 1."""
    t, y = swing()
    path = tmp_path / "plain.txt"
    np.savetxt(path, np.column_stack([t, -y, y]))
    trace = read_angle(path, 3)
    assert (trace.time_column, trace.angle_column) == ("column 1", "column 3")
    np.testing.assert_allclose(trace.angle_deg, y, rtol=1e-15)
    t2, y2 = read_trace(path, "2", flexion_negative=True)  # a number as the CLI passes it
    assert np.array_equal(t2, trace.time_s) and np.allclose(y2, y, rtol=1e-15)


def test_no_time_column_with_a_rate_and_negative_flexion(tmp_path):
    t, y = swing()
    path = write(tmp_path / "bare.csv", "Knee (deg)\n" + "".join(f"{-float(v)!r}\n" for v in y))
    t2, y2 = read_trace(path, rate_hz=RATE_HZ, flexion_negative=True)
    np.testing.assert_allclose(t2, t, rtol=0, atol=1e-12)
    assert np.array_equal(y2, y)
    with pytest.raises(InputError, match="--rate") as err:
        read_trace(path)
    assert "Knee (deg)" in str(err.value)  # the columns there are


def test_radians_from_the_name_or_the_unit_option(tmp_path):
    t, y = swing()
    rad = np.radians(y)
    for header in ("time_s,knee_rad", "Time (s),Knee (rad)", "t,knee [rad]"):
        path = write(tmp_path / "rad.csv", header + "\n" + lines(t, rad, "{!r},{!r}"))
        trace = read_angle(path)
        assert (trace.unit, trace.unit_from) == ("rad", "column name"), header
        np.testing.assert_allclose(trace.angle_deg, y, rtol=1e-14)
    plain = write(tmp_path / "plain.csv", "time_s,knee\n" + lines(t, rad, "{!r},{!r}"))
    with pytest.warns(UserWarning, match="looks like radians"):
        read_trace(plain)  # read in deg by default: every angle within +-pi is suspicious
    t2, y2 = read_trace(plain, unit="rad")
    np.testing.assert_allclose(y2, y, rtol=1e-14)
    _, y3 = read_trace(write(tmp_path / "deg.csv", "time_s,knee_rad\n" + lines(t, y)), unit="deg")
    np.testing.assert_allclose(y3, y, rtol=1e-9)  # the option overrides the name


def test_time_in_milliseconds_and_a_chosen_time_column(tmp_path):
    t, y = swing()
    path = write(tmp_path / "ms.csv", "sample,Time [ms],knee_deg\n" + "".join(
        f"{k},{1000 * a:.6f},{float(b)!r}\n" for k, (a, b) in enumerate(zip(t, y, strict=True))))
    trace = read_angle(path)
    np.testing.assert_allclose(trace.time_s, t, rtol=0, atol=1e-9)
    by_name = read_angle(path, time_column="TIME [MS]")  # case and spaces do not matter
    assert by_name.time_column == "Time [ms]"
    samples = read_angle(path, time_column="sample", rate_hz=None)
    assert samples.time_s[-1] == t.size - 1


def test_the_stimulus_profile_reads_through_the_same_reader(tmp_path):
    path = write(tmp_path / "stim.tsv", "time_s\tstimulus\n0\t0\n0.5\t0,5\n1\t1\n")
    t, s = read_stimulus_csv(str(path))  # a decimal comma where tabs separate the columns
    assert s.tolist() == [0.0, 0.5, 1.0]
    path = write(tmp_path / "bad.tsv", "time_s\tstimulus\n0\t0\n0.5\thalf\n1\t1\n")
    with pytest.raises(InputError, match=r"bad.tsv:stimulus, line 3") as err:
        read_stimulus_csv(str(path))
    assert err.value.field == "stimulation.csv_path"
    path = write(tmp_path / "stim.csv", "Time (s);Stimulus\n0;0\n0,5;0,5\n1;1\n")
    t, s = read_stimulus_csv(str(path))
    assert t.tolist() == [0.0, 0.5, 1.0] and s.tolist() == [0.0, 0.5, 1.0]


# -- errors ---------------------------------------------------------------------------------
T = np.arange(12) * 0.1
OK = "time_s,knee_deg\n" + lines(T, 10 * T)


@pytest.mark.parametrize(("text", "kwargs", "field_end", "words"), [
    ("", {}, "", ["an empty file"]),
    ("\n# only a comment\n\n", {}, "", ["an empty file"]),
    ("time_s,knee_deg\n", {}, "", ["no data rows", "time_s, knee_deg"]),
    (OK, {"angle_column": "hip_deg"}, ":hip_deg", ["time_s, knee_deg", "column number 1 to 2"]),
    (OK, {"time_column": "clock"}, ":clock", ["time_s, knee_deg"]),
    (OK.replace("time_s", "x"), {}, ":time column", ["x, knee_deg", "--time-column", "--rate"]),
    ("time_s,hip_deg,ankle_deg\n" + lines(T, T, "{},{},1"), {}, ":angle column",
     ["hip_deg, ankle_deg", "--angle-column"]),
    (OK.replace("0.3,3\n", "0.3,nan\n"), {}, ":knee_deg, line 5", ["'nan'", "finite"]),
    (OK.replace("0.3,3\n", "NaN,3\n"), {}, ":time_s, line 5", ["'NaN'", "finite"]),
    (OK.replace("0.3,3\n", "0.3,\n"), {}, ":knee_deg, line 5", ["empty cell"]),
    (OK.replace("0.3,3\n", "0.3,three\n"), {}, ":knee_deg, line 5", ["'three'", "a number"]),
    (OK.replace("0.3,3\n", "0.2,3\n"), {}, ":time_s, line 5", ["increase", "repeats 0.2 on line 4"]),
    (OK.replace("0.3,3\n", "0.1,3\n"), {}, ":time_s, line 5", ["goes back from 0.2 on line 4"]),
    (OK.replace("0.3,3\n", "0.3,3,4\n"), {}, ", line 5", ["3 fields", "2 fields"]),
    ("time_s,knee_deg\n" + lines(T, T, "{:.2f},{:.2f}").replace(".", ","), {}, ", line 2",
     ["4 fields", "decimal commas"]),
    (OK, {"rate_hz": 100.0}, "", ["time_s", "without a time column"]),
    (OK, {"rate_hz": -1.0}, "", ["above 0 Hz"]),
    (OK, {"unit": "grad"}, "", ["deg or rad"]),
])
def test_errors_name_the_file_column_and_line(tmp_path, text, kwargs, field_end, words):
    path = write(tmp_path / "trace.csv", text)
    with pytest.raises(InputError) as err:
        read_trace(path, **kwargs)
    message = str(err.value)
    if field_end or not ({"rate_hz", "unit"} & set(kwargs)):
        assert err.value.field == f"{path}{field_end}", message
    else:
        assert "--rate" in err.value.field or "--unit" in err.value.field
    for w in words:
        assert w in message, (w, message)


@pytest.mark.parametrize(("header", "field_end", "words"), [
    ("nRows=11\nnColumns=2\ninDegrees=yes\n", ":nRows", ["12 data rows"]),
    ("nRows=12\nnColumns=3\ninDegrees=yes\n", ":nColumns", ["2 columns (time included)"]),
    ("nRows=12\ninDegrees=maybe\n", ":inDegrees", ["yes or no"]),
    ("version=1\n", ":inDegrees", ["--unit"]),  # unit unknown
])
def test_an_opensim_header_that_does_not_fit_is_an_error(tmp_path, header, field_end, words):
    path = write(tmp_path / "m.mot", "m\n" + header + "endheader\ntime\tknee_angle_r\n"
                 + lines(T, T, "{}\t{}"))
    with pytest.raises(InputError) as err:
        read_trace(path)
    assert err.value.field == f"{path}{field_end}"
    assert all(w in str(err.value) for w in words), str(err.value)
    if field_end == ":inDegrees" and "version" in header:
        assert read_trace(path, unit="deg")[1][-1] == pytest.approx(1.1)


def test_a_missing_or_binary_file(tmp_path):
    with pytest.raises(InputError, match="readable") as err:
        read_trace(tmp_path / "nope.csv")
    assert err.value.field == str(tmp_path / "nope.csv")  # the path in full
    binary = tmp_path / "trial.c3d"
    binary.write_bytes(b"\x02\x50" + bytes(600))
    with pytest.raises(InputError, match="binary"):
        read_trace(binary)
    with pytest.raises(InputError) as err:  # the scenario key, the file as its value
        read_stimulus_csv(str(tmp_path / "nope.csv"))
    assert err.value.field == "stimulation.csv_path"
    assert err.value.value == str(tmp_path / "nope.csv")


# -- the command line -----------------------------------------------------------------------
def test_limbsim_analyze_pendulum_reads_an_opensim_mot(tmp_path, capsys):
    opensim = pytest.importorskip("opensim")
    t, y = swing()
    table = opensim.TimeSeriesTable()
    table.setColumnLabels(["knee_angle_r"])
    for ti, yi in zip(t, y, strict=True):
        table.appendRow(float(ti), opensim.RowVector([-math.radians(yi)]))
    table.addTableMetaDataString("inDegrees", "no")
    path = tmp_path / "trial.mot"
    opensim.STOFileAdapter.write(table, str(path))
    assert main(["analyze", "pendulum", str(path), "--flexion-negative", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = pendulum_metrics(t, y).to_dict()
    assert got["number_of_oscillations"] == want["number_of_oscillations"] > 2
    for key in ("start_deg", "rest_deg", "relaxation_index", "damped_period_s"):
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-9), key


def test_the_reader_options_on_the_command_line(tmp_path, capsys):
    """--time-column, --angle-column (a number), --unit, --rate reach the reader; an error is one
    line naming the file and the columns there are (before fit simulates anything)."""
    t, y = swing()
    path = write(tmp_path / "g.csv", "Zeit;Hüfte;Knie\n" + "".join(
        f"{a:.2f};0;{math.radians(b):.9f}\n".replace(".", ",") for a, b in zip(t, y, strict=True)),
        encoding="cp1252")
    assert main(["analyze", "pendulum", str(path), "--time-column", "Zeit", "--angle-column", "3",
                 "--unit", "rad", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["rest_deg"] == pytest.approx(pendulum_metrics(t, y).rest_deg, abs=1e-5)
    assert main(["analyze", "pendulum", str(path), "--angle-column", "Knie", "--unit", "rad"]) == 2
    err = capsys.readouterr().err
    assert "g.csv:time column" in err and "Zeit, Hüfte, Knie" in err and "Traceback" not in err
    assert main(["fit", "pendulum", str(path), "--height", "1.72", "--mass", "70",
                 "--time-column", "Uhr"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "g.csv:Uhr" in err[0] and "Zeit, Hüfte, Knie" in err[0]
    bare = write(tmp_path / "bare.txt", "".join(f"{float(v)!r}\n" for v in y))
    assert main(["analyze", "pendulum", str(bare), "--rate", "100", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sample_rate_hz"] == pytest.approx(RATE_HZ)


def test_delimiters_that_hide_in_a_header_or_in_decimal_commas(tmp_path):
    """A ';' inside a comma file's header name does not make it semicolon-separated, and a
    headerless TSV with decimal commas is data from its first line."""
    path = write(tmp_path / "named.csv", "Time (s),Knee; flexion (deg)\n0.0,12.5\n0.1,13.0\n")
    trace = read_angle(path)
    assert trace.angle_deg.tolist() == [12.5, 13.0]
    path = write(tmp_path / "plain.tsv", "0,00\t12,5\n0,01\t13,0\n0,02\t13,5\n")
    trace = read_angle(path)
    assert trace.time_s.tolist() == [0.0, 0.01, 0.02] and trace.angle_deg[0] == 12.5


# -- C3D, written by ezc3d -------------------------------------------------------------------
def write_c3d(path, t, knee_deg, *, angle_units="deg", gap_at=None, analog_rate=1000.0):
    """A motion-capture trial as Vicon's Plug-in Gait writes it: a marker (mm) and the right
    knee's angles as a point (x = flexion), an analog channel at its own rate; the first frame
    is not 0 (the trial was cropped)."""
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE_HZ]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("RKNE", "RKneeAngles")
    n = t.size
    points = np.zeros((4, 2, n))
    points[3] = 0.0  # residuals: valid
    points[:3, 0] = [[250.0], [-80.0], [480.0]]
    points[0, 1], points[1, 1], points[2, 1] = knee_deg, 0.1 * knee_deg, -2.0
    if gap_at is not None:
        points[:3, 1, gap_at] = np.nan
    c["data"]["points"] = points
    c.add_parameter("POINT", "ANGLES", ["RKneeAngles"])
    c.add_parameter("POINT", "ANGLE_UNITS", [angle_units])
    c["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ("Gonio",)
    c["data"]["analogs"] = np.zeros((1, 1, int(round(n * analog_rate / RATE_HZ))))
    c["header"]["points"]["first_frame"] = 20
    c.write(str(path))
    return path


def test_a_c3d_trial_reads_its_knee_angle_and_time(tmp_path, capsys):
    """The knee angle of a C3D file (float32 in the file) at the point rate, time from its first
    frame; `limbsim analyze pendulum` on it gives the CSV's metrics."""
    t, y = swing()
    path = write_c3d(tmp_path / "trial.c3d", t, y)
    trace = read_angle(path, "RKneeAngles_x")
    assert trace.unit == "deg"
    np.testing.assert_allclose(trace.time_s, t + 20 / RATE_HZ, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trace.angle_deg, y, rtol=0, atol=1e-5)  # float32 storage
    assert main(["analyze", "pendulum", str(path), "--angle-column", "RKneeAngles_x",
                 "--json"]) == 0
    from_c3d = json.loads(capsys.readouterr().out)
    csv = write(tmp_path / "trial.csv", "time_s,knee_deg\n"
                + lines(trace.time_s, trace.angle_deg, fmt="{:.17g},{:.17g}"))
    assert main(["analyze", "pendulum", str(csv), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == from_c3d
    radians = read_angle(write_c3d(tmp_path / "rad.c3d", t, np.radians(y), angle_units="rad"),
                         "RKneeAngles_x")
    np.testing.assert_allclose(radians.angle_deg, y, rtol=0, atol=1e-4)


def test_a_c3d_gap_or_missing_channel_is_named(tmp_path):
    t, y = swing()
    with pytest.raises(InputError) as info:
        read_angle(write_c3d(tmp_path / "gap.c3d", t, y, gap_at=37), "RKneeAngles_x")
    assert info.value.field.endswith("gap.c3d:RKneeAngles_x, frame 58")  # first frame 20 (0-based)
    with pytest.raises(InputError) as info:
        read_angle(write_c3d(tmp_path / "t.c3d", t, y), "Gonio")
    assert "RKneeAngles_x" in info.value.allowed and "Gonio" in info.value.hint
    assert "1000 Hz" in info.value.hint
    with pytest.raises(InputError) as info:  # a marker's position is no angle
        read_angle(write_c3d(tmp_path / "t.c3d", t, y), "RKNE_x")
    assert "POINT:ANGLES (RKneeAngles_x, RKneeAngles_y, RKneeAngles_z)" in info.value.allowed
    with pytest.raises(InputError) as info:
        read_angle(write_c3d(tmp_path / "u.c3d", t, y, angle_units="grad"), "RKneeAngles_x")
    assert info.value.field.endswith("u.c3d:POINT:ANGLE_UNITS") and info.value.value == "grad"


def test_a_c3d_with_more_than_255_points_reads_them_all(tmp_path):
    """Labels past the 255th are in POINT:LABELS2 (ezc3d writes them so): every point is a
    column, none dropped."""
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE_HZ]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"M{i}" for i in range(300))
    points = np.zeros((4, 300, 20))
    points[0] = np.arange(300.0)[:, None]
    c["data"]["points"] = points
    c.write(str(tmp_path / "many.c3d"))
    trajectory = read_trajectory(tmp_path / "many.c3d")
    assert len(trajectory.columns) == 3 * 300
    np.testing.assert_array_equal(trajectory.columns["M299_x"], 299.0)
