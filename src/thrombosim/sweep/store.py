"""Sweep results on disk: a Zarr store written block by block, exported to NetCDF and CSV.

The results of a sweep form one :class:`xarray.Dataset`:

- a **grid** sweep has one dimension per varied field, named by its dotted key
  (``"suction.pressure"``), with the values as coordinate in the field's unit (attribute
  ``units``);
- a **sample** sweep has the dimension ``"sample"``, and each varied field is a data
  variable over ``sample`` named by its dotted key (attribute ``units``);
- over those dimensions: ``outcome`` (int8: 0 stuck, 1 extracted whole, 2 fragmented,
  3 corked, 4 ingested, -1 failed; attributes ``flag_values`` and ``flag_meanings``) and the
  float summary quantities of :data:`RESULT_VARIABLES` (NaN where a run gives none, or failed), each
  with its ``units``;
- attributes ``base_case_toml``, ``sweep_spec`` (TOML text), ``thrombosim_version`` and
  ``kind`` (``"grid"`` or ``"sample"``).

In the result folder, ``results.zarr`` holds this dataset while the sweep runs: it is
divided into blocks of cases (one Zarr chunk each), and a block is written as soon as its
cases are computed, its ``outcome`` last, so a block whose outcome holds no
:data:`NOT_COMPUTED` is complete. ``results.nc`` and ``results.csv`` are written when the
sweep is complete; ``failures.jsonl`` lists the cases that failed with their message.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from thrombosim.model.risk import OUTCOMES, outcome_name

#: Float result variables: summary key -> unit.
RESULT_VARIABLES: dict[str, str] = {
    "max_von_mises_stress_kPa": "kPa",
    "max_elongation_mm": "mm",
    "max_strain": "1",
    "extraction_time_s": "s",
    "safety_factor": "1",
    "peak_suction_force_N": "N",
    "resistive_force_N": "N",
    "slip_onset_force_N": "N",
}
OUTCOME_STUCK, OUTCOME_EXTRACTED, OUTCOME_FRAGMENTED, OUTCOME_FAILED = 0, 1, 2, -1
#: with the catheter entry (``catheter.entry``): sealed the tip, or went in whole
OUTCOME_CORKED, OUTCOME_INGESTED = 3, 4
FLAG_VALUES = (OUTCOME_STUCK, OUTCOME_EXTRACTED, OUTCOME_FRAGMENTED, OUTCOME_CORKED,
               OUTCOME_INGESTED, OUTCOME_FAILED)
FLAG_MEANINGS = "stuck extracted fragmented corked ingested failed"
#: outcome name -> code
_CODES = dict(zip(OUTCOMES, (OUTCOME_STUCK, OUTCOME_EXTRACTED, OUTCOME_FRAGMENTED, OUTCOME_CORKED,
                   OUTCOME_INGESTED), strict=True))
#: ``outcome`` of a case not computed yet (only inside an unfinished ``results.zarr``).
NOT_COMPUTED = -128

ZARR_NAME = "results.zarr"
NETCDF_NAME = "results.nc"
CSV_NAME = "results.csv"
FAILURES_NAME = "failures.jsonl"
SPEC_NAME = "sweep.toml"
CASE_NAME = "case.toml"

#: Cases per block (one task, one Zarr chunk) unless chosen otherwise.
DEFAULT_BLOCK_CASES = 2048


def outcome_of(summary: dict) -> int:
    """The outcome code of a run's summary: its ``outcome`` (2 fragmented, 1 extracted
    whole, 0 stuck, 3 corked, 4 ingested), or from its flags when it has none."""
    name = summary.get("outcome")
    if name not in _CODES:
        name = outcome_name(bool(summary.get("fragmentation")), bool(summary.get("extracted")))
    return _CODES[name]


def block_shape(shape: Sequence[int], cases: int) -> tuple[int, ...]:
    """Chunk shape of about ``cases`` cases: whole trailing axes, part of one axis.

    Parameters
    ----------
    shape : sequence of int
        Shape of the results.
    cases : int
        Wanted number of cases per block (>= 1).

    Returns
    -------
    tuple of int
        The block (chunk) shape.
    """
    out = [1] * len(shape)
    left = max(1, int(cases))
    for d in range(len(shape) - 1, -1, -1):
        if shape[d] <= left:
            out[d] = shape[d]
            left //= max(shape[d], 1)
        else:
            out[d] = max(1, left)
            break
    return tuple(out)


def blocks(shape: Sequence[int], chunks: Sequence[int]) -> list[tuple[slice, ...]]:
    """All blocks of an array of ``shape`` cut in ``chunks``, in C order."""
    ranges = [range(0, n, c) for n, c in zip(shape, chunks, strict=True)]
    return [tuple(slice(s, min(s + c, n)) for s, c, n in zip(start, chunks, shape,
                                                                strict=True))
            for start in product(*ranges)]


def block_indices(shape: Sequence[int], block: tuple[slice, ...]) -> np.ndarray:
    """Flat (C-order) case indices of ``block``, in the block's own C order."""
    grids = np.meshgrid(*[np.arange(s.start, s.stop) for s in block], indexing="ij")
    return np.ravel_multi_index([g.ravel() for g in grids], tuple(shape))


