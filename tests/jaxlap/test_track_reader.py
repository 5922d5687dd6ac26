"""OpenTRACK readers: the shape-data workbook and the logged-data CSV, their errors, and every shared
track."""

import math
import os
import re
import warnings

import numpy as np
import openpyxl
import pytest

from jaxlap.io.logged_data import moving_average, read_logged_data
from jaxlap.io.track import load_track
from jaxlap.io.track_workbook import read_track_workbook

INFO = ("Test Track", "Nowhere", "Town", "Permanent", "Closed", "Forward", "Off")


def write_workbook(
    path,
    shape,
    info=INFO,
    elevation=((0, 0), (1, 0)),
    banking=((0, 0), (1, 0)),
    grip=((0, 1), (1, 1)),
    sectors=((0, 1),),
    skip_sheet=None,
):
    """Write a shape-data workbook with the OpenTRACK layout; `shape` rows are (type, length, radius)."""
    wb = openpyxl.Workbook()
    wb.remove(wb.active)
    sheets = {
        "Info": (
            None,
            list(zip(("Name", "Country", "City", "Type", "Configuration", "Direction", "Mirror"), info)),
        ),
        "Shape": (("Type", "Section Length", "Corner Radius"), shape),
        "Elevation": (("Point [m]", "Elevation [m]"), elevation),
        "Banking": (("Point [m]", "Banking [deg]"), banking),
        "Grip Factors": (("Start Point [m]", "Grip Factor [-]"), grip),
        "Sectors": (("Start Point [m]", "Sector"), sectors),
    }
    for name, (header, rows) in sheets.items():
        if name == skip_sheet:
            continue
        ws = wb.create_sheet(name)
        if header:
            ws.append(header)
        for row in rows:
            ws.append(list(row))
    wb.save(path)
    return path


LOG_HEADER = [
    "Format,OpenTRACK,,,,,,",
    "Name,Log Test,,,,,,",
    "Country,X,,,,,,",
    "City,Y,,,,,,",
    "Type,Permanent,,,,,,",
    "Config,{config},,,,,,",
    "Direction,Forward,,,,,,",
    "Mirror,{mirror},,,,,,",
    "Export Frequency,{freq},Hz,,,,,",
    ",,,,,,,",
    "Distance,Speed,Yaw Velocity,Lateral Acceleration,Elevation,Banking,Grip Factor,Sector",
    "{units},,",
    ",,,,,,,",
]


def write_log(path, rows, units="m,km/h,deg/s,G,m,deg", config="Open", mirror="Off", freq=20, newline="\r\n"):
    """Write an OpenTRACK logged-data CSV with the given data rows (lists of 8 values)."""
    header = "\n".join(LOG_HEADER).format(config=config, mirror=mirror, freq=freq, units=units).split("\n")
    lines = header + [",".join(str(v) for v in row) for row in rows]
    path.write_bytes((newline.join(lines) + newline).encode())
    return path


def circle_log(n=200, radius=50.0, speed_kmh=72.0):
    """Rows of a constant-speed, constant-radius left-hand log (1 m apart) with a duplicate distance."""
    v = speed_kmh / 3.6
    rows = [
        [
            i,
            speed_kmh,
            math.degrees(v / radius),
            v**2 / radius / 9.81,
            100 + 0.01 * i,
            0,
            1,
            1 + (i >= n // 2),
        ]
        for i in range(n)
    ]
    return rows[:5] + [[4] + rows[4][1:]] + rows[5:]


# ---- shape-data workbook -----------------------------------------------------------------------------------


def test_workbook_contents(tmp_path):
    path = write_workbook(
        tmp_path / "t.xlsx",
        [("Straight", 100, 0), ("Left", 20, 10), ("Right", 5, 30)],
        banking=((0, 2), (125, 2)),
    )
    data = read_track_workbook(path)
    assert data.info.name == "Test Track" and data.info.config == "Closed" and data.info.mode == "shape data"
    np.testing.assert_array_equal(data.segment_type, [0, 1, -1])
    np.testing.assert_array_equal(data.length, [100, 20, 5])
    np.testing.assert_array_equal(data.radius, [math.inf, 10, 30])
    np.testing.assert_array_equal(data.banking, [[0, 2], [125, 2]])


def test_workbook_empty_point_sheets_default(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], elevation=(), banking=(), grip=(), sectors=())
    track = load_track(path, mesh_size=1.0)
    assert np.all(np.asarray(track.elevation) == 0) and np.all(np.asarray(track.mesh.grip) == 1)
    assert track.n_sectors == 1


