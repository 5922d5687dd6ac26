"""Solver test inputs: vehicles and meshes from the OpenLAP reference files, and a small test car."""

import csv
import json
import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import solver

CASES = {"fsae": "FSAE_Car__2019_Endurance", "f1": "Formula_1__Spa-Francorchamps"}


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A numeric CSV with a header row, as name -> column."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def case_dir(shared: Path, case: str) -> Path:
    return shared / "reference" / "openlap" / CASES[case]


def vehicle_from_reference(shared: Path, case: str) -> solver.Vehicle:
    """The reference case's vehicle from its summary.json and engine curve (SI units)."""
    folder = case_dir(shared, case)
    v = json.loads((folder / "summary.json").read_text())["vehicle"]
    curve = read_csv(folder / "vehicle_engine_curve.csv")
    n_grid = len(read_csv(folder / "vehicle_tractive_force.csv")["vehicle_speed_mps"]) - 1
    per_deg = 180 / math.pi
    return solver.Vehicle(
        mass=v["M"],
        front_mass_fraction=v["df"],
        wheelbase=v["L"],
        steering_rack_ratio=v["rack"],
        cl=v["Cl"],
        cd=v["Cd"],
        cl_scale=v["factor_Cl"],
        cd_scale=v["factor_Cd"],
        front_aero_fraction=v["da"],
        frontal_area=v["A"],
        air_density=v["rho"],
        brake_disc_diameter=v["br_disc_d"],
        brake_pad_height=v["br_pad_h"],
        brake_pad_mu=v["br_pad_mu"],
        brake_pistons=v["br_nop"],
        brake_piston_diameter=v["br_pist_d"] / 1000,
        master_cylinder_diameter=v["br_mast_d"] / 1000,
        pedal_ratio=v["br_ped_r"],
        grip_factor=v["factor_grip"],
        tyre_radius=v["tyre_radius"],
        rolling_resistance=v["Cr"],
        mu_x=v["mu_x"],
        mu_x_load_rating=v["mu_x_M"],
        mu_x_sensitivity=v["sens_x"],
        mu_y=v["mu_y"],
        mu_y_load_rating=v["mu_y_M"],
        mu_y_sensitivity=v["sens_y"],
        front_cornering_stiffness=v["CF"] * per_deg,
        rear_cornering_stiffness=v["CR"] * per_deg,
        power_factor=v["factor_power"],
        thermal_efficiency=v["n_thermal"],
        fuel_lhv=v["fuel_LHV"],
        shift_time=v["shift_time"],
        primary_efficiency=v["n_primary"],
        final_efficiency=v["n_final"],
        gearbox_efficiency=v["n_gearbox"],
        primary_drive=v["ratio_primary"],
        final_drive=v["ratio_final"],
        gear_ratios=jnp.atleast_1d(jnp.asarray(v["ratio_gearbox"], float)),
        engine_speed=jnp.asarray(curve["engine_speed_rpm"] * 2 * math.pi / 60),
        engine_torque=jnp.asarray(curve["engine_torque_Nm"]),
        drive=v["drive"],
        speed_grid_points=n_grid,
    )


def track_from_reference(shared: Path, case: str) -> solver.Mesh:
    """The reference case's 1 m mesh from track_mesh.csv (grade = -OpenLAP inclination)."""
    m = read_csv(case_dir(shared, case) / "track_mesh.csv")
    return solver.Mesh(
        distance=jnp.asarray(m["distance_m"]),
        dx=jnp.asarray(m["dx_m"]),
        curvature=jnp.asarray(m["curvature_1pm"]),
        elevation=jnp.asarray(m["elevation_m"]),
        inclination=jnp.asarray(-np.radians(m["inclination_deg"])),
        banking=jnp.asarray(np.radians(m["banking_deg"])),
        grip=jnp.asarray(m["grip_factor"]),
        sector=jnp.asarray(m["sector"].astype(int)),
        closed=True,
    )


def simple_vehicle(gear_ratios=(3.0, 2.0, 1.5), torque=(100.0, 120.0, 110.0, 80.0), **overrides):
    """A car with round numbers: overall ratio 8 x gear ratio, driveline efficiency 0.9 * 0.95 * 0.8."""
    fields = dict(
        mass=300.0,
        front_mass_fraction=0.45,
        wheelbase=1.6,
        steering_rack_ratio=5.0,
        cl=-1.0,
        cd=-0.8,
        cl_scale=1.0,
        cd_scale=1.0,
        front_aero_fraction=0.5,
        frontal_area=1.0,
        air_density=1.2,
        brake_disc_diameter=0.22,
        brake_pad_height=0.04,
        brake_pad_mu=0.45,
        brake_pistons=2.0,
        brake_piston_diameter=0.03,
        master_cylinder_diameter=0.02,
        pedal_ratio=4.0,
        grip_factor=1.0,
        tyre_radius=0.25,
        rolling_resistance=-0.01,
        mu_x=1.5,
        mu_x_load_rating=80.0,
        mu_x_sensitivity=1e-4,
        mu_y=1.5,
        mu_y_load_rating=80.0,
        mu_y_sensitivity=1e-4,
        front_cornering_stiffness=4e4,
        rear_cornering_stiffness=4e4,
        power_factor=1.0,
        thermal_efficiency=0.3,
        fuel_lhv=4.4e7,
        shift_time=0.05,
        primary_efficiency=0.9,
        final_efficiency=0.95,
        gearbox_efficiency=0.8,
        primary_drive=2.0,
        final_drive=4.0,
        gear_ratios=jnp.asarray(gear_ratios),
        engine_speed=jnp.asarray([100.0, 400.0, 800.0, 1200.0]),
        engine_torque=jnp.asarray(torque),
        drive="RWD",
        speed_grid_points=300,
    )
    fields.update(overrides)
    return solver.Vehicle(**fields)