def skeleton(spec, base_case_toml: str, version: str, sample_values=None):
    """The dataset of ``spec`` with no case computed (outcome :data:`NOT_COMPUTED`).

    Parameters
    ----------
    spec : thrombosim.sweep.spec.SweepSpec
        The validated sweep.
    base_case_toml : str
        The base case as TOML text.
    version : str
        thrombosim version.
    sample_values : ndarray, optional
        Sample sweeps: the drawn values, shape ``(samples, fields)`` [field units].

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    shape = spec.shape
    if spec.kind == "grid":
        dims = spec.keys
        coords = {f.key: xr.Variable(f.key, np.asarray(v, dtype=float), {"units": f.unit or "1"})
                  for f, v in zip(spec.fields, spec.grid, strict=True)}
        data_vars: dict[str, Any] = {}
    else:
        dims = ("sample",)
        coords = {}
        data_vars = {f.key: (dims, np.asarray(sample_values[:, j], dtype=float),
                             {"units": f.unit or "1"})
                     for j, f in enumerate(spec.fields)}
    data_vars["outcome"] = (dims, np.full(shape, NOT_COMPUTED, dtype=np.int8),
                            {"flag_values": np.array(FLAG_VALUES, dtype=np.int8),
                             "flag_meanings": FLAG_MEANINGS,
                             "long_name": "outcome of the case"})
    for name, unit in RESULT_VARIABLES.items():
        data_vars[name] = (dims, np.full(shape, np.nan), {"units": unit})
    attrs = {"base_case_toml": base_case_toml, "sweep_spec": spec.to_toml(),
             "thrombosim_version": version, "kind": spec.kind}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def create_store(folder: Path, ds, chunks: Sequence[int]) -> Path:
    """Write the skeleton ``ds`` as ``folder/results.zarr`` cut in ``chunks``."""
    path = Path(folder) / ZARR_NAME
    dims = ds["outcome"].dims
    encoding = {name: {"chunks": tuple(chunks)} for name, var in ds.data_vars.items()
                if var.dims == dims}
    encoding["outcome"]["fill_value"] = None
    ds.to_zarr(path, mode="w", encoding=encoding, consolidated=False)
    return path


def open_group(folder: Path):
    """The Zarr group of ``folder/results.zarr`` for writing blocks."""
    import zarr

    return zarr.open_group(str(Path(folder) / ZARR_NAME), mode="r+")


def chunk_shape(group) -> tuple[int, ...]:
    """Block (chunk) shape of an existing store."""
    return tuple(group["outcome"].chunks)


class BlockWriter:
    """Writes the results of finished blocks into the store of ``folder``; a block's
    ``outcome`` last (it marks the block done).

    The arrays are opened once, and with Zarr 3 the variables of a block are written
    together through its asynchronous API (one wait for all of them: 9 ms a block instead
    of 40 ms, time the sweep's own process takes from the workers on a small machine).
    :meth:`close` when done.
    """

    def __init__(self, folder: str | Path) -> None:
        import asyncio

        import zarr

        self._path = str(Path(folder) / ZARR_NAME)
        self._names = (*RESULT_VARIABLES, "outcome")
        self._loop = None
        if int(zarr.__version__.split(".")[0]) >= 3:
            import zarr.api.asynchronous as za

            async def arrays():
                group = await za.open_group(store=self._path, mode="r+")
                return {name: await group.getitem(name) for name in self._names}

            self._loop = asyncio.new_event_loop()
            self._arrays = self._loop.run_until_complete(arrays())
        else:  # pragma: no cover - Zarr 2
            group = zarr.open_group(self._path, mode="r+")
            self._arrays = {name: group[name] for name in self._names}

    def write(self, block: tuple[slice, ...], outcome: np.ndarray, values: np.ndarray
              ) -> None:
        """Write one block.

        Parameters
        ----------
        block : tuple of slice
            The block.
        outcome : ndarray of int8
            Outcome of each case of the block, in the block's C order.
        values : ndarray
            Float results, shape ``(cases, len(RESULT_VARIABLES))`` [units of the
            variables].
        """
        shape = tuple(s.stop - s.start for s in block)
        columns = {name: values[:, j].reshape(shape)
                   for j, name in enumerate(RESULT_VARIABLES)}
        flags = np.asarray(outcome, dtype=np.int8).reshape(shape)
        arrays = self._arrays
        if self._loop is None:  # pragma: no cover - Zarr 2
            for name, column in columns.items():
                arrays[name][block] = column
            arrays["outcome"][block] = flags
            return
        import asyncio

        async def write():
            await asyncio.gather(*(arrays[name].setitem(block, column)
                                   for name, column in columns.items()))
            await arrays["outcome"].setitem(block, flags)

        self._loop.run_until_complete(write())

    def close(self) -> None:
        """Release the event loop."""
        if self._loop is not None:
            self._loop.close()
            self._loop = None


def done_blocks(group, all_blocks: Iterable[tuple[slice, ...]]) -> set[int]:
    """Indices of the blocks of ``all_blocks`` whose cases are all written."""
    outcome = np.asarray(group["outcome"][...])
    return {j for j, b in enumerate(all_blocks) if not np.any(outcome[b] == NOT_COMPUTED)}


def append_failures(folder: Path, failures: Iterable[tuple[int, str]]) -> None:
    """Append ``(case index, message)`` lines to ``failures.jsonl``."""
    lines = [json.dumps({"case": int(i), "message": str(m)}) + "\n" for i, m in failures]
    if lines:
        with open(Path(folder) / FAILURES_NAME, "a", encoding="utf-8") as fh:
            fh.writelines(lines)


def read_failures(folder: Path) -> dict[int, str]:
    """Case index -> message of the failed cases recorded in ``folder``."""
    path = Path(folder) / FAILURES_NAME
    out: dict[int, str] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                item = json.loads(line)
                out[int(item["case"])] = item["message"]
    return out


def load_dataset(folder: str | Path):
    """The sweep results of a result folder as an in-memory :class:`xarray.Dataset`.

    Cases not computed yet (an interrupted sweep) have ``outcome`` :data:`NOT_COMPUTED`
    and NaN results.
    """
    import xarray as xr

    # chunks=None: read straight into numpy (no dask graph for a few arrays)
    with xr.open_zarr(Path(folder) / ZARR_NAME, consolidated=False, chunks=None,
                      mask_and_scale=False) as ds:
        out = ds.load()
    for var in out.variables.values():  # mask_and_scale=False: NaN stays as written
        var.attrs.pop("_FillValue", None)
        var.encoding = {}
    out["outcome"].attrs["flag_values"] = np.array(FLAG_VALUES, dtype=np.int8)
    kind = out.attrs.get("kind")
    first = list(tomllib.loads(out.attrs["sweep_spec"]).get("sample", {})) \
        if kind == "sample" else []
    order = first + ["outcome"] + list(RESULT_VARIABLES)
    return out[order]


def is_complete(ds) -> bool:
    """True if every case of ``ds`` is computed."""
    return not bool(np.any(ds["outcome"].values == NOT_COMPUTED))


def load_writers() -> None:
    """Import what :func:`export` writes with (h5netcdf, and ``distributed``, which xarray's
    NetCDF writer imports to look for a Dask client): a sweep does it while its workers
    compute, not after them (two tenths of a second)."""
    import importlib
    import importlib.util

    for name in ("h5netcdf", "distributed"):
        if importlib.util.find_spec(name) is not None:
            importlib.import_module(name)


def export(ds, folder: Path) -> None:
    """Write ``results.nc`` and ``results.csv`` of the complete dataset into ``folder``."""
    from thrombosim.output.policy import atomic_output_file

    folder = Path(folder)
    with atomic_output_file(folder / NETCDF_NAME, overwrite=True) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    with atomic_output_file(folder / CSV_NAME, overwrite=True) as tmp:
        write_csv(ds, tmp)


_NAN_CELL = re.compile(r"(?<![^,\n])nan(?![^,\n])")


def write_csv(ds, path: str | Path) -> None:
    """Write the results as a table: a column per dimension then per variable, a row per
    case in the C order of the dimensions; floats to 12 digits, NaN as an empty cell.

    The table pandas writes for ``ds.to_dataframe().reset_index()`` with
    ``float_format="%.12g"``, written here with :func:`numpy.savetxt` (one format per row
    instead of one per value: a third of the time for a 20,000-case sweep).
    """
    import io

    shape = ds["outcome"].shape
    dims = ds["outcome"].dims
    index = np.indices(shape).reshape(len(shape), -1)
    columns, formats = [], []
    for j, dim in enumerate(dims):
        coord = np.asarray(ds[dim].values)
        columns.append(coord[index[j]])
        formats.append("%d" if coord.dtype.kind in "iu" else "%.12g")
    for var in ds.data_vars.values():
        columns.append(np.asarray(var.values).ravel())
        formats.append("%d" if var.dtype.kind in "iub" else "%.12g")
    body = io.StringIO()
    np.savetxt(body, np.column_stack([c.astype(float) for c in columns]), fmt=formats,
               delimiter=",")
    header = ",".join([*dims, *ds.data_vars]) + "\n"
    text = body.getvalue()
    # the cells of NaN (no value: never reached, not extracted) left empty
    text = _NAN_CELL.sub("", text)
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(header)
        fh.write(text)


def cases_count(shape: Sequence[int]) -> int:
    """Number of cases of results of ``shape``."""
    return math.prod(shape)
