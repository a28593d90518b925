"""The synthetic world (DESIGN 7): a truth atmosphere and forecasts of it, pure numpy from a seed.

- ``world``: ``World``, the truth and the forecasts as fields and canonical datasets;
- ``layout``: what a world is made from (``WorldParameters``) and holds (``WorldSpec``);
- ``profiles``: the mean state and vertical shapes (reference temperature, jet, air mass);
- ``balance``: Coriolis parameter and hypsometric heights;
- ``plane_waves``: the random geopotential components and their geostrophic winds;
- ``autoregressive``: the seeded time series that drive them;
- ``forecast_error``: the 250 hPa wind-error std per lead;
- ``attributes``: the files' variable and global attributes;
- ``statistics``: the world's statistics against its targets.
"""
