"""The sweep store written with Zarr itself and the NetCDF written with h5netcdf read back
in xarray as the dataset xarray's own writers give."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from thrombosim.sweep import engine, store
from thrombosim.sweep.spec import build_spec

FIXED = ["solver.duration=0.5 s"]


def grid_spec():
    return build_spec(preset="paper-10mm-slip", overrides=FIXED,
                      vary={"suction.pressure": "0.5kPa:4kPa:5",
                            "contact.friction_static": "0.2,0.6,1.2"})


def sample_spec():
    return build_spec(preset="paper-10mm-slip", overrides=FIXED, samples=9, seed=3,
                      sample={"suction.pressure": "uniform(0.5 kPa, 4 kPa)",
                              "contact.friction_static": "uniform(0.2, 1.2)"})


def _open(path, **kw):
    with xr.open_zarr(path, consolidated=False, chunks=None, **kw) as ds:
        return ds.load()


@pytest.mark.parametrize("make", [grid_spec, sample_spec], ids=["grid", "sample"])
def test_the_store_reads_as_the_one_xarray_writes(tmp_path, make):
    spec = make()
    values = spec.sample_values() if spec.kind == "sample" else None
    chunks = store.block_shape(spec.shape, 4)
    ours = store.create_store(tmp_path / "ours", store.layout(spec, "[case]", "v", values),
                              chunks)
    # the reference: xarray's writer of the same dataset, blocks as encoding
    ds = store.skeleton(spec, "[case]", "v", values)
    encoding = {name: {"chunks": chunks} for name, var in ds.data_vars.items()
                if var.dims == ds["outcome"].dims}
    encoding["outcome"]["fill_value"] = None
    (tmp_path / "ref").mkdir()
    ds.to_zarr(tmp_path / "ref" / store.ZARR_NAME, mode="w", encoding=encoding,
               consolidated=False)
    for kw in ({}, {"mask_and_scale": False}):
        a, b = _open(ours, **kw), _open(tmp_path / "ref" / store.ZARR_NAME, **kw)
        for var in (*a.variables.values(), *b.variables.values()):
            var.attrs.pop("_FillValue", None)  # xarray's own copy of the fill value
        xr.testing.assert_identical(a, b)  # the order of the variables aside
    assert (store.load_dataset(tmp_path / "ours")["outcome"] == store.NOT_COMPUTED).all()
    group = store.open_group(tmp_path / "ours")
    assert store.chunk_shape(group) == tuple(chunks)


@pytest.mark.parametrize("make", [grid_spec, sample_spec], ids=["grid", "sample"])
def test_netcdf_reads_as_the_dataset_of_the_store(tmp_path, make):
    rep = engine.run_spec(make(), tmp_path / "sweep", workers=1, block_cases=4)
    ds = store.load_dataset(rep.output)
    assert store.is_complete(ds) and len(np.unique(ds["outcome"])) >= 2
    nc = xr.load_dataset(rep.output / store.NETCDF_NAME)
    xr.testing.assert_identical(nc, ds)
    assert list(nc.data_vars) == list(ds.data_vars)
    assert nc["outcome"].dtype == np.int8
    # the same file as xarray's writer gives, read back
    ds.to_netcdf(tmp_path / "ref.nc", engine="h5netcdf")
    xr.testing.assert_identical(nc, xr.load_dataset(tmp_path / "ref.nc"))


def test_a_new_store_holds_no_computed_case(tmp_path):
    spec = grid_spec()
    store.create_store(tmp_path, store.layout(spec, "", "v"), store.block_shape(spec.shape, 4))
    read, empty = store.read_results(tmp_path), store.empty_results(spec.shape)
    assert read.keys() == empty.keys()
    for name in read:
        assert read[name].dtype == empty[name].dtype
        np.testing.assert_array_equal(read[name], empty[name])
