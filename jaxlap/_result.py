"""The lap result: lap and sector times, channels, KPIs and their exports (summary JSON, channels CSV, 50 Hz log)."""

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np

import solver

from .io._cells import output_folder

EXPORT_FREQUENCY = 50.0  # Hz, OpenLAP's time-based export rate


@dataclasses.dataclass(frozen=True)
class LapResult:
    """A solved lap (NumPy values, ready for reports).

    Attributes:
      lap_time: Lap time, s.
      sector_times: Time per sector, s; each segment counts in the sector it starts in, so they add up to
        `lap_time`.
      sector_times_openlap: OpenLAP's own sector times (max - min of the cumulative time inside a sector, which
        drops the boundary segments), s.
      channels: Per-mesh-point channels, name -> array; units in `units`.
      units: Channel name -> unit.
      kpis: Key performance indicators, name -> value (units in the names).
      car: Car name.
      track: Track name.
      settings: Inputs' names and solver settings.
      warnings: Warnings raised while solving, one line each.
    """

    lap_time: float
    sector_times: np.ndarray
    sector_times_openlap: np.ndarray
    channels: dict
    units: dict
    kpis: dict
    car: str
    track: str
    settings: dict
    warnings: tuple[str, ...] = ()

    def summary(self) -> dict:
        """The JSON-ready summary: lap time, sectors, KPIs, inputs and settings."""
        return {
            "car": self.car,
            "track": self.track,
            "lap_time_s": self.lap_time,
            "sector_times_s": [float(t) for t in self.sector_times],
            "sector_times_openlap_s": [float(t) for t in self.sector_times_openlap],
            "kpis": self.kpis,
            "settings": self.settings,
            "warnings": list(self.warnings),
        }

    def write(self, out_dir) -> list[Path]:
        """Write summary.json, channels.csv and export_50Hz.csv into `out_dir`; returns the paths."""
        out = output_folder(out_dir)
        paths = [out / "summary.json", out / "channels.csv", out / "export_50Hz.csv"]
        paths[0].write_text(json.dumps(self.summary(), indent=2) + "\n")
        self.write_channels_csv(paths[1])
        self.write_time_export(paths[2])
        return paths

    def write_channels_csv(self, path) -> None:
        """One row per mesh point; the header gives each channel with its unit, e.g. `speed [m/s]`."""
        names = list(self.channels)
        columns = [np.asarray(self.channels[n], dtype=float) for n in names]
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow([f"{n} [{self.units[n]}]" for n in names])
            for row in zip(*columns):
                writer.writerow([f"{x:.10g}" for x in row])

    def write_time_export(self, path, frequency: float = EXPORT_FREQUENCY) -> None:
        """Time-based export like OpenLAP's: every channel linearly interpolated at `frequency` (Hz) from t = 0
        (gear by nearest neighbour), with a short header block."""
        t = np.asarray(self.channels["time"], dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError("cannot export a lap that was not completed (non-finite time)")
        samples = np.arange(0.0, t[-1] + 0.5 / frequency, 1.0 / frequency)
        names = [n for n in self.channels if n != "time"]
        data = [samples]
        for n in names:
            y = np.asarray(self.channels[n], dtype=float)
            if n == "gear":
                right = np.clip(np.searchsorted(t, samples), 1, len(t) - 1)
                nearest = np.where(samples - t[right - 1] <= t[right] - samples, right - 1, right)
                data.append(y[nearest])
            else:
                data.append(np.interp(samples, t, y))
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            for key, value in (
                ("Format", "jaxlap export"),
                ("Venue", self.track),
                ("Vehicle", self.car),
                ("Frequency [Hz]", f"{frequency:g}"),
            ):
                writer.writerow([key, value])
            writer.writerow([])
            writer.writerow(["time"] + names)
            writer.writerow(["s"] + [self.units[n] for n in names])
            for row in zip(*data):
                writer.writerow([f"{x:.8g}" for x in row])


def kpis(channels: dict, sector: np.ndarray, vehicle_top_speed: float, n_gears: int) -> dict:
    """OpenLAP's KPIs from the channels (percentages are of mesh points, i.e. of distance on a uniform mesh;
    `percent_in_gear` has one entry per gear of the car's `n_gears`, unused ones 0).

    `speed_mean_mps` is likewise the mean over the mesh points (over distance; the lap's average speed, length /
    lap time, is lower); `vehicle_top_speed_mps` the rev-limited top speed (OpenLAP's `v_max`).
    `percent_in_full_throttle` is computed from the final throttle trace (OpenLAP's own value has a bug).
    """
    v = channels["speed"]
    throttle = channels["throttle"]
    brake = channels["brake_pressure"]
    gear = channels["gear"].astype(int)
    ay = channels["lat_acc"]
    n = len(v)

    def pct(mask):
        return float(100.0 * np.count_nonzero(mask) / n)

    sectors = sorted(set(int(s) for s in sector))
    return {
        "percent_in_corners": pct(channels["curvature"] != 0),
        "percent_in_accel": pct(throttle > 0),
        "percent_in_decel": pct(brake > 0),
        "percent_in_coast": pct((throttle == 0) & (brake == 0)),
        "percent_in_full_throttle": pct(throttle >= 1.0),
        "percent_in_gear": [pct(gear == g) for g in range(1, n_gears + 1)],
        "gear_shifts": int(np.count_nonzero(np.diff(gear))),
        "speed_min_mps": float(v.min()),
        "speed_max_mps": float(v.max()),
        "speed_mean_mps": float(v.mean()),
        "sector_speed_min_mps": [float(v[sector == s].min()) for s in sectors],
        "sector_speed_max_mps": [float(v[sector == s].max()) for s in sectors],
        "lat_acc_max_mps2": float(ay[np.argmax(np.abs(ay))]),  # OpenLAP's KPI: the signed ay of largest |ay|
        "long_acc_max_mps2": float(channels["long_acc"].max()),
        "long_acc_min_mps2": float(channels["long_acc"].min()),
        "vehicle_top_speed_mps": float(vehicle_top_speed),
        "fuel_used_kg": float(channels["fuel_used"][-1]),
        "energy_used_J": float(channels["energy_used"][-1]),
    }


def from_solution(
    sol: solver.LapSolution,
    sector: np.ndarray,
    top_speed: float,
    car: str,
    track: str,
    settings: dict,
    n_gears: int,
) -> LapResult:
    """Convert the solver's JAX result to a `LapResult` (`n_gears`: the car's number of gears)."""
    channels = {name: np.asarray(value) for name, value in sol.channels.items()}
    channels["gear"] = channels["gear"].astype(int)
    for flag in ("from_forward_pass", "power_limited_corner"):
        channels[flag] = channels[flag].astype(int)
    return LapResult(
        lap_time=float(sol.lap_time),
        sector_times=np.asarray(sol.sector_times),
        sector_times_openlap=np.asarray(sol.sector_times_openlap),
        channels=channels,
        units=dict(solver.CHANNEL_UNITS),
        kpis=kpis(channels, sector, top_speed, n_gears),
        car=car,
        track=track,
        settings=settings,
    )
