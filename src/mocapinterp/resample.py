"""Resampling marker trajectories with the paper's cubic methods.

Two ways of choosing the new samples:

By frame count (the paper's procedure)
    ``Δa = (n_o - 1) / (n_d - 1)``; new sample ``d`` lies at original position
    ``Δa·d``, in the segment ``i = ⌊Δa·d⌋`` at ``u = Δa·d - i`` (computed as
    ``d·(n_o - 1) / (n_d - 1)``, one rounding, so that a sample on an original
    frame is exactly that frame). The first and the last sample are kept
    unchanged. The new rate is
    ``rate · (n_d - 1) / (n_o - 1)`` so that the first and last sample keep their
    times.
By rate
    New sample ``k`` is at time ``k / new_rate`` from the first frame, exactly
    (its original position is computed as ``k · rate / new_rate``, and one
    within 1e-9 frame of a whole frame is that frame exactly, so positions that
    fall on original frames are exact). Samples run up to the last original
    frame's time.

Each sample comes from the segment of four samples around it (see
:mod:`mocapinterp.interp`). Missing data stay missing: a sample between two
original frames is computed only when both are present; a sample that falls on
an original frame (within 1e-9 frame) is that frame's value, bit for bit, even
next to a gap.

Boundaries: at the end of a run of present samples (the trial's ends, or a
gap) a segment lacks its outer neighbour. ``boundary="linear"`` (the default)
puts a phantom point on the line through the last two samples
(``P[-1] = 2 P[0] - P[1]``), so that a constant-speed line is reproduced up to
the ends; ``boundary="clamp"`` repeats the end sample (``P[-1] = P[0]``), which
is what reproduces the paper's published tables. Either way no value is ever
computed from across a gap.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ._validate import (
    check_choice,
    check_coordinates,
    check_int,
    check_positive_float,
    check_trial,
)
from .interp._evaluator import basis_weights
from .interp._paper import BP_M, CR_M, PAPER_METHODS, paper_segments, zero_denominators
from .trial import Trial

__all__ = [
    "ANALOG_MODES",
    "BOUNDARIES",
    "frame_positions",
    "interpolate_at",
    "rate_positions",
    "resample",
    "resample_points",
]

#: Boundary rules for the missing outer neighbour of a run's first and last segment.
BOUNDARIES = ("linear", "clamp")

#: What :func:`resample` does with the analog channels.
ANALOG_MODES = ("auto", "keep", "resample", "drop")

#: A position this close to a whole frame (in frames) is that frame exactly.
KNOT_TOLERANCE = 1e-9

#: Relative tolerance on ``analog rate / new rate`` being whole, for a rate given by hand
#: (the writer's own test of a whole number of analog samples per frame).
RATE_TOLERANCE = 1e-6

#: The most values (frames x markers x 3, plus analog samples) a resampled trial may hold.
MAX_VALUES = 2**30

_CHUNK = 4096  # output frames evaluated at once (bounds memory for wide trials)


def frame_positions(n_in: int, n_out: int) -> np.ndarray:
    """Original positions (in frames) of the paper's resampled samples.

    Examples
    --------
    >>> frame_positions(5, 3).tolist()
    [0.0, 2.0, 4.0]
    """
    n_in = check_int("number of input frames", n_in, minimum=1)
    n_out = check_int("n_frames", n_out, minimum=2 if n_in > 1 else 1)
    if n_out == 1 or n_in == 1:
        return np.zeros(n_out)
    # d·(n_in - 1) is a whole number (exact in float64 below 2**53): one division, so
    # that a sample on an original frame is that frame exactly (Δa·d is not)
    s = (np.arange(n_out, dtype=np.float64) * float(n_in - 1)) / float(n_out - 1)
    s[-1] = n_in - 1  # the last sample is kept: no rounding at the end
    return _snap(s)


def _snap(s: np.ndarray) -> np.ndarray:
    """Positions within :data:`KNOT_TOLERANCE` of a whole frame set to that frame, in place.

    Examples
    --------
    >>> _snap(np.array([10.999999999999998, 0.5, 111.00000000000001])).tolist()
    [11.0, 0.5, 111.0]
    """
    r = np.rint(s)
    np.copyto(s, r, where=np.abs(s - r) <= KNOT_TOLERANCE)
    return s


def _rate_count(n_in: int, rate: float, new_rate: float) -> int:
    """Samples at ``new_rate`` from the first frame up to the last original frame's time."""
    return int(math.floor((n_in - 1) * new_rate / rate + KNOT_TOLERANCE)) + 1


