"""Per-block work through dask: in-process by default, or on a dask.distributed cluster (DESIGN 8).

``cfg.compute.scheduler`` is "in-process" (dask's threaded scheduler in this process) or
"tcp://HOST:PORT" of a running dask.distributed scheduler (the CLI's ``--scheduler``). The
function and its arguments are pickled to the workers, which must see the same input files
(same paths) and have this package installed; results come back in item order, so the
scheduler never changes what a stage writes.
"""

from __future__ import annotations

import functools
import os
import uuid
from collections.abc import Callable, Sequence
from typing import Any

import dask

from pipeline.errors import ConfigError


def map_blocks(
    func: Callable[..., Any], items: Sequence[Any], cfg, rep, *, label: str = "blocks", **kwargs
) -> list:
    """``[func(item, **kwargs) for item in items]`` through dask, in item order.

    func must be a module-level function (picklable); kwargs are passed to every call.
    """
    items = list(items)
    if not items:
        return []
    # kwargs bound once: dask.delayed would walk them (plans, per-day statistics) per task
    call = dask.delayed(functools.partial(func, **kwargs), pure=False)
    keys = _keys(label, len(items))
    tasks = [call(item, dask_key_name=key) for item, key in zip(items, keys, strict=True)]
    scheduler = cfg.compute.scheduler
    if scheduler == "in-process":
        workers = min(len(items), os.cpu_count() or 1)
        rep.detail(f"{label}: {len(items)} in-process on {workers} thread(s)")
        return list(dask.compute(*tasks, scheduler="threads", num_workers=workers))
    try:
        from distributed import Client
    except ImportError:  # the optional extra [distributed]
        raise ConfigError(
            f"compute.scheduler = {scheduler!r} needs dask.distributed "
            "(pip install 'balloon-pipeline[distributed]')"
        ) from None
    try:
        client = Client(scheduler, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise ConfigError(
            f"compute.scheduler: cannot connect to the dask scheduler at {scheduler} ({err})"
        ) from None
    with client:
        rep.detail(f"{label}: {len(items)} on the dask cluster at {scheduler}")
        return list(client.gather(client.compute(tasks)))


def _keys(label: str, n: int) -> list[str]:
    """Task names that make dask start the tasks in item order: it runs independent tasks by
    their names, last first (random names would run them in random order, and consecutive
    items share their input chunks: :mod:`pipeline.atmosphere.snapshots`)."""
    token = uuid.uuid4().hex
    return [f"{label}-{token}-{n - 1 - i:08d}" for i in range(n)]
