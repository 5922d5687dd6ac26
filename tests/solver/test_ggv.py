"""GGV map against OpenVEHICLE's stored map, and its shape and symmetry."""

import jax.numpy as jnp
import numpy as np
import pytest

import solver
from solver._ggv import ggv, ggv_speeds
from tests.solver.reference import CASES, case_dir, read_csv, simple_vehicle, vehicle_from_reference

# Columns at ay = +-ay_max, where the ellipse factor sqrt(1 - (ay / ay_max)^2) is the square root of a
# round-off: an error of 1e-16 in the ratio becomes ~1.5e-8 in the factor, ~1e-6 m/s^2 in ax.
ELLIPSE_ENDS = [0, 44, 88]


@pytest.mark.parametrize("case", sorted(CASES))
def test_ggv_matches_openvehicle(shared, case):
    veh = vehicle_from_reference(shared, case)
    ref = read_csv(case_dir(shared, case) / "vehicle_ggv.csv")
    n_v = int(ref["speed_index"].max())
    g = ggv(veh)
    assert g.ax.shape == g.ay.shape == (n_v, 89)
    np.testing.assert_allclose(np.asarray(g.speed), ref["speed_mps"].reshape(n_v, 89)[:, 0], rtol=1e-9)
    ax_ref, ay_ref = ref["ax_mps2"].reshape(n_v, 89), ref["ay_mps2"].reshape(n_v, 89)
    ax = np.asarray(g.ax)
    # The reference stores 10 significant digits and was computed in double: 1e-8 relative everywhere else.
    np.testing.assert_allclose(np.asarray(g.ay), ay_ref, rtol=1e-8, atol=1e-8)
    inner = np.setdiff1d(np.arange(89), ELLIPSE_ENDS)
    np.testing.assert_allclose(ax[:, inner], ax_ref[:, inner], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(ax[:, ELLIPSE_ENDS], ax_ref[:, ELLIPSE_ENDS], rtol=0, atol=5e-6)


def test_speeds_follow_openvehicle_grid():
    veh = simple_vehicle()
    speeds = ggv_speeds(veh)
    v_max = 1200.0 / 12.0 * 0.25
    np.testing.assert_allclose(speeds, [*np.arange(0.0, v_max, 2.0), v_max])


def test_closed_envelope_pairs_each_ax_with_its_ay():
    veh = simple_vehicle()
    speeds = jnp.asarray([0.0, 10.0, 20.0])
    compat, closed = ggv(veh, speeds, n_points=21), ggv(veh, speeds, n_points=21, openlap_order=False)
    assert closed.ax.shape == (3, 41)
    np.testing.assert_array_equal(np.asarray(closed.ax[:, :21]), np.asarray(compat.ax[:, :21]))
    # The braking half runs from -ay_max back to +ay_max, so the loop closes on the first point.
    np.testing.assert_allclose(np.asarray(closed.ay[:, -1]), np.asarray(closed.ay[:, 0]), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(closed.ax[:, -1]), np.asarray(closed.ax[:, 0]), atol=1e-6)
    # Braking is symmetric in ay, and braking ax lies below driving ax at the same ay.
    dec = np.asarray(closed.ax[:, 20:])
    np.testing.assert_allclose(dec, dec[:, ::-1], rtol=1e-9, atol=1e-6)
    assert np.all(dec[:, 1:-1] < np.asarray(closed.ax[:, 1:20])[:, ::-1])


def test_engine_caps_driving_branch_when_grip_is_ample():
    veh = simple_vehicle(mu_x=20.0, mu_x_sensitivity=0.0)
    speed = 20.0
    g = ggv(veh, jnp.asarray([speed]), n_points=45)
    table = solver.tractive_table(veh)
    resistance = (-0.5 * 1.2 * 1.0 * 0.8 * speed**2 - 0.01 * (300 * 9.81 + 0.5 * 1.2 * speed**2)) / 300
    expected = float(solver.engine_force(veh, table, speed)) / 300 + resistance
    assert float(g.ax[0, 22]) == pytest.approx(expected, rel=1e-12)  # ay = 0
    np.testing.assert_allclose(np.asarray(g.ax[0, 5:40]), expected, rtol=1e-12)  # flat top: engine-limited


def test_speeds_end_at_a_given_top_speed():
    """Plots pass the reachable top speed: the grid is 0:2:v with v appended."""
    np.testing.assert_allclose(ggv_speeds(simple_vehicle(), 7.5), [0.0, 2.0, 4.0, 6.0, 7.5])
