"""Gap detection: parametrised tables of masks and the gaps they hold."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mocapinterp import find_gaps, missing_mask

CASES = [
    # (mask of one marker, [(start, stop, kind), ...])
    ("....", []),
    ("x...", [(0, 1, "leading")]),
    ("...x", [(3, 4, "trailing")]),
    (".x..", [(1, 2, "interior")]),
    (".x.x.", [(1, 2, "interior"), (3, 4, "interior")]),
    ("xxxx", [(0, 4, "never")]),
    ("xx..xx", [(0, 2, "leading"), (4, 6, "trailing")]),
    (".xxx..x", [(1, 4, "interior"), (6, 7, "trailing")]),
    ("x", [(0, 1, "never")]),
    (".", []),
]


@pytest.mark.parametrize("pattern,expected", CASES)
def test_gap_table(pattern, expected):
    mask = np.array([c == "x" for c in pattern])[:, None]
    g = find_gaps(mask)
    got = list(zip(g.start.tolist(), g.stop.tolist(), g.kind.tolist(), strict=True))
    assert got == expected
    assert g.length.tolist() == [b - a for a, b, _ in expected]


def test_points_and_mask_agree():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(50, 4, 3))
    p[rng.random((50, 4)) < 0.2] = np.nan
    p[7, 1, 2] = np.nan  # one coordinate is enough
    a, b = find_gaps(p), find_gaps(missing_mask(p))
    assert (a.marker == b.marker).all() and (a.start == b.start).all()
    assert missing_mask(p)[7, 1]


def test_sample_index_covers_every_missing_sample():
    mask = np.zeros((10, 3), bool)
    mask[2:5, 0] = mask[0, 2] = mask[8:, 1] = True
    g = find_gaps(mask)
    frames, markers, gap = g.sample_index()
    rebuilt = np.zeros_like(mask)
    rebuilt[frames, markers] = True
    assert (rebuilt == mask).all()
    assert gap.tolist() == sorted(gap.tolist())


def test_rejects_bad_shapes():
    with pytest.raises(ValueError, match="frames x markers"):
        find_gaps(np.zeros(5))
    with pytest.raises(ValueError, match="frames x markers x 3"):
        missing_mask(np.zeros((4, 2, 2)))


@given(hnp.arrays(bool, st.tuples(st.integers(1, 40), st.integers(0, 5))))
def test_gaps_are_maximal_runs(mask):
    g = find_gaps(mask)
    n = mask.shape[0]
    rebuilt = np.zeros_like(mask)
    for m, a, b in zip(g.marker, g.start, g.stop, strict=True):
        assert mask[a:b, m].all()
        assert a == 0 or not mask[a - 1, m]
        assert b == n or not mask[b, m]
        rebuilt[a:b, m] = True
    assert (rebuilt == mask).all()
