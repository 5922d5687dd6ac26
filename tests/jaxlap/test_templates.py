"""Tests of the OpenLAP-layout workbook writers."""

import dataclasses
import warnings

import numpy as np
import openpyxl
import pytest

import jaxlap
from jaxlap import TrackInfo, examples
from jaxlap._parameters import PARAMETERS
from jaxlap.io.templates import write_track_workbook, write_vehicle_workbook
from jaxlap.io.vehicle_workbook import load_vehicle


def cells(path, sheet, columns=None):
    """All non-empty rows of a sheet as value tuples (optionally only the first `columns` columns)."""
    workbook = openpyxl.load_workbook(path)
    rows = [row[:columns] for row in workbook[sheet].iter_rows(values_only=True)]
    return [row for row in rows if any(v is not None for v in row)]


def assert_same_car(a, b):
    pa, pb = jaxlap.params(a), jaxlap.params(b)
    assert set(pa) == set(pb)
    for name, value in pa.items():
        np.testing.assert_allclose(np.asarray(value), np.asarray(pb[name]), rtol=1e-12, atol=0, err_msg=name)
    assert (a.name, a.type, a.extra_rows, a.drive, a.grip_scaling) == (
        b.name,
        b.type,
        b.extra_rows,
        b.drive,
        b.grip_scaling,
    )
    assert a.speed_grid_points == b.speed_grid_points


def test_blank_vehicle_template(tmp_path):
    path = write_vehicle_workbook(tmp_path / "blank.xlsx")
    info = cells(path, "Info")
    assert info[0] == ("Category", "Description", "Value", "Unit", "Comment")
    descriptions = [row[1] for row in info]
    first_gear = descriptions.index("1st Gear Ratio")
    assert descriptions[first_gear : first_gear + 10] == [
        f"{n}{s} Gear Ratio" for n, s in zip(range(1, 11), ["st", "nd", "rd"] + ["th"] * 7, strict=True)
    ]
    four_wheel = [p.row for p in PARAMETERS if p.row and not p.openlap_row]
    assert descriptions[first_gear + 10 :] == four_wheel + ["Front Tyre File", "Rear Tyre File", "Tyre Grip Scaling"]
    assert all(row[4] for row in info[1:42]), "every parameter row has a help text"
    assert cells(path, "Torque Curve") == [("Engine Speed [rpm]", "Torque [Nm]")]
    with pytest.raises(ValueError, match=r"row 4: required parameter 'Total Mass' \(mass\) is blank"):
        load_vehicle(path)


def test_blank_vehicle_template_matches_openlap_layout(shared, tmp_path):
    path = write_vehicle_workbook(tmp_path / "blank.xlsx")
    theirs = shared / "data/openlap/OpenVEHICLE tmp.xlsx"
    assert openpyxl.load_workbook(path).sheetnames == openpyxl.load_workbook(theirs).sheetnames
    ours, openlap = cells(path, "Info", 4), cells(theirs, "Info", 4)
    # OpenLAP's rows first, in its order (it reads them by position); jaxlap's four-wheel rows follow the gears.
    assert [row[1::2] for row in ours[: len(openlap)]] == [row[1::2] for row in openlap]
    assert cells(path, "Torque Curve")[0] == cells(theirs, "Torque Curve")[0]


def test_vehicle_round_trip(tmp_path):
    car = load_vehicle(examples.vehicle)
    assert_same_car(load_vehicle(write_vehicle_workbook(tmp_path / "car.xlsx", car)), car)
    car = dataclasses.replace(car, extra_rows=(("Anti-roll Bar", "12", "N*m/deg"),))
    with pytest.warns(UserWarning, match="Anti-roll Bar"):
        assert_same_car(load_vehicle(write_vehicle_workbook(tmp_path / "extra.xlsx", car)), car)


@pytest.mark.parametrize("workbook", ["Formula 1.xlsx", "caltech-fsae/FSAE Car.xlsx"])
def test_reference_vehicle_round_trip(shared, tmp_path, workbook):
    car = load_vehicle(shared / "data/openlap" / workbook)
    copy = load_vehicle(write_vehicle_workbook(tmp_path / "car.xlsx", car))
    assert_same_car(dataclasses.replace(copy, source=car.source), car)
    ours, theirs = (
        cells(tmp_path / "car.xlsx", "Info", 4),
        cells(shared / "data/openlap" / workbook, "Info", 4),
    )
    assert [row[1] for row in ours] == [row[1] for row in theirs][: len(ours)]  # OpenLAP's positional order


TRACK_SHEETS = ["Info", "Shape", "Elevation", "Banking", "Grip Factors", "Sectors"]


def test_blank_track_template(tmp_path):
    path = write_track_workbook(tmp_path / "blank.xlsx")
    workbook = openpyxl.load_workbook(path)
    assert workbook.sheetnames == TRACK_SHEETS
    assert [row[:2] for row in cells(path, "Info")] == [
        (label, None) for label in ("Name", "Country", "City", "Type", "Configuration", "Direction", "Mirror")
    ]
    assert all(row[2] for row in cells(path, "Info")), "help text in column C"
    assert cells(path, "Shape") == [("Type", "Section Length", "Corner Radius")]
    for sheet in TRACK_SHEETS[1:]:
        assert workbook[sheet]["A1"].comment is not None, sheet
        assert workbook[sheet].max_column <= (3 if sheet == "Shape" else 2), sheet


def test_blank_track_template_matches_openlap_layout(shared, tmp_path):
    path = write_track_workbook(tmp_path / "blank.xlsx")
    theirs = shared / "data/openlap/OpenTRACK Shape Data tmp.xlsx"
    assert openpyxl.load_workbook(theirs).sheetnames == TRACK_SHEETS
    assert [row[0] for row in cells(path, "Info")] == [row[0] for row in cells(theirs, "Info")]
    for sheet in TRACK_SHEETS[1:]:
        assert cells(path, sheet)[0] == cells(theirs, sheet)[0], sheet


def test_filled_track_workbook(tmp_path):
    shape = [("Straight", 50.0, 0.0), ("Left", 1.0, 10.0), ("Left", 29.4, 10.0), ("Left", 1.0, 10.0)]
    info = TrackInfo(name="Test", country="Nowhere", config="Open")
    path = write_track_workbook(
        tmp_path / "t.xlsx", shape=shape, elevation=[(0, 1), (81.4, 2)], sectors=[(0, 1), (40, 2)], info=info
    )
    assert [row[:2] for row in cells(path, "Info")][:5] == [
        ("Name", "Test"),
        ("Country", "Nowhere"),
        ("City", None),
        ("Type", None),
        ("Configuration", "Open"),
    ]
    assert cells(path, "Shape")[1:] == shape
    assert cells(path, "Elevation")[1:] == [(0, 1), (81.4, 2)]
    assert cells(path, "Banking")[1:] == [(0, 0), (81.4, 0)]
    assert cells(path, "Grip Factors")[1:] == [(0, 1), (81.4, 1)]
    assert cells(path, "Sectors")[1:] == [(0, 1), (40, 2)]
    track = pytest.importorskip("jaxlap.io.track")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = track.load_track(path)
    assert loaded.info.name == "Test" and not loaded.closed
    assert float(loaded.length) == pytest.approx(81.4)
    assert loaded.n_sectors == 2


def test_every_info_row_has_a_readable_unit_and_help():
    for param in PARAMETERS:
        assert param.help and param.unit and param.category and param.typical_step > 0, param.name
        if param.row:
            assert param.sheet_factor > 0, param.name  # the written unit is one the reader converts
