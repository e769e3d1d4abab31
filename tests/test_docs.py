"""docs/api.md's example runs as written and does what its text says."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_api_example_runs_as_written(tmp_path: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)
    assert len(blocks) == 1
    here = Path.cwd()
    os.chdir(tmp_path)
    try:
        ns: dict[str, object] = {}
        exec(compile(blocks[0], "docs/api.md", "exec"), ns)
    finally:
        os.chdir(here)
    data, step, attrs, runs = ns["data"], ns["step"], ns["attrs"], ns["runs"]
    assert data.taps.shape == (12 * 90, 100, 12)  # type: ignore[attr-defined]
    assert step.decided and step.angle_deg == 120.0  # type: ignore[attr-defined]
    reasons = attrs["lost_reasons"]  # type: ignore[index]
    assert isinstance(reasons, list) and len(reasons) == 5
    assert runs["n_decisions"].shape == (5,)  # type: ignore[index]
    for name in ("train.h5", "test.h5", "model.h5", "runs.h5"):
        assert (tmp_path / name).exists()


def test_the_extending_examples_run_as_written(tmp_path: Path) -> None:
    """docs/extending.md: a strategy passed as an object, then the environment."""
    text = (ROOT / "docs" / "extending.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 2
    here = Path.cwd()
    os.chdir(tmp_path)
    try:
        ns: dict[str, object] = {}
        for block in blocks:
            exec(compile(block, "docs/extending.md", "exec"), ns)
    finally:
        os.chdir(here)
    runs = ns["runs"]
    assert set(runs) == {"prior", "half"}  # type: ignore[arg-type]
    assert runs["prior"] != runs["half"]  # type: ignore[index]
    info = ns["info"]
    assert 0.0 < info["metrics"]["taps_per_decision"] < 1.0  # type: ignore[index]
    assert ns["paper"]["closed"] in (0.0, 1.0)  # type: ignore[index]
