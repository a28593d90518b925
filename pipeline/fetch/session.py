"""Fetching what a config needs (DESIGN 4.5, 4.6), for the `fetch` stage and `nightly
--fetch`: plan what the config's days need (analyses, forecasts, soundings), say it
(--dry-run, as text or --json), or download what is missing with bounded parallelism, and
record it in manifest.json.

Idempotent: every file is written atomically and records what it holds
(:mod:`.holdings`); a present file that covers the need is not fetched again, one that
holds less is completed; temporary files a killed fetch left beside the outputs are
removed first. What belongs to a source (its kind, counting unit, key, latency, gaps) is
declared by its module. Sounding files are present or not (:mod:`.soundings`): a day found
without an ascent is asked again only after ``MISS_RETRY_S``.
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
from pipeline.fetch import soundings
from pipeline.fetch.download import Downloader, NotFound
from pipeline.fetch.holdings import still_needed
from pipeline.fetch.needs import Needs, Request, needs_of
from pipeline.io.atomic import remove_temporaries
from pipeline.io.manifest import read_manifest, update_manifest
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
"""Gridded source name -> its module (``plan``, ``fetch`` and the facts KIND, UNIT,
NEEDS_KEY...)."""
SOUNDING_SOURCES = {"igra2": "pipeline.fetch.igra2", "wyoming": "pipeline.fetch.wyoming"}
"""Sounding source name -> its module: the same verbs and facts, and ``asks`` (what the
plan asks of the service, in words)."""
BY_SETTING = {("analysis", "ncei"): "ncei-analysis"}
"""([fetch] key, value) -> source, where the value names a server rather than one source."""
WHAT = ("analysis", "forecast", "soundings")


def source_module(name: str):
    return importlib.import_module((SOURCES | SOUNDING_SOURCES)[name])


def source_of(kind: str, setting: str) -> str:
    """The source that ``[fetch] <kind> = setting`` names."""
    return BY_SETTING.get((kind, setting), setting)


def plan_all(cfg, needs: Needs, what) -> dict[str, list[Request]]:
    """Source name -> its Requests for ``what`` (no network; ConfigError/DataError for a
    top level too low or a day outside the archive's span, before any download)."""
    plans = {}
    for kind in WHAT:
        setting = getattr(cfg.fetch, kind)
        if kind in what and setting != "none":
            name = source_of(kind, setting)
            plans[name] = source_module(name).plan(needs, cfg.fetch)
    return plans


def still_to_fetch(
    plans: dict[str, list[Request]], recorded: dict, now_s: float
) -> dict[str, list[Request]]:
    """Per source what its present files lack (their holdings checked, not trusted); for
    soundings the absent days, but those the manifest's ``fetch`` entry (``recorded``)
    found without an ascent less than MISS_RETRY_S before ``now_s``."""
    out = {}
    for name, reqs in plans.items():
        module = source_module(name)
        if module.KIND == soundings.KIND:
            todo = [soundings.still_needed(r, recorded, now_s) for r in reqs]
        else:
            todo = [still_needed(r, getattr(module, "PARTIAL", False)) for r in reqs]
        out[name] = [t for t in todo if t is not None]
    return out


def available_at(request: Request, cfg) -> float:
    """When ``request``'s data exist [s since 1970]: a forecast run dissemination_delay_h
    after its init, an analysis day (or the soundings of a launch) its source's latency
    after its last hour."""
    if request.kind == "forecast":
        return request.times_s[0] + cfg.fetch.dissemination_delay_h * 3600.0
    return max(request.times_s) + source_module(request.source).LATENCY_S


def usable_now(requests: list[Request], cfg, now_s: float) -> tuple[list[Request], int]:
    """The requests whose data exist at ``now_s`` (of one with several files, one per time,
    the files whose time has come), and how many files do not yet."""
    keep, late = [], 0
    for r in requests:
        if r.outputs:
            ready = [i for i in range(len(r.files)) if available_at(r.only([i]), cfg) <= now_s]
            keep += [r.only(ready)] if ready else []
            late += len(r.files) - len(ready)
        elif available_at(r, cfg) <= now_s:
            keep.append(r)
        else:
            late += 1
    return keep, late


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
                latency_s = source_module(name).LATENCY_S
                behind = (
                    f"{latency_s / 86_400.0:g} days"
                    if latency_s >= 86_400.0
                    else f"{latency_s / 3600.0:g} h"
                )
                what = f"{first.kind} {iso(max(first.times_s))}"
                why = f"{name} is {behind} behind"
            raise DataError(
                f"{name}: {what} is not in the archive yet (from {iso(available_at(first, cfg))}"
                f": {why}); `nightly --fetch` takes what exists"
            )


def plan_text(
    plans: dict[str, list[Request]],
    todo: dict[str, list[Request]],
    needs: Needs,
    settings,
    skipped_future: int = 0,
) -> str:
    """The --dry-run table: per source files, messages (or chunks, requests), bytes, what is
    present; per sounding source its days and what it asks (``settings``: ``[fetch]``)."""
    lines = [
        f"fetch plan: {needs.launch_s.size} launch days, leads {list(needs.leads_h)} h, "
        f"flight {needs.flight_s / 3600:.2f} h, region lat {needs.region.lat_min:g}.."
        f"{needs.region.lat_max:g} lon {needs.region.lon_min:g}..{needs.region.lon_max:g}"
    ]
    for name, reqs in plans.items():
        module = source_module(name)
        if module.KIND == soundings.KIND:
            lines.append(soundings.plan_line(module, reqs, todo[name], settings))
            continue
        unit = module.UNIT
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
        days = [iso(t)[:10] for r in reqs for t in _file_times(r)]
        sources.append(
            {
                "source": name,
                "kind": module.KIND,
                "requests": sum(r.messages for r in missing),
                "files": sum(len(r.files) for r in missing),
                "files_planned": sum(len(r.files) for r in reqs),
                "estimated_bytes": int(sum(r.estimated_bytes for r in missing)),
                "first_day": min(days) if days else None,
                "last_day": max(days) if days else None,
                "needs_key": bool(module.NEEDS_KEY),
            }
        )
    total = sum(s["estimated_bytes"] for s in sources)
    return json.dumps({"sources": sources, "total_bytes": total}, indent=2)


def _file_times(r: Request) -> list[float]:
    """The time naming each file of ``r``: a run's init, an analysis day's first hour, the
    launch of each day's sounding [s since 1970]."""
    if r.kind == soundings.KIND:
        return list(r.times_s)
    return [r.times_s[0] if r.kind == "forecast" else min(r.times_s)]


def _size(n: float) -> str:
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.1f} {unit}"
    return f"{n:.0f} B"


