"""Save built cars and tracks and load them back without their workbooks (like OpenLAP's .mat files).

Supported objects: `jaxlap.Car` (with its tyre models: `tyre.MagicFormula`, `tyre.CoefficientGrid`),
`jaxlap.Track`, `jaxlap.TrackInfo` (and the `solver.Mesh` inside it).

Format, version 1. Every array leaf is stored under its dotted field path from the saved object
(``vehicle.mass``, ``mesh.curvature``, ``x``), with its dtype and shape. A JSON description, stored as entry
``__jaxlap__``, holds::

    {"format": "jaxlap.saved", "version": 1,
     "root": {"class": "jaxlap.Car",                # class of this module
              "static": {"name": "...", ...},       # static fields (str, int, bool, nested lists for tuples)
              "arrays": ["..."],                    # array fields of this module (their entries: path + name)
              "dicts": {"params": ["FNOMIN", ...]}, # dict-of-array fields (entries: path + name + "." + key)
              "children": {"mesh": {...}}}}         # nested modules (None for an absent one), same structure

Version 2 (this one) has the flat car of the parameter table and its tyre models; a Magic Formula model is
stored without its parsed .tir text (`source`), so writing it back gives a generic .tir header. A car saved with
one ``tyre_pressure`` for all four tyres loads with it on both axles. Version 1 files
(cars before the parameter table) are refused with a message saying to save the car again.

Two containers are written, chosen by the file suffix:

* ``.npz`` (default): a NumPy archive with one array per dotted path, plus ``__jaxlap__`` as a 0-d unicode
  array. It loads without pickling.
* ``.json``: one JSON object, the description above plus ``"arrays": {path: {"dtype", "shape", "data"}}`` with
  the values as (nested) lists of numbers. Python floats print with round-trip precision, so it is exact too.

Loading rebuilds each module with its constructor, so the usual checks run, and `jnp.asarray` turns the stored
arrays into leaves (under JAX's default 32-bit mode float64 arrays come back as float32). The loaded object's
`source` names the saved file and the one it was first read from: ``car.npz (saved from FSAE Car.xlsx)``.
"""

import dataclasses
import json
import zipfile
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

import solver
import tyre
from jaxlap._car import Car
from jaxlap._track import Track, TrackInfo

FORMAT = "jaxlap.saved"
VERSION = 2
_DESCRIPTION = "__jaxlap__"
_CLASSES: dict[str, type[eqx.Module]] = {
    "jaxlap.Car": Car,
    "jaxlap.Track": Track,
    "jaxlap.TrackInfo": TrackInfo,
    "solver.Mesh": solver.Mesh,
    "tyre.MagicFormula": tyre.MagicFormula,
    "tyre.CoefficientGrid": tyre.CoefficientGrid,
}
_NAMES = {cls: name for name, cls in _CLASSES.items()}
_RENAMED = {"solver.Track": "solver.Mesh"}  # class names written by earlier versions
_SPLIT = {("jaxlap.Car", "tyre_pressure"): ("tyre_pressure_front", "tyre_pressure_rear")}  # fields now per axle
_SAVED_FROM = " (saved from "  # a loaded object's source: "car.npz (saved from FSAE Car.xlsx)"
_NOT_SAVED = {"tyre.MagicFormula": ("source",), "solver.Mesh": ("road",)}  # "road": derived when built


def _describe(module: eqx.Module, prefix: str, arrays: dict[str, np.ndarray]) -> dict:
    """The JSON node of `module`; its arrays are added to `arrays` under their dotted paths."""
    if type(module) not in _NAMES:
        raise TypeError(f"cannot save a {type(module).__name__}; supported: {', '.join(_CLASSES)}")
    name = _NAMES[type(module)]
    node = {"class": name, "static": {}, "arrays": [], "dicts": {}, "children": {}}
    for field in dataclasses.fields(module):
        value = getattr(module, field.name)
        if field.name in _NOT_SAVED.get(name, ()):
            continue
        if field.metadata.get("static", False):
            node["static"][field.name] = value
        elif value is None or isinstance(value, eqx.Module):
            node["children"][field.name] = None if value is None else _describe(value, f"{prefix}{field.name}.", arrays)
        elif isinstance(value, dict):
            node["dicts"][field.name] = list(value)
            arrays |= {f"{prefix}{field.name}.{key}": np.asarray(v) for key, v in value.items()}
        else:
            node["arrays"].append(field.name)
            arrays[prefix + field.name] = np.asarray(value)
    return node


