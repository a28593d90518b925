"""`fetch`: the public archives into the folders ``[data]`` points at (DESIGN 4.5, 4.6).

One small module per source, each with ``plan(needs) -> list[Request]`` (pure: which files,
URLs, messages, levels; no network) and ``fetch(request, downloader)`` (download, crop,
write atomically), and its facts (KIND, UNIT, NEEDS_KEY, ...): :mod:`.gfs`,
:mod:`.ecmwf_open` (GRIB messages by HTTP range on their inventories), :mod:`.arco` (the
ERA5 zarr store), :mod:`.cds` (ERA5 through cdsapi), :mod:`.ncei`, :mod:`.ncei_analysis`
and :mod:`.rda` (GFS cropped on THREDDS servers by NCSS); the soundings' :mod:`.igra2`
and :mod:`.wyoming` (what they share in :mod:`.soundings`). What to fetch comes from
:mod:`pipeline.coverage` through :mod:`.needs`; :mod:`.holdings` checks what present files
hold; :mod:`.download` does ranges, retries, back-off, progress; :mod:`.session` plans,
says and downloads for the command.
"""