def test_a_steep_elevation_step_is_named(tmp_path):
    # 83 m over 100 m (a typo, say 830 mm typed as 830 m elsewhere): the lap would fail far from the cause.
    path = write_workbook(tmp_path / "steep.xlsx", [("Straight", 200, 0)], elevation=((0, 0), (100, 83), (200, 83)))
    with pytest.warns(
        UserWarning,
        match=r"sheet 'Elevation': the elevation goes from 0 m at point 0 m to 83 m at point 100 m, a grade of 83 %",
    ):
        load_track(path)
    gentle = write_workbook(tmp_path / "gentle.xlsx", [("Straight", 200, 0)], elevation=((0, 0), (100, 15)))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        load_track(gentle)  # 15 %, as steep as a circuit gets
    assert not any("grade" in str(w.message) for w in record)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            {"shape": [("Straight", 10, 0), ("Wiggle", 5, 3)]},
            r"sheet 'Shape', row 3, column A \(segment Type\).*'Wiggle'",
        ),
        ({"shape": [("Left", 10, 0)]}, r"sheet 'Shape', row 2, column C \(Corner Radius \[m\]\).*radius > 0"),
        ({"shape": [("Right", 10, -5)]}, r"sheet 'Shape', row 2, column C.*radius > 0 m, got -5"),
        (
            {"shape": [("Straight", 10, 0), ("Straight", 0, 0)]},
            r"sheet 'Shape', row 3, column B \(Section Length.*> 0 m",
        ),
        ({"shape": [("Straight", -3, 0)]}, r"row 2, column B.*got -3"),
        ({"shape": []}, r"sheet 'Shape': empty Shape sheet"),
        ({"shape": [("Straight", "ten", 0)]}, r"sheet 'Shape', row 2, column B.*expected a number, got 'ten'"),
        (
            {"shape": [("Straight", 10, 0)], "elevation": ((0, 0), ("x", 1))},
            r"sheet 'Elevation', row 3, column A",
        ),
        ({"shape": [("Straight", 10, 0)], "skip_sheet": "Banking"}, r"missing sheet 'Banking'"),
        (
            {"shape": [("Straight", 10, 0)], "info": INFO[:4] + ("Loop", "Forward", "Off")},
            r"sheet 'Info', row 5 \(cell B5\), parameter Configuration: "
            r"got 'Loop', expected one of 'Closed', 'Open'",
        ),
        (
            {"shape": [("Straight", 10, 0)], "info": INFO[:5] + ("Reverse", "Off")},
            r"sheet 'Info', row 6 .*parameter Direction.*'Forward', 'Backward'",
        ),
        (
            {"shape": [("Straight", 10, 0)], "info": INFO[:6] + ("Yes",)},
            r"row 7 .*parameter Mirror.*'On', 'Off'",
        ),
        (
            {"shape": [("Straight", 10, 0)], "elevation": ((5, 0), (5, 1))},
            r"sheet 'Elevation', row 3: point 5.0 m",
        ),
        (
            {"shape": [("Straight", 10, 0)], "grip": ((0, 0),)},
            r"sheet 'Grip Factors', row 2.*grip factor within \(0, 5\]",
        ),
        (
            {"shape": [("Straight", 10, 0)], "grip": ((0, 100),)},
            r"within \(0, 5\] \(a multiplier: 0\.75 for 75 %\), got 100",
        ),
        ({"shape": [("Straight", 10, 0)], "sectors": ((0, 1.5),)}, r"sheet 'Sectors', row 2.*positive integer"),
        (
            {"shape": [("Straight", 10, 0)], "banking": ((0, 120),)},
            r"sheet 'Banking', row 2.*within \(-90, 90\), got 120",
        ),
    ],
)
def test_workbook_errors(tmp_path, kwargs, match):
    path = write_workbook(tmp_path / "bad.xlsx", **kwargs)
    with pytest.raises(ValueError, match=match) as info:
        load_track(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "row, column",
    [
        (("Straight", None, 0), r"column B \(Section Length \[m\]\)"),
        (("Left", 30, None), r"column C \(Corner Radius \[m\]\)"),
        (("Straight", 30, "  "), r"column C \(Corner Radius \[m\]\)"),
        ((None, 30, 20), r"column A \(segment Type\)"),
    ],
)
def test_blank_shape_cell_is_an_error(tmp_path, row, column):
    """OpenLAP drops such a row, which silently shortens the track (30 m of the endurance track)."""
    path = write_workbook(tmp_path / "blank.xlsx", [("Straight", 100, 0), row, ("Right", 20, 15)])
    with pytest.raises(ValueError, match=rf"blank\.xlsx: sheet 'Shape', row 3: blank {column}; fill it in or delete"):
        load_track(path)


