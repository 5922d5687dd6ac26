"""OpenLAP meshing: reference meshes, pchip, analytic tracks, Mirror/Backward, mesh errors, report and
plots."""

import math
import warnings

import numpy as np
import pytest

from jaxlap._track_report import format_track_report, track_report
from jaxlap.io.track import load_track, mesh_points, pchip
from jaxlap.plots.track import plot_track

from .test_track_reader import INFO, write_workbook

REFERENCE_CASES = [
    ("FSAE_Car__2019_Endurance", "caltech-fsae/2019_Endurance.xlsx"),
    ("Formula_1__Spa-Francorchamps", "Spa-Francorchamps.xlsx"),
]


@pytest.mark.parametrize("case, track_file", REFERENCE_CASES)
def test_reference_mesh(shared, case, track_file):
    """The 1 m mesh reproduces OpenLAP's track_mesh.csv.

    The CSV stores 10 significant digits, and a faithful transcription reproduces them (openlap.md §c), so the
    channels are compared with rtol 1e-8 plus atol 1e-10 (1/m, m, rad) for the last-digit rounding; the map
    to 5e-7 m.
    """
    ref = np.genfromtxt(shared / "reference/openlap" / case / "track_mesh.csv", delimiter=",", names=True)
    track = load_track(shared / "data/openlap" / track_file, mesh_size=1.0)
    mesh = track.mesh
    assert track.n_points == ref.shape[0]
    np.testing.assert_allclose(float(track.length), ref["distance_m"][-1], rtol=1e-12)
    close = {"rtol": 1e-8, "atol": 1e-10}
    np.testing.assert_allclose(np.asarray(mesh.distance), ref["distance_m"], **close)
    np.testing.assert_allclose(np.asarray(mesh.dx), ref["dx_m"], **close)
    np.testing.assert_allclose(np.asarray(mesh.curvature), ref["curvature_1pm"], **close)
    np.testing.assert_allclose(np.asarray(mesh.elevation), ref["elevation_m"], **close)
    np.testing.assert_allclose(np.asarray(mesh.inclination), -np.deg2rad(ref["inclination_deg"]), **close)
    np.testing.assert_allclose(np.asarray(mesh.banking), np.deg2rad(ref["banking_deg"]), **close)
    np.testing.assert_allclose(np.asarray(mesh.grip), ref["grip_factor"], **close)
    np.testing.assert_array_equal(np.asarray(mesh.sector), ref["sector"])
    np.testing.assert_allclose(np.asarray(track.x), ref["X_m"], rtol=1e-8, atol=5e-7)
    np.testing.assert_allclose(np.asarray(track.y), ref["Y_m"], rtol=1e-8, atol=5e-7)
    np.testing.assert_array_equal(np.asarray(track.apex), np.flatnonzero(ref["is_geometric_apex"]))


