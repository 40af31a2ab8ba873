"""Shared fixtures: the bundled sample and the real-file corpus.

The corpus is found through ``MOCAPINTERP_CORPUS`` (default ``../shared/data/c3d``
beside the repository). Tests that need it skip, with the reason, when it is
absent; everything else runs on the bundled sample and generated data.
"""

from __future__ import annotations

import os
from pathlib import Path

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


@pytest.fixture(scope="session")
def sample_path() -> Path:
    return mocapinterp.sample_path()


@pytest.fixture(scope="session")
def sample(sample_path):
    return mocapinterp.read(sample_path)
