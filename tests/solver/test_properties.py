"""Property test: random valid cars on the bundled track and a reference track.

Every lap is finite or a flagged failure with a reason, nothing is NaN, a heavier race car is never faster (see
`MAX_DRAG_AREA_PER_MASS` for the cars where the model says otherwise), and the gradients are finite. The tracks
are resampled to one coarse mesh of the same length, so a single compiled function evaluates both tracks and both
masses (vmap) with gradients for every example.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import solver

from .reference import track_from_reference

N_POINTS = 400  # coarse mesh: about 2.4 m on the bundled track, 4.6 m on the endurance track
MASS_STEP = 1.05  # the heavier car of each pair, x mass
N_GEARS = 6  # gear-ratio vector length of the random cars (fixed: one compiled function)


def resample(track: solver.Mesh, n: int) -> solver.Mesh:
    """The closed track on `n` equal segments (linear interpolation of every channel), one sector."""
    length = float(track.distance[-1] + track.dx[-1])
    x = np.arange(n) * length / n
    distance = np.asarray(track.distance)

    def at(channel):
        return jnp.asarray(np.interp(x, distance, np.asarray(channel)))

    return solver.Mesh(
        distance=jnp.asarray(x),
        dx=jnp.full((n,), length / n),
        curvature=at(track.curvature),
        elevation=at(track.elevation),
        inclination=at(track.inclination),
        banking=at(track.banking),
        grip=at(track.grip),
        sector=jnp.ones((n,), int),
        closed=True,
    )


@pytest.fixture(scope="module")
def setup(request):
    import jaxlap
    from jaxlap import examples

    base = jaxlap.load_vehicle(examples.vehicle).vehicle
    assert float(base.frontal_area) == FRONTAL_AREA
    tracks = [resample(jaxlap.load_track(examples.track).mesh, N_POINTS)]
    try:
        shared = request.getfixturevalue("shared")
        tracks.append(resample(track_from_reference(shared, "fsae"), N_POINTS))
    except pytest.skip.Exception:
        pass  # outside CI: the bundled track only
    meshes = jax.tree.map(lambda *a: jnp.stack(a), *tracks)

    def lap(params, mesh):
        sol = solver.solve_lap(dataclasses.replace(base, **params), mesh)
        nan_free = ~jnp.any(jnp.isnan(sol.channels["speed"])) & ~jnp.isnan(sol.lap_time)
        return sol.lap_time, (sol.status, sol.failed_at, nan_free)

    @jax.jit
    def evaluate(params):
        def one(mass_factor, mesh):
            heavier = {**params, "mass": params["mass"] * mass_factor}
            (time, aux), grad = jax.value_and_grad(lap, has_aux=True)(heavier, mesh)
            return time, aux, grad

        per_mass = jax.vmap(one, in_axes=(0, None))
        return jax.vmap(per_mass, in_axes=(None, 0))(jnp.asarray([1.0, MASS_STEP]), meshes)

    return base, evaluate, len(tracks)


#: Where the model makes a heavier car faster, so the random cars stay out: drag-compensated cornering gains more
#: grip from the weight than the inertia costs once drag eats much of the longitudinal grip. Found by this test (a
#: 150 kg car with CD 2 and no downforce, 0.24 s faster 5 % heavier; or with mu_y 3.7 times its mu_x): a drag area
#: per mass above any race car's (FSAE about 0.004, F1 0.003 m^2/kg), or a longitudinal grip far from the lateral
#: (tyres: within 0.8-1.25 times). Within these, 600 random cars (1171 laps) were all slower 5 % heavier.
MAX_DRAG_AREA_PER_MASS = 0.005  # m^2/kg
MU_X_PER_MU_Y = (0.8, 1.25)
FRONTAL_AREA = 1.1  # m^2: the bundled car's, the base of every random car (checked in `setup`)


@st.composite
def cars(draw):
    """Random valid race cars: FSAE to sports-prototype mass, aero, grip, gearing and torque-curve shapes."""
    n_curve = 11  # the bundled car's torque-curve length
    mass = draw(st.floats(150.0, 900.0))
    mu_y = draw(st.floats(0.6, 2.2))
    return {
        "mass": mass,
        "cl": draw(st.floats(-4.0, 0.0)),
        "cd": draw(st.floats(-min(2.0, MAX_DRAG_AREA_PER_MASS * mass / FRONTAL_AREA), -0.4)),
        "mu_x": mu_y * draw(st.floats(*MU_X_PER_MU_Y)),
        "mu_y": mu_y,
        "final_drive": draw(st.floats(1.0, 8.0)),
        "first_gear": draw(st.floats(1.5, 4.0)),
        "gear_steps": draw(st.lists(st.floats(0.6, 0.95), min_size=N_GEARS - 1, max_size=N_GEARS - 1)),
        "torque_scale": draw(st.floats(20.0, 400.0)),
        "torque_shape": draw(st.lists(st.floats(0.2, 1.0), min_size=n_curve, max_size=n_curve)),
    }


def leaves(draw: dict) -> dict:
    gears = draw["first_gear"] * np.cumprod([1.0, *draw["gear_steps"]])
    scalars = {k: jnp.asarray(draw[k]) for k in ("mass", "cl", "cd", "mu_x", "mu_y", "final_drive")}
    return {
        **scalars,
        "gear_ratios": jnp.asarray(gears),
        "engine_torque": jnp.asarray(draw["torque_scale"] * np.asarray(draw["torque_shape"])),
    }


# Found by this test: OpenLAP's drag-compensation step overshoots on a draggy car without downforce, which
# made the heavier car faster until overshoots were replaced by the grip balance (a drag area per mass beyond the
# random cars', kept as the example it was found as).
OVERSHOOT = dict(mass=150.0, cl=0.0, cd=-2.0, mu_x=1.0, mu_y=1.0, final_drive=1.0, first_gear=2.0)
OVERSHOOT.update(gear_steps=[0.75] * (N_GEARS - 1), torque_scale=45.0, torque_shape=[1.0] * 11)


@settings(max_examples=40, deadline=None, derandomize=True)  # compiling dominates: examples are cheap
@given(draw=cars())
@example(draw=OVERSHOOT)
def test_random_cars_finite_flagged_monotone_in_mass(setup, draw):
    base, evaluate, n_tracks = setup
    times, (status, failed_at, nan_free), grads = evaluate(leaves(draw))
    times, failed_at = np.asarray(times), np.asarray(failed_at)
    assert times.shape == (n_tracks, 2)
    assert np.all(np.asarray(nan_free))
    ok = np.asarray(status == solver.LapStatus.ok)
    np.testing.assert_array_equal(np.isfinite(times), ok)  # finite exactly when the lap completes
    for k in zip(*np.nonzero(~ok)):
        reason = solver.LapStatus[jax.tree.map(lambda a: a[k], status)]
        assert reason and reason != solver.LapStatus[solver.LapStatus.ok]
        assert 0 <= failed_at[k] < N_POINTS
    assert np.all(ok[:, 0] | ~ok[:, 1])  # the heavier car completes only if the lighter one does
    both = ok[:, 0] & ok[:, 1]
    assert np.all(times[both, 1] >= times[both, 0] * (1 - 1e-12))
    # Finite derivatives; not their sign: the lap time is piecewise smooth in the mass (a shift or a torque-curve
    # breakpoint moves from one mesh point to the next), so its exact derivative may be negative at a point while
    # every finite step up is slower (600 random cars: 4 of 1171 laps, all on the weakest engine). The derivatives
    # themselves equal central differences in tests/jaxlap/test_gradients.py.
    for name, g in grads.items():
        assert np.all(np.isfinite(np.asarray(g))), name
