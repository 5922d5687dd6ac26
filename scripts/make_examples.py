"""Generate the bundled examples in jaxlap/examples/: an FSAE car, an FSAE autocross track and a skidpad.

Run from the repository root: ``python scripts/make_examples.py``. The numbers are our own choice of a typical
Formula Student combustion car and FSAE-style layouts; the comments below explain them.
"""

import dataclasses
import math
from pathlib import Path

import jax
import numpy as np

import solver
import tyre
from jaxlap import Car, TrackInfo, examples
from jaxlap.io.templates import write_track_workbook, write_vehicle_workbook

jax.config.update("jax_enable_x64", True)  # write the numbers exactly as chosen, not rounded to float32

OUT = Path(__file__).resolve().parents[1] / "jaxlap" / "examples"
RPM = 2 * math.pi / 60  # rad/s per rpm
N_PER_DEG = 180 / math.pi  # N/rad per N/deg

# A restricted 600 cc four-cylinder: torque rises to ~60 N*m around 9000 rpm and falls off towards the
# 13000 rpm rev limit (the 20 mm intake restrictor chokes the top end); peak power ~64 kW near 11000 rpm.
TORQUE_CURVE = (  # (rpm, N*m)
    (3000, 38.0),
    (4000, 42.0),
    (5000, 47.0),
    (6000, 52.0),
    (7000, 56.0),
    (8000, 59.0),
    (9000, 60.0),
    (10000, 59.0),
    (11000, 56.0),
    (12000, 51.0),
    (13000, 45.0),
)
# Six-speed sequential motorcycle gearbox with the usual spread; first gear tops out at ~64 km/h, sixth at
# ~146 km/h.
GEARS = (2.75, 2.00, 1.67, 1.44, 1.30, 1.21)
PRIMARY, FINAL, TYRE_RADIUS = 2.11, 3.00, 0.228  # gear primary drive, 39/13 chain, 18 in tyre on a 10 in rim


def fsae_car() -> Car:
    """The example car, every number in SI, with the bundled FSAE tyre on both axles."""
    engine_speed = np.array([rpm for rpm, _ in TORQUE_CURVE]) * RPM
    model = tyre.load_tir(examples.tyre)
    car = Car(
        mass=300.0,  # 230 kg car + 70 kg driver
        front_mass_fraction=0.47,  # slightly rear-biased, mid engine
        wheelbase=1.55,
        steering_rack_ratio=5.0,  # ~100 deg steering wheel for ~20 deg road wheel
        cl=-3.2,  # front + rear wing and undertray
        cd=-1.3,  # a winged FSAE car is draggy
        cl_scale=1.0,
        cd_scale=1.0,
        front_aero_fraction=0.45,  # a little rear aero bias for high-speed stability
        frontal_area=1.1,
        air_density=1.225,
        brake_disc_diameter=0.22,
        brake_pad_height=0.03,
        brake_pad_mu=0.45,
        brake_pistons=2.0,  # twin-piston callipers
        brake_piston_diameter=0.032,
        master_cylinder_diameter=0.0159,  # 5/8 in
        pedal_ratio=4.5,
        grip_factor=1.0,
        tyre_radius=TYRE_RADIUS,
        rolling_resistance=-0.012,  # soft racing slicks
        # Racing slicks on a dry autocross surface: mu ~1.5 (braking/traction) and ~1.6 (cornering) at 80 kg
        # per tyre (about a quarter of the car plus some downforce), dropping by 0.03 per 100 N above that.
        mu_x=1.5,
        mu_x_load_rating=80.0,
        mu_x_sensitivity=0.0003,
        mu_y=1.6,
        mu_y_load_rating=80.0,
        mu_y_sensitivity=0.0003,
        # Linear slope of a small slick: peak force ~1300 N reached at ~4-5 deg slip.
        front_cornering_stiffness=300.0 * N_PER_DEG,
        rear_cornering_stiffness=330.0 * N_PER_DEG,
        power_factor=1.0,
        thermal_efficiency=0.30,
        fuel_lhv=4.4e7,  # petrol
        shift_time=0.05,  # pneumatic paddle shift
        primary_efficiency=0.98,  # spur gears
        final_efficiency=0.95,  # roller chain
        gearbox_efficiency=0.97,
        primary_drive=PRIMARY,
        final_drive=FINAL,
        gear_ratios=np.array(GEARS),
        engine_speed=engine_speed,
        engine_torque=np.array([torque for _, torque in TORQUE_CURVE]),
        # Four-wheel model (yaw-moment diagrams and the tyre-based lap).
        cg_height=0.28,
        track_front=1.22,
        track_rear=1.18,
        roll_stiffness_front=350.0 * N_PER_DEG,  # N*m/deg -> N*m/rad; a little more front roll stiffness
        roll_stiffness_rear=300.0 * N_PER_DEG,
        roll_centre_front=0.03,
        roll_centre_rear=0.05,
        tyre_pressure_front=83e3,  # 12 psi
        tyre_pressure_rear=83e3,
        camber_front=math.radians(-1.5),
        camber_rear=math.radians(-1.0),
        camber_gain_front=0.5,
        camber_gain_rear=0.4,
        # The generic MFeval FSAE tyre has rig-belt friction (PDY1 = 3); 0.55 brings it to about the road
        # friction of the workbook rows above.
        tyre_grip_factor=0.55,
        tyre_front=model,
        tyre_rear=model,
        drive="RWD",
        name="jaxlap FSAE example",
        type="Open Wheel",
        source="scripts/make_examples.py",
    )
    return dataclasses.replace(car, speed_grid_points=solver.speed_grid_points(car.vehicle))


