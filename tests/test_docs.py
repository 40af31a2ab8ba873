"""What the README and docs/guide.md say runs, runs: their commands and Python examples,
on the bundled sample, in a scratch folder."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from mocapinterp.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _commands(text: str) -> list[list[str]]:
    """The ``$ mocapinterp ...`` lines of a document's code blocks, as argument lists."""
    return [shlex.split(m.group(1)) for m in re.finditer(r"^\$ mocapinterp (.+)$", text, re.M)]


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)


@pytest.fixture()
def scratch(tmp_path, sample_path, monkeypatch):
    """A folder as the guide has it: trial.c3d, and a session of two trials."""
    shutil.copy(sample_path, tmp_path / "trial.c3d")
    (tmp_path / "session").mkdir()
    for name in ("a.c3d", "b.c3d"):
        shutil.copy(sample_path, tmp_path / "session" / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_guide_has_commands_and_python():
    text = (ROOT / "docs" / "guide.md").read_text()
    assert len(_commands(text)) >= 6 and _python_blocks(text)


def test_the_guides_commands_run_as_written(scratch, capsys):
    for argv in _commands((ROOT / "docs" / "guide.md").read_text()):
        assert main(argv) == 0, f"mocapinterp {' '.join(argv)}: {capsys.readouterr().err}"
    assert (scratch / "report.csv").exists() and (scratch / "filled.png").exists()
    assert (scratch / "out" / "summary.csv").exists()


@pytest.mark.parametrize("doc", ["README.md", "docs/guide.md"])
def test_the_python_examples_run(scratch, doc):
    for block in _python_blocks((ROOT / doc).read_text()):
        exec(compile(block, doc, "exec"), {})  # noqa: S102 - our own documentation


def test_the_guides_python_runs_when_no_fill_has_an_estimate(tmp_path, monkeypatch):
    """docs/guide.md §2's example on a trial whose one gap cannot be estimated (so
    ``max_error`` leaves it, and nothing is filled): it runs, and finds no worst fill."""
    import numpy as np

    import mocapinterp

    # B, alone, is seen on frames 0-1 and 4-5 only: no stretch to validate a fill on
    pts = np.arange(6.0)[:, None, None] * [1.0, 2.0, 0.0] + 10.0
    pts[2:4, 0] = np.nan
    mocapinterp.write(mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                        ["B"], rate=100.0), tmp_path / "trial.c3d")
    monkeypatch.chdir(tmp_path)
    (block,) = [b for b in _python_blocks((ROOT / "docs" / "guide.md").read_text())
                if "worst" in b]
    names: dict = {}
    exec(compile(block, "docs/guide.md", "exec"), names)  # noqa: S102 - our own documentation
    assert names["worst"] is None and [r.filled for r in names["report"]] == [False]
    assert (tmp_path / "report.csv").read_text().count("\n") == 2
