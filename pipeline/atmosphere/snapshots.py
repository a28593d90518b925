"""Snapshots of a canonical dataset as float32 arrays, each stored chunk decoded once.

A field (:mod:`pipeline.atmosphere.wind_field`) needs a few snapshots of u, v, t and zg per
launch; the stored (dask) chunks along the time or init axis hold a month or so of them, and
dask reads and decodes a whole chunk to give any part of it. The blocks of a stage walk the
days in order, and the sounding, actual and forecast fields of a block, the blocks of one
month and the hours of a launch window all ask for the same chunks: each chunk is decoded
once into float32 and kept, the least recently used dropped beyond :data:`CACHE_BYTES`.

A chunk is computed as the one block of the array's graph, optimised once per array: a slice
computed through dask would optimise the whole graph (the tasks of every file of the
history) for each chunk, two thirds of the time of a read.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import Future

import numpy as np

from pipeline.errors import DataError

VARIABLES = ("u", "v", "t", "zg")
CACHE_BYTES = 64 * 2**20
"""Decoded chunks kept per process [bytes] (float32): the chunks of the blocks in flight,
with room for their neighbours. On the
24-hour window and on 18 winters, 64 MiB decodes as many chunks as 96 MiB did (about the
data once) and holds less: optimize's peak was 0.86 GB in 4 runs of 7 and 0.92-0.93 in the
others, 0.87-0.93 GB at 96 MiB; at 48 MiB build-db decodes half as many chunks again."""


class _ChunkCache:
    """Decoded chunks by (dask name, first, stop), least recently used dropped first.

    A chunk is decoded by the first thread that asks for it, outside the lock: the others
    take cached chunks or decode other ones meanwhile, and one asking for the same chunk
    waits for that decoding (the netCDF library still reads one file at a time, under
    xarray's lock, but the rest of a decoding and the flights run beside it)."""

    def __init__(self, max_bytes: int):
        self.max_bytes = max_bytes
        self._chunks: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._decoding: dict[tuple, Future] = {}
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, key: tuple, compute) -> np.ndarray:
        """The chunk ``key``, from ``compute()`` the first time."""
        with self._lock:
            hit = self._chunks.get(key)
            if hit is not None:
                self._chunks.move_to_end(key)
                return hit
            pending = self._decoding.get(key)
            if pending is None:
                pending = self._decoding[key] = Future()
                mine = True
            else:
                mine = False
        if not mine:
            return pending.result()
        try:
            values = compute()
        except BaseException as err:
            with self._lock:
                del self._decoding[key]
            pending.set_exception(err)
            raise
        with self._lock:
            del self._decoding[key]
            self._chunks[key] = values
            self._bytes += values.nbytes
            while self._bytes > self.max_bytes and len(self._chunks) > 1:
                _, old = self._chunks.popitem(last=False)
                self._bytes -= old.nbytes
        pending.set_result(values)
        return values


_CACHE = _ChunkCache(CACHE_BYTES)


class _BlockGraphs:
    """The optimised graph of each dask array, by name (the most recent few kept), to
    compute one block at a time: culled to that block's tasks, run synchronously."""

    def __init__(self, keep: int):
        self.keep = keep
        self._graphs: OrderedDict[str, tuple[dict, str]] = OrderedDict()
        self._lock = threading.Lock()

    def block(self, array, index: tuple[int, ...]) -> np.ndarray:
        """Block ``index`` of the dask array ``array`` (its position in ``array.blocks``)."""
        import dask
        from dask.local import get_sync
        from dask.optimization import cull

        with self._lock:
            entry = self._graphs.get(array.name)
            if entry is not None:
                self._graphs.move_to_end(array.name)
        if entry is None:  # two threads may both optimise it: the same graph
            (optimised,) = dask.optimize(array)
            entry = (dict(optimised.__dask_graph__()), optimised.name)
            with self._lock:
                self._graphs[array.name] = entry
                while len(self._graphs) > self.keep:
                    self._graphs.popitem(last=False)
        graph, name = entry
        key: tuple[str | int, ...] = (name, *index)
        return get_sync(cull(graph, [key])[0], key)


_BLOCKS = _BlockGraphs(keep=32)


def _chunk_bounds(var, dim: str) -> np.ndarray:
    """Positions where the stored chunks of ``var`` along ``dim`` start, and its length."""
    if var.chunks is None:
        return np.array([0, var.sizes[dim]])
    return np.cumsum([0, *var.chunks[var.dims.index(dim)]])


def load_snapshots(ds, dims: tuple[str, ...], **indexers) -> dict[str, np.ndarray]:
    """u, v, t, zg at the snapshots ``indexers`` (dim -> integer positions, one per snapshot,
    taken pointwise; the first dim is the chunked one) as float32 arrays (snapshot, *dims).

    Each stored chunk along the first dim is decoded once per process (the module's cache);
    a variable without dask chunks (in memory) is indexed as it is.
    """
    import dask

    lead = next(iter(indexers))
    picks = {d: np.asarray(i, dtype=np.int64) for d, i in indexers.items()}
    rest = [d for d in indexers if d != lead]
    try:
        with dask.config.set(scheduler="synchronous"):
            return _gather(ds, dims, lead, picks, rest)
    except (OSError, RuntimeError, ValueError) as err:  # the netCDF library's read errors
        where = ds.attrs.get("source_files", "input data")
        raise DataError(
            f"{where}: cannot read the values ({type(err).__name__}: {err}); "
            "is a file truncated or corrupt? `balloon-pipeline inspect` checks each file"
        ) from None


def _decoded(var, name: str, lead: str, chunk: int, lo: int, hi: int) -> np.ndarray:
    """Chunk ``chunk`` of ``var`` along ``lead`` (positions lo..hi-1) as float32, decoded
    once per process."""

    def read() -> np.ndarray:
        one_block = var.chunks is not None and all(
            len(n) == 1 for d, n in zip(var.dims, var.chunks, strict=True) if d != lead
        )
        if one_block:
            index = tuple(chunk if d == lead else 0 for d in var.dims)
            return np.asarray(_BLOCKS.block(var.data, index), dtype=np.float32)
        return np.asarray(var.isel({lead: slice(lo, hi)}).values, dtype=np.float32)

    if var.chunks is None:
        return read()
    return _CACHE.get((var.data.name, name, lo, hi), read)


def _gather(ds, dims, lead, picks, rest) -> dict[str, np.ndarray]:
    out = {}
    for name in VARIABLES:
        var = ds[name].transpose(*picks, *dims)
        bounds = _chunk_bounds(var, lead)
        chunk_of = np.searchsorted(bounds, picks[lead], side="right") - 1
        values = np.empty((chunk_of.size, *(var.sizes[d] for d in dims)), np.float32)
        for chunk in np.unique(chunk_of):
            lo, hi = int(bounds[chunk]), int(bounds[chunk + 1])
            block = _decoded(var, name, lead, int(chunk), lo, hi)
            here = np.flatnonzero(chunk_of == chunk)
            values[here] = block[(picks[lead][here] - lo, *(picks[d][here] for d in rest))]
        out[name] = values
    return out
