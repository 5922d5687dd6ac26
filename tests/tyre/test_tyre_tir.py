"""The .tir reader and writer: every shared file, defaults, errors, units and the write/read round trip."""

import warnings

import numpy as np
import pytest

import tyre

LOADABLE = [
    "mfeval_samples/MagicFormula61_Parameters.tir",
    "mfeval_samples/MagicFormula62_Parameters.tir",
    "mfeval_samples/MagicFormula52_Parameters.tir",
    "mfeval_samples/FSAE_Defaults.tir",
    "mfeval_samples/PacejkaBook_Defaults.tir",
    "chrono/mf_185_80R14.tir",
    "chrono/Sedan_Pac02Tire.tir",
    "gpl-3.0_teasit/obfuscated.tir",
]
GOODYEAR = "chrono/335_65R22_5_G275MSA_60psi.tir"


def _load(path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tyre.load_tir(path, **kwargs)


def test_every_shared_file_loads_or_fails_clearly(shared):
    files = sorted((shared / "data/tyres").rglob("*.tir"))
    assert len(files) == len(LOADABLE) + 1
    for path in files:
        rel = path.relative_to(shared / "data/tyres").as_posix()
        if rel == GOODYEAR:
            with pytest.raises(ValueError, match=r"335_65R22_5.*line 55.*FITTYP = 5"):
                _load(path)
        else:
            model = _load(path)
            out = tyre.forces(model, model["FNOMIN"], 0.05, 0.05, 0.0)
            assert np.isfinite([out.fx, out.fy, out.mz]).all(), rel


def test_fittyp_versions(shared):
    d = shared / "data/tyres"
    assert _load(d / "mfeval_samples/MagicFormula61_Parameters.tir").version == 61
    assert _load(d / "mfeval_samples/MagicFormula62_Parameters.tir").fittyp == 62
    assert _load(d / "mfeval_samples/MagicFormula52_Parameters.tir").version == 52
    pac = _load(d / "chrono/Sedan_Pac02Tire.tir")  # no FITTYP, PROPERTY_FILE_FORMAT = 'PAC2002'
    assert (pac.fittyp, pac.version, pac.tyreside) == (6, 52, "LEFT")
    goodyear = _load(d / GOODYEAR, fittyp=6)
    assert goodyear.version == 52 and float(goodyear["FNOMIN"]) == 21674.0


def test_missing_coefficients_warn_by_name(shared):
    with pytest.warns(UserWarning, match=r"defaulted: .*RBX1=0"):
        model = tyre.load_tir(shared / "data/tyres/chrono/Sedan_Pac02Tire.tir")
    assert float(model["RBX1"]) == 0.0
    with pytest.warns(UserWarning) as record:  # blank values and Q_RE0 = 0 in obfuscated.tir
        model = tyre.load_tir(shared / "data/tyres/gpl-3.0_teasit/obfuscated.tir")
    messages = [str(w.message) for w in record]
    assert any("INFLPRES=97000" in m and "VERTICAL_STIFFNESS=0" in m for m in messages)
    assert any("Q_RE0 = 0 is not a free-radius ratio" in m for m in messages)
    assert float(model["INFLPRES"]) == float(model["NOMPRES"]) == 97000.0
    out = tyre.forces(model, 2750.0, 0.0, 0.0, 0.0)
    assert float(out.re) == float(model["UNLOADED_RADIUS"])  # no stiffness, no radius model: the free radius


@pytest.mark.parametrize("rel", LOADABLE)
def test_round_trip_identical(shared, tmp_path, rel):
    model = _load(shared / "data/tyres" / rel)
    again = _load(tyre.save_tir(model, tmp_path / "out.tir"))
    assert again.fittyp == model.fittyp and again.tyreside == model.tyreside
    assert set(again.params) == set(model.params)
    for key, value in model.params.items():
        assert float(again.params[key]) == float(value), key
    assert tyre.read_tir(tmp_path / "out.tir").get("SHAPE") is None  # tables kept as tables, not keys


def test_round_trip_of_replaced_coefficient(shared, tmp_path):
    model = tyre.replace(_load(shared / "data/tyres/mfeval_samples/FSAE_Defaults.tir"), LMUY=0.75, PDY1=2.9)
    again = _load(tyre.save_tir(model, tmp_path / "fit.tir"))
    assert float(again["LMUY"]) == 0.75 and float(again["PDY1"]) == 2.9


TEXT = """[UNITS]
LENGTH = 'mm'
FORCE = 'kN'
ANGLE = 'deg'
[MODEL]
FITTYP = 61 $ version
TYRESIDE = 'left'
LONGVL = 16000
[DIMENSION]
UNLOADED_RADIUS = 300
[OPERATING_CONDITIONS]
NOMPRES = 0.0002
INFLPRES =
[VERTICAL]
FNOMIN = 4.0
[INCLINATION_ANGLE_RANGE]
CAMMAX = 10
[SHAPE]
{radial width}
 1.0 0.0
 0.9 1.0
"""


def test_units_crlf_and_tables(tmp_path):
    path = tmp_path / "units.tir"
    path.write_bytes(TEXT.replace("\n", "\r\n").encode())
    with pytest.warns(UserWarning, match="missing or blank"):
        model = tyre.load_tir(path)
    assert float(model["UNLOADED_RADIUS"]) == pytest.approx(0.3)
    assert float(model["FNOMIN"]) == pytest.approx(4000.0)
    assert float(model["NOMPRES"]) == pytest.approx(2e5)  # kN/mm² -> Pa
    assert float(model["LONGVL"]) == pytest.approx(16.0)
    assert float(model["CAMMAX"]) == pytest.approx(np.deg2rad(10))
    assert model.tyreside == "LEFT"
    tir = tyre.read_tir(path)
    shape = [s for s in tir.sections if s.name == "SHAPE"][0]
    assert shape.table == ((1.0, 0.0), (0.9, 1.0)) and shape.table_header == "{radial width}"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[MODEL]\nFITTYP = 61\n[VERTICAL]\nFNOMIN = 4x\n", r"bad\.tir, line 4, key FNOMIN"),
        ("FNOMIN = 4\n", r"line 1.*before the first"),
        ("[MODEL]\nFITTYP = 61\n[SHAPE]\n1.0 abc\n", r"line 4, section \[SHAPE\]"),
        ("[MODEL]\nTYRESIDE = 'LEFT\n", r"line 2, key TYRESIDE.*unterminated"),
        ("[MODEL]\nFITTYP = 7\n", r"line 2: \[MODEL\] key FITTYP = 7 is not supported"),
        ("[MODEL]\nPROPERTY_FILE_FORMAT = 'USER'\n", "has no FITTYP"),
        ("[UNITS]\nLENGTH = 'furlong'\n[MODEL]\nFITTYP = 61\n", "LENGTH = 'furlong'"),
    ],
)
def test_malformed_files_name_file_line_and_key(tmp_path, text, match):
    path = tmp_path / "bad.tir"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match=match):
            tyre.load_tir(path)


def test_bundled_tyres_are_unchanged_copies(shared):
    from jaxlap import examples

    for path in sorted(examples.tyres.glob("*")):
        if path.suffix in (".tir", ".txt"):
            assert path.read_bytes() == (shared / "data/tyres/mfeval_samples" / path.name).read_bytes(), path.name
