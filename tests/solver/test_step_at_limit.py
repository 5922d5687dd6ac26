"""The passes' tangent rule differentiates only `_step_at_limit`: where it says a step does not meet its demand,
its next speed is the whole step's (the same operations, equal to round-off as XLA compiles them); where it says
the step does, the whole step reaches the cap at the next point (to round-off) or goes beyond it, so the pass
is capped there."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import solver._lap as lap
import solver._passes as passes

from .test_passes_batched import setting  # noqa: F401 (a fixture)


@pytest.mark.parametrize("mode", passes.MODES)
def test_step_at_limit_is_the_step_or_the_cap(setting, mode):  # noqa: F811
    vehicle, track, table, top_speed, v_max = setting
    inputs = lap._mesh_inputs(track, v_max, lap._strict_minima(v_max), backward=mode == -1)
    rng = np.random.default_rng(mode + 2)
    # Speeds from well below the envelope to a little above it, several per point.
    speeds = jnp.asarray(v_max)[None, :] * jnp.asarray(rng.uniform(0.8, 1.05, (8, v_max.shape[0])))

    @jax.jit
    def both(v):
        whole = passes.step(vehicle, table, top_speed, inputs, v, mode)[0]
        return whole, *passes._step_at_limit(vehicle, table, inputs, v, mode)

    whole, limited, meets_demand = map(np.asarray, both(speeds))
    cap = np.broadcast_to(np.asarray(passes._cap(inputs, flat_apex=False)), whole.shape)
    assert 0.2 < meets_demand.mean() < 0.8, meets_demand.mean()  # both kinds of step occur
    np.testing.assert_allclose(limited[~meets_demand], whole[~meets_demand], rtol=1e-15, atol=0)
    assert np.all(whole[meets_demand] >= cap[meets_demand] * (1 - 1e-12))