def rate_positions(n_in: int, rate: float, new_rate: float, n_out: int | None = None
                   ) -> np.ndarray:
    """Original positions (in frames) of samples at ``new_rate``, on an exact time axis.

    Sample ``k`` is at time ``k / new_rate``, i.e. at position ``k · rate / new_rate``;
    a position within 1e-9 frame of a whole frame is that frame exactly (so that a
    sample on an original frame takes that frame's value). By default the samples
    run up to the last original frame.

    Examples
    --------
    >>> rate_positions(3, 50.0, 100.0).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0]
    >>> float(rate_positions(40, 29.97, 59.94)[22])  # 22 · 29.97 / 59.94 is 10.999999999999998
    11.0
    """
    n_in = check_int("number of input frames", n_in, minimum=1)
    rate = check_positive_float("rate", rate)
    new_rate = check_positive_float("new_rate", new_rate)
    if n_out is None:
        n_out = _rate_count(n_in, rate, new_rate)
    k = np.arange(n_out, dtype=np.float64)
    return _snap(k * rate / new_rate)


def _missing(pts: np.ndarray) -> np.ndarray:
    """``frames x markers`` mask: any coordinate NaN (three strided passes beat a reduce)."""
    return np.isnan(pts[..., 0]) | np.isnan(pts[..., 1]) | np.isnan(pts[..., 2])


def _segment_inputs(pts: np.ndarray, missing: np.ndarray, i: np.ndarray, mk: np.ndarray | None,
                    boundary: str) -> tuple[np.ndarray, ...]:
    """``P[i-1], P[i], P[i+1], P[i+2]`` per row (and marker), with phantom outer neighbours.

    ``mk`` None: rows x markers x 3 for all markers; else one marker per row (rows x 3).
    """
    n_frames = pts.shape[0]
    im1 = np.maximum(i - 1, 0)
    ip2 = np.minimum(i + 2, n_frames - 1)
    if mk is None:
        p0, p1, pm1, p2 = pts[i], pts[i + 1], pts[im1], pts[ip2]
        out_m1 = (i < 1)[:, None] | missing[im1]
        out_p2 = (i + 2 > n_frames - 1)[:, None] | missing[ip2]
    else:
        p0, p1, pm1, p2 = pts[i, mk], pts[i + 1, mk], pts[im1, mk], pts[ip2, mk]
        out_m1 = (i < 1) | missing[im1, mk]
        out_p2 = (i + 2 > n_frames - 1) | missing[ip2, mk]
    if boundary == "clamp":
        pm1[out_m1] = p0[out_m1]
        p2[out_p2] = p1[out_p2]
    else:
        pm1[out_m1] = 2.0 * p0[out_m1] - p1[out_m1]
        p2[out_p2] = 2.0 * p1[out_p2] - p0[out_p2]
    return pm1, p0, p1, p2


def _segments(pts, missing, i, u, mk, method, boundary) -> np.ndarray:
    """Evaluate through the method's own formulation (tangents, or its matrix)."""
    pm1, p0, p1, p2 = _segment_inputs(pts, missing, i, mk, boundary)
    uu = u[:, None] if mk is not None else u[:, None, None]
    with np.errstate(invalid="ignore"):
        v = paper_segments(method, pm1, p0, p1, p2, uu)
    # Samples on an original frame are that frame (even next to a gap).
    on0 = u == 0.0
    v[on0] = p0[on0]
    on1 = u == 1.0
    v[on1] = p1[on1]
    return v