def corner(direction: str, radius: float, angle_deg: float, piece: float = 1.0) -> list[tuple[str, float, float]]:
    """A constant-radius corner as a short entry piece, a long middle piece and a short exit piece.

    OpenLAP puts one curvature point at the centre of each piece and interpolates between them, so the
    curvature is exactly 1/radius from the entry centre to the exit centre.
    """
    arc = radius * math.radians(angle_deg)
    return [(direction, piece, radius), (direction, arc - 2 * piece, radius), (direction, piece, radius)]


def end_point(layout) -> np.ndarray:
    """End position of a layout of ('S', length) and ('C', direction, radius, angle_deg) items, start at 0
    heading along +x."""
    position, heading = np.zeros(2), 0.0
    for item in layout:
        if item[0] == "S":
            position = position + item[1] * np.array([math.cos(heading), math.sin(heading)])
        else:
            _, direction, radius, angle = item
            turn = math.radians(angle) * (1 if direction == "Left" else -1)
            centre = position + radius * np.sign(turn) * np.array([-math.sin(heading), math.cos(heading)])
            heading += turn
            position = centre - radius * np.sign(turn) * np.array([-math.sin(heading), math.cos(heading)])
    return position


def close_layout(layout, adjustable: tuple[int, int]):
    """Lengthen or shorten two straights so that the layout ends where it starts (one Newton step is exact,
    since the end point is linear in straight lengths)."""
    layout = list(layout)
    directions = []
    for index in adjustable:
        bumped = list(layout)
        bumped[index] = ("S", layout[index][1] + 1.0)
        directions.append(end_point(bumped) - end_point(layout))
    delta = np.linalg.solve(np.array(directions).T, -end_point(layout))
    for index, change in zip(adjustable, delta, strict=True):
        layout[index] = ("S", layout[index][1] + float(change))
    return layout


def shape_rows(layout) -> list[tuple[str, float, float]]:
    """Shape-sheet rows (type, length, radius) of a layout."""
    rows = []
    for item in layout:
        rows += [("Straight", item[1], 0.0)] if item[0] == "S" else corner(*item[1:])
    return rows


