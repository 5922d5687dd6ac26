"""The .tir reader and writer: every shared file, defaults, errors, units and the write/read round trip."""

import dataclasses
import warnings

import numpy as np
import pytest

import tyre
from jaxlap import examples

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


@pytest.mark.parametrize("side", ["LEFT", "RIGHT", "UNKNOWN"])
def test_a_saved_tyre_is_the_same_tyre_on_each_wheel_of_a_car(tmp_path, side):
    # MF 6.1's shifts make the tyre asymmetric. A mirrored model is written as the tyre it mirrors, labelled so
    # that the car's right-hand tyre (`tyre.right_hand`, which `without_labels` applies) is the same.
    from jaxlap import examples

    measured = tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")
    measured = dataclasses.replace(measured, tyreside=side)
    args = (3000.0, 0.02, 0.08, 0.03)
    for model in (measured, tyre.mirror(measured)):
        back = tyre.load_tir(tyre.save_tir(model, tmp_path / "out.tir"))
        assert not back.mirrored
        a, b = (tyre.forces(tyre.without_labels(m), *args) for m in (model, back))
        np.testing.assert_array_equal([a.fy, a.mz, a.fx], [b.fy, b.mz, b.fx])
    assert back.tyreside == {"LEFT": "LEFT", "RIGHT": "RIGHT", "UNKNOWN": "LEFT"}[side]
    assert f"TYRESIDE                 = '{back.tyreside}'" in (tmp_path / "out.tir").read_text()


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
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.6
PDX1 = 1.4
PKX1 = 30
[LATERAL_COEFFICIENTS]
PCY1 = 1.4
PDY1 = 1.3
PKY1 = -20
PKY2 = 1.5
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


CORE = dict(
    FNOMIN=("VERTICAL", 1100.0),
    UNLOADED_RADIUS=("DIMENSION", 0.2),
    NOMPRES=("OPERATING_CONDITIONS", 83e3),
    PCX1=("LONGITUDINAL_COEFFICIENTS", 1.6),
    PDX1=("LONGITUDINAL_COEFFICIENTS", 1.4),
    PKX1=("LONGITUDINAL_COEFFICIENTS", 30.0),
    PCY1=("LATERAL_COEFFICIENTS", 1.4),
    PDY1=("LATERAL_COEFFICIENTS", 1.3),
    PKY1=("LATERAL_COEFFICIENTS", -20.0),
    PKY2=("LATERAL_COEFFICIENTS", 1.5),
)


def _core_file(fittyp=61, drop=(), blank=()):
    """A minimal .tir with the core coefficients, some dropped or written blank."""
    sections: dict[str, list[str]] = {"MODEL": [f"FITTYP = {fittyp}"]}
    for key, (section, value) in CORE.items():
        if key not in drop:
            sections.setdefault(section, []).append(f"{key} = " + ("" if key in blank else repr(value)))
    return "".join(f"[{name}]\n" + "".join(line + "\n" for line in lines) for name, lines in sections.items())


@pytest.mark.parametrize("written, side", [("' left '", "LEFT"), ("'Right'", "RIGHT"), ("'SYMMETRIC'", "SYMMETRIC")])
def test_tyreside_is_read_trimmed_in_upper_case(tmp_path, written, side):
    path = tmp_path / "side.tir"
    path.write_text(_core_file().replace("[MODEL]\n", f"[MODEL]\nTYRESIDE = {written}\n"))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        assert tyre.load_tir(path).tyreside == side
    assert not [w for w in record if "TYRESIDE" in str(w.message)]  # a label MF-Tyre files use


