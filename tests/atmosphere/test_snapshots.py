"""Snapshots gathered from stored chunks: the values of pointwise indexing, each chunk read once."""

import dask.array as da
import numpy as np
import xarray as xr

from pipeline.atmosphere.snapshots import load_snapshots

DIMS = ("level", "lat", "lon")


def counted_dataset(reads: list, chunk: int = 5, lead=("time",), shape=(20,)) -> xr.Dataset:
    """u, v, t, zg of known values, chunked along the first dim; ``reads`` collects every
    chunk dask computes."""
    rng = np.random.default_rng(3)
    full = (*shape, 3, 4, 5)

    def counted(block, block_info=None):
        reads.append(block_info[0]["chunk-location"][0])
        return block

    data = {}
    for name in ("u", "v", "t", "zg"):
        values = rng.normal(size=full)
        chunks = (chunk, *full[1:])
        lazy = da.from_array(values, chunks=chunks).map_blocks(counted, dtype=float)
        data[name] = ((*lead, *DIMS), lazy)
    return xr.Dataset(data)


def test_pointwise_values_and_each_chunk_read_once():
    reads: list = []
    ds = counted_dataset(reads)
    picks = np.array([7, 3, 3, 19, 0, 12])
    got = load_snapshots(ds, DIMS, time=picks)
    for name in ("u", "v", "t", "zg"):
        want = ds[name].values[picks].astype(np.float32)
        np.testing.assert_array_equal(got[name], want)
        assert got[name].dtype == np.float32
    reads.clear()  # the .values above read everything again, uncached
    more = load_snapshots(ds, DIMS, time=np.array([1, 8, 14, 16]))  # chunks 0..3 again
    assert reads == []  # every chunk it needs was decoded by the first call
    np.testing.assert_array_equal(more["t"], ds["t"].values[[1, 8, 14, 16]].astype(np.float32))


def test_two_pointwise_dims_of_a_forecast():
    reads: list = []
    ds = counted_dataset(reads, chunk=2, lead=("init", "step"), shape=(6, 4))
    init, step = np.array([5, 0, 2, 2]), np.array([3, 1, 0, 3])
    got = load_snapshots(ds, DIMS, init=init, step=step)
    assert sorted(reads) == [0] * 4 + [1] * 4 + [2] * 4  # inits 0-1, 2-3, 4-5; four variables
    np.testing.assert_array_equal(got["u"], ds["u"].values[init, step].astype(np.float32))


def test_chunks_along_another_dim_read_by_slices():
    """An array also chunked along a horizontal dim is read by slices, same values."""
    ds = counted_dataset([], chunk=4).chunk({"lat": 2})
    picks = np.array([9, 2, 17])
    got = load_snapshots(ds, DIMS, time=picks)
    np.testing.assert_array_equal(got["zg"], ds["zg"].values[picks].astype(np.float32))