def _linear_operator(m: np.ndarray, i: np.ndarray, u: np.ndarray, n_frames: int,
                     boundary: str):
    """The resampling of a gap-free trajectory as a sparse (n x frames) matrix.

    Row ``k`` holds the four weights ``Uᵀ M`` of sample ``k`` on frames
    ``i-1 .. i+2``; a phantom neighbour beyond an end is folded into the end
    samples (clamp: ``P[-1] = P[0]``; linear: ``P[-1] = 2 P[0] - P[1]``).
    """
    from scipy.sparse import csr_matrix

    w = basis_weights(m, u)
    cols = i[:, None] + np.arange(-1, 3)
    lo = cols[:, 0] < 0
    hi = cols[:, 3] > n_frames - 1
    if boundary == "clamp":
        w[lo, 1] += w[lo, 0]
        w[hi, 2] += w[hi, 3]
    else:
        w[lo, 1] += 2.0 * w[lo, 0]
        w[lo, 2] -= w[lo, 0]
        w[hi, 2] += 2.0 * w[hi, 3]
        w[hi, 1] -= w[hi, 3]
    w[lo, 0] = 0.0
    cols[lo, 0] = cols[lo, 1]
    w[hi, 3] = 0.0
    cols[hi, 3] = cols[hi, 2]
    w[u == 0.0] = (0.0, 1.0, 0.0, 0.0)  # exact knots
    w[u == 1.0] = (0.0, 0.0, 1.0, 0.0)
    n = u.size
    return csr_matrix((w.ravel(), cols.ravel(), np.arange(0, 4 * n + 1, 4)),
                      shape=(n, n_frames))