def _tuples(value):
    """JSON lists back to the tuples that static fields hold."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _build(node: dict, prefix: str, arrays: dict[str, np.ndarray]) -> eqx.Module:
    """Rebuild the module described by `node`."""
    class_name = _RENAMED.get(node["class"], node["class"])
    if class_name not in _CLASSES:
        raise ValueError(f"unknown class {node['class']!r} in saved file")
    kwargs = {}
    for name in node["arrays"]:
        value = jax.device_put(arrays[prefix + name])
        kwargs |= dict.fromkeys(_SPLIT.get((class_name, name), (name,)), value)
    kwargs |= {name: _tuples(value) for name, value in node["static"].items()}
    kwargs |= {
        name: {key: jax.device_put(arrays[f"{prefix}{name}.{key}"]) for key in keys}
        for name, keys in node.get("dicts", {}).items()
    }
    kwargs |= {
        name: None if child is None else _build(child, f"{prefix}{name}.", arrays)
        for name, child in node["children"].items()
    }
    return _CLASSES[class_name](**kwargs)


def save(obj: Car | Track | TrackInfo, path) -> Path:
    """Save a car, track or track info.

    Args:
      obj: What to save.
      path: Output file; ``.json`` writes the JSON container, anything else the ``.npz`` one (NumPy appends
        ``.npz`` when the name lacks it).

    Returns:
      The path written.
    """
    path = Path(path)
    if path.suffix.lower() in (".xlsx", ".xls", ".csv", ".tir"):
        raise ValueError(
            f"{path}: save writes jaxlap's own .npz or .json files, not {path.suffix} (a vehicle workbook: "
            "jaxlap.io.templates.write_vehicle_workbook)"
        )
    if not path.parent.is_dir():
        raise ValueError(f"{path}: the folder {path.parent} does not exist")
    arrays: dict[str, np.ndarray] = {}
    description = {"format": FORMAT, "version": VERSION, "root": _describe(obj, "", arrays)}
    if path.suffix.lower() == ".json":
        description["arrays"] = {
            key: {"dtype": a.dtype.str, "shape": list(a.shape), "data": a.tolist()} for key, a in arrays.items()
        }
        path.write_text(json.dumps(description, indent=1))
        return path
    if path.suffix.lower() != ".npz":
        path = path.with_name(path.name + ".npz")
    np.savez(path, **arrays, **{_DESCRIPTION: np.asarray(json.dumps(description))})
    return path


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """The JSON description and the arrays of a saved file (no checks of what they hold)."""
    if path.suffix.lower() == ".json":
        description = json.loads(path.read_text())
        arrays = {
            key: np.asarray(entry["data"], dtype=np.dtype(entry["dtype"])).reshape(entry["shape"])
            for key, entry in description.get("arrays", {}).items()
        }
        return description, arrays
    with np.load(path, allow_pickle=False) as archive:
        if _DESCRIPTION not in archive.files:
            grid = "a coefficient grid, which a workbook's tyre file row names; " if "fz" in archive.files else ""
            raise ValueError(
                f"{path}: not a jaxlap saved file (no {_DESCRIPTION!r} entry): {grid}expected a file "
                "written by jaxlap.save"
            )
        description = json.loads(str(archive[_DESCRIPTION]))
        return description, {key: archive[key] for key in archive.files if key != _DESCRIPTION}


def load(path) -> Car | Track | TrackInfo:
    """Load what `save` wrote.

    Args:
      path: A ``.npz`` or ``.json`` file written by `save`.

    Returns:
      The saved object, rebuilt.

    Raises:
      ValueError: The file is unreadable, not a jaxlap saved file, or of another format version.
    """
    path = Path(path)
    try:
        description, arrays = _read(path)
        if not isinstance(description, dict):
            raise ValueError("the description is not a JSON object")
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as err:
        if isinstance(err, ValueError) and str(err).startswith(str(path)):
            raise
        raise ValueError(f"{path}: not a readable jaxlap saved file ({type(err).__name__}: {err})") from None
    if description.get("format") != FORMAT:
        raise ValueError(f"{path}: not a jaxlap saved file (format {description.get('format')!r})")
    if description.get("version", 0) < VERSION:
        raise ValueError(
            f"{path}: format version {description.get('version')} is from an older jaxlap; load the car or track "
            "from its workbook and save it again"
        )
    if description.get("version", 0) > VERSION:
        raise ValueError(
            f"{path}: format version {description['version']} is newer than this jaxlap (reads up to {VERSION})"
        )
    try:
        loaded = _build(description["root"], "", arrays)
    except (KeyError, TypeError) as err:
        missing = f"missing {err}" if isinstance(err, KeyError) else str(err)
        raise ValueError(f"{path}: a damaged jaxlap saved file ({missing}); save it again from its workbook") from None
    return _sourced(loaded, path)


def _sourced(loaded, path: Path):
    """`loaded` with its `source` naming the saved file and, in brackets, the file it was first read from."""
    holder = loaded.info if isinstance(loaded, Track) else loaded  # the Car or TrackInfo with the source
    first = holder.source.partition(_SAVED_FROM)[2].removesuffix(")") or holder.source
    holder = dataclasses.replace(holder, source=f"{path}{_SAVED_FROM}{first})" if first else str(path))
    return dataclasses.replace(loaded, info=holder) if isinstance(loaded, Track) else holder
