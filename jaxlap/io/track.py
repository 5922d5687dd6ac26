"""Load an OpenTRACK file (shape-data workbook or logged-data CSV) and mesh it as OpenLAP does.

The meshing follows `openlap.md` §c: coarse curvature points, a uniform mesh, pchip curvature, linear
elevation, banking and grip, 'previous' sectors, the map with its closed-track closures, the inclination with
its end-point rule and 5-point smoothing, and the Direction/Mirror edits.
"""

import dataclasses
import warnings
from pathlib import Path

import jax
import numpy as np

import solver

from .._track import Track, TrackInfo
from .logged_data import FILTER_DT, moving_average, read_logged_data
from .track_workbook import ShapeData, read_track_workbook

#: Default mesh spacing, m (OpenLAP used 1 m; 0.5 m resolves FSAE corners better).
MESH_SIZE = 0.5
# A closed track whose end lies further than this share of its length from its start (after its heading is
# closed) is most likely not a circuit: a straight or an open sprint with Config left at Closed.
CLOSURE_GAP_SHARE = 0.5
# A mesh that keeps less than this share of the tightest corner's curvature gets a warning: that corner's apex
# speed comes out about 2.6 % high (the speed goes as 1/sqrt(curvature)).
CURVATURE_RESOLVED = 0.95


@dataclasses.dataclass(frozen=True)
class _Coarse:
    """Coarse channels before meshing: (position [m], value) arrays per channel, SI units and radians."""

    info: TrackInfo
    length: float
    curvature: tuple[np.ndarray, np.ndarray]
    elevation: tuple[np.ndarray, np.ndarray]
    banking: tuple[np.ndarray, np.ndarray]
    grip: tuple[np.ndarray, np.ndarray]
    sector: tuple[np.ndarray, np.ndarray]


def pchip(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Shape-preserving piecewise cubic Hermite interpolation with extrapolation (MATLAB `pchip`).

    Interior slopes are the weighted harmonic mean of the neighbouring secants (0 where they change sign);
    the end slopes use the one-sided three-point formula, limited to keep the shape (Fritsch-Carlson), as in
    MATLAB and `scipy.interpolate.PchipInterpolator(extrapolate=True)`. Beyond the ends the end cubics are
    continued.

    Args:
      x: Strictly increasing breakpoints, shape (k,).
      y: Values at the breakpoints, shape (k,).
      xq: Query points, shape (m,).

    Returns:
      The interpolated values, shape (m,).
    """
    x, y, xq = (np.asarray(a, dtype=np.float64) for a in (x, y, xq))
    if x.shape[0] == 1:
        return np.full(xq.shape, y[0])
    h = np.diff(x)
    delta = np.diff(y) / h
    d = np.full(x.shape, delta[0]) if x.shape[0] == 2 else np.zeros_like(x)
    if x.shape[0] > 2:
        w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
        same = np.sign(delta[1:]) * np.sign(delta[:-1]) > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
        d[1:-1] = np.where(same, harmonic, 0.0)
        for end, (h0, h1, m0, m1) in (
            (0, (h[0], h[1], delta[0], delta[1])),
            (-1, (h[-1], h[-2], delta[-1], delta[-2])),
        ):
            slope = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
            if np.sign(slope) != np.sign(m0):
                slope = 0.0
            elif np.sign(m0) != np.sign(m1) and abs(slope) > abs(3 * m0):
                slope = 3 * m0
            d[end] = slope
    k = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.shape[0] - 2)
    t = xq - x[k]
    c3 = (d[k] + d[k + 1] - 2 * delta[k]) / h[k]
    c2 = (delta[k] - d[k]) / h[k] - c3
    return ((c3 / h[k] * t + c2) * t + d[k]) * t + y[k]


def _linear(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Linear interpolation with linear extrapolation beyond both ends (constant for a single point)."""
    if x.shape[0] == 1:
        return np.full(xq.shape, y[0])
    out = np.interp(xq, x, y)
    left, right = xq < x[0], xq > x[-1]
    out[left] = y[0] + (xq[left] - x[0]) * (y[1] - y[0]) / (x[1] - x[0])
    out[right] = y[-1] + (xq[right] - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2])
    return out


