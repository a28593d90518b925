"""Physics and statistics kernels take values, never the configuration (issue 14 item 6).

An import scan: no module of pipeline/stats, pipeline/balloon, pipeline/atmosphere or
pipeline/trajectory.py imports the config, a stage, the CLI, the readers and writers or the
config-level helpers, at module level or inside a function.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pipeline"
KERNELS = sorted(
    [
        *(PACKAGE / "stats").glob("*.py"),
        *(PACKAGE / "balloon").glob("*.py"),
        *(PACKAGE / "atmosphere").glob("*.py"),
        PACKAGE / "trajectory.py",
    ]
)
FORBIDDEN = (
    "pipeline.config",
    "pipeline.stages",
    "pipeline.cli",
    "pipeline.io",
    "pipeline.days",
    "pipeline.coverage",
    "pipeline.outputs",
    "pipeline.report",
)


def imported_modules(path: Path) -> set[str]:
    """Every module an ``import`` or ``from ... import`` anywhere in the file names."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_the_scan_sees_every_kind_of_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import pipeline.config\nfrom pipeline import stages\n"
        "def f():\n    from pipeline.io.readers import open_analysis\n"
    )
    got = imported_modules(probe)
    assert {"pipeline.config", "pipeline.stages", "pipeline.io.readers"} <= got


@pytest.mark.parametrize("path", KERNELS, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_kernel_does_not_import_config_or_stages(path):
    bad = sorted(
        m for m in imported_modules(path) if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)
    )
    assert not bad, f"{path.relative_to(PACKAGE)} imports {bad}"
