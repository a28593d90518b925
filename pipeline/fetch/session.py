"""Fetching what a config needs (DESIGN 4.5, 4.6), for the `fetch` stage and `nightly
--fetch`: plan what the config's days need, say it
(--dry-run, as text or --json), or download what is missing with bounded parallelism, and
record it in manifest.json.

Idempotent: every file is written atomically and records what it holds
(:mod:`.holdings`); a present file that covers the need is not fetched again, one that
holds less is completed; temporary files a killed fetch left beside the outputs are
removed first. What belongs to a source (its kind, counting unit, key, latency, gaps) is
declared by its module.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import importlib
import json
import time
from pathlib import Path

from pipeline.coverage import iso
from pipeline.errors import ConfigError, DataError, InputError
from pipeline.fetch.download import Downloader, NotFound
from pipeline.fetch.holdings import still_needed
from pipeline.fetch.needs import Needs, Request, needs_of
from pipeline.io.atomic import remove_temporaries
from pipeline.io.manifest import update_manifest
from pipeline.report import ByteProgress

SOURCES = {
    "gfs": "pipeline.fetch.gfs",
    "ecmwf-open": "pipeline.fetch.ecmwf_open",
    "arco": "pipeline.fetch.arco",
    "cds": "pipeline.fetch.cds",
    "ncei": "pipeline.fetch.ncei",
    "ncei-analysis": "pipeline.fetch.ncei_analysis",
    "rda": "pipeline.fetch.rda",
}
"""Source name -> its module (``plan``, ``fetch`` and the facts KIND, UNIT, NEEDS_KEY...)."""
BY_SETTING = {("analysis", "ncei"): "ncei-analysis"}
"""([fetch] key, value) -> source, where the value names a server rather than one source."""
WHAT = ("analysis", "forecast", "soundings")


def source_module(name: str):
    return importlib.import_module(SOURCES[name])


def source_of(kind: str, setting: str) -> str:
    """The source that ``[fetch] <kind> = setting`` names."""
    return BY_SETTING.get((kind, setting), setting)


def plan_all(cfg, needs: Needs, what) -> dict[str, list[Request]]:
    """Source name -> its Requests for ``what`` (no network; ConfigError/DataError for a
    top level too low or a day outside the archive's span, before any download)."""
    plans = {}
    for kind in ("analysis", "forecast"):
        setting = getattr(cfg.fetch, kind)
        if kind in what and setting != "none":
            name = source_of(kind, setting)
            plans[name] = source_module(name).plan(needs, cfg.fetch)
    return plans


def still_to_fetch(plans: dict[str, list[Request]]) -> dict[str, list[Request]]:
    """Per source what its present files lack (their holdings checked, not trusted)."""
    out = {}
    for name, reqs in plans.items():
        partial = getattr(source_module(name), "PARTIAL", False)
        out[name] = [t for r in reqs if (t := still_needed(r, partial)) is not None]
    return out


def available_at(request: Request, cfg) -> float:
    """When ``request``'s data exist [s since 1970]: a forecast run dissemination_delay_h
    after its init, an analysis day its source's latency after its last hour."""
    if request.kind == "forecast":
        return request.times_s[0] + cfg.fetch.dissemination_delay_h * 3600.0
    return max(request.times_s) + source_module(request.source).LATENCY_S


def usable_now(requests: list[Request], cfg, now_s: float) -> tuple[list[Request], int]:
    """The requests whose data exist at ``now_s``, and how many do not yet."""
    keep = [r for r in requests if available_at(r, cfg) <= now_s]
    return keep, len(requests) - len(keep)


def check_published(plans: dict[str, list[Request]], cfg, now_s: float) -> None:
    """DataError naming the first request whose data do not exist yet (a day in the future)."""
    for name, reqs in plans.items():
        late = [r for r in reqs if available_at(r, cfg) > now_s]
        if late:
            first = min(late, key=lambda r: r.times_s[0])
            if first.kind == "forecast":
                what = f"run {iso(first.times_s[0])}"
                why = f"a run is usable {cfg.fetch.dissemination_delay_h:g} h after its init"
            else:
                days = source_module(name).LATENCY_S / 86_400.0
                what, why = f"analysis {iso(max(first.times_s))}", f"{name} is {days:g} days behind"
            raise DataError(
                f"{name}: {what} is not in the archive yet (from {iso(available_at(first, cfg))}"
                f": {why}); `nightly --fetch` takes what exists"
            )


def plan_text(
    plans: dict[str, list[Request]],
    todo: dict[str, list[Request]],
    needs: Needs,
    skipped_future: int = 0,
) -> str:
    """The --dry-run table: per source files, messages (or chunks, requests), bytes, what is
    present."""
    lines = [
        f"fetch plan: {needs.launch_s.size} launch days, leads {list(needs.leads_h)} h, "
        f"flight {needs.flight_s / 3600:.2f} h, region lat {needs.region.lat_min:g}.."
        f"{needs.region.lat_max:g} lon {needs.region.lon_min:g}..{needs.region.lon_max:g}"
    ]
    for name, reqs in plans.items():
        unit = source_module(name).UNIT
        missing = todo[name]
        whole = {r.dest for r in missing if not r.merge}
        per = missing[0] if missing else (reqs[0] if reqs else None)
        levels = (
            f"{len(per.levels_hpa)} levels {per.levels_hpa[0]:g}-{per.levels_hpa[-1]:g} hPa"
            if per
            else ""
        )
        completed = len(missing) - len(whole)
        lines.append(
            f"  {name}: {len(reqs)} files ({len(reqs) - len(missing)} present, "
            f"{len(whole)} to fetch{f', {completed} to complete' if completed else ''}), "
            f"{sum(r.messages for r in missing)} {unit}, about "
            f"{_size(sum(r.estimated_bytes for r in missing))}; {levels}"
        )
        present = sorted({iso(r.times_s[0])[:10] for r in reqs if r.dest not in whole})
        if present:
            lines.append(
                f"    present: {', '.join(present[:8])}{' ...' if len(present) > 8 else ''}"
            )
    if skipped_future:
        lines.append(
            f"  not yet available (dissemination or archive latency): {skipped_future} files"
        )
    return "\n".join(lines)


def plan_json(plans: dict[str, list[Request]], todo: dict[str, list[Request]]) -> str:
    """The --dry-run --json object (DESIGN 4.6): per source what is still to fetch."""
    sources = []
    for name, reqs in plans.items():
        module = source_module(name)
        missing = todo[name]
        days = [iso(r.times_s[0] if r.kind == "forecast" else min(r.times_s))[:10] for r in reqs]
        sources.append(
            {
                "source": name,
                "kind": module.KIND,
                "requests": sum(r.messages for r in missing),
                "files": len(missing),
                "files_planned": len(reqs),
                "estimated_bytes": int(sum(r.estimated_bytes for r in missing)),
                "first_day": min(days) if days else None,
                "last_day": max(days) if days else None,
                "needs_key": bool(module.NEEDS_KEY),
            }
        )
    total = sum(s["estimated_bytes"] for s in sources)
    return json.dumps({"sources": sources, "total_bytes": total}, indent=2)


def _size(n: float) -> str:
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.1f} {unit}"
    return f"{n:.0f} B"


