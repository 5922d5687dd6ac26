"""Tests of saving and reloading built cars and tracks."""

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxlap
import solver
import tyre
from jaxlap import Car, Track, TrackInfo, examples
from jaxlap._api import _numbers
from jaxlap.io.saved import load, save
from jaxlap.io.vehicle_workbook import load_vehicle


def statics(module):
    """Static fields of a module and of every module inside it, by dotted path."""
    out = {}
    for field in dataclasses.fields(module):
        value = getattr(module, field.name)
        if isinstance(value, (Car, Track, TrackInfo, solver.Mesh, tyre.MagicFormula)):
            out |= {f"{field.name}.{k}": v for k, v in statics(value).items()}
        elif field.metadata.get("static", False):
            out[field.name] = value
    return out


def assert_identical(a, b):
    assert type(a) is type(b)
    assert jax.tree.structure(a) == jax.tree.structure(b)
    assert jax.tree.all(
        jax.tree.map(
            lambda x, y: x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y, equal_nan=True),
            a,
            b,
        )
    )
    assert statics(a) == statics(b)


def small_track() -> Track:
    n = 5
    mesh = solver.Mesh(
        distance=jnp.arange(n, dtype=float),
        dx=jnp.ones(n),
        curvature=jnp.asarray([0, 0.1, 1 / 3, 0.1, 0]),
        elevation=jnp.linspace(0, 1, n),
        inclination=jnp.full(n, -0.25),
        banking=jnp.zeros(n),
        grip=jnp.ones(n),
        sector=jnp.asarray([1, 1, 2, 2, 2]),
        closed=False,
    )
    info = TrackInfo(name="T", country="C", city="X", type="Temporary", config="Open", source="test")
    return Track(
        mesh=mesh,
        x=jnp.arange(n, dtype=float) ** 0.5,
        y=jnp.zeros(n),
        apex=jnp.asarray([2]),
        mesh_size=jnp.asarray(1.0),
        info=info,
    )


def without_tyre_sources(obj):
    """The object with its tyre models' parsed .tir text dropped (saved files do not keep it)."""
    if not isinstance(obj, Car) or not obj.has_tyre_models:
        return obj
    strip = {axle: dataclasses.replace(getattr(obj, axle), source=None) for axle in ("tyre_front", "tyre_rear")}
    return dataclasses.replace(obj, **strip)


def as_loaded(obj, path):
    """What loading `obj` back from `path` should give: its source names the saved file, then the first file."""
    if isinstance(obj, Track):
        return dataclasses.replace(obj, info=as_loaded(obj.info, path))
    return dataclasses.replace(obj, source=f"{path} (saved from {obj.source})")


def example_car() -> Car:
    car = load_vehicle(examples.vehicle)
    return dataclasses.replace(car, extra_rows=(("Anti-roll Bar", "12", "N*m/deg"), ("Colour", "red", "-")))


@pytest.mark.parametrize("suffix", [".npz", ".json"])
@pytest.mark.parametrize("make", [example_car, small_track, lambda: small_track().info])
def test_round_trip_is_exact(tmp_path, suffix, make):
    obj = make()
    path = save(obj, tmp_path / f"obj{suffix}")
    assert path.suffix == suffix
    assert_identical(load(path), as_loaded(without_tyre_sources(obj), path))


def test_float32_leaves_keep_their_dtype(tmp_path):
    car = example_car()
    car32 = jax.tree.map(lambda x: x.astype(jnp.float32), car)
    for suffix in (".npz", ".json"):
        path = save(car32, tmp_path / f"car{suffix}")
        assert_identical(load(path), as_loaded(without_tyre_sources(car32), path))


def test_loaded_track_round_trip(tmp_path):
    track_io = pytest.importorskip("jaxlap.io.track")
    track = track_io.load_track(examples.track)
    path = save(track, tmp_path / "track.npz")
    assert_identical(load(path), as_loaded(track, path))
    again = save(load(path), tmp_path / "again.json")  # saved from a saved file: the first file is kept
    assert load(again).info.source == f"{again} (saved from {examples.track})"


