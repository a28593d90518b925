"""Shared rerun plumbing: deterministic recording streams, atomic save, small geometry helpers."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import rerun as rr

from pipeline.io.atomic import atomic_path

APP_ID = "balloon-pipeline"


def new_recording(name: str, start_time: np.datetime64 | None = None) -> rr.RecordingStream:
    """A recording stream whose id derives from ``name`` and which logs no wall-clock time,
    so that the same inputs give a recording with the same content.

    The recording properties are sent by hand: its name is ``name`` and its start time is
    ``start_time`` (e.g. the launch time) or absent; rerun would otherwise store the wall
    clock of the run as the start time.
    """
    rid = hashlib.sha256(f"{APP_ID}/{name}".encode()).hexdigest()[:32]
    rec = rr.RecordingStream(APP_ID, recording_id=rid, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.send_recording_name(name)
    if start_time is not None:
        rec.send_recording_start_time_nanos(
            int(start_time.astype("datetime64[ns]").astype(np.int64))
        )
    return rec


def save_recording(rec: rr.RecordingStream, path: str | Path, blueprint=None, log=None) -> Path:
    """Write the recording to ``path`` atomically: ``log(rec)`` runs after ``save`` starts,
    so everything lands in the file; then flush, disconnect and rename."""
    path = Path(path)
    with atomic_path(path) as tmp:
        rec.save(str(tmp), default_blueprint=blueprint)
        if log is not None:
            log(rec)
        rec.flush()
        rec.disconnect()
    return path


def send_series(rec: rr.RecordingStream, entity: str, style, index: rr.TimeColumn, values) -> None:
    """A whole scalar series at once: ``style`` (rr.SeriesLines / rr.SeriesPoints) logged
    static, then one row per entry of ``index`` with ``values`` (columnar API)."""
    rec.log(entity, style, static=True)
    rec.send_columns(
        entity,
        indexes=[index],
        columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
    )


def enu_km(lat_deg, lon_deg, alt_m, lat0_deg: float, lon0_deg: float) -> np.ndarray:
    """Local east/north/up [km] about (lat0, lon0), equirectangular (fine over a few 100 km)."""
    from pipeline.constants import R_EARTH_M

    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    dlon = np.radians(np.asarray(lon_deg, dtype=np.float64) - lon0_deg)
    east = R_EARTH_M * np.cos(np.radians(lat0_deg)) * dlon / 1e3
    north = R_EARTH_M * (lat - np.radians(lat0_deg)) / 1e3
    up = np.asarray(alt_m, dtype=np.float64) / 1e3 * np.ones_like(east)
    return np.stack([east, north, up], axis=-1)


def recording_content(path: str | Path) -> dict[tuple[str, bool], list[str]]:
    """What a recording holds, for comparisons: per (entity, static) the sorted rows of data.

    Row ids, chunk ids and the chunking itself (which the batcher may choose differently
    each time) are left out; two recordings of the same inputs give equal results.
    """
    from rerun.chunk import RrdReader

    rows: dict[tuple[str, bool], list[str]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        keep = [
            name
            for name, fld in zip(batch.schema.names, batch.schema, strict=True)
            if (fld.metadata or {}).get(b"rerun:kind") != b"control"
        ]
        table = batch.select(keep).to_pylist()
        rows.setdefault((chunk.entity_path, chunk.is_static), []).extend(
            repr(sorted(r.items())) for r in table
        )
    return {key: sorted(value) for key, value in sorted(rows.items())}
