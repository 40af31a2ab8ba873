"""``rigid`` (a Kabsch fit of the marker's most rigid donors carries it across the gap)
and ``pattern`` (the shape of the donor whose offset to it varies least, pinned).
"""

from __future__ import annotations

import numpy as np

from ..gaps import GapSet
from ..interp._single import (
    FillerResult,
)
from ._common import (
    _no_cluster,
    _per_gap,
    _pin,
)
from ._donors import (
    choose_donors,
    rigid_donors,
)
from ._kabsch import kabsch


def _rigid_one(w, vis, m, gs, ge, rate, n_donors: int = 4):
    best = rigid_donors(w, vis, m, gs, ge, n_donors)
    if best.size < 3:
        return _no_cluster("rigid")
    n = w.shape[0]
    tg = np.arange(gs, ge)
    refs = [r for r in (gs - 1, ge) if 0 <= r < n and vis[r, m] and vis[r, best].all()]
    if not refs:
        return None, "rigid needs the marker and its donors visible next to the gap"
    ests = []
    for r in refs:
        rot, ca, cb = kabsch(w[r, best], w[tg][:, best])
        ests.append(np.einsum("tij,j->ti", rot, w[r, m] - ca) + cb)
    if len(ests) == 1:
        return ests[0], None
    u = ((tg - (gs - 1)) / float(ge - gs + 1))[:, None]
    return ests[0] * (1 - u) + ests[1] * u, None


def fill_rigid(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
               labels: list[str] | None = None) -> FillerResult:
    """Rigid-body fill from the (up to four) donors whose distances to the marker vary least.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 1, 50)[:, None]
    >>> base = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> c, s = np.cos(t), np.sin(t); z = 0 * t
    >>> rot = np.stack([np.hstack([c, -s, z]), np.hstack([s, c, z]),
    ...                 np.hstack([z, z, 1 + z])], 1)
    >>> p = np.einsum("tij,mj->tmi", rot, base) + 3 * t[:, None]
    >>> truth = p[20:30, 0].copy(); p[20:30, 0] = np.nan
    >>> bool(np.allclose(fill_rigid(p, find_gaps(p), rate=50).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _rigid_one)


# --------------------------------------------------------------------------------------
# pattern


def _pattern_one(w, vis, m, gs, ge, rate):
    donors, rows = choose_donors(vis, m, gs, ge, min_cover=0.5)
    if donors.size == 0:
        return None, "pattern needs a donor marker visible throughout the gap"
    both = vis[:, m][:, None] & vis[:, donors]
    both[gs:ge] = False
    off = w[:, m][:, None] - w[:, donors]
    cnt = both.sum(axis=0)
    k = np.maximum(cnt, 1)[:, None]
    off = np.where(both[..., None], off, 0.0)
    mean = off.sum(axis=0) / k
    var = ((off**2).sum(axis=0) / k - mean**2).sum(axis=1)
    var[cnt < 2] = np.inf
    d = donors[int(np.argmin(var))]
    return _pin(w[:, d], w, m, gs, ge), None


def fill_pattern(points: np.ndarray, gaps: GapSet, *, rate: float = 100.0,
                 labels: list[str] | None = None) -> FillerResult:
    """Copy the shape of the donor whose offset to the marker varies least, pinned to the ends.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapinterp.gaps import find_gaps
    >>> t = np.linspace(0, 2, 40)
    >>> d = np.stack([np.sin(t), np.cos(t), t], 1)
    >>> p = np.stack([d + [1.0, 2.0, 0.0], d], 1)
    >>> truth = p[10:20, 0].copy(); p[10:20, 0] = np.nan
    >>> bool(np.allclose(fill_pattern(p, find_gaps(p), rate=20).values, truth))
    True
    """
    return _per_gap(points, gaps, rate, _pattern_one)
