"""Sweep segmentation and binning on hand-made runs (known set points, transitions, warm-up) and the shared runs."""

import math

import numpy as np
import pytest

import tyre

RATE = 100


def _run(pieces, kind="cornering"):
    """A TTCRun (ISO-W, SI) from pieces (seconds, fz, gamma_deg, slip amplitude, alpha_deg set point)."""
    cols = {k: [] for k in ("fz", "gamma", "alpha", "kappa")}
    for seconds, fz, gamma, amp, alpha in pieces:
        n = int(seconds * RATE)
        sweep = amp * np.sin(2 * np.pi * np.arange(n) / n)
        cols["fz"].append(np.broadcast_to(fz, (n,)) if np.ndim(fz) == 0 else fz)
        cols["gamma"].append(np.full(n, math.radians(gamma)))
        if kind == "cornering":
            cols["alpha"].append(np.radians(sweep))
            cols["kappa"].append(np.zeros(n))
        else:
            cols["alpha"].append(np.full(n, math.radians(alpha)))
            cols["kappa"].append(sweep)
    ch = {k: np.concatenate(v).astype(float) for k, v in cols.items()}
    rng = np.random.default_rng(1)
    m = len(ch["fz"])
    ch["fz"] = ch["fz"] + rng.normal(0, 5, m)
    ch |= {
        "time": np.arange(m) / RATE,
        "speed": np.full(m, 11.1),
        "pressure": np.full(m, 83e3) + rng.normal(0, 150, m),
        "fx": -ch["kappa"] * 1e4,
        "fy": -ch["alpha"] * 1e4,
        "mz": ch["alpha"] * 100,
    }
    return tyre.TTCRun(ch, "hand.dat", "hand-made", {}, 0)


def test_cornering_sweeps_bins_transitions_and_skips():
    ramp = np.linspace(450, 900, 200)  # a 2 s load change: transition samples
    run = _run(
        [
            (3, 450, 0, 1.0, 0),  # warm-up: a small sweep (skipped: alpha range below 4 deg)
            (2, ramp, 0, 0.0, 0),  # load change: transition samples
            (8, 900, 0, 12.0, 0),  # sweep -> bin (900 N, 0 deg)
            (0.5, 450, 0, 12.0, 0),  # a blip too short to be a sweep
            (8, 900, 2, 12.0, 0),  # sweep -> bin (900 N, 2 deg)
            (8, 450, 0, 12.0, 0),  # sweep -> bin (450 N, 0 deg)
            (8, 900, 2, 12.0, 0),  # second sweep of bin (900 N, 2 deg)
        ]
    )
    seg = tyre.segment(run)
    assert seg.kind == "cornering" == tyre.run_kind(run)
    assert len(seg.sweeps) == 4 and len(seg.bins) == 3
    reasons = [r for *_, r in seg.skipped]
    assert any("alpha range" in r for r in reasons)
    assert any("shorter than" in r for r in reasons)
    assert 110 <= seg.transition_samples <= 140  # the 200-sample ramp less its ends within ±80 N of a level
    by_set = {(round(b.fz, -1), round(math.degrees(b.gamma))): b for b in seg.bins}
    assert set(by_set) == {(450, 0), (900, 0), (900, 2)}
    assert by_set[(900, 2)].sweeps == 2 and by_set[(900, 2)].n == 1600
    assert by_set[(450, 0)].n == 800 and by_set[(450, 0)].pressure == pytest.approx(83e3, abs=100)
    assert all(math.isnan(b.alpha) for b in seg.bins)
    text = seg.report()
    assert "4 sweeps in 3 bins" in text and "skipped" in text


def test_warm_up_window_is_skipped():
    run = _run([(8, 450, 0, 12.0, 0), (8, 900, 0, 12.0, 0)])
    seg = tyre.segment(run, tyre.SegmentOptions(skip_before_s=8.0))
    assert [round(b.fz, -1) for b in seg.bins] == [900]
    assert any("warm-up" in r for *_, r in seg.skipped)


def test_drive_brake_sweeps_binned_by_slip_angle():
    run = _run([(6, 450, 0, 0.2, 0), (6, 900, 0, 0.2, 0), (6, 450, 0, 0.2, 4), (6, 900, 0, 0.2, 4)], "drive/brake")
    seg = tyre.segment(run)
    assert seg.kind == "drive/brake"
    got = sorted((round(b.fz, -1), round(math.degrees(b.alpha))) for b in seg.bins)
    assert got == [(450, 0), (450, 4), (900, 0), (900, 4)]
    assert all(b.sweeps == 1 and np.ptp(b.slip) > 0.3 for b in seg.bins)


def test_a_run_without_sweeps_is_an_error():
    run = _run([(5, 450, 0, 0.5, 0)])
    with pytest.raises(ValueError, match="neither the slip angle .* nor the slip ratio"):
        tyre.segment(run)


def test_shared_runs_segment_into_the_tested_set_points(shared):
    folder = shared / "data" / "tyres" / "synthetic_ttc_format"
    corner = tyre.segment(tyre.read_ttc(folder / "B0000run1.dat"))
    assert corner.kind == "cornering" and len(corner.sweeps) == 15 and len(corner.bins) == 15
    loads = sorted({round(b.fz / 4.4482216, -1) for b in corner.bins})  # lbf
    assert loads == [50, 100, 150, 200, 250]
    assert sorted({round(math.degrees(b.gamma)) for b in corner.bins}) == [0, 2, 4]
    drive = tyre.segment(tyre.read_ttc(folder / "B0000run2.mat"))
    assert drive.kind == "drive/brake" and len(drive.bins) == 6
    assert sorted({round(math.degrees(b.alpha)) for b in drive.bins}) == [-4, 0]  # ISO: SAE SA = 4 deg


def test_speed_is_a_set_point():
    run = _run([(8, 450, 0, 12.0, 0), (8, 450, 0, 12.0, 0)])
    run.channels["speed"][800:] = 20.0  # the second sweep at 72 km/h
    seg = tyre.segment(run)
    assert sorted(round(b.speed, 1) for b in seg.bins) == [11.1, 20.0]
    assert all(b.n == 800 for b in seg.bins)