def test_blank_point_cell_warns_and_is_dropped(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], elevation=((0, 0), (50, None), (100, 0)))
    with pytest.warns(UserWarning, match=r"sheet 'Elevation', row 3: blank column B \(Elevation \[m\]\); row ignored"):
        data = read_track_workbook(path)
    np.testing.assert_array_equal(data.elevation, [[0, 0], [100, 0]])


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"Type,Section Length,Corner Radius\nStraight,100,0\n",  # a CSV renamed .xlsx
        b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1" + bytes(600),  # an old binary .xls renamed .xlsx
        "truncated",
        "corrupt sheet",
    ],
)
def test_unreadable_workbook_is_one_line_error(tmp_path, content):
    good = write_workbook(tmp_path / "good.xlsx", [("Straight", 100, 0)]).read_bytes()
    if content == "truncated":
        content = good[: len(good) // 2]
    elif content == "corrupt sheet":
        content = _rezip(good, lambda name, data: data[: len(data) // 2] if name.endswith("sheet2.xml") else data)
    path = tmp_path / "bad.xlsx"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=r"^\S*bad\.xlsx: not a readable \.xlsx workbook \(\w+") as info:
        load_track(path)
    assert "\n" not in str(info.value)
    if os.path.isdir("/proc/self/fd"):  # the file is closed, not left open by the failed parse
        assert not [fd for fd in os.listdir("/proc/self/fd") if os.path.realpath(f"/proc/self/fd/{fd}") == str(path)]


def _rezip(data: bytes, edit) -> bytes:
    """The zip archive `data` with each member's bytes passed through edit(name, bytes)."""
    import io
    import zipfile

    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, edit(name, src.read(name)))
    return out.getvalue()


def test_no_openpyxl_notes_about_saving(tmp_path, recwarn):
    """Excel's data-validation extension makes openpyxl warn that saving would drop it; we only read values."""
    ext = (
        b'<extLst><ext uri="{CCE6A557-97BC-4b89-ADB6-D9C93CAAB3DF}" xmlns:x14="http://schemas.microsoft.com/office/'
        b'spreadsheetml/2009/9/main"><x14:dataValidations count="0"/></ext></extLst></worksheet>'
    )
    open_info = INFO[:4] + ("Open",) + INFO[5:]  # a closed straight would warn that its ends do not meet
    good = write_workbook(tmp_path / "good.xlsx", [("Straight", 100, 0)], info=open_info).read_bytes()
    path = tmp_path / "excel.xlsx"
    path.write_bytes(_rezip(good, lambda name, data: data.replace(b"</worksheet>", ext)))
    assert load_track(path).n_points == 201 and not recwarn.list


def test_log_mode_and_filter_dt_are_errors_for_a_workbook(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)])
    with pytest.raises(ValueError, match=r"t\.xlsx: log_mode 'yaw' applies to logged-data \.csv tracks only"):
        load_track(path, log_mode="yaw")
    with pytest.raises(ValueError, match=r"t\.xlsx: filter_dt 0\.2 applies to logged-data \.csv tracks only"):
        load_track(path, filter_dt=0.2)
    assert load_track(path, log_mode=None, filter_dt=None).n_points == 201


def test_straight_with_radius_warns(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 50, 0), ("Straight", 50, 200)])
    with pytest.warns(UserWarning, match=r"sheet 'Shape', row 3: Straight with Corner Radius 200.0 m"):
        track = load_track(path, mesh_size=1.0)
    assert np.all(np.asarray(track.curvature) == 0)


