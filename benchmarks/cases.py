"""The benchmarks' lap case: FSAE Car @ 2019 Endurance at 1 m (1825 points) when the shared data is present, else
the bundled example (its plain OpenLAP friction, without the tyre models) at 1 m."""

import dataclasses
from pathlib import Path

import jaxlap


def endurance_case(shared: Path):
    """(car, track) of the lap benchmarks."""
    if shared.is_dir():
        car = jaxlap.load_vehicle(shared / "data/openlap/caltech-fsae/FSAE Car.xlsx")
        return car, jaxlap.load_track(shared / "data/openlap/caltech-fsae/2019_Endurance.xlsx", mesh_size=1.0)
    car = dataclasses.replace(jaxlap.load_vehicle(jaxlap.examples.vehicle), tyre_front=None, tyre_rear=None)
    return car, jaxlap.load_track(jaxlap.examples.track, mesh_size=1.0)