def download(requests: list[Request], rep, jobs: int):
    """Fetch ``requests`` with at most ``jobs`` at once; the first error stops the rest, but
    a file a source's archive lacks (``GAPS``) is listed: (written, gaps {file: why}, dl)."""
    progress = ByteProgress(rep, sum(r.estimated_bytes for r in requests), "fetch")
    progress.files(len(requests))
    dl = Downloader(progress=progress)
    done: list[Path] = []
    gaps: dict[str, str] = {}
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(source_module(r.source).fetch, r, dl): r for r in requests}
        try:
            for fut in cf.as_completed(futures):
                req = futures[fut]
                try:
                    fut.result()
                except NotFound as err:
                    if not getattr(source_module(req.source), "GAPS", False):
                        raise
                    gaps[str(req.dest)] = str(err)
                    continue
                done.append(req.dest)
                progress.file_done()
                rep.detail(f"wrote {req.dest}")
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        finally:
            progress.close()
    if gaps and not done:
        raise DataError(f"{len(gaps)} files, none in the archive: {next(iter(gaps.values()))}")
    return done, gaps, dl


def _soundings(cfg, rep, day, dry_run, jobs) -> tuple[list[Path], int]:
    """The soundings source through the shared downloader, with a progress bar of the bytes
    the services announce; (written paths, bytes downloaded)."""
    from pipeline.fetch import soundings

    progress = ByteProgress(rep, None, "fetch soundings")
    dl = Downloader(progress=progress)
    try:
        days = None if day is None else [day]
        written = soundings.run(cfg, rep, days=days, dry_run=dry_run, jobs=jobs, downloader=dl)
    finally:
        progress.close()
    return written, dl.bytes_read