def test_a_corner_radius_in_another_unit_warns(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 50, 0), ("Right", 0.0126, 0.008), ("Straight", 50, 0)])
    with pytest.warns(UserWarning) as caught:
        load_track(path, mesh_size=1.0)
    notes = [str(w.message) for w in caught]
    assert any("row 3, column C (Corner Radius [m]): a radius of 0.008 m is tighter" in n for n in notes)
    assert any("misses the tightest corner" in n and "apex speed comes out unlimited by it;" in n for n in notes)


def test_a_sector_that_starts_beyond_the_end_warns(tmp_path):
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], sectors=((0, 1), (40, 2), (5000, 3)))
    with pytest.warns(UserWarning, match=r"sheet 'Sectors': sectors that start at or beyond the track's length "
                      r"L = 100 m are ignored \(sector 3 at 5000 m\)"):  # fmt: skip
        track = load_track(path, mesh_size=1.0)
    assert track.n_sectors == 2


def test_points_beyond_the_end_and_a_track_in_mm_warn(tmp_path):
    sprint = (*INFO[:4], "Open", *INFO[5:])
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], sprint, elevation=((0, 0), (50, 1), (1000, 10)))
    with pytest.warns(UserWarning, match=r"sheet 'Elevation': points beyond the track's length L = 100 m are "
                      r"ignored \(1000 m\)"):  # fmt: skip
        track = load_track(path, mesh_size=1.0)
    # OpenLAP's linear extrapolation of the points within the track (towards 1000 m it would reach 1.47 m)
    assert float(track.mesh.elevation[-1]) == pytest.approx(2.0)
    path = write_workbook(tmp_path / "mm.xlsx", [("Straight", 300e3, 0), ("Left", 60e3, 20e3)], sprint)  # in mm
    with pytest.warns(UserWarning, match=r"the track is 360 km long, longer than any circuit .*: are the section "
                      r"lengths and corner radii in metres\?"):  # fmt: skip
        load_track(path, mesh_size=100.0)


def test_unsupported_suffix(tmp_path):
    with pytest.raises(ValueError, match=r"unsupported track file suffix '.txt'"):
        load_track(tmp_path / "track.txt")


# ---- logged-data CSV ---------------------------------------------------------------------------------------


def test_moving_average_matches_matlab_smooth():
    y = np.array([1.0, 4.0, 2.0, 8.0, 5.0, 7.0, 3.0])
    # MATLAB smooth(y, 5): windows of 1, 3, 5, 5, 5, 3, 1 points.
    expected = [1.0, 7 / 3, 4.0, 26 / 5, 5.0, 5.0, 3.0]
    np.testing.assert_allclose(moving_average(y, 5), expected, rtol=1e-15)
    np.testing.assert_allclose(moving_average(y, 6), expected, rtol=1e-15)  # even span -> 5
    np.testing.assert_array_equal(moving_average(y, 2), y)
    np.testing.assert_allclose(moving_average(y, 99), [1.0, 7 / 3, 4.0, 30 / 7, 5.0, 5.0, 3.0], rtol=1e-15)


@pytest.mark.parametrize("newline", ["\r\n", "\n"])
@pytest.mark.parametrize("log_mode", ["speed & latacc", "speed & yaw"])
def test_logged_circle(tmp_path, newline, log_mode):
    path = write_log(tmp_path / "log.csv", circle_log(), newline=newline)
    log = read_logged_data(path, log_mode=log_mode)
    np.testing.assert_array_equal(log.distance, np.arange(200.0))  # duplicate distance 4 dropped
    np.testing.assert_allclose(log.curvature, 1 / 50.0, rtol=1e-12)
    np.testing.assert_allclose(log.elevation, 100 + 0.01 * np.arange(200), rtol=1e-12)
    track = load_track(path, mesh_size=1.0, log_mode=log_mode)
    assert track.n_points == 200 and track.info.mode == "logged data" and not track.closed
    assert (track.info.log_mode, track.info.filter_dt) == (log_mode.split()[-1], 0.1)
    np.testing.assert_allclose(np.asarray(track.curvature), 1 / 50.0, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(track.mesh.inclination), math.atan(0.01), rtol=1e-9)
    assert track.n_sectors == 2