def test_a_saved_track_refuses_meshing_settings(tmp_path):
    path = save(small_track(), tmp_path / "track.npz")
    np.testing.assert_array_equal(jaxlap.load_track(path).mesh.curvature, small_track().mesh.curvature)
    for given in ({"mesh_size": 1.0}, {"log_mode": "yaw"}, {"filter_dt": 0.2}):
        (name,) = given
        with pytest.raises(ValueError, match=rf"track\.npz: a saved track keeps the mesh it was saved with; {name}"):
            jaxlap.load_track(path, **given)


def test_npz_layout(tmp_path):
    path = save(example_car(), tmp_path / "car")  # suffix added
    assert path.name == "car.npz"
    with np.load(path, allow_pickle=False) as archive:
        assert "mass" in archive.files and "gear_ratios" in archive.files and "cg_height" in archive.files
        description = json.loads(str(archive["__jaxlap__"]))
    assert description["format"] == "jaxlap.saved" and description["version"] == 2
    assert description["root"]["class"] == "jaxlap.Car"
    assert description["root"]["static"]["drive"] == "RWD"


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_tyre_models_round_trip(tmp_path, suffix):
    model = tyre.load_tir(examples.tyre)
    car = dataclasses.replace(example_car(), tyre_front=model, tyre_rear=tyre.replace(model, LMUY=0.9))
    loaded = load(save(car, tmp_path / f"car{suffix}"))
    assert loaded.tyre_rear.name == model.name and loaded.tyre_rear.source is None  # the parsed text is not kept
    assert_identical(_numbers(loaded), _numbers(car))


def test_old_format_is_refused(tmp_path):
    (tmp_path / "old.json").write_text(json.dumps({"format": "jaxlap.saved", "version": 1, "root": {}}))
    with pytest.raises(ValueError, match="older jaxlap; load the car or track from its workbook and save it again"):
        load(tmp_path / "old.json")


def test_track_saved_before_the_mesh_rename_loads(tmp_path):
    """Files written when the solver's mesh class was called `solver.Track` still load."""
    path = save(small_track(), tmp_path / "track.json")
    path.write_text(path.read_text().replace('"solver.Mesh"', '"solver.Track"'))
    assert '"solver.Track"' in path.read_text()
    np.testing.assert_array_equal(load(path).mesh.curvature, small_track().mesh.curvature)


def test_a_car_saved_with_one_tyre_pressure_loads_it_on_both_axles(tmp_path):
    """Files written when the car had one `tyre_pressure` for all four tyres still load."""
    pressure = jnp.asarray(91e3, dtype=example_car().tyre_pressure_front.dtype)
    car = dataclasses.replace(example_car(), tyre_pressure_front=pressure, tyre_pressure_rear=pressure)
    document = json.loads(save(car, tmp_path / "car.json").read_text())
    root, arrays = document["root"], document["arrays"]
    root["arrays"] = [n for n in root["arrays"] if n != "tyre_pressure_rear"]
    root["arrays"][root["arrays"].index("tyre_pressure_front")] = "tyre_pressure"
    arrays["tyre_pressure"] = arrays.pop("tyre_pressure_front")
    del arrays["tyre_pressure_rear"]
    (tmp_path / "old.json").write_text(json.dumps(document))
    loaded = load(tmp_path / "old.json")
    assert float(loaded.tyre_pressure_front) == float(loaded.tyre_pressure_rear) == 91e3
    assert_identical(_numbers(loaded), _numbers(car))


def test_save_refuses_other_formats_and_missing_folders(tmp_path):
    with pytest.raises(ValueError, match=r"car\.xlsx: save writes jaxlap's own \.npz or \.json files, not \.xlsx"):
        save(example_car(), tmp_path / "car.xlsx")
    with pytest.raises(ValueError, match="the folder .*nowhere does not exist"):
        save(example_car(), tmp_path / "nowhere" / "car.npz")