# An FSAE-style autocross/endurance lap, counter-clockwise (net +360 deg), about 1 km: hairpins of R 5-6 m
# (FSAE's minimum 9 m outside diameter plus half a car width), a cone slalom (alternating R 9 m arcs at ~18 m
# pitch), 15-25 m sweepers, a chicane and straights of at most ~80 m. The top straight and the west straight
# are resized so that the loop closes exactly.
AUTOCROSS = (
    ("S", 60.0),  # start/finish, heading east
    ("C", "Right", 15.0, 30.0),  # kink
    ("C", "Left", 15.0, 30.0),
    ("S", 60.0),
    ("C", "Left", 20.0, 90.0),  # turn 1 sweeper, now heading north
    ("S", 35.0),
    ("C", "Left", 9.0, 35.0),  # slalom: half, then full arcs of alternating sign, then half
    ("C", "Right", 9.0, 70.0),
    ("C", "Left", 9.0, 70.0),
    ("C", "Right", 9.0, 70.0),
    ("C", "Left", 9.0, 70.0),
    ("C", "Right", 9.0, 70.0),
    ("C", "Left", 9.0, 70.0),
    ("C", "Right", 9.0, 35.0),
    ("S", 45.0),
    ("C", "Left", 12.0, 90.0),  # heading west along the top
    ("S", 50.0),
    ("C", "Right", 10.0, 45.0),  # chicane
    ("C", "Left", 10.0, 45.0),
    ("S", 40.0),
    ("C", "Left", 5.0, 180.0),  # hairpin, back east
    ("S", 65.0),
    ("C", "Right", 6.0, 180.0),  # hairpin, west again
    ("S", 70.0),
    ("C", "Left", 25.0, 90.0),  # long sweeper, heading south
    ("S", 30.0),
    ("C", "Left", 10.0, 90.0),  # into the infield, heading east
    ("S", 75.0),
    ("C", "Right", 5.0, 180.0),  # infield hairpin, back west
    ("S", 75.0),
    ("C", "Left", 10.0, 90.0),  # heading south again
    ("S", 40.0),  # west straight
    ("C", "Left", 5.5, 90.0),  # tight left onto the start straight
)
ADJUSTABLE = (16, 31)


def autocross_rows() -> list[tuple[str, float, float]]:
    """Shape rows of the closed autocross lap."""
    turned = sum(
        math.radians(a) * (1 if d == "Left" else -1) for kind, *rest in AUTOCROSS if kind == "C" for d, _, a in [rest]
    )
    assert abs(turned - 2 * math.pi) < 1e-9, f"autocross turns {math.degrees(turned)} deg, not 360"
    layout = close_layout(AUTOCROSS, ADJUSTABLE)
    assert all(0 < item[1] <= 80 for item in layout if item[0] == "S"), layout
    return shape_rows(layout)


def skidpad_rows() -> list[tuple[str, float, float]]:
    """FSAE skidpad: one full right circle, then one full left circle, centreline radius 9.125 m."""
    return corner("Right", 9.125, 360.0) + corner("Left", 9.125, 360.0)


def main() -> None:
    OUT.mkdir(exist_ok=True)
    tyre_file = examples.tyre.relative_to(examples.vehicle.parent).as_posix()  # beside the bundled car
    write_vehicle_workbook(OUT / "fsae_car.xlsx", fsae_car(), tyre_files=(tyre_file, tyre_file))

    rows = autocross_rows()
    length = sum(length for _, length, _ in rows)
    # A gentle 4 m rise and fall over the lap (a car park with a slope), sampled every ~50 m.
    points = np.linspace(0.0, length, 21)
    write_track_workbook(
        OUT / "fsae_track.xlsx",
        shape=rows,
        elevation=[(x, 2.0 * (1 - math.cos(2 * math.pi * x / length))) for x in points],
        sectors=[(0.0, 1), (round(length / 3), 2), (round(2 * length / 3), 3)],
        info=TrackInfo(name="jaxlap FSAE Autocross", country="", city="", type="Temporary"),
    )

    rows = skidpad_rows()
    write_track_workbook(
        OUT / "fsae_skidpad.xlsx",
        shape=rows,
        sectors=[(0.0, 1), (sum(length for _, length, _ in rows) / 2, 2)],  # sector 1 right, 2 left
        info=TrackInfo(name="jaxlap FSAE Skidpad", country="", city="", type="Temporary"),
    )
    print(f"wrote {OUT}: autocross {length:.1f} m, {len(rows)} skidpad rows")


if __name__ == "__main__":
    main()