def test_log_mode_spellings(tmp_path):
    path = write_log(tmp_path / "log.csv", circle_log())
    for short, openlap in (("latacc", "speed & latacc"), ("yaw", "speed & yaw"), ("YAW", "speed & yaw")):
        np.testing.assert_array_equal(
            read_logged_data(path, log_mode=short).curvature, read_logged_data(path, log_mode=openlap).curvature
        )
    np.testing.assert_array_equal(read_logged_data(path).curvature, read_logged_data(path, "latacc").curvature)


def test_latin1_csv_reads(tmp_path):
    """A CSV saved by Excel in a Windows code page (not UTF-8) still reads."""
    path = write_log(tmp_path / "log.csv", circle_log())
    path.write_bytes(path.read_bytes().replace(b"Log Test", "Autódromo".encode("latin-1")))
    assert read_logged_data(path).info.name == "Autódromo"


def test_a_steep_logged_grade_is_named(tmp_path):
    # A 3.5 m altitude step in one sample (GPS) climbs 36 % over the 10 m baseline; the 1 % climb stays silent.
    rows = circle_log()
    for row in rows[101:]:
        row[4] += 3.5
    with pytest.warns(UserWarning, match=r"log\.csv, lines \d+\.\.\d+: the smoothed elevation has a grade of 36 % over "
                      r"10 m from distance 91 m \(roads stay within about 20 %\): GPS altitude steps"):  # fmt: skip
        read_logged_data(write_log(tmp_path / "log.csv", rows))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_logged_data(write_log(tmp_path / "calm.csv", circle_log()))


def test_sectors_out_of_order_are_named(tmp_path):
    # Logged: sectors start at 1 and step up by one; a workbook sector that holds no mesh point is named too.
    for first, second, match in ((2, 3, "line 14, column 8 .*sector 2 on the first line"),
                                 (1, 3, "line 115, column 8 .*sector 3 after sector 1")):  # fmt: skip
        rows = circle_log()
        for i, row in enumerate(rows):
            row[7] = first if i < 101 else second
        with pytest.raises(ValueError, match=match + r"; sectors are numbered 1, 2, 3, ... in order"):
            read_logged_data(write_log(tmp_path / "log.csv", rows))
    rows = circle_log()
    rows[50][6] = 7.5
    with pytest.raises(ValueError, match=r"column 7 \(grip factor\): expected a value within \(0, 5\] .*, got 7\.5"):
        read_logged_data(write_log(tmp_path / "log.csv", rows))
    # A workbook's sectors follow the same rule, by row.
    for sectors, match in ((((0, 2), (40, 3)), r"row 2, column B \(Sector\): sector 2 in the first row"),
                           (((0, 1), (40, 3)), r"row 3, column B \(Sector\): sector 3 after sector 1")):  # fmt: skip
        path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], sectors=sectors)
        with pytest.raises(ValueError, match=r"t\.xlsx: sheet 'Sectors', " + match + "; sectors are numbered 1, 2"):
            load_track(path, mesh_size=1.0)
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], sectors=((0, 1), (40.2, 2), (40.5, 3)))
    with pytest.raises(ValueError, match=r"t\.xlsx: sector\(s\) 2 of 1\.\.3 hold no mesh point"):
        load_track(path, mesh_size=1.0)


def test_a_ninth_value_and_semicolons_are_named(tmp_path):
    rows = circle_log()
    rows[20] = rows[20] + ["1"]  # "1,1" typed in the grip cell shifts every later value
    with pytest.raises(ValueError, match=r"log\.csv, line 34: 9 values, expected 8 \(a comma inside a value"):
        read_logged_data(write_log(tmp_path / "log.csv", rows))
    path = write_log(tmp_path / "semi.csv", circle_log())
    path.write_text(path.read_text().replace(",", ";"))
    with pytest.raises(ValueError, match=r"semi\.csv, line 1: semicolon-separated"):
        read_logged_data(path)