def download(requests: list[Request], rep, jobs: int):
    """Fetch ``requests`` with at most ``jobs`` at once; the first error stops the rest, but
    a file a source's archive lacks (``GAPS``), or that a source's answer lacks (a day
    without an ascent), is listed: (written, gaps {file: why}, dl). If no request found its
    file in the archive: an error (the source's ``none_found`` if it says what that means)."""
    progress = ByteProgress(rep, sum(r.estimated_bytes for r in requests), "fetch")
    progress.files(sum(len(r.files) for r in requests))
    dl = Downloader(progress=progress)
    done: list[Path] = []
    gaps: dict[str, str] = {}
    absent: list[Request] = []
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(source_module(r.source).fetch, r, dl): r for r in requests}
        try:
            for fut in cf.as_completed(futures):
                req = futures[fut]
                try:
                    lacking = fut.result() or {}
                except NotFound as err:
                    if not getattr(source_module(req.source), "GAPS", False):
                        raise
                    absent.append(req)
                    lacking = dict.fromkeys(req.files, str(err))
                for path in req.files:
                    if path in lacking:
                        gaps[str(path)] = lacking[path]
                        continue
                    done.append(path)
                    progress.file_done()
                    rep.detail(f"wrote {path}")
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        finally:
            progress.close()
    for name in dict.fromkeys(r.source for r in requests):
        mine = [r for r in requests if r.source == name]
        explain = getattr(source_module(name), "none_found", None)
        if explain is not None and len([r for r in absent if r.source == name]) == len(mine):
            raise explain(mine)
    if requests and len(absent) == len(requests):
        raise DataError(f"{len(gaps)} files, none in the archive: {next(iter(gaps.values()))}")
    return done, gaps, dl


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
    if "soundings" in what and cfg.fetch.soundings == "none":
        rep.info("fetch: [fetch] soundings = none: no soundings fetched")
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
    recorded = read_manifest(cfg.out_dir)["stages"].get("fetch", {})
    asked = dt.datetime.now(dt.UTC)
    remaining = still_to_fetch(plans, recorded, asked.timestamp())
    if dry_run:
        rep.result(
            plan_json(plans, remaining)
            if json_plan
            else plan_text(plans, remaining, needs, cfg.fetch, skipped)
        )
        return []
    rep.info(plan_text(plans, remaining, needs, cfg.fetch, skipped))
    todo = [r for reqs in remaining.values() for r in reqs]
    remove_temporaries([f for reqs in plans.values() for r in reqs for f in r.files], rep)
    written, gaps, dl = download(todo, rep, jobs) if todo else ([], {}, None)
    gridded = {n: r for n, r in plans.items() if source_module(n).KIND != soundings.KIND}
    gridded_gaps = [g for r in todo if r.source in gridded and (g := gaps.get(str(r.dest)))]
    if gridded_gaps:
        rep.warn(
            f"fetch: {len(gridded_gaps)} files not in the archive (their days are skipped by "
            f"the stages): {'; '.join(gridded_gaps[:3])}{' ...' if len(gridded_gaps) > 3 else ''}"
        )
    read = 0 if dl is None else dl.bytes_read
    rep.info(f"fetch: {len(written)} files written, {_size(read)} downloaded")
    extra = {}
    for name, reqs in plans.items():
        fetched = remaining[name]
        if name not in gridded and fetched:
            url = getattr(cfg.fetch, source_module(name).URL_KEY).rstrip("/")
            timing_s = time.monotonic() - t0
            args = (name, url, reqs, fetched, gaps, recorded, asked, timing_s)
            extra["soundings"] = soundings.record(rep, *args)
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
                for name, reqs in gridded.items()
            },
            "bytes_downloaded": read,
            "retrieved_utc": dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat(),
            "day": None if day is None else day.isoformat(),
        }
        | extra,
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