def test_tested_ranges_are_in_si_units_and_none_where_not_given(tmp_path):
    # A kN file: its FZMAX of 2 is 2000 N and its pressures in kN/m^2 are kPa (the file's raw numbers are not SI).
    text = _core_file().replace("FNOMIN = 1100.0", "FNOMIN = 1.1").replace("NOMPRES = 83000.0", "NOMPRES = 83.0")
    text = "[UNITS]\nFORCE = 'kN'\n" + text + "[VERTICAL_FORCE_RANGE]\nFZMAX = 2\n"
    text += "[INFLATION_PRESSURE_RANGE]\nPRESMIN = 50\nPRESMAX = 150\n"
    path = tmp_path / "kn.tir"
    path.write_text(text)
    model = _load(path)
    assert float(model["FNOMIN"]) == pytest.approx(1100.0)
    assert tyre.tested_range(model, "FZ", "VERTICAL_FORCE_RANGE") == (None, pytest.approx(2000.0))  # FZMIN defaulted
    assert tyre.tested_range(model, "PRES", "INFLATION_PRESSURE_RANGE") == (pytest.approx(50e3), pytest.approx(150e3))
    assert tyre.tested_range(model, "ALP", "SLIP_ANGLE_RANGE") == (None, None)


def test_an_unknown_tyreside_says_what_a_car_makes_of_it(tmp_path):
    path = tmp_path / "side.tir"
    path.write_text(_core_file().replace("[MODEL]\n", "[MODEL]\nTYRESIDE = 'L'\n"))
    with pytest.warns(UserWarning, match=r"side.tir: \[MODEL\] key TYRESIDE = 'L' is none of LEFT, RIGHT.*right-hand"):
        model = tyre.load_tir(path)
    assert tyre.right_hand(model) is model


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[MODEL]\nFITTYP = 61\n[VERTICAL]\nFNOMIN = 4x\n", r"bad\.tir, line 4, key FNOMIN"),
        ("FNOMIN = 4\n", r"line 1.*before the first"),
        ("[MODEL]\nFITTYP = 61\n[SHAPE]\n1.0 abc\n", r"line 4, section \[SHAPE\]"),
        ("[MODEL]\nTYRESIDE = 'LEFT\n", r"line 2, key TYRESIDE.*unterminated"),
        ("[MODEL]\nFITTYP = 7\n", r"line 2: \[MODEL\] key FITTYP = 7 is not supported"),
        ("[MODEL]\nPROPERTY_FILE_FORMAT = 'USER'\n", "has no FITTYP"),
        ("\n! only a comment\n", r"bad\.tir: no \[SECTION\] with KEY = value lines: an empty file"),
        ("[UNITS]\nLENGTH = 'furlong'\n[MODEL]\nFITTYP = 61\n", "LENGTH = 'furlong'"),
        (b"PK\x03\x04\x00\x00binary\x00zip", r"bad\.tir: not a readable \.tir file \(binary data"),
        (bytes(range(128, 256)) * 8, r"bad\.tir, line 1: '.{60}\.\.\.' appears before the first \[SECTION\]"),
        (_core_file().replace("PDY1 = 1.3", "PDY1 = nan").encode(), r"bad\.tir, line \d+, key PDY1.*not a finite"),
        (
            _core_file().replace("UNLOADED_RADIUS = 0.2", "UNLOADED_RADIUS = -0.2").encode(),
            "UNLOADED_RADIUS must be > 0",
        ),
        (  # kPa written in a file that holds Pa
            _core_file().replace("NOMPRES = 83000.0", "NOMPRES = 83").encode(),
            r"key NOMPRES = 83 Pa is not a tyre pressure \(expected 10 to 1000 kPa.*kPa, bar or psi\?",
        ),
        (
            _core_file().replace("NOMPRES = 83000.0", "NOMPRES = 83000.0\nINFLPRES = 12").encode(),
            "key INFLPRES = 12 Pa is not a tyre pressure",
        ),
        (  # a percentage for a friction multiplier
            _core_file() + "[SCALING_COEFFICIENTS]\nLMUY = 75\n",
            r"\[SCALING_COEFFICIENTS\] key LMUY = 75 is not a friction multiplier \(expected within \(0, 5\]",
        ),
    ],
)
def test_malformed_files_name_file_line_and_key(tmp_path, text, match):
    path = tmp_path / "bad.tir"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match=match):
            tyre.load_tir(path)