def test_units_the_data_contradict_are_named(tmp_path):
    # The circle at 72 km/h, 1 m per sample at 20 Hz: its channels agree, so it reads in silence.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_logged_data(write_log(tmp_path / "good.csv", circle_log()))
    # km/h data labelled m/s: the distance runs 1/3.6 of the speed's, and ay is 1/3.6 of v x yaw rate.
    with pytest.warns(UserWarning) as record:
        read_logged_data(write_log(tmp_path / "ms.csv", circle_log(), units="m,m/s,deg/s,G,m,deg"))
    notes = [str(w.message) for w in record]
    speed_note = r"the logged distance runs 0\.27\d times the distance the logged speed covers at the Export Frequency"
    assert any(re.search(speed_note + r" of 20 Hz: check the speed unit \(line 12, column 2\)", n) for n in notes)
    assert any("the lateral acceleration is 0.278 times speed x yaw rate" in n for n in notes)
    # G labelled m/s^2, and a wrong Export Frequency
    with pytest.warns(UserWarning, match=r"the lateral acceleration is 0\.102 times speed x yaw rate"):
        read_logged_data(write_log(tmp_path / "g.csv", circle_log(), units="m,km/h,deg/s,m/s/s,m,deg"))
    with pytest.warns(UserWarning, match=r"the logged distance runs 0\.497 times .* Export Frequency of 10 Hz"):
        read_logged_data(write_log(tmp_path / "f.csv", circle_log(), freq=10))


def test_a_filter_longer_than_the_log_is_an_error(tmp_path):
    path = write_log(tmp_path / "log.csv", circle_log())
    with pytest.raises(
        ValueError, match=r"log\.csv: filter_dt 500 s spans 10000 samples at 20 Hz, more than the log's 200"
    ):
        read_logged_data(path, filter_dt=500.0)


def test_logged_units_and_mirror(tmp_path):
    v = 20.0
    rows = [
        [i / 1000, v * 3600 / 1609.344, v / 50 * 60 / (2 * math.pi), v**2 / 50 / 0.3048, 0, 0.1, 1, 1]
        for i in range(100)
    ]
    path = write_log(tmp_path / "log.csv", rows, units="km,mph,rpm,ft/s/s,ft,rad", mirror="On")
    for mode in ("speed & latacc", "speed & yaw"):
        log = read_logged_data(path, log_mode=mode)
        np.testing.assert_allclose(log.distance[-1], 99.0, rtol=1e-12)
        np.testing.assert_allclose(log.curvature, -1 / 50.0, rtol=1e-9)
        np.testing.assert_allclose(log.banking, 0.1, rtol=1e-12)


def test_logged_smoothing_span(tmp_path):
    rows = circle_log()
    rows[100][3] *= 2  # a spike in lateral acceleration
    path = write_log(tmp_path / "log.csv", rows, freq=50)  # span round(50 * 0.1) = 5
    log = read_logged_data(path)
    raw = np.full(200, 1 / 50.0)
    raw[99] *= 2  # row 100 is distance 99 once the duplicate distance is dropped
    np.testing.assert_allclose(log.curvature, moving_average(moving_average(raw, 5), 5), rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            {"units": "m,km/h,furlong/s,G,m,deg"},
            r"line 12, column 3 \(yaw velocity\): unknown unit 'furlong/s'; "
            r"accepted units: rad/s, deg/s, rpm, rps",
        ),
        (
            {"units": "yd,km/h,deg/s,G,m,deg"},
            r"line 12, column 1 \(distance\).*accepted units: m, km, miles, ft",
        ),
        ({"units": "m,km/h,deg/s,G,m,grad"}, r"column 6 \(banking\): unknown unit 'grad'"),
        ({"config": "Loop"}, r"line 6, field 2 \(Config\): got 'Loop'"),
        ({"mirror": "Maybe"}, r"line 8, field 2 \(Mirror\)"),
        ({"freq": "fast"}, r"line 9, field 2 \(Export Frequency\)"),
    ],
)
def test_logged_header_errors(tmp_path, kwargs, match):
    path = write_log(tmp_path / "bad.csv", circle_log(), **kwargs)
    with pytest.raises(ValueError, match=match) as info:
        load_track(path)
    assert str(path) in str(info.value)


def test_logged_data_errors(tmp_path):
    rows = circle_log()
    short = write_log(tmp_path / "short.csv", rows[:10] + [[10, 72, 1, 0.1]] + rows[11:])
    with pytest.raises(ValueError, match=r"short.csv, line 24: expected 8 columns, found 4"):
        load_track(short)
    text = write_log(tmp_path / "text.csv", rows[:3] + [[3, "fast", 1, 0.1, 0, 0, 1, 1]])
    with pytest.raises(ValueError, match=r"text.csv, line 17, column 2 \(speed\): expected a number, got 'fast'"):
        load_track(text)
    empty = write_log(tmp_path / "empty.csv", [])
    with pytest.raises(ValueError, match=r"no data lines"):
        load_track(empty)
    with pytest.raises(ValueError, match=r"log_mode must be one of"):
        load_track(write_log(tmp_path / "ok.csv", rows), log_mode="speed only")


