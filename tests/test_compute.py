"""Per-block work through dask: results in item order, and tasks started in item order."""

import threading
import time
from types import SimpleNamespace

from pipeline.compute import map_blocks
from pipeline.report import Reporter

CFG = SimpleNamespace(compute=SimpleNamespace(scheduler="in-process"))


def _record(item, *, started, lock):
    with lock:
        started.append(item)
    time.sleep(0.002)
    return item * item


def test_in_process_tasks_start_in_item_order():
    """Consecutive blocks share their input chunks (decoded once, kept a while), so the
    threads must take the blocks in order: dask runs independent tasks by name, and random
    names ran them in random order."""
    started: list[int] = []
    items = list(range(40))
    out = map_blocks(_record, items, CFG, Reporter(-1), started=started, lock=threading.Lock())
    assert out == [i * i for i in items]
    assert sorted(started) == items
    assert max(abs(pos - item) for pos, item in enumerate(started)) <= 1  # two threads
