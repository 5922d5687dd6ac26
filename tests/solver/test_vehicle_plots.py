"""The car's report figures end at the reachable (drag-limited) top speed, not at the rev limit."""

import matplotlib.figure
import numpy as np
import pytest

import solver


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """Draw the report figures of a car and return {file name: the figure's axes} instead of only PNGs."""
    from jaxlap.plots.vehicle import plot_vehicle

    figures = {}
    save = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kwargs):
        figures[path.name] = fig.axes[0]
        return save(fig, path, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    return lambda car: (plot_vehicle(car, tmp_path), figures)[1]


def test_figures_end_at_reachable_top_speed(shared, drawn):
    import jaxlap

    car = jaxlap.load_vehicle(shared / "data/openlap/caltech-fsae/FSAE Car.xlsx")
    v_drag = float(solver.drag_limited_top_speed(car.vehicle))
    v_rev = float(solver.rev_limited_top_speed(car.vehicle))
    assert v_rev > 2.5 * v_drag  # 416 km/h against 146 km/h
    figures = drawn(car)
    x_end = figures["vehicle_tractive_force.png"].get_xlim()[1] / 3.6
    assert v_drag < x_end <= 1.2 * v_drag
    labels = [t.get_text() for t in figures["vehicle_ggv.png"].get_legend().get_texts()]
    assert labels[-1] == f"{v_drag * 3.6:.0f} km/h"
    # The force axis fits the forces up to there (not the drag at the rev limit).
    y_top = figures["vehicle_tractive_force.png"].get_ylim()[1]
    resistance = -solver._forces.point_loads(car.vehicle, v_rev, solver._forces.FLAT).drag
    assert y_top < 0.5 * float(resistance)
    assert np.isfinite(y_top)


def test_tractive_force_figure_shows_the_traction_limit(shared, drawn):
    """At rest the driven (rear) pair's traction limit is mu_x at its load times that load: the workbook's rows by
    hand (load-sensitive mu_x = mu_x + sensitivity x (rating - load))."""
    import jaxlap

    car = jaxlap.load_vehicle(shared / "data/openlap/caltech-fsae/FSAE Car.xlsx")
    assert car.drive == "RWD"
    ax = drawn(car)["vehicle_tractive_force.png"]
    (line,) = [line for line in ax.get_lines() if line.get_label() == "traction limit (workbook friction rows)"]
    load = (1 - float(car.front_mass_fraction)) * float(car.mass) * solver.G / 2  # N per rear tyre
    mu = float(car.mu_x) + float(car.mu_x_sensitivity) * (float(car.mu_x_load_rating) * solver.G - load)
    assert line.get_xdata()[0] == 0 and line.get_ydata()[0] == pytest.approx(2 * mu * load, rel=1e-9)
