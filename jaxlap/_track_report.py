"""A summary of a meshed track for design reports: length, corners, apexes, sectors, elevation, curvature."""

import numpy as np

from ._track import Track

SHOWN_APEXES = 30  # apexes the text lists (noisy logged data may have hundreds; the dict keeps every one)


def _runs(mask: np.ndarray, closed: bool) -> list[tuple[int, int]]:
    """(first, last) index of each contiguous run of True; on a closed track a run across the start counts
    once."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    runs = list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))
    if closed and len(runs) > 1 and mask[0] and mask[-1]:
        runs[0] = (runs.pop()[0], runs[0][1])
    return [(int(a), int(b)) for a, b in runs]


def track_report(track: Track, corner_curvature: float = 1e-3) -> dict:
    """Summarise a meshed track.

    Args:
      track: The meshed track.
      corner_curvature: |curvature| above which a point belongs to a corner, 1/m (1e-3: radius below 1 km). A
        corner is a run of such points turning one way: a left-right chicane counts two, and so do the skidpad's
        two circles (a closed track's run across the start joins only runs turning the same way).

    Returns:
      A dict with name, config, direction, mirror, mode, length_m, n_points, mesh_size_m, n_corners,
      corner_curvature_1pm, apex_indices, apex_distances_m, sectors (list of dicts with sector, start_m,
      end_m, length_m), elevation_min_m, elevation_max_m, elevation_range_m, max_abs_curvature_1pm and
      min_radius_m (inf for a straight track).
    """
    distance = np.asarray(track.distance)
    signed = np.asarray(track.curvature)
    curvature = np.abs(signed)
    elevation = np.asarray(track.elevation)
    sector = np.asarray(track.mesh.sector)
    apex = np.asarray(track.apex)
    length = float(distance[-1])
    starts = np.flatnonzero(np.concatenate(([True], np.diff(sector) != 0)))
    ends = np.append(starts[1:], len(distance) - 1)
    sectors = [
        {
            "sector": int(sector[a]),
            "start_m": float(distance[a]),
            "end_m": float(distance[b]),
            "length_m": float(distance[b] - distance[a]),
        }
        for a, b in zip(starts, ends)
    ]
    max_curvature = float(curvature.max())
    return {
        "name": track.info.name,
        "config": track.info.config,
        "direction": track.info.direction,
        "mirror": track.info.mirror,
        "mode": track.info.mode,
        "length_m": length,
        "n_points": int(track.n_points),
        "mesh_size_m": float(track.mesh_size),
        "n_corners": sum(len(_runs(side * signed > corner_curvature, track.closed)) for side in (1, -1)),
        "corner_curvature_1pm": float(corner_curvature),
        "apex_indices": apex.tolist(),
        "apex_distances_m": distance[apex].tolist(),
        "sectors": sectors,
        "elevation_min_m": float(elevation.min()),
        "elevation_max_m": float(elevation.max()),
        "elevation_range_m": float(elevation.max() - elevation.min()),
        "max_abs_curvature_1pm": max_curvature,
        "min_radius_m": 1.0 / max_curvature if max_curvature > 0 else float("inf"),
    }


def format_track_report(report: dict) -> str:
    """Format a `track_report` dict as a readable text block with units."""
    shown = report["apex_distances_m"][:SHOWN_APEXES]
    apexes = ", ".join(f"{d:.6g}" for d in shown) + (", ..." if len(report["apex_distances_m"]) > len(shown) else "")
    lines = [
        f"Track: {report['name']} ({report['config']}, {report['direction']}, mirror {report['mirror']}, "
        f"{report['mode']})",
        f"  Length:            {report['length_m']:.3f} m",
        f"  Mesh:              {report['n_points']} points at {report['mesh_size_m']:g} m",
        f"  Corners:           {report['n_corners']} (runs of |curvature| > {report['corner_curvature_1pm']:g} 1/m "
        "turning one way)",
        f"  Geometric apexes:  {len(report['apex_distances_m'])}"
        + (f" at {apexes} m" if apexes else "")
        + " (OpenLAP's: the first point of each curvature peak, none at the track's ends)",
        f"  Elevation:         {report['elevation_min_m']:.1f} to {report['elevation_max_m']:.1f} m "
        f"(range {report['elevation_range_m']:.1f} m)",
        f"  Max |curvature|:   {report['max_abs_curvature_1pm']:.4g} 1/m (min radius {report['min_radius_m']:.4g} m)",
        "  Sectors:",
    ]
    lines += [
        f"    {s['sector']}: {s['start_m']:.1f} to {s['end_m']:.1f} m ({s['length_m']:.1f} m)"
        for s in report["sectors"]
    ]
    return "\n".join(lines)
