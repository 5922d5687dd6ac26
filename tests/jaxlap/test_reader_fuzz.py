"""Fuzz the file readers: random cell edits, wrong types, truncation and corrupt bytes in vehicle and track
workbooks, logged-data CSVs and .tir files. A broken file must give a ValueError naming the file, never another
exception type; a blank Shape cell must never load as a shorter track.

Seeded loops (reproducible, small: well under 30 s in all).
"""

import datetime
import random
import warnings

import openpyxl
import pytest

import jaxlap
import tyre
from jaxlap import examples
from tests.jaxlap.test_track_reader import circle_log, write_log

ROUNDS = 12  # cases per reader and mutation kind
WRONG_VALUES = (None, "", "  ", "abc", "#DIV/0!", "1,5", 0, -1, -1e9, 1e308, 0.5, 3, True, datetime.date(2020, 1, 2))


def _load(loader, path):
    """Call loader(path); None on success, else the ValueError (any other exception fails the test)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            loader(path)
        except ValueError as err:
            assert str(path) in str(err), f"{path.name}: the message does not name the file: {err}"
            return err
    return None


def _corrupt_bytes(rng: random.Random, data: bytes) -> bytes:
    """Truncate, flip bytes in, or prepend garbage to a file's bytes."""
    kind = rng.choice(("truncate", "flip", "garbage"))
    if kind == "truncate":
        return data[: rng.randrange(len(data))]
    if kind == "flip":
        out = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            out[rng.randrange(len(out))] = rng.randrange(256)
        return bytes(out)
    return bytes(rng.randrange(256) for _ in range(rng.randint(1, 64))) + data


WORKBOOKS = [
    pytest.param(examples.vehicle, jaxlap.load_vehicle, id="vehicle"),
    pytest.param(examples.track, jaxlap.load_track, id="track"),
]


@pytest.mark.parametrize("source, loader", WORKBOOKS)
def test_workbook_cell_edits(tmp_path, source, loader):
    rng = random.Random(12)
    for case in range(ROUNDS):
        workbook = openpyxl.load_workbook(source)
        sheet = rng.choice(workbook.worksheets)
        row, column = rng.randint(1, sheet.max_row + 1), rng.randint(1, sheet.max_column + 1)
        value = rng.choice(WRONG_VALUES)
        sheet.cell(row, column).value = value
        path = tmp_path / f"{case}.xlsx"
        workbook.save(path)
        err = _load(loader, path)
        shape_data_cell = sheet.title == "Shape" and row > 1 and column <= 3 and row <= sheet.max_row
        if shape_data_cell and value in (None, "", "  "):
            assert err is not None, f"blank Shape cell {row},{column} loaded silently"


@pytest.mark.parametrize("source, loader", WORKBOOKS)
def test_workbook_corrupt_bytes(tmp_path, source, loader):
    rng = random.Random(13)
    data = source.read_bytes()
    for case in range(ROUNDS):
        path = tmp_path / f"{case}.xlsx"
        path.write_bytes(_corrupt_bytes(rng, data))
        _load(loader, path)


def _csv_text(tmp_path) -> str:
    return write_log(tmp_path / "base.csv", circle_log(n=60), newline="\n").read_text()


def test_csv_field_edits_and_corrupt_bytes(tmp_path):
    rng = random.Random(14)
    lines = _csv_text(tmp_path).splitlines()
    tokens = ("", "abc", "nan", "inf", "1e309", "-5", "0", "99999", "1;2", '"', "\x00")
    for case in range(3 * ROUNDS):
        edited = list(lines)
        i = rng.randrange(len(edited))
        fields = edited[i].split(",")
        kind = rng.choice(("field", "drop field", "drop line", "duplicate line"))
        if kind == "field":
            fields[rng.randrange(len(fields))] = rng.choice(tokens)
            edited[i] = ",".join(fields)
        elif kind == "drop field":
            edited[i] = ",".join(fields[:-1])
        elif kind == "drop line":
            del edited[i]
        else:
            edited.insert(i, edited[i])
        path = tmp_path / f"{case}.csv"
        path.write_text("\n".join(edited) + "\n")
        _load(jaxlap.load_track, path)
    data = "\n".join(lines).encode()
    for case in range(ROUNDS):
        path = tmp_path / f"bytes{case}.csv"
        path.write_bytes(_corrupt_bytes(rng, data))
        _load(jaxlap.load_track, path)


def test_tir_line_edits_and_corrupt_bytes(tmp_path):
    rng = random.Random(15)
    lines = examples.tyre.read_text().splitlines()
    tokens = ("", "abc", "'text'", "nan", "1e999", "-1", "0", "1D3", "'unterminated", "[", "= 3")
    for case in range(3 * ROUNDS):
        edited = list(lines)
        i = rng.randrange(len(edited))
        kind = rng.choice(("value", "drop line", "header"))
        if kind == "value" and "=" in edited[i]:
            key = edited[i].split("=", 1)[0]
            edited[i] = f"{key}= {rng.choice(tokens)}"
        elif kind == "header":
            edited[i] = rng.choice(("[", "[MODEL", "[UNKNOWN_SECTION]", "]", "{a b}", "1.0 x"))
        else:
            del edited[i]
        path = tmp_path / f"{case}.tir"
        path.write_text("\n".join(edited) + "\n")
        _load(tyre.load_tir, path)
    data = examples.tyre.read_bytes()
    for case in range(ROUNDS):
        path = tmp_path / f"bytes{case}.tir"
        path.write_bytes(_corrupt_bytes(rng, data))
        _load(tyre.load_tir, path)