def test_a_repeated_key_and_a_bad_replacement_are_named(tmp_path):
    path = tmp_path / "twice.tir"
    path.write_text(_core_file().replace("PDY1 = 1.3", "PDY1 = 1.3\nPDY1 = 1.5"))
    with pytest.warns(UserWarning, match=r"twice\.tir: key PDY1 is given more than once .* the first, 1\.3"):
        model = tyre.load_tir(path)
    assert float(model["PDY1"]) == 1.3
    for bad in ("abc", float("nan"), "3"):  # text is no number, even where it reads as one
        with pytest.raises(ValueError, match="coefficient PDY1 must be a finite number"):
            tyre.replace(model, PDY1=bad)


def test_pressures_shapes_and_names_are_checked_where_given():
    # The MF 6.1 sample's pressure terms flip Fy at 83 "Pa": a kPa (or bar, psi) figure is an error, not a force.
    model = tyre.load_tir(examples.tyres / "MagicFormula61_Parameters.tir")
    for call in (
        lambda: tyre.forces(model, 4000.0, 0.0, 0.1, 0.0, pressure=83.0),
        lambda: tyre.lateral_force(model, 4000.0, 0.1, 0.0, pressure=2.2),
    ):
        with pytest.raises(ValueError, match=r"pressure .* Pa is not a tyre pressure \(expected 10 to 1000 kPa"):
            call()
    with pytest.raises(ValueError, match=r"coefficient INFLPRES = 2\.2 Pa is not a tyre pressure"):
        tyre.replace(model, INFLPRES=2.2)
    assert float(tyre.replace(model, INFLPRES=2.2e5)["INFLPRES"]) == 2.2e5
    with pytest.raises(
        ValueError, match=r"tyre\.forces: the inputs' shapes do not broadcast .*: fz \(3,\), kappa \(2,\)"
    ):
        tyre.forces(model, np.full(3, 800.0), np.zeros(2), 0.05, 0.0)
    assert "fzmax" in model and "FZMAX" in model and "NOPE" not in model and 3 not in model
    # Degrees given for radians: a 5 "rad" slip angle, a -2 "rad" inclination (its Fy flipped sign).
    with pytest.raises(ValueError, match=r"tyre\.forces: alpha 5 rad \(286\.5 deg\) is beyond 90 deg: angles are in"):
        tyre.forces(model, 800.0, 0.0, 5.0, 0.0)
    with pytest.raises(ValueError, match=r"tyre\.lateral_force: gamma -2 rad .* beyond 20 deg.*-2 deg is -0\.03491"):
        tyre.lateral_force(model, 800.0, 0.05, -2.0)
    # kN given for N: a warning (small loads are physical), none for a sweep from 0 or a wheel off the ground.
    with pytest.warns(UserWarning, match=r"tyre\.lateral_force: the largest load fz, 1\.5 N, is below 1% of .*1500 N"):
        tyre.lateral_force(model, 1.5, 0.05, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tyre.forces(model, np.linspace(0.0, 3000.0, 4), 0.0, 0.05, 0.0)
        tyre.forces(model, 0.0, 0.0, 0.05, 0.0)
    # A slip ratio in percent warns (a wheel can spin); a NaN or an infinite input is an error naming it.
    with pytest.warns(UserWarning, match=r"tyre\.forces: slip ratio kappa 10 is beyond \+-2: .* 10 % is 0\.1"):
        tyre.forces(model, 800.0, 10.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"tyre\.forces: fz must be finite, got nan"):
        tyre.forces(model, np.nan, 0.0, 0.05, 0.0)
    with pytest.raises(ValueError, match=r"tyre\.lateral_force: alpha must be finite, got inf \(element 1 of 2\)"):
        tyre.lateral_force(model, 800.0, np.array([0.05, np.inf]), 0.0)
    listed = tyre.forces(model, [800.0, 900.0], 0.0, 0.05, 0.0).fy  # a list is an array
    np.testing.assert_array_equal(listed, tyre.forces(model, np.array([800.0, 900.0]), 0.0, 0.05, 0.0).fy)


def test_a_load_or_radius_in_another_unit_is_named(tmp_path):
    path = tmp_path / "kn.tir"
    path.write_text(_core_file().replace("FNOMIN = 1100.0", "FNOMIN = 1.1").replace("RADIUS = 0.2", "RADIUS = 200"))
    with pytest.warns(UserWarning) as record:
        tyre.load_tir(path)
    notes = [str(w.message) for w in record]
    assert any("[VERTICAL] key FNOMIN = 1.1 N is outside 100..100000 N, the usual span of tyres" in n for n in notes)
    assert any("[DIMENSION] key UNLOADED_RADIUS = 200 m is outside 0.1..2 m" in n for n in notes)


def test_a_positive_cornering_stiffness_is_named(tmp_path):
    path = tmp_path / "sae.tir"
    path.write_text(_core_file().replace("PKY1 = -20.0", "PKY1 = 20.0"))
    with pytest.warns(UserWarning, match=r"sae\.tir: the cornering stiffness at FNOMIN is not negative.*SAE"):
        tyre.load_tir(path)


def test_replace_checks_as_a_file_is_checked(tmp_path):
    """`tyre.replace` (and so `with_params`) names what `load_tir` names: a unit mistake, an SAE sign; FNOMIN of 0
    is an error (every force divides by it)."""
    path = tmp_path / "ok.tir"
    path.write_text(_core_file())
    model = tyre.load_tir(path)
    with pytest.warns(UserWarning, match=r"ok\.tir: coefficient FNOMIN = 1\.1 N is outside 100\.\.100000 N"):
        tyre.replace(model, FNOMIN=1.1)
    with pytest.warns(UserWarning, match=r"ok\.tir: coefficient UNLOADED_RADIUS = 260 m is outside 0\.1\.\.2 m"):
        tyre.replace(model, UNLOADED_RADIUS=260.0)
    with pytest.warns(UserWarning, match=r"ok\.tir: the cornering stiffness at FNOMIN is not negative"):
        tyre.replace(model, PKY1=20.0)
    with pytest.raises(ValueError, match=r"ok\.tir: coefficient FNOMIN = 0 must be > 0 N"):
        tyre.replace(model, FNOMIN=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tyre.replace(model, FNOMIN=1500.0, PKY1=-25.0, LMUY=0.9)


def test_core_file_loads_with_neutral_defaults(tmp_path):
    path = tmp_path / "core.tir"
    path.write_text(_core_file())
    with pytest.warns(UserWarning, match=r"defaulted: .*LMUY=1.*RBX1=0"):
        model = tyre.load_tir(path)
    assert float(model["INFLPRES"]) == 83e3 and float(model["PKY4"]) == 2.0 and float(model["Q_RE0"]) == 1.0
    out = tyre.forces(model, 1100.0, 0.0, 0.05, 0.0)
    assert float(out.fy) < -100.0 and float(out.muy) == pytest.approx(1.3)
    assert set(tyre.REQUIRED[61]) == set(CORE) and set(tyre.REQUIRED[52]) == set(CORE) - {"NOMPRES"}


@pytest.mark.parametrize("key", ["PDY1", "FNOMIN", "UNLOADED_RADIUS", "PKY1", "PKY2", "PCX1", "NOMPRES"])
@pytest.mark.parametrize("how", ["drop", "blank"])
def test_missing_core_coefficient_is_an_error(tmp_path, key, how):
    path = tmp_path / "core.tir"
    path.write_text(_core_file(**{how: (key,)}))
    section = CORE[key][0]
    with pytest.raises(
        ValueError, match=rf"core\.tir: missing, blank or non-numeric core coefficient\(s\) \[{section}\] {key};"
    ):
        tyre.load_tir(path)


def test_mf52_needs_no_pressure_and_a_string_is_not_a_coefficient(tmp_path):
    path = tmp_path / "core.tir"
    path.write_text(_core_file(fittyp=6, drop=("NOMPRES",)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert tyre.load_tir(path).version_label == "5.2"
    path.write_text(_core_file().replace("PDY1 = 1.3", "PDY1 = 'high'"))
    with pytest.raises(ValueError, match=r"\[LATERAL_COEFFICIENTS\] PDY1"):
        tyre.load_tir(path)


def test_bundled_tyres_are_unchanged_copies(shared):
    from jaxlap import examples

    for path in sorted(examples.tyres.glob("*")):
        if path.suffix in (".tir", ".txt"):
            assert path.read_bytes() == (shared / "data/tyres/mfeval_samples" / path.name).read_bytes(), path.name
