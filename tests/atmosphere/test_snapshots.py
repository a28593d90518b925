"""Snapshots gathered from stored chunks: the values of pointwise indexing, each chunk read once."""

import dask.array as da
import numpy as np
import pytest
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


def test_a_chunk_is_decoded_once_while_other_threads_go_on():
    """Two threads asking for one chunk decode it once; a third, asking for another chunk,
    is not held up by that decoding; a failed decoding is not cached."""
    import threading

    from pipeline.atmosphere.snapshots import _ChunkCache

    cache, started, release = _ChunkCache(2**20), threading.Event(), threading.Event()
    calls: list[str] = []

    def slow():
        calls.append("slow")
        started.set()
        assert release.wait(10)
        return np.ones(3, np.float32)

    got: dict = {}
    first = threading.Thread(target=lambda: got.setdefault("a", cache.get(("k", 1), slow)))
    first.start()
    assert started.wait(10)
    second = threading.Thread(target=lambda: got.setdefault("b", cache.get(("k", 1), slow)))
    other = threading.Thread(
        target=lambda: got.setdefault("c", cache.get(("k", 2), lambda: np.zeros(2, np.float32)))
    )
    second.start()
    other.start()
    other.join(10)
    assert not other.is_alive() and "a" not in got  # done while chunk 1 is still decoding
    release.set()
    first.join(10)
    second.join(10)
    assert calls == ["slow"] and got["a"] is got["b"]

    def broken():
        raise OSError("truncated")

    for _ in range(2):  # not cached: the second request decodes again and fails again
        with pytest.raises(OSError, match="truncated"):
            cache.get(("k", 3), broken)