@pytest.mark.parametrize(
    "row, column, value, match",
    [
        (50, 0, 99999, r"line 64, column 1 \(distance\): the distance jumps from 48 m to 99999 m in one sample"),
        (200, 0, 99999, r"line 214, column 1 \(distance\): the distance jumps from 198 m to 99999 m"),
        (80, 0, 20, r"line 94, column 1 \(distance\): 20 m is less than 78 m on line 93; .* must not decrease"),
        (30, 4, "nan", r"line 44, column 5 \(elevation\): expected a number, got 'nan'"),
        (7, 1, "inf", r"line 21, column 2 \(speed\): expected a number, got 'inf'"),
        (7, 1, -5, r"line 21, column 2 \(speed\): expected a speed >= 0, got -1\.38889 m/s \(a logged speed has no"),
    ],
)
def test_logged_distance_and_value_errors_name_the_line(tmp_path, row, column, value, match):
    """The issue's typo (one sample at 99,999 m) gave a 2,468.7 s lap; NaN gave no line number."""
    rows = circle_log()  # line 14 + i holds row i, at distance i - 1 from row 6 on (rows 4, 5: 4 m)
    rows[row][column] = value
    path = write_log(tmp_path / "log.csv", rows)
    with pytest.raises(ValueError, match=match) as info:
        load_track(path)
    assert str(path) in str(info.value)


def test_a_file_without_the_opentrack_header_says_so(tmp_path):
    path = write_log(tmp_path / "log.csv", circle_log())
    lines = path.read_text().splitlines()
    (tmp_path / "plain.csv").write_text("\n".join(lines[10:]) + "\n")  # channel names, units, then data
    with pytest.raises(ValueError, match=r"plain\.csv, line 6, field 2 \(Config\): .*\. Line 1 is not "
                       r"'Format,OpenTRACK': is this an OpenTRACK logged-data CSV"):  # fmt: skip
        read_logged_data(tmp_path / "plain.csv")
    with pytest.raises(ValueError, match=r"line 6, field 2 \(Config\): got 'Loop'[^.]*$"):  # no hint: a real header
        read_logged_data(write_log(tmp_path / "loop.csv", circle_log(), config="Loop"))


def test_data_on_line_13_warns_and_other_acceleration_units_read(tmp_path):
    path = write_log(tmp_path / "log.csv", circle_log())
    lines = path.read_text().splitlines()
    del lines[12]  # no "Paste data under this line" row: the first sample sits on line 13
    (tmp_path / "short.csv").write_text("\n".join(lines) + "\n")
    with pytest.warns(UserWarning, match=r"short\.csv, line 13: a row of numbers where OpenTRACK's header has"):
        short = read_logged_data(tmp_path / "short.csv")
    assert short.distance.shape[0] == read_logged_data(path).distance.shape[0] - 1
    rows = [[*row[:3], row[3] * 9.81, *row[4:]] for row in circle_log()]
    for unit in ("m/s/s", "m/s^2", "m/s²"):
        log = read_logged_data(write_log(tmp_path / "si.csv", rows, units=f"m,kph,deg/s,{unit},m,deg"))
        np.testing.assert_allclose(log.curvature, read_logged_data(path).curvature, rtol=1e-12)


def test_single_distance_log_names_the_file(tmp_path):
    path = write_log(tmp_path / "log.csv", circle_log()[:1])
    with pytest.raises(ValueError, match=r"log\.csv: the logged distance covers 0 m"):
        load_track(path)


def test_logged_shared_distance_steps_are_plausible(tmp_path):
    """Duplicate distances are dropped (as OpenLAP does); a step of 3 x speed / frequency + 10 m is still plausible."""
    rows = circle_log()  # 20 m/s at 10 Hz: 2 m per sample, steps of 1 m
    rows = rows[:100] + [[r[0] + 15] + r[1:] for r in rows[100:]]  # one 16 m step = 3 * 2 m + 10 m
    assert read_logged_data(write_log(tmp_path / "log.csv", rows, freq=10)).distance[-1] == 214.0