def test_pchip_matches_scipy():
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(0)
    for k in (2, 3, 5, 40):
        x = np.cumsum(rng.uniform(0.1, 3.0, k))
        y = rng.normal(size=k) * (rng.uniform(size=k) > 0.3)
        xq = np.linspace(x[0] - 2, x[-1] + 2, 1001)
        expected = scipy_interpolate.PchipInterpolator(x, y, extrapolate=True)(xq)
        np.testing.assert_allclose(pchip(x, y, xq), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(pchip([1.0], [2.0], [0.0, 5.0]), [2.0, 2.0])


def test_a_closed_track_whose_ends_do_not_meet_is_named(tmp_path):
    straight = [("Straight", 100, 0)]
    with pytest.warns(UserWarning, match=r"s\.xlsx: Config is Closed, but the track's end lies 100 m from its start"):
        load_track(write_workbook(tmp_path / "s.xlsx", straight))
    open_info = INFO[:4] + ("Open",) + INFO[5:]
    circle = [("Left", 2 * math.pi * 20, 20)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_track(write_workbook(tmp_path / "open.xlsx", straight, info=open_info))
        load_track(write_workbook(tmp_path / "circle.xlsx", circle))
    # A circuit of four tight corners on a 5 m mesh: the mesh misses their curvature (named), but the circuit
    # still closes (its map is checked on a fine mesh); the map at 5 m would end 420 m from its start.
    rectangle = [("Straight", 100, 0), ("Left", math.pi / 2 * 5, 5)] * 4
    with pytest.warns(UserWarning) as record:
        load_track(write_workbook(tmp_path / "rectangle.xlsx", rectangle), mesh_size=5.0)
    notes = [str(w.message) for w in record]
    assert any("misses the tightest corner" in n for n in notes) and not any("Config is Closed" in n for n in notes)


def test_mesh_points_end_rule():
    np.testing.assert_array_equal(mesh_points(10.4, 1.0), [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 10.4])
    np.testing.assert_array_equal(mesh_points(10.0, 1.0), np.arange(11.0))
    np.testing.assert_allclose(mesh_points(10.0, 3.0), [0, 3, 6, 9, 10])  # OpenLAP stops at 9 (quirk 2)
    np.testing.assert_allclose(mesh_points(1.0, 0.1), np.linspace(0, 1, 11), atol=1e-15)


def test_straight(tmp_path):
    track = load_track(write_workbook(tmp_path / "s.xlsx", [("Straight", 60, 0), ("Straight", 40.25, 0)]))
    assert track.n_points == 202 and float(track.length) == 100.25
    np.testing.assert_array_equal(np.asarray(track.curvature), 0.0)
    dx = np.asarray(track.mesh.dx)
    np.testing.assert_allclose(dx[:-2], 0.5)
    assert dx[-1] == dx[-2] == pytest.approx(0.25)
    np.testing.assert_allclose(np.asarray(track.y), 0.0, atol=1e-12)
    assert track.apex.shape == (0,) and track_report(track)["n_corners"] == 0


def test_circle(tmp_path):
    """One closed left circle, as entry/exit pieces plus a long middle piece (openlap.md §g item 18)."""
    radius = 20.0
    length = 2 * math.pi * radius
    shape = [("Left", 1, radius), ("Left", length - 2, radius), ("Left", 1, radius)]
    track = load_track(write_workbook(tmp_path / "c.xlsx", shape), mesh_size=0.25)
    np.testing.assert_allclose(float(track.length), length, rtol=1e-12)
    assert track.n_points == math.floor(length / 0.25) + 2
    np.testing.assert_allclose(np.asarray(track.curvature), 1 / radius, rtol=1e-12)
    x, y = np.asarray(track.x), np.asarray(track.y)
    np.testing.assert_allclose([x[-1], y[-1]], [x[0], y[0]], atol=1e-9)
    np.testing.assert_allclose(np.hypot(x, y - radius), radius, rtol=1e-2)  # heading east at the start, centre (0, R)
    report = track_report(track)
    assert report["n_corners"] == 1 and report["min_radius_m"] == pytest.approx(radius)


def test_the_skidpads_two_circles_count_two_corners(shared):
    """A corner is a run of curvature turning one way: the skidpad (closed) starts in its right circle and ends in
    its left one, which the run across the start joined into one corner."""
    track = load_track(shared / "data/openlap/FSAE Skidpad.xlsx")
    curvature = np.asarray(track.curvature)
    assert track.closed and curvature[0] > 1e-3 and curvature[-1] < -1e-3
    assert track_report(track)["n_corners"] == 2


def _hilly(tmp_path, name, **info):
    shape = [
        ("Straight", 50, 0),
        ("Left", 30, 25),
        ("Straight", 40, 0),
        ("Right", 20, 15),
        ("Straight", 60.5, 0),
    ]
    fields = dict(zip(("name", "country", "city", "type", "config", "direction", "mirror"), INFO)) | info
    return write_workbook(
        tmp_path / name,
        shape,
        info=tuple(fields.values()),
        elevation=((0, 10), (100, 15), (200.5, 10)),
        banking=((0, 0), (100, 4), (200.5, 0)),
        grip=((0, 0.9), (200.5, 1.1)),
        sectors=((0, 1), (90, 2), (150, 3)),
    )


def test_mirror_negates_curvature(tmp_path):
    forward = load_track(_hilly(tmp_path, "f.xlsx"))
    mirrored = load_track(_hilly(tmp_path, "m.xlsx", mirror="On"))
    np.testing.assert_array_equal(np.asarray(mirrored.curvature), -np.asarray(forward.curvature))
    np.testing.assert_allclose(np.asarray(mirrored.y), -np.asarray(forward.y), atol=1e-9)
    np.testing.assert_array_equal(np.asarray(mirrored.mesh.banking), np.asarray(forward.mesh.banking))


@pytest.mark.parametrize("config", ["Closed", "Open"])
def test_backward_reverses(tmp_path, config):
    fwd = load_track(_hilly(tmp_path, "f.xlsx", config=config), mesh_size=1.0)
    bwd = load_track(_hilly(tmp_path, "b.xlsx", config=config, direction="Backward"), mesh_size=1.0)
    f, b = fwd.mesh, bwd.mesh
    np.testing.assert_array_equal(np.asarray(b.distance), np.asarray(f.distance))
    np.testing.assert_array_equal(np.asarray(b.curvature), -np.asarray(f.curvature)[::-1])
    np.testing.assert_array_equal(np.asarray(b.grip), np.asarray(f.grip)[::-1])  # OpenLAP leaves grip unflipped
    np.testing.assert_array_equal(np.asarray(b.sector), np.asarray(f.sector)[::-1])
    np.testing.assert_allclose(np.asarray(b.elevation), np.asarray(f.elevation)[::-1], atol=1e-12)
    np.testing.assert_allclose(np.asarray(b.banking), -np.asarray(f.banking)[::-1], atol=1e-12)
    # Driving the other way the climbs become descents; segment j backward is segment n - 2 - j forward.
    np.testing.assert_allclose(np.asarray(b.inclination)[5:-5], -np.asarray(f.inclination)[::-1][6:-4], atol=1e-12)
    n = fwd.n_points
    np.testing.assert_array_equal(np.sort(n - 1 - np.asarray(bwd.apex)), np.asarray(fwd.apex))


def test_closed_track_closes(tmp_path):
    track = load_track(_hilly(tmp_path, "h.xlsx"))
    for a in (track.x, track.y, track.elevation, track.mesh.banking):
        assert float(a[-1]) == pytest.approx(float(a[0]), abs=1e-9)
    incl = np.asarray(track.mesh.inclination)
    distance = np.asarray(track.distance)
    assert incl[distance == 30] > 0 > incl[distance == 150]  # climbing to 100 m, then descending
    assert track.n_sectors == 3


@pytest.mark.parametrize(
    "mesh_size, match",
    [
        (0.0, r"mesh_size must be .* > 0 m, got 0.0"),
        (-1.0, r"got -1.0"),
        (500.0, r"h\.xlsx: mesh_size 500 m is larger than the track length 200.5 m"),
    ],
)
def test_mesh_size_errors(tmp_path, mesh_size, match):
    with pytest.raises(ValueError, match=match):
        load_track(_hilly(tmp_path, "h.xlsx"), mesh_size=mesh_size)


def test_coarse_mesh_warns_of_the_tightest_corner(tmp_path):
    """The 15 m right-hander (1/15 1/m at its middle, 130 m) keeps its curvature on a 2 m mesh; on a 7 m mesh
    the points round it miss the peak and the warning names the corner and the apex speed's error."""
    path = _hilly(tmp_path, "h.xlsx", config="Open")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_track(path, mesh_size=2.0)
    with pytest.warns(UserWarning, match=r"h\.xlsx: mesh_size 7 m misses the tightest corner") as caught:
        track = load_track(path, mesh_size=7.0)
    kept = np.abs(np.asarray(track.curvature))[np.abs(np.asarray(track.distance) - 130) <= 7].max()
    assert kept < 0.95 / 15
    text = str(caught[0].message)
    assert "0.06667 1/m at 130 m" in text and f"{kept:.4g} 1/m" in text
    assert f"about {np.sqrt(1 / 15 / kept) - 1:.0%} high" in text


@pytest.mark.parametrize(
    "track_file, fine, coarse", [("caltech-fsae/2019_Endurance.xlsx", 1.0, 2.0), ("Spa-Francorchamps.xlsx", 5.0, 10.0)]
)
def test_reference_tracks_warn_of_a_coarse_mesh(shared, track_file, fine, coarse):
    path = shared / "data/openlap" / track_file
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_track(path, mesh_size=fine)
    assert not [w for w in caught if "misses the tightest corner" in str(w.message)]
    with pytest.warns(UserWarning, match=f"mesh_size {coarse:g} m misses the tightest corner"):
        load_track(path, mesh_size=coarse)


def test_report_and_plots(tmp_path):
    track = load_track(_hilly(tmp_path, "h.xlsx"))
    report = track_report(track)
    assert report["n_points"] == track.n_points and report["length_m"] == pytest.approx(200.5)
    assert report["n_corners"] == 2 and len(report["apex_distances_m"]) == 2
    assert [s["sector"] for s in report["sectors"]] == [1, 2, 3]
    assert report["sectors"][1]["start_m"] == 90 and report["sectors"][-1]["end_m"] == pytest.approx(200.5)
    assert report["elevation_range_m"] == pytest.approx(5.0, abs=0.1)
    text = format_track_report(report)
    assert "Test Track" in text and "200.500 m" in text and "1/m" in text
    apexes = ", ".join(f"{d:.6g}" for d in report["apex_distances_m"])
    assert f"Geometric apexes:  2 at {apexes} m (OpenLAP's" in text
    many = {**report, "apex_distances_m": [0.5 * k for k in range(100)]}  # noisy logged data: listed in part
    assert "Geometric apexes:  100 at 0, 0.5, 1, 1.5," in format_track_report(many)
    assert "14.5, ... m (OpenLAP's" in format_track_report(many)
    paths = plot_track(track, tmp_path / "figures")
    assert [p.name for p in paths] == ["track_map.png", "track_curvature.png", "track_elevation.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