def interpolate_at(points: np.ndarray, positions: np.ndarray, method: str = "cr", *,
                   boundary: str = "linear", engine: str = "auto") -> np.ndarray:
    """Evaluate trajectories at fractional frame positions.

    Parameters
    ----------
    points : ndarray, shape (frames, markers, 3) or (frames, 3)
        NaN = missing.
    positions : ndarray, shape (n,)
        Positions in frames, within ``[0, frames - 1]``. A position within 1e-9
        of a whole frame is that frame (its value, even next to a gap).
    method : {"cr", "bp", "cmp", "cmp-published"}
    boundary : {"linear", "clamp"}
        Phantom outer neighbour at the ends of runs of present samples:
        ``2 P[0] - P[1]`` ("linear") or ``P[0]`` ("clamp", the paper's tables).
    engine : {"auto", "segments"}
        ``"segments"`` evaluates every sample through the method's own
        formulation (:func:`mocapinterp.interp.paper_segments`: tangents for
        ``cr``, the blended-parabola matrix for ``bp``), as the paper does.
        ``"auto"`` does the same for ``cmp``; for the linear methods ``cr`` and
        ``bp`` it applies their weights ``Uᵀ M`` as one sparse matrix to all
        markers and axes at once, and re-evaluates only the samples next to
        gaps segment by segment. Both give the same values to rounding.

    Returns
    -------
    ndarray, shape (n, markers, 3) (or (n, 3))
        NaN where a sample would need a missing neighbour on either side of its
        segment (missing stays missing).

    Examples
    --------
    >>> p = np.array([[0.0, 0, 0], [1, 1, 0], [2, 4, 0], [3, 9, 0]])
    >>> interpolate_at(p, np.array([1.5]), "cr").tolist()
    [[1.5, 2.25, 0.0]]
    """
    check_choice("method", method, PAPER_METHODS)
    check_choice("boundary", boundary, BOUNDARIES)
    check_choice("engine", engine, ["auto", "segments"])
    pts = np.asarray(points, dtype=np.float64)
    squeeze = pts.ndim == 2
    if squeeze:
        pts = pts[:, None, :]
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {pts.shape}")
    s = _snap(np.array(positions, dtype=np.float64).ravel())  # a copy: the caller's stays
    n_frames, n_markers = pts.shape[:2]
    if s.size and (not np.all(np.isfinite(s)) or s.min() < 0 or s.max() > n_frames - 1 + 1e-9):
        raise ValueError(f"positions must lie within [0, {n_frames - 1}]")
    if n_frames == 1:
        out = np.repeat(pts[:1], s.size, axis=0)
        return out[:, 0] if squeeze else out
    i = np.clip(np.floor(s).astype(np.int64), 0, n_frames - 2)
    u = np.clip(s - i, 0.0, 1.0)
    missing = _missing(pts)
    if missing.sum() != np.count_nonzero(np.isnan(pts[..., 0])):
        pts = pts.copy()  # a partly missing sample is missing: all of it
        np.copyto(pts, np.nan, where=missing[..., None])
    if engine == "auto" and method in ("cr", "bp"):
        op = _linear_operator(CR_M if method == "cr" else BP_M, i, u, n_frames, boundary)
        clean = pts.copy()
        np.copyto(clean, 0.0, where=missing[..., None])
        clean = clean.reshape(n_frames, n_markers * 3)
        out = np.asarray(op @ clean).reshape(s.size, n_markers, 3)
        if missing.any():
            # Samples whose four inputs touch a missing sample: segment by segment.
            # near[f]: a sample among frames f-1 .. f+2 is missing (one gather per row).
            near = missing.copy()
            near[1:] |= missing[:-1]
            near[:-1] |= missing[1:]
            near[:-2] |= missing[2:]
            near = near[i]
            rows, mk = np.nonzero(near)
            out[rows, mk] = _segments(pts, missing, i[rows], u[rows], mk, method, boundary)
        return out[:, 0] if squeeze else out
    out = np.empty((s.size, n_markers, 3))
    chunk = max(64, _CHUNK * 32 // max(1, n_markers))  # cache-sized blocks of output frames
    for a in range(0, s.size, chunk):
        b = min(a + chunk, s.size)
        out[a:b] = _segments(pts, missing, i[a:b], u[a:b], None, method, boundary)
    return out[:, 0] if squeeze else out


def resample_points(points: np.ndarray, n_frames: int | None = None, *,
                    rate: float | None = None, new_rate: float | None = None,
                    method: str = "cr", boundary: str = "linear", engine: str = "auto"
                    ) -> np.ndarray:
    """Resample trajectories to a frame count (the paper's way) or to a new rate.

    Parameters
    ----------
    points : ndarray, shape (frames, markers, 3) or (frames, 3)
        NaN = missing.
    n_frames : int, optional
        Desired frame count (the paper's ``n_d``); first and last sample kept.
    rate, new_rate : float, optional
        Instead of ``n_frames``: the current and the desired rate in Hz; sample
        ``k`` is at time ``k / new_rate`` exactly, up to the last original frame.
    method : {"cr", "bp", "cmp", "cmp-published"}
    boundary, engine
        See :func:`interpolate_at`.

    Returns
    -------
    ndarray
        The resampled points (NaN where the source was missing).

    Examples
    --------
    >>> t = np.arange(5.0)
    >>> line = np.stack([t, 2 * t, 3 * t], axis=1)
    >>> resample_points(line, 9, method="bp")[:, 0].tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    >>> resample_points(line, rate=50.0, new_rate=100.0).shape
    (9, 3)
    """
    check_choice("method", method, PAPER_METHODS)
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise ValueError(f"points must be frames x markers x 3, got shape {pts.shape}")
    if (n_frames is None) == (new_rate is None):
        raise ValueError("give either n_frames or new_rate (with rate), not both or neither")
    if n_frames is not None:
        s = frame_positions(pts.shape[0], n_frames)
    else:
        if rate is None:
            raise ValueError("resampling to new_rate needs the current rate")
        s = rate_positions(pts.shape[0], rate, new_rate)
    return interpolate_at(pts, s, method, boundary=boundary, engine=engine)


def _valid_rates(analog_rate: float, rate: float) -> str:
    """The first rates that divide ``analog_rate``, printed so that each is accepted back.

    Eight significant digits: within 5e-8 of the exact rate, well inside
    :data:`RATE_TOLERANCE`.

    Examples
    --------
    >>> _valid_rates(200.0, 50.0)
    '200, 100, 66.666667, 50, 40, 33.333333, 28.571429, 25, 22.222222, 20, 18.181818, 16.666667'
    """
    rates = [analog_rate / k for k in range(1, 65)]
    shown = [f"{r:.8g}" for r in rates if r >= min(rate, analog_rate) / 8][:12]
    return ", ".join(shown)


def _resample_analog(analog: np.ndarray, old_rate: float, new_rate: float, n: int
                     ) -> np.ndarray:
    """Linear resampling of analog channels onto ``n`` samples at ``new_rate``.

    The caller keeps ``n`` within the recording (no sample after the last one).
    """
    t_old = np.arange(analog.shape[1]) / old_rate
    t_new = np.arange(n) / new_rate
    out = np.empty((analog.shape[0], n))
    for c in range(analog.shape[0]):  # few channels; each one is vectorised
        out[c] = np.interp(t_new, t_old, analog[c])
    return out


def _events_moved(trial: Trial, new_rate: float) -> tuple[int, Any, Any, float]:
    """The first frame number at ``new_rate`` and the parameters and header with the
    events moved, so that every event keeps its time relative to the first sample.

    The first sample keeps its time: its number becomes
    ``round((first_frame - 1) · new_rate / rate) + 1`` (at least 1), and events
    (``EVENT:TIMES``, in seconds, with the C3D mapping frame = time · rate + 1; and
    the header's event times) move by what that rounding leaves:
    ``(new_first - 1) / new_rate - (first_frame - 1) / rate``.

    Returns
    -------
    first_frame : int
    parameters : ParameterTree or None
        A copy when events moved; the trial's own otherwise.
    header
        A copy (``dataclasses.replace``) when its events moved; the trial's own otherwise.
    shift : float
        Seconds every event moved by.

    Examples
    --------
    >>> t = Trial(np.zeros((4, 1, 3)), np.ones((4, 1)), ["M"], rate=100.0, first_frame=63)
    >>> _events_moved(t, 50.0)[0], _events_moved(t, 50.0)[3]  # 0.62 s: frame 32 at 50 Hz
    (32, 0.0)
    >>> first, _, _, shift = _events_moved(t.replace(first_frame=64), 50.0)  # 0.63 s
    >>> first, round(shift, 12)  # frame 33 at 50 Hz is at 0.64 s: events 0.01 s later
    (33, 0.01)
    """
    first = int(trial.first_frame)
    new_first = max(1, int(round((first - 1) * new_rate / trial.rate)) + 1)
    shift = (new_first - 1) / new_rate - (first - 1) / trial.rate
    params, header = trial.parameters, trial._header
    if shift == 0.0:
        return new_first, params, header, 0.0
    get = getattr(params, "get", None)
    times = get("EVENT", "TIMES") if get is not None else None
    if times is not None and times.type == 4 and times.dims and times.dims[0] == 2:
        params = params.copy()
        p = params.get("EVENT", "TIMES")
        v = np.asarray(p.value, dtype=np.float64).reshape(-1, 2)  # (minutes, seconds) per event
        sec = v[:, 1] + shift
        borrow = (sec < 0) & (v[:, 0] >= 1)  # keep the seconds from going below 0
        v[:, 0] -= borrow
        sec += 60.0 * borrow
        v[:, 1] = sec
        p.value = v.ravel().astype(np.float32)
    events = getattr(header, "events", None)
    if dataclasses.is_dataclass(header) and events and events.get("times"):
        moved = (np.asarray(events["times"], dtype=np.float64) + shift).tolist()
        header = dataclasses.replace(header, events={**events, "times": moved})
    return new_first, params, header, shift


def resample(trial: Trial, *, frames: int | None = None, rate: float | None = None,
             method: str = "cr", analog: str = "auto", boundary: str = "linear") -> Trial:
    """Resample a trial's markers to a frame count or a rate, keeping it consistent.

    Parameters
    ----------
    trial : Trial
        Not modified.
    frames : int, optional
        New frame count (the paper's procedure: first and last frame kept); the
        new rate is ``rate · (frames - 1) / (n_frames - 1)``.
    rate : float, optional
        New point rate in Hz (exact time axis: frame ``k`` at ``k / rate``),
        up to the last original frame's time.
    method : {"cr", "bp", "cmp", "cmp-published"}
    analog : {"auto", "keep", "resample", "drop"}
        A C3D file needs a whole number of analog samples per point frame.
        ``"keep"``: analog data are kept sample for sample; the new rate must
        divide the analog rate (otherwise a ValueError names the valid rates; a
        ``rate`` within a relative 1e-6 of one is taken as that rate exactly,
        ``analog rate / k``, with a warning); the analog tail after the last new
        frame (less than one old frame) is dropped. ``"resample"``: analog
        channels are resampled linearly to ``k · new rate`` Hz,
        ``k = ⌈analog rate / new rate⌉``, so they stay in step. ``"auto"``
        (default): keep when possible; otherwise resample the analog data when
        ``frames`` was given, and refuse (naming valid rates) when ``rate`` was
        given. ``"drop"``: the output has no analog channels (for a TRC file,
        which holds none); the rate is then free.
    boundary : {"linear", "clamp"}
        See :func:`interpolate_at`.

    Returns
    -------
    Trial
        New points, rate and frame count; interpolated samples are flagged in
        ``filled`` (residual 0), samples on original frames keep their residual,
        missing samples stay missing (residual -1). Analog data are never
        extrapolated: when the last point frames would need analog samples after
        the last recorded one (when ``frames`` lowers the rate, the last frame's
        analog samples span more time than the recording has left; likewise a
        ``rate`` whose last frame the analog data cannot fill), those frames are
        dropped, and a warning says how many (with ``frames`` the output then has
        fewer frames than asked, and its last frame is not the original last
        one; ``analog="drop"`` keeps them all). The first sample keeps its
        time: ``first_frame`` becomes ``round((first_frame - 1) · new_rate / rate)
        + 1`` and the events (``EVENT:TIMES`` and the header's) move by what that
        rounding leaves, so each stays at the same point of the data.

    Raises
    ------
    ValueError
        For bad arguments, an analog rate the new rate does not divide (with
        ``"keep"``, or ``"auto"`` and ``rate``), fewer than 2 output frames, or an
        output of more than :data:`MAX_VALUES` values.

    Examples
    --------
    >>> t = np.arange(4.0)
    >>> p = np.stack([t, t, t], axis=1)[:, None, :]
    >>> tr = Trial(p, np.ones((4, 1)), ["M"], rate=50.0)
    >>> out = resample(tr, rate=100.0)
    >>> out.n_frames, out.rate, out.points[:3, 0, 0].tolist()
    (7, 100.0, [0.0, 0.5, 1.0])
    """
    check_trial("trial", trial)
    check_coordinates("trial.points", trial.points, trial.labels)
    check_choice("method", method, PAPER_METHODS)
    check_choice("analog", analog, ANALOG_MODES)
    check_choice("boundary", boundary, BOUNDARIES)
    if (frames is None) == (rate is None):
        raise ValueError("give either frames or rate, not both or neither")
    nf = trial.n_frames
    if nf < 2:
        raise ValueError(f"cannot resample a trial of {nf} frame(s)")
    if frames is not None:
        frames = check_int("frames", frames, minimum=2)
        new_rate = trial.rate * (frames - 1) / (nf - 1)
        n_new = frames
    else:
        new_rate = check_positive_float("rate", rate)
        n_new = _rate_count(nf, trial.rate, new_rate)
    warnings = list(trial.warnings)

    # ---------------------------------------------------------------- analog
    ana = trial.analog
    ana_rate = trial.analog_rate
    ana_labels = trial.analog_labels
    n_ana = ana.shape[1] if trial.n_analog else 0
    if analog == "drop" or (trial.n_analog and not n_ana):
        ana, ana_labels, ana_rate, n_ana = np.zeros((0, 0)), [], 0.0, 0
    k = 0
    if n_ana:
        ratio = ana_rate / new_rate
        k = int(round(ratio))
        # a rate typed by hand may be a rounded valid rate (66.6667 for 200 / 3)
        tol = RATE_TOLERANCE * ratio if frames is None else KNOT_TOLERANCE
        whole = k >= 1 and abs(ratio - k) <= tol
        mode = analog
        if mode == "auto":
            mode = ("keep" if whole and (frames is None or n_new * k <= n_ana)
                    else "resample" if frames is not None else "refuse")
        if mode in ("keep", "refuse") and not whole:
            raise ValueError(
                f"new rate {new_rate:.8g} Hz does not divide the analog rate {ana_rate:.8g} Hz, "
                f"so the analog data cannot stay in step; valid rates: "
                f"{_valid_rates(ana_rate, trial.rate)} ... (or resample the analog channels "
                f"too: analog='resample', or --analog resample; or leave them out: "
                f"analog='drop')"
            )
        if mode == "keep":
            if frames is None and new_rate != ana_rate / k:
                exact = ana_rate / k
                warnings.append(f"resample: rate {new_rate:.8g} Hz taken as {exact:.10g} Hz "
                                f"(analog rate {ana_rate:.10g} Hz / {k}), so the analog "
                                f"data stay in step")
                new_rate = exact
                n_new = _rate_count(nf, trial.rate, new_rate)
            cover = n_ana // k  # frames with a full set of analog samples
            if frames is not None and n_new > cover:
                raise ValueError(
                    f"{n_new} frames at {new_rate:.8g} Hz need {n_new * k} analog samples, "
                    f"the trial has {n_ana}; use analog='resample'")
        else:
            k = max(1, math.ceil(ratio - KNOT_TOLERANCE))
            new_ana_rate = k * new_rate
            # the analog samples at the new rate within the recording, in whole frames
            cover = _rate_count(n_ana, ana_rate, new_ana_rate) // k
        if n_new > cover:
            # The last frames' analog samples would lie after the last recorded one:
            # drop those frames rather than invent analog data.
            asked = "asked" if frames is not None else "up to the last frame's time"
            warnings.append(
                f"resample: dropped the last {n_new - cover} point frame(s), kept {cover} of "
                f"the {n_new} {asked}: the analog data end at "
                f"{(n_ana - 1) / ana_rate:.6g} s and are not extrapolated (analog='drop' "
                f"keeps every frame, without the analog channels)")
            n_new = cover
    if n_new < 2:
        why = (f" (the analog data cover {max(n_new, 0)} frame(s) of it; analog='drop' "
               "leaves them out)" if n_ana else "")
        dur = (nf - 1) / trial.rate
        raise ValueError(
            f"resampling to {new_rate:.8g} Hz leaves {max(n_new, 0)} frame(s) of a {dur:g} s "
            f"trial{why}; at least 2 are needed")
    size = n_new * (trial.n_markers * 3 + k * ana.shape[0])
    if size > MAX_VALUES:
        raise ValueError(
            f"resampling to {n_new} frames at {new_rate:.8g} Hz would make "
            f"{size:.3g} values ({size * 8 / 2**30:.3g} GiB), more than the {MAX_VALUES:.3g} "
            f"allowed")
    if n_ana:
        if mode == "keep":
            need = n_new * k
            if need < n_ana:
                warnings.append(f"resample: dropped the last {n_ana - need} analog "
                                f"samples (after the last point frame)")
                ana = ana[:, :need]
        else:
            ana = _resample_analog(ana, ana_rate, new_ana_rate, n_new * k)
            warnings.append(f"resample: analog channels resampled linearly from "
                            f"{ana_rate:.10g} to {new_ana_rate:.10g} Hz")
            ana_rate = new_ana_rate
    if frames is not None:
        s = frame_positions(nf, frames)[:n_new]
    else:
        s = rate_positions(nf, trial.rate, new_rate, n_out=n_new)

    # ---------------------------------------------------------------- points
    if method in ("cmp", "cmp-published"):
        z = int(zero_denominators(trial.points).sum())
        if z:
            warnings.append(f"resample: {z} knots with |P[i+1] - P[i-1]| = 0 (CMP tangent 0/0; "
                            + ("defined as 0)" if method == "cmp" else "left undefined)"))
    pts = interpolate_at(trial.points, s, method, boundary=boundary)
    missing = np.isnan(pts[..., 0])  # interpolate_at returns whole missing samples
    on_knot = s == np.rint(s)  # positions near a frame are snapped onto it
    knot = np.rint(s).astype(np.int64)
    kr = np.flatnonzero(on_knot)
    residuals = np.zeros((n_new, trial.n_markers))
    residuals[kr] = trial.residuals[knot[kr]]
    np.copyto(residuals, -1.0, where=missing)
    filled = ~(missing | on_knot[:, None])
    filled[kr] = trial.filled[knot[kr]] & ~missing[kr]
    masks = np.zeros((n_new, trial.n_markers), dtype=np.uint8)
    masks[kr] = trial.camera_masks[knot[kr]]
    np.copyto(masks, 0, where=missing)
    first, params, header, _ = _events_moved(trial, new_rate)
    return trial.replace(
        points=pts, residuals=residuals, rate=float(new_rate), filled=filled,
        camera_masks=masks, analog=ana, analog_labels=list(ana_labels),
        analog_rate=float(ana_rate), warnings=warnings, first_frame=first,
        parameters=params, _header=header,
        _raw_fourth=None, _raw_analog=None if ana is not trial.analog else trial._raw_analog,
    )