def fetch_needs(
    cfg,
    rep,
    what: tuple[str, ...] | None = None,
    day: dt.date | None = None,
    dry_run: bool = False,
    json_plan: bool = False,
    jobs: int = 4,
    now: dt.datetime | None = None,
    with_config_days: bool = False,
) -> list[Path]:
    """Fetch what ``cfg``'s days (or ``day``) need; with ``now``, only what exists by then."""
    t0 = time.monotonic()
    what = tuple(
        what or ("analysis", "forecast") + (("soundings",) if cfg.fetch.soundings != "none" else ())
    )
    bad = [w for w in what if w not in WHAT]
    if bad:
        raise InputError(f"fetch --what: unknown {bad}; expected some of {', '.join(WHAT)}")
    if jobs < 1:
        raise InputError(f"fetch --jobs: expected at least 1, got {jobs}")
    if cfg.data.synthetic:
        raise ConfigError(
            f"{cfg.path}: data.synthetic: expected false to fetch real archives into "
            f"{cfg.data.analysis} and {cfg.data.forecast} (the readers refuse a mix)"
        )
    needs = needs_of(cfg, day, with_config_days=with_config_days)
    plans = plan_all(cfg, needs, what)
    if not dry_run:
        for name in plans:
            if source_module(name).NEEDS_KEY:
                source_module(name).check_key()
    skipped = 0
    if now is None and not dry_run:
        check_published(plans, cfg, time.time())
    else:
        now_s = time.time() if now is None else now.timestamp()
        for name in plans:
            plans[name], n = usable_now(plans[name], cfg, now_s)
            skipped += n
    remaining = still_to_fetch(plans)
    if dry_run:
        rep.result(
            plan_json(plans, remaining)
            if json_plan
            else plan_text(plans, remaining, needs, skipped)
        )
        if "soundings" in what and not json_plan:
            _soundings(cfg, rep, day, True, jobs)
        return []
    rep.info(plan_text(plans, remaining, needs, skipped))
    todo = [r for reqs in remaining.values() for r in reqs]
    remove_temporaries([r.dest for reqs in plans.values() for r in reqs], rep)
    written, gaps, dl = download(todo, rep, jobs) if todo else ([], {}, None)
    if gaps:
        rep.warn(
            f"fetch: {len(gaps)} files not in the archive (their days are skipped by the "
            f"stages): {'; '.join(list(gaps.values())[:3])}{' ...' if len(gaps) > 3 else ''}"
        )
    read = 0 if dl is None else dl.bytes_read
    if "soundings" in what:
        sounding_files, sounding_bytes = _soundings(cfg, rep, day, False, jobs)
        written, read = written + sounding_files, read + sounding_bytes
    rep.info(f"fetch: {len(written)} files written, {_size(read)} downloaded")
    update_manifest(
        cfg,
        "fetch",
        timing_s=time.monotonic() - t0,
        extra={
            "sources": {
                name: {
                    "files": len(reqs),
                    "fetched": sum(1 for r in todo if r.source == name)
                    - sum(1 for r in todo if r.source == name and str(r.dest) in gaps),
                    "not_in_archive": sorted(str(r.dest) for r in todo if str(r.dest) in gaps),
                    "url": reqs[0].urls[0].rsplit("/", 1)[0] if reqs else "",
                }
                for name, reqs in plans.items()
            },
            "bytes_downloaded": read,
            "retrieved_utc": dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat(),
            "day": None if day is None else day.isoformat(),
        },
    )
    return sorted(written)


def fetch_usable(cfg, rep, day: dt.date | None, now: dt.datetime | None = None) -> list[Path]:
    """`nightly --fetch`: every config day and ``day``, fetched as far as the data exist at
    ``now`` (default: the clock): the newest runs disseminated, the analyses published."""
    now = now or dt.datetime.now(dt.UTC)
    rep.info(f"nightly --fetch: what exists at {now:%Y-%m-%d %H:%M} UTC")
    return fetch_needs(
        cfg, rep, what=("analysis", "forecast"), day=day, now=now, with_config_days=True
    )