def _previous(x: np.ndarray, y: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """'previous' interpolation: the value of the last breakpoint at or before each query (the first one
    before x[0])."""
    return y[np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.shape[0] - 1)]


def _coarse_from_shape(shape: ShapeData) -> _Coarse:
    """OpenLAP's shape-data pre-processing (`openlap.md` §c, steps 1-5; the kappa split never triggers)."""
    kind = -shape.segment_type if shape.info.mirror == "On" else shape.segment_type
    # Merge consecutive straights.
    merged: list[list[float]] = []
    for t, length, radius in zip(kind, shape.length, shape.radius):
        if t == 0 and merged and merged[-1][0] == 0:
            merged[-1][1] += length
        else:
            merged.append([t, length, radius])
    seg = np.asarray(merged, dtype=np.float64)
    end = np.cumsum(seg[:, 1])
    start = end - seg[:, 1]
    length = float(end[-1])
    xs, rs = [], []
    for t, l_seg, radius, s0, s1 in zip(seg[:, 0], seg[:, 1], seg[:, 2], start, end):
        if t == 0:
            xs += [s0, s1]
            rs += [0.0, 0.0]
        else:
            xs.append(s0 + l_seg / 2)
            rs.append(t / radius)

    def within(points: np.ndarray, sheet: str) -> tuple[np.ndarray, np.ndarray]:
        keep = points[:, 0] <= length
        if not keep.all():
            beyond = ", ".join(f"{x:g} m" for x in points[~keep, 0][:5]) + (", ..." if (~keep).sum() > 5 else "")
            warnings.warn(
                f"{shape.info.source}: sheet {sheet!r}: points beyond the track's length L = {length:g} m are "
                f"ignored ({beyond})",
                UserWarning,
                stacklevel=3,
            )
        return points[keep, 0], points[keep, 1]

    inside = shape.sectors[:, 0] < length
    sectors = shape.sectors[inside]
    if 0 < sectors.shape[0] < shape.sectors.shape[0]:
        beyond = ", ".join(f"sector {int(k)} at {x:g} m" for x, k in shape.sectors[~inside])
        warnings.warn(
            f"{shape.info.source}: sheet 'Sectors': sectors that start at or beyond the track's length L = "
            f"{length:g} m are ignored ({beyond})",
            UserWarning,
            stacklevel=3,
        )
    if sectors.shape[0] == 0:
        raise ValueError(f"{shape.info.source}: sheet 'Sectors': every sector starts at or beyond L = {length:g} m")
    sectors = np.vstack([sectors, [length, sectors[-1, 1]]])
    bank_x, bank = within(shape.banking, "Banking")
    return _Coarse(
        info=shape.info,
        length=length,
        curvature=(np.asarray(xs), np.asarray(rs)),
        elevation=within(shape.elevation, "Elevation"),
        banking=(bank_x, np.deg2rad(bank)),
        grip=within(shape.grip, "Grip Factors"),
        sector=(sectors[:, 0], sectors[:, 1]),
    )


def mesh_points(length: float, mesh_size: float) -> np.ndarray:
    """Uniform mesh positions: 0, h, 2h, ... <= L, with L appended when the last of them falls short of L.

    With h = 1 m this is OpenLAP's rule (0, 1, ..., floor(L), plus L when L is fractional) and reproduces its
    point count. For other h we append L whenever it is not already a mesh point (tolerance 1e-9 h), so the
    mesh always ends at L; OpenLAP instead steps to floor(L) and can stop short of an integer L (`openlap.md`
    §g item 2).

    Args:
      length: Track length L, m.
      mesh_size: Mesh spacing h, m.

    Returns:
      The positions, m, shape (n,).
    """
    tol = 1e-9 * mesh_size
    count = int(np.floor(length / mesh_size + 1e-9))
    x = mesh_size * np.arange(count + 1, dtype=np.float64)
    x[-1] = min(x[-1], length)
    if length - x[-1] > tol:
        x = np.append(x, length)
    return x


