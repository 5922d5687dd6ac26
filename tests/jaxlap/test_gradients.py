"""`jax.grad` of the lap time equals central finite differences for every number of the car."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxlap
import solver
import solver._envelope as solver_envelope
from jaxlap import examples
from jaxlap._params import param_value

# The parameters that enter the OpenLAP lap (the others have an exactly zero gradient: tests/jaxlap/test_car.py).
LAP_PARAMETERS = [
    name for name in jaxlap.PARAMETER_NAMES if jaxlap.parameter_info(name).effect in ("lap", "workbook friction")
]
# The four-wheel parameters, through the steady-state mu of the tyre-based lap (tyre_pressure and tyre.LMUY: both
# axles'), and the mass, which both models read.
TYRE_PARAMETERS = [
    "cg_height", "roll_stiffness_front", "track_front", "tyre_pressure", "camber_front", "tyre.LMUY", "mass"
]  # fmt: skip


def check_central_differences(lap, params, grad, name, rel_step=1e-6, rel=1e-5):
    x = params[name]
    got = np.asarray(grad[name]).reshape(-1)
    lap_time = float(lap(params))
    for i in range(x.size):
        h = rel_step * max(abs(float(x.reshape(-1)[i])), 1e-3)  # small: the tractive table is piecewise linear
        e = jnp.zeros(x.size).at[i].set(h).reshape(x.shape)
        fd = float(lap({**params, name: x + e}) - lap({**params, name: x - e})) / (2 * h)
        noise = 1e-13 * lap_time / h  # round-off of the two lap times, s per unit of the parameter
        assert got[i] == pytest.approx(fd, rel=rel, abs=noise), f"d(lap time)/d {name}[{i}]"
    # 0 = 0 proves nothing: every parameter must move the lap (a vector in at least one entry: an unused top
    # gear or a torque point the car never reaches has an exactly zero derivative).
    assert np.any(got != 0.0), f"d(lap time)/d {name} is zero"


@pytest.fixture(scope="module")
def setup():
    car = jaxlap.load_vehicle(examples.vehicle)
    track = jaxlap.load_track(examples.track)
    lap = jax.jit(lambda p: jaxlap.lap_time(jaxlap.with_params(car, **p), track, friction="workbook"))
    params = {k: jnp.asarray(jaxlap.params(car)[k], jnp.float64) for k in LAP_PARAMETERS}
    return lap, params, jax.grad(lap)(params)


@pytest.mark.parametrize("name", LAP_PARAMETERS)
def test_gradient_matches_central_differences(setup, name):
    check_central_differences(*setup, name)


def test_every_mode_of_differentiation_gives_the_same_gradient(setup):
    """`lap_time`'s derivative (one compiled gradient, `sensitivity.OnePointGradient`) is the same in the user's
    eager `jax.grad` (compiled at the top level) and inside a `jit` (`setup`), and equals forward-mode tangents
    through the solver's own rules (`jax.jacfwd` of `solve`'s lap time), another way of computing it."""
    _, params, grad = setup
    car = jaxlap.load_vehicle(examples.vehicle)
    track = jaxlap.load_track(examples.track)
    names = ["mass", "cl", "final_drive", "gear_ratios"]
    theta = {k: params[k] for k in names}

    def lap(p):
        return jaxlap.lap_time(jaxlap.with_params(car, **p), track, friction="workbook")

    def solved(p):
        return jaxlap.solve(jaxlap.with_params(car, **p), track, friction="workbook", channels=False).solution.lap_time

    eager = jax.grad(lap)(theta)
    forward = jax.jacfwd(lap)(theta)
    tangents = jax.jacfwd(solved)(theta)
    for name in names:
        np.testing.assert_allclose(eager[name], grad[name], rtol=1e-12, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(forward[name], grad[name], rtol=1e-12, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(tangents[name], grad[name], rtol=1e-10, atol=1e-13, err_msg=name)


def test_second_derivatives_are_refused_with_a_clear_error():
    car = jaxlap.load_vehicle(examples.vehicle)
    track = jaxlap.load_track(examples.track)
    with pytest.raises(NotImplementedError, match="jaxlap.lap_time: second derivatives .* are not supported"):
        jax.hessian(lambda m: jaxlap.lap_time(jaxlap.with_params(car, mass=m), track, friction="workbook"))(300.0)


@pytest.fixture(scope="module")
def tyre_case():
    car = jaxlap.load_vehicle(examples.vehicle)
    # The bundled FSAE tyre has no pressure dependence; these coefficients (MFeval's MF 6.1 sample) give it one.
    car = jaxlap.with_params(car, **{"tyre.PPY1": 0.34, "tyre.PPY3": 0.0985, "tyre.PPY4": -0.1})
    return car, jaxlap.load_track(examples.track, mesh_size=2.0)


@pytest.fixture(scope="module")
def tyre_setup(tyre_case):
    car, track = tyre_case
    lap = jax.jit(lambda p: jaxlap.lap_time(jaxlap.with_params(car, **p), track, friction="tyre"))
    params = {k: jnp.asarray(param_value(car, k), jnp.float64) for k in TYRE_PARAMETERS}
    return lap, params, jax.grad(lap)(params)


@pytest.mark.parametrize("name", TYRE_PARAMETERS)
def test_tyre_based_lap_gradient_matches_central_differences(tyre_setup, name):
    """d(lap time)/d(chassis and tyre parameters) through the four-wheel model's steady-state mu."""
    check_central_differences(*tyre_setup, name, rel_step=1e-5)