@pytest.mark.parametrize(
    "content, match",
    [
        (b"", r"empty\.csv: expected a 13-line header, the file has 0 lines"),
        (b"PK\x03\x04\x00\x14\x00\x06\x00binary", r"empty\.csv: not a readable \.csv text file \(binary data\)"),
        (bytes(range(128, 256)) * 20, r"empty\.csv: expected a 13-line header"),
    ],
)
def test_empty_and_binary_csv_name_the_file(tmp_path, content, match):
    path = tmp_path / "empty.csv"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=match):
        load_track(path)


# ---- shared OpenLAP files ----------------------------------------------------------------------------------

SHARED_TRACKS = [
    "Spa-Francorchamps.xlsx",
    "Autodromo Nazionale Monza.xlsx",
    "Donington Park.xlsx",
    "Indianapolis Motor Speedway.xlsx",
    "FSAE Skidpad.xlsx",
    "caltech-fsae/2019_Endurance.xlsx",
]


@pytest.mark.parametrize("name", SHARED_TRACKS)
def test_shared_shape_tracks_load(shared, name):
    track = load_track(shared / "data/openlap" / name)
    assert track.closed and track.n_points > 100
    assert np.all(np.isfinite(np.asarray(track.curvature)))
    np.testing.assert_allclose([track.x[-1], track.y[-1]], [track.x[0], track.y[0]], atol=1e-6)


@pytest.mark.parametrize("name", ["Formula 1.xlsx", "OpenVEHICLE tmp.xlsx"])
def test_shared_vehicle_workbooks_rejected(shared, name):
    with pytest.raises(ValueError, match=r"a vehicle workbook \(sheet 'Torque Curve', no sheet 'Shape'\), not a track"):
        load_track(shared / "data/openlap" / name)


def test_a_blank_info_choice_says_blank(tmp_path):
    blank = (*INFO[:4], None, *INFO[5:])
    path = write_workbook(tmp_path / "t.xlsx", [("Straight", 100, 0)], blank)
    with pytest.raises(ValueError, match=r"parameter Configuration: got a blank cell, expected one of 'Closed'"):
        load_track(path)


def test_shared_blank_templates_rejected(shared):
    # The blank shape template has three sample Shape rows, but its Info cells hold the instructions.
    with pytest.raises(ValueError, match=r"sheet 'Info', row 5 \(cell B5\), parameter Configuration"):
        load_track(shared / "data/openlap/OpenTRACK Shape Data tmp.xlsx")
    with pytest.raises(ValueError, match=r"line 6, field 2 \(Config\): got 'Type Here'"):
        load_track(shared / "data/openlap/OpenTRACK Logged Data tmp.csv")


@pytest.mark.parametrize("log_mode", ["speed & latacc", "speed & yaw"])
def test_shared_logged_tracks_load(shared, log_mode):
    ricard = load_track(shared / "data/openlap/Paul Ricard Data.csv", log_mode=log_mode)
    assert ricard.closed and ricard.info.name == "Paul Ricard"
    assert float(ricard.length) == 5762.0 and ricard.n_points == 11525
    np.testing.assert_allclose([ricard.x[-1], ricard.y[-1]], [ricard.x[0], ricard.y[0]], atol=1e-6)
    # The hill climb's GPS altitude rises 6 m over 10 m in a hairpin, about 2.1 km up the road; and its distance
    # runs twice what its speed covers at its Export Frequency of 20 Hz (10 Hz data?).
    with pytest.warns(
        UserWarning, match=r"Portaria Data\.csv, lines 821\.\.831: the smoothed elevation has a grade of 63 %"
    ):
        portaria = load_track(shared / "data/openlap/Portaria Data.csv", log_mode=log_mode)
    assert not portaria.closed and portaria.info.mirror == "On"
    np.testing.assert_allclose(float(portaria.length), 3008.0, rtol=1e-12)  # km -> m
    elevation = np.asarray(portaria.elevation)
    assert elevation[0] == pytest.approx(379, abs=1) and elevation[-1] == pytest.approx(551, abs=2)
    for track in (ricard, portaria):
        assert np.all(np.isfinite(np.asarray(track.curvature)))
