"""Shared fixtures: the bundled sample and the real-file corpus.

The corpus is found through ``MOCAPINTERP_CORPUS`` (default ``../shared/data/c3d``
beside the repository). Tests that need it skip, with the reason, when it is
absent; everything else runs on the bundled sample and generated data.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocapinterp

REPO = Path(__file__).resolve().parents[1]


def corpus_dir() -> Path:
    """The corpus folder (may not exist)."""
    return Path(os.environ.get("MOCAPINTERP_CORPUS", REPO / ".." / "shared" / "data" / "c3d"))


def corpus_file(name: str) -> Path:
    """Path of one corpus file, or skip the calling test with the reason."""
    p = corpus_dir() / name
    if not p.is_file():
        pytest.skip(f"corpus file {name} not found in {corpus_dir()} (set MOCAPINTERP_CORPUS)")
    return p


def read_with_python_c3d(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """python-c3d's reading of a file: points (frames x markers x 5: x, y, z, residual,
    cameras) and analog (frames x channels x samples per frame)."""
    c3d = pytest.importorskip("c3d")
    with warnings.catch_warnings(), open(path, "rb") as fh:
        warnings.simplefilter("ignore")
        frames = [(p.copy(), a.copy()) for _, p, a in c3d.Reader(fh).read_frames()]
    return np.array([f[0] for f in frames]), np.array([f[1] for f in frames])


def noisy_sines_with_gap() -> np.ndarray:
    """Four markers, 600 frames of a noisy sine, marker 0 missing on frames 300..305."""
    rng = np.random.default_rng(3)
    t = np.arange(600.0)[:, None]
    p = np.stack([np.hstack([t, np.sin(t / 30) * 50, 0 * t + k]) for k in range(4)], 1)
    p += rng.normal(scale=0.3, size=p.shape)
    p[300:306, 0] = np.nan
    return p


def validation_reach(how: str) -> int:
    """The "within N frames" of an ``auto`` estimate_how text."""
    return int(how.split(" frames")[0].rsplit("within ", 1)[1])


@pytest.fixture(scope="session")
def sample_path() -> Path:
    return mocapinterp.sample_path()


@pytest.fixture(scope="session")
def sample(sample_path):
    return mocapinterp.read(sample_path)