def test_bad_files(tmp_path):
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(ValueError, match="not a jaxlap saved file"):
        load(tmp_path / "other.npz")
    np.savez(tmp_path / "grid.npz", gamma=np.zeros(2), fz=np.ones(2), pressure=np.ones(1))
    with pytest.raises(ValueError, match="saved file .*: a coefficient grid, which a workbook"):
        load(tmp_path / "grid.npz")
    (tmp_path / "new.json").write_text(json.dumps({"format": "jaxlap.saved", "version": 99, "root": {}}))
    with pytest.raises(ValueError, match="version 99 is newer"):
        load(tmp_path / "new.json")
    with pytest.raises(TypeError, match="cannot save"):
        save(small_track().mesh.distance, tmp_path / "x.npz")


@pytest.mark.parametrize("suffix", [".npz", ".json"])
def test_corrupt_files_name_the_file(tmp_path, suffix):
    path = save(example_car(), tmp_path / f"car{suffix}")
    path.write_bytes(path.read_bytes()[:50])
    with pytest.raises(ValueError, match=rf"car{suffix}: not a readable jaxlap saved file"):
        load(path)


def test_an_edited_saved_car_is_checked_as_a_workbook_is(tmp_path):
    # A JSON file edited by hand: a mass out of range is named (as the workbook reader names it), a deleted field
    # says the file is damaged.
    path = jaxlap.save(load_vehicle(examples.vehicle), tmp_path / "car.json")
    document = json.loads(path.read_text())
    arrays = document["arrays"]
    arrays["mass"] = -5.0 if not isinstance(arrays["mass"], dict) else {**arrays["mass"], "data": -5.0}
    (tmp_path / "negative.json").write_text(json.dumps(document))
    with pytest.raises(ValueError, match=r"negative\.json: parameter 'mass' must be > 0 kg, got -5\.0"):
        jaxlap.load_vehicle(tmp_path / "negative.json")
    del arrays["cl"]
    (tmp_path / "damaged.json").write_text(json.dumps(document))
    with pytest.raises(ValueError, match=r"damaged\.json: a damaged jaxlap saved file \(missing 'cl'\)"):
        jaxlap.load_vehicle(tmp_path / "damaged.json")


def test_an_edited_saved_car_gets_every_workbook_check(tmp_path):
    """Engine speeds out of order, a torque curve one point short, a drive of '4WD': each a one-line error naming
    the file; a mass in grams warns as the workbook reader warns."""
    path = jaxlap.save(load_vehicle(examples.vehicle), tmp_path / "car.json")

    def edited(name: str, change) -> Path:
        document = json.loads(path.read_text())
        change(document)
        out = tmp_path / f"{name}.json"
        out.write_text(json.dumps(document))
        return out

    def set_array(key, transform):
        def change(document):
            entry = document["arrays"][key]
            entry["data"] = transform(entry["data"])
            entry["shape"] = list(np.shape(entry["data"]))

        return change

    swapped = edited("swapped", set_array("engine_speed", lambda v: [v[0], v[2], v[1], *v[3:]]))
    with pytest.raises(
        ValueError,
        match=r"swapped\.json: parameter 'engine_speed' must be strictly increasing .*: "
        r"point 3 \([\d.]+\) is not above point 2",
    ):
        jaxlap.load_vehicle(swapped)
    short = edited("short", set_array("engine_torque", lambda v: v[:-1]))
    with pytest.raises(ValueError, match=r"short\.json: engine_speed and engine_torque must have the same length"):
        jaxlap.load_vehicle(short)
    four = edited("four", lambda d: d["root"]["static"].update(drive="4WD"))
    with pytest.raises(ValueError, match=r"four\.json: the drive must be 'RWD', 'FWD' or 'AWD', got '4WD'"):
        jaxlap.load_vehicle(four)
    grams = edited("grams", set_array("mass", lambda v: 295000.0))
    with pytest.warns(UserWarning, match=r"grams\.json: parameter 'mass': 295000 kg is outside 50\.\.3000 kg"):
        jaxlap.load_vehicle(grams)
