"""The trajectory cache key is derived from the config's dataclasses (issue 14 item 6): every
field of a key section changes it unless it is excluded on purpose, and every section of
the config is either in the key or excluded with a reason."""

from __future__ import annotations

import dataclasses
import datetime as dt

import pytest

from pipeline.build_key import (
    EXCLUDED_FIELDS,
    EXCLUDED_SECTIONS,
    KEY_SECTIONS,
    build_sha256,
)
from pipeline.config import Config, load_config
from tests.conftest import write_config

SCHEME = ["midpoint", 1]


def _changed(value):
    """A different value of the same kind."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int | float):
        return value + 1
    if isinstance(value, str):
        return value + "x"
    if isinstance(value, dt.date):
        return value + dt.timedelta(days=1)
    if isinstance(value, tuple):
        return (*value, value[-1]) if value else (1,)
    raise TypeError(type(value))


@pytest.fixture
def cfg(tmp_path):
    return load_config(write_config(tmp_path / "c.toml", data={"synthetic": True}))


def test_every_section_is_classified():
    sections = {f.name for f in dataclasses.fields(Config)} - {"path", "sha256"}
    assert sections == set(KEY_SECTIONS) | set(EXCLUDED_SECTIONS)
    assert not set(KEY_SECTIONS) & set(EXCLUDED_SECTIONS)


def test_each_field_in_or_out_of_the_key(cfg):
    base = build_sha256(cfg, SCHEME)
    assert build_sha256(cfg, SCHEME) == base
    assert build_sha256(cfg, ["other", 1]) != base
    for name in KEY_SECTIONS:
        section = getattr(cfg, name)
        for f in dataclasses.fields(section):
            other = dataclasses.replace(
                cfg,
                **{
                    name: dataclasses.replace(
                        section, **{f.name: _changed(getattr(section, f.name))}
                    )
                },
            )
            key = f"{name}.{f.name}"
            moved = build_sha256(other, SCHEME) != base
            assert moved == (key not in EXCLUDED_FIELDS), key
    for name in EXCLUDED_SECTIONS:
        section = getattr(cfg, name)
        f = dataclasses.fields(section)[0]
        value = getattr(section, f.name)
        if isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            continue  # target.zones: covered by the next line
        other = dataclasses.replace(
            cfg, **{name: dataclasses.replace(section, **{f.name: _changed(value)})}
        )
        assert build_sha256(other, SCHEME) == base, name
    shifted = dataclasses.replace(
        cfg, target=dataclasses.replace(cfg.target, altitude_max_m=cfg.target.altitude_max_m + 1)
    )
    assert build_sha256(shifted, SCHEME) == base
    # a real world: its generating parameters do not shape trajectories of other files
    real = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, synthetic=False))
    seed = dataclasses.replace(real, synthetic=dataclasses.replace(cfg.synthetic, seed=1))
    assert build_sha256(real, SCHEME) == build_sha256(seed, SCHEME)
