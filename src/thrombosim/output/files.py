"""Writing results: NetCDF, CSV a spreadsheet opens, the resolved case, summary, figures.

Everything is written into a temporary folder beside the target, which is renamed into
place only when complete: a failed run leaves no half-written result folder behind.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from thrombosim.simulation import SimulationResult

# per-slice CSV columns: (dataset variable, column name, factor from SI)
SLICE_COLUMNS = [
    ("displacement", "displacement_mm", 1e3),
    ("velocity", "velocity_mm_per_s", 1e3),
    ("elongation", "elongation_mm", 1e3),
    ("strain", "strain", 1.0),
    ("axial_force", "axial_force_N", 1.0),
    ("torque", "torque_N_mm", 1e3),
    ("axial_stress", "axial_stress_kPa", 1e-3),
    ("shear_stress", "shear_stress_kPa", 1e-3),
    ("sigma_1", "sigma_1_kPa", 1e-3),
    ("sigma_2", "sigma_2_kPa", 1e-3),
    ("tau_max", "tau_max_kPa", 1e-3),
    ("von_mises_stress", "von_mises_stress_kPa", 1e-3),
    ("tresca_shear_stress", "tresca_shear_stress_kPa", 1e-3),
]
TIME_COLUMNS = [
    ("suction_pressure", "suction_pressure_kPa", 1e-3),
    ("load_force", "load_force_N", 1.0),
    ("load_torque", "load_torque_N_mm", 1e3),
    ("clot_elongation", "clot_elongation_mm", 1e3),
    ("clot_twist", "clot_twist_rad", 1.0),
    ("total_friction", "total_friction_N", 1.0),
    ("kinetic_energy", "kinetic_energy_J", 1.0),
    ("strain_energy", "strain_energy_J", 1.0),
    ("load_work", "load_work_J", 1.0),
]


@contextmanager
def atomic_directory(target: str | Path) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``target`` only if the block succeeds."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = target.parent / f".{target.name}.old.{os.getpid()}"
        os.replace(target, old)
    os.replace(tmp, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_atomic_text(path: Path, text: str) -> None:
    """Write a text file through a temporary name and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_netcdf(result: SimulationResult, path: Path) -> None:
    """``results.nc``: the dataset with units in attrs and the resolved case embedded."""
    ds = result.dataset.copy()
    ds.attrs["case_toml"] = result.case.to_toml()
    ds.attrs["summary_json"] = json.dumps(result.summary)
    ds.to_netcdf(path, engine="h5netcdf")


def write_slice_csv(result: SimulationResult, path: Path) -> None:
    """``results.csv``: long format, one row per instant and slice, in user units."""
    f = result.fields
    time = result.output.time
    n_t, n_s = f["strain"].shape
    cols = [np.repeat(time, n_s), np.tile(np.arange(1, n_s + 1), n_t)]
    cols += [np.asarray(f[name]).reshape(-1) * k for name, _, k in SLICE_COLUMNS]
    header = ["time_s", "slice"] + [c for _, c, _ in SLICE_COLUMNS]
    _write_columns(path, header, cols)


def write_time_csv(result: SimulationResult, path: Path) -> None:
    """``timeseries.csv``: one row per instant, clot-level quantities in user units."""
    f = result.fields
    cols = [result.output.time] + [np.asarray(f[name]) * k for name, _, k in TIME_COLUMNS]
    header = ["time_s"] + [c for _, c, _ in TIME_COLUMNS]
    _write_columns(path, header, cols)


def _write_columns(path: Path, header: list[str], cols: list[np.ndarray]) -> None:
    data = np.column_stack(cols)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        fmt = ["%.9g"] * len(header)
        if "slice" in header:
            fmt[header.index("slice")] = "%d"
        np.savetxt(fh, data, delimiter=",", fmt=fmt)


def write_results(result: SimulationResult, outdir: str | Path, figures: bool = True,
                  extra: Callable[[Path], None] | None = None) -> Path:
    """Write every output of a run into ``outdir`` atomically.

    Files: ``results.nc``, ``results.csv``, ``timeseries.csv``, ``case.toml``,
    ``summary.json`` and, with ``figures``, ``displacement.png``, ``stress.png``,
    ``stress_elongation.png``.

    Returns
    -------
    Path
        The output folder.
    """
    outdir = Path(outdir)
    with atomic_directory(outdir) as tmp:
        (tmp / "case.toml").write_text(result.case.to_toml())
        (tmp / "summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
        write_netcdf(result, tmp / "results.nc")
        write_slice_csv(result, tmp / "results.csv")
        write_time_csv(result, tmp / "timeseries.csv")
        if figures:
            from thrombosim.output.figures import save_standard_figures

            save_standard_figures(result, tmp)
        if extra is not None:
            extra(tmp)
    return outdir