def _findpeaks(y: np.ndarray) -> np.ndarray:
    """0-based indices of strict local maxima (first sample of a flat top), never the end points (MATLAB
    findpeaks)."""
    starts = np.flatnonzero(np.concatenate(([True], np.diff(y) != 0)))
    v = y[starts]
    peak = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])) + 1
    return starts[peak]


def _grade(z: np.ndarray, x: np.ndarray, closed: bool) -> np.ndarray:
    """Road grade angle, rad, positive uphill, smoothed over 5 points (OpenLAP's incl with its sign flipped).

    atan(dZ/dx) over each segment; the last point repeats the last segment for an open track and takes
    (second-to-last + first segment) / 2 for a closed one (`openlap.md` §g item 19).
    """
    seg = np.arctan(np.diff(z) / np.diff(x))
    last = (seg[-2] + seg[0]) / 2 if closed and seg.shape[0] > 1 else seg[-1]
    return moving_average(np.append(seg, last), 5)


def _map(x: np.ndarray, dx: np.ndarray, r: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Map X, Y, m: chain the segments along the heading sum(dx * r), closing the heading on closed tracks."""
    heading = np.cumsum(dx * r)
    if closed:
        residual = np.mod(heading[-1], 2 * np.pi)
        if residual > np.pi:
            residual -= 2 * np.pi
        heading = heading - x / x[-1] * residual
    step_x, step_y = dx[:-1] * np.cos(heading[:-1]), dx[:-1] * np.sin(heading[:-1])
    return np.concatenate(([0.0], np.cumsum(step_x))), np.concatenate(([0.0], np.cumsum(step_y)))


def _how_high(peak: float, kept: float) -> str:
    """How far a corner's apex speed comes out high where the mesh keeps `kept` of its curvature `peak` (1/m): the
    speed goes as 1/sqrt(curvature), and a corner the mesh misses altogether is no limit."""
    if kept < 0.01 * peak:
        return "unlimited by it"
    return f"about {np.sqrt(peak / kept) - 1:.0%} high"


def _warn_of_a_coarse_mesh(coarse: _Coarse, x: np.ndarray, r: np.ndarray, mesh_size: float) -> None:
    """A warning where the mesh points `x` (m) round the data's tightest corner keep less than `CURVATURE_RESOLVED`
    of its curvature (`r` is the mesh's, 1/m)."""
    at, peak = coarse.curvature[0], np.abs(coarse.curvature[1])
    k = int(np.argmax(peak))
    near = np.abs(x - at[k]) <= mesh_size
    kept = float(np.max(np.abs(r[near]), initial=0.0))
    if kept < CURVATURE_RESOLVED * peak[k]:
        warnings.warn(
            f"{coarse.info.source}: mesh_size {mesh_size:g} m misses the tightest corner: its curvature is "
            f"{peak[k]:.4g} 1/m at {at[k]:.0f} m in the data but {kept:.4g} 1/m ({kept / peak[k]:.0%}) on the mesh, "
            f"so its apex speed comes out {_how_high(peak[k], kept)}; use a finer "
            "mesh (OpenLAP used 1 m)",
            UserWarning,
            stacklevel=4,
        )


def _check_sectors(coarse: _Coarse, sector: np.ndarray, mesh_size: float) -> None:
    """ValueError where a sector number 1..n holds no mesh point: sectors are numbered 1, 2, ... and each must be
    longer than the mesh spacing (an empty sector would have no time)."""
    present = np.unique(np.rint(sector).astype(int))
    missing = sorted(set(range(1, int(present.max()) + 1)) - set(present.tolist()))
    if missing:
        raise ValueError(
            f"{coarse.info.source}: sector(s) {', '.join(map(str, missing))} of 1..{int(present.max())} hold no mesh "
            f"point: sectors are numbered 1, 2, ... along the track, each longer than the mesh spacing "
            f"({mesh_size:g} m)"
        )


def _warn_of_an_open_circuit(coarse: _Coarse, mesh_size: float) -> None:
    """A warning where a Closed track's map, its heading closed, ends more than `CLOSURE_GAP_SHARE` of its length
    from its start: no circuit. The map is drawn on a mesh no coarser than `MESH_SIZE`, so that a coarse lap mesh
    (whose corners lose curvature) does not open a circuit."""
    length = coarse.length
    x = mesh_points(length, min(mesh_size, MESH_SIZE))
    dx = np.append(np.diff(x), x[-1] - x[-2])
    px, py = _map(x, dx, pchip(*coarse.curvature, x), closed=True)
    gap = float(np.hypot(px[-1] - px[0], py[-1] - py[0]))
    if gap > CLOSURE_GAP_SHARE * length:
        warnings.warn(
            f"{coarse.info.source}: Config is Closed, but the track's end lies {gap:.0f} m from its start "
            f"(length {length:g} m), so it is no circuit: the lap joins its end to its start anyway (a flying "
            "lap); set Config to Open for a sprint or an acceleration run from rest",
            UserWarning,
            stacklevel=4,
        )


#: Longer than any track a lap simulation drives, m (the Isle of Man TT course is 60.7 km): a track this long is
#: most likely in another length unit (a workbook typed in mm is 1000 times its length).
MAX_TRACK_LENGTH = 100e3


def _length_unit_hint(info: TrackInfo) -> str:
    """Where a track's length unit is set: line 12 of a logged-data CSV, the Shape sheet of a workbook."""
    if info.mode == "logged data":
        return "is the distance unit on line 12, column 1, the data's?"
    return "are the section lengths and corner radii in metres?"


def _mesh(coarse: _Coarse, mesh_size: float) -> Track:
    """Mesh the coarse channels and apply the map edits (`openlap.md` §c Meshing, Map, Apexes, Map edit)."""
    length = coarse.length
    if not np.isfinite(mesh_size) or mesh_size <= 0:
        raise ValueError(f"mesh_size must be a finite length > 0 m, got {mesh_size}")
    if mesh_size > length:
        raise ValueError(
            f"{coarse.info.source}: mesh_size {mesh_size:g} m is larger than the track length {length:.4g} m "
            f"({_length_unit_hint(coarse.info)})"
        )
    if length > MAX_TRACK_LENGTH:
        warnings.warn(
            f"{coarse.info.source}: the track is {length / 1e3:.4g} km long, longer than any circuit (the longest "
            f"road courses are about 60 km): {_length_unit_hint(coarse.info)}",
            UserWarning,
            stacklevel=3,
        )
    closed = coarse.info.config == "Closed"
    x = mesh_points(length, mesh_size)
    dx = np.diff(x)
    dx = np.append(dx, dx[-1])
    r = pchip(*coarse.curvature, x)
    z = _linear(*coarse.elevation, x)
    bank = _linear(*coarse.banking, x)
    grip = _linear(*coarse.grip, x)
    sector = _previous(*coarse.sector, x)
    _check_sectors(coarse, sector, mesh_size)
    _warn_of_a_coarse_mesh(coarse, x, r, mesh_size)
    px, py = _map(x, dx, r, closed)
    if closed:
        _warn_of_an_open_circuit(coarse, mesh_size)
    if coarse.info.direction == "Backward":
        r, bank = -r[::-1], -bank[::-1]
        z, grip, sector, px, py = (a[::-1] for a in (z, grip, sector, px, py))
    if closed:
        frac = x / length
        px, py, z, bank = (a - frac * (a[-1] - a[0]) for a in (px, py, z, bank))
    mesh = solver.Mesh(
        distance=jax.device_put(x),
        dx=jax.device_put(dx),
        curvature=jax.device_put(r),
        elevation=jax.device_put(z),
        inclination=jax.device_put(_grade(z, x, closed)),
        banking=jax.device_put(bank),
        grip=jax.device_put(grip),
        sector=jax.device_put(np.rint(sector).astype(np.int32)),
        closed=closed,
    )
    return Track(
        mesh=mesh,
        x=jax.device_put(px),
        y=jax.device_put(py),
        apex=jax.device_put(_findpeaks(np.abs(r)).astype(np.int32)),
        mesh_size=jax.device_put(np.float64(mesh_size)),
        info=coarse.info,
    )


def load_track(
    path: str | Path, mesh_size: float | None = None, log_mode: str | None = None, filter_dt: float | None = None
) -> Track:
    """Load and mesh an OpenTRACK track file.

    The suffix picks the format: `.xlsx` is a shape-data workbook, `.csv` a logged-data file. Both are meshed
    OpenLAP's way (`openlap.md` §c), converted to SI: banking in rad, inclination as the road grade angle in
    rad, positive uphill (minus OpenLAP's incl), curvature in 1/m, left positive.

    Deviations from OpenLAP, chosen deliberately:
      * Mesh end: points 0, h, 2h, ... <= L, with L appended unless it is already a mesh point (see
        `mesh_points`); identical to OpenLAP at h = 1 m.
      * Direction Backward flips every channel including the grip factor (OpenLAP's typo leaves grip
        unflipped) and the apexes are found on the flipped curvature (OpenLAP's apex index is off by one).
        The inclination is always recomputed from the final elevation, which equals OpenLAP's for every
        forward track and for closed ones.
      * Sector positions before the first Sectors row take the first sector (where MATLAB's 'previous' has no
        value).
      * Mirror On negates the curvature only, not the banking, as OpenLAP does.

    Args:
      path: A `.xlsx` shape-data workbook or a `.csv` logged-data file.
      mesh_size: Mesh spacing, m (> 0 and at most the track length; None: `MESH_SIZE`; OpenLAP's default is 1 m).
      log_mode: Curvature source for logged data: "latacc" (a_y / v^2, the default) or "yaw" (yaw rate / v);
        OpenLAP's "speed & latacc" and "speed & yaw" work too. None means not given; any other value is an error
        for a shape-data workbook.
      filter_dt: Moving-average window for logged data, s (None: `FILTER_DT`); an error for a workbook.

    Returns:
      The meshed `jaxlap.Track`.

    Raises:
      ValueError: An unsupported suffix, an invalid mesh_size, a log_mode or filter_dt for a workbook, or any reader
        error (the message names the file, sheet or line, row and parameter).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".xlsx":
        for name, value in (("log_mode", log_mode), ("filter_dt", filter_dt)):
            if value is not None:
                raise ValueError(
                    f"{path}: {name} {value!r} applies to logged-data .csv tracks only, not to a shape-data workbook"
                )
        coarse = _coarse_from_shape(read_track_workbook(path))
    elif suffix == ".csv":
        log = read_logged_data(path, log_mode=log_mode, filter_dt=FILTER_DT if filter_dt is None else filter_dt)
        coarse = _Coarse(
            info=log.info,
            length=float(log.distance[-1]),
            curvature=(log.distance, log.curvature),
            elevation=(log.distance, log.elevation),
            banking=(log.distance, log.banking),
            grip=(log.distance, log.grip),
            sector=(log.distance, log.sector),
        )
    else:
        raise ValueError(
            f"{path}: unsupported track file suffix {path.suffix!r}; expected .xlsx (an OpenTRACK shape-data "
            "workbook), .csv (logged data), .npz or .json (a saved track)"
        )
    return _mesh(coarse, float(MESH_SIZE if mesh_size is None else mesh_size))
