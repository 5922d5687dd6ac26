"""Smoke test of the tyre figures."""

import pytest

import tyre
from jaxlap import examples

pytest.importorskip("matplotlib")


def test_plot_tyre_writes_pngs(tmp_path):
    from jaxlap.plots.tyre import plot_tyre

    model = tyre.load_tir(examples.tyres / "FSAE_Defaults.tir")
    paths = plot_tyre(model, tmp_path / "plots")
    assert [p.name for p in paths] == ["fy_alpha.png", "fx_kappa.png", "mu_load.png", "friction_ellipse.png"]
    for path in paths:
        assert path.stat().st_size > 10_000
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
