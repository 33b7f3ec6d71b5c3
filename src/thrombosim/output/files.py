"""Writing results: NetCDF, CSV a spreadsheet opens, the resolved case, summary, figures.

Everything is written into a temporary folder beside the target, which is renamed into
place only when complete (:mod:`thrombosim.output.policy`): a failed run leaves no
half-written result folder behind and nothing of the user's is replaced. Values are SI
inside; each column names its unit and is converted in one place
(:func:`thrombosim.case.units.to_unit`).
"""

from __future__ import annotations

import csv
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from thrombosim.case.units import to_unit
from thrombosim.cli_common import dumps
from thrombosim.output.policy import atomic_output_dir
from thrombosim.simulation import SimulationResult

# CSV columns: (result variable, column name, unit); values are converted from SI by
# thrombosim.case.units.to_unit, the one place where output units are applied
SLICE_COLUMNS = [
    ("displacement", "displacement_mm", "mm"),
    ("velocity", "velocity_mm_per_s", "mm/s"),
    ("elongation", "elongation_mm", "mm"),
    ("strain", "strain", "1"),
    ("axial_force", "axial_force_N", "N"),
    ("torque", "torque_N_mm", "N*mm"),
    ("axial_stress", "axial_stress_kPa", "kPa"),
    ("shear_stress", "shear_stress_kPa", "kPa"),
    ("sigma_1", "sigma_1_kPa", "kPa"),
    ("sigma_2", "sigma_2_kPa", "kPa"),
    ("tau_max", "tau_max_kPa", "kPa"),
    ("von_mises_stress", "von_mises_stress_kPa", "kPa"),
    ("tresca_shear_stress", "tresca_shear_stress_kPa", "kPa"),
]
TIME_COLUMNS = [
    ("suction_pressure", "suction_pressure_kPa", "kPa"),
    ("load_force", "load_force_N", "N"),
    ("load_torque", "load_torque_N_mm", "N*mm"),
    ("clot_elongation", "clot_elongation_mm", "mm"),
    ("clot_twist", "clot_twist_rad", "1"),
    ("total_friction", "total_friction_N", "N"),
    ("kinetic_energy", "kinetic_energy_J", "J"),
    ("strain_energy", "strain_energy_J", "J"),
    ("load_work", "load_work_J", "J"),
]


def write_netcdf(result: SimulationResult, path: Path) -> None:
    """``results.nc``: the dataset with units in attrs and the resolved case embedded."""
    ds = result.dataset.copy()
    ds.attrs["case_toml"] = result.case.to_toml()
    ds.attrs["summary_json"] = dumps(result.summary, indent=None)
    ds.to_netcdf(path, engine="h5netcdf")


def write_slice_csv(result: SimulationResult, path: Path) -> None:
    """``results.csv``: long format, one row per instant and slice, in user units."""
    f = result.fields
    time = result.output.time
    n_t, n_s = f["strain"].shape
    cols = [np.repeat(time, n_s), np.tile(np.arange(1, n_s + 1), n_t)]
    cols += [to_unit(np.asarray(f[name]).reshape(-1), u) for name, _, u in SLICE_COLUMNS]
    header = ["time_s", "slice"] + [c for _, c, _ in SLICE_COLUMNS]
    _write_columns(path, header, cols)


def write_time_csv(result: SimulationResult, path: Path) -> None:
    """``timeseries.csv``: one row per instant, clot-level quantities in user units."""
    f = result.fields
    cols = [result.output.time] + [to_unit(np.asarray(f[name]), u) for name, _, u in TIME_COLUMNS]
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


def write_case(case, folder: Path) -> None:
    """``case.toml`` that re-runs from ``folder`` alone: a suction table is copied beside it
    (as ``suction_table.csv``) and referred to by that relative name."""
    data = case.to_dict()
    if case.suction.table is not None:
        src = Path(case.suction.table)
        if not src.is_absolute() and case.base_dir is not None:
            src = Path(case.base_dir) / src
        shutil.copyfile(src, folder / "suction_table.csv")
        data["suction"]["table"] = "suction_table.csv"
    import tomli_w

    (folder / "case.toml").write_text(tomli_w.dumps(data))


def write_results(result: SimulationResult, outdir: str | Path, figures: bool = True,
                  extra: Callable[[Path], None] | None = None, overwrite: bool = False,
                  inputs: Iterable[str | Path] = (), command: str = "run") -> Path:
    """Write every output of a run into ``outdir`` atomically.

    Files: ``results.nc``, ``results.csv``, ``timeseries.csv``, ``case.toml`` (with the
    suction table copied beside it), ``summary.json`` and, with ``figures``,
    ``displacement.png``, ``stress.png``, ``stress_elongation.png``.

    Parameters
    ----------
    result : SimulationResult
        What :func:`thrombosim.simulate` returned.
    outdir : str or Path
        The results folder; the policy of :mod:`thrombosim.output.policy` applies.
    figures : bool
        Also write the PNG figures.
    extra : callable, optional
        Called with the temporary folder to add files of its own.
    overwrite : bool
        Replace a previous result of the same command.
    inputs : iterable of path
        Files the run read (never inside a replaced folder).
    command : str
        Command recorded in the result marker.

    Returns
    -------
    Path
        The output folder.
    """
    outdir = Path(outdir)
    with atomic_output_dir(outdir, command, overwrite, inputs) as tmp:
        write_case(result.case, tmp)
        (tmp / "summary.json").write_text(dumps(result.summary) + "\n")
        write_netcdf(result, tmp / "results.nc")
        write_slice_csv(result, tmp / "results.csv")
        write_time_csv(result, tmp / "timeseries.csv")
        if figures:
            from thrombosim.output.figures import save_standard_figures

            save_standard_figures(result, tmp)
        if extra is not None:
            extra(tmp)
    return outdir