REPLAY = solver_envelope.DRAG_COMPENSATION_REPLAY
SLOTS = solver_envelope.DRAG_COMPENSATION_SLOTS


@pytest.mark.parametrize("replay, slots", [(REPLAY, SLOTS), (1, SLOTS), (REPLAY, 0.5)])
def test_envelope_derivative_through_drag_compensation(replay, slots, monkeypatch):
    """Corners where drag takes grip (OpenLAP's drag-compensation loop) get the loop's own derivative. With a
    replay shorter than the loop (1 step, where the example needs up to 5), or fewer slots than the lap's steps
    (0.5 per point, where the example takes 0.64: its points keep at most one step; below the one per point that
    `_slots` guarantees, so set through it), the derivative is approximate: those chains start from the grip
    balance's implicit derivative."""
    monkeypatch.setattr(solver_envelope, "DRAG_COMPENSATION_REPLAY", replay)
    monkeypatch.setattr(solver_envelope, "_slots", lambda n, openlap_compat: int(slots * n))
    car = jaxlap.load_vehicle(examples.vehicle)
    mesh = jaxlap.load_track(examples.track).mesh

    @jax.jit
    def speeds(cl):
        vehicle = jaxlap.with_params(car, cl=cl).vehicle
        table = solver.tractive_table(vehicle)
        return solver.cornering_envelope(vehicle, mesh, table, solver.rev_limited_top_speed(vehicle)).speed

    cl = float(jaxlap.params(car)["cl"])
    tangent = np.asarray(jax.jit(lambda x: jax.jvp(speeds, (x,), (1.0,))[1])(cl))
    h = 1e-6
    fd = np.asarray(speeds(cl + h) - speeds(cl - h)) / (2 * h)
    corner = np.asarray(mesh.curvature) != 0
    assert corner.sum() > 100
    error = np.abs(tangent[corner] - fd[corner]) / np.maximum(np.abs(fd[corner]), 1e-2)
    if (replay, slots) == (REPLAY, SLOTS):
        np.testing.assert_allclose(tangent[corner], fd[corner], rtol=1e-6, atol=1e-8)
    else:
        assert 1e-5 < error.max() < 3e-3


F1_PARAMETERS = ["cl", "cd", "mass", "mu_y", "final_drive"]


@pytest.fixture(scope="module")
def f1_setup(shared):
    """Formula 1 @ Spa at 1 m: a car and track of another scale (up to 9 drag-compensation steps per corner
    point). One compiled lap and one gradient serve every parameter."""
    car = jaxlap.load_vehicle(shared / "data/openlap/Formula 1.xlsx")
    track = jaxlap.load_track(shared / "data/openlap/Spa-Francorchamps.xlsx", mesh_size=1.0)
    lap = jax.jit(lambda p: jaxlap.lap_time(jaxlap.with_params(car, **p), track))
    params = {k: jnp.asarray(jaxlap.params(car)[k], jnp.float64) for k in F1_PARAMETERS}
    return lap, params, jax.grad(lap)(params)


@pytest.mark.slow  # its own compilations (about 20 s); `test_sensitivities.py` checks Spa at 5 m by default
@pytest.mark.parametrize("name", F1_PARAMETERS)
def test_formula_1_at_spa_gradient_matches_central_differences(f1_setup, name):
    check_central_differences(*f1_setup, name)


def test_one_parameter_forward_mode_equals_the_gradient(tyre_case, tyre_setup):
    """`sensitivities` of one name (forward mode with the sector times, compiled with the one-point options) on the
    tyre-based lap equals the gradient (itself checked against central differences above): an XLA:CPU
    optimisation level that miscompiled this call to a wrong number is not used."""
    forward = jaxlap.sensitivities(*tyre_case, wrt=["mass"])
    assert forward.mode == "forward"
    np.testing.assert_allclose(forward["mass"], tyre_setup[2]["mass"], rtol=1e-9)
