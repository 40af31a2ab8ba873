"""Fill every gap and resample every marker of a 100 x 20,000 trial: ours vs the usual tools.

Compared, in one run on the same synthetic trial (``_synthetic.synthetic_points``,
100 markers x 20,000 frames at 100 Hz, about 3,000 gaps):

fill
    * ours, array level: ``mocapinterp.interp.fill_paper`` (method ``cr``, every
      interior gap at once, vectorised across gaps);
    * ours, trial level: ``mocapinterp.fill(trial, "cr", estimate=False)`` (gap
      selection, report, flags; like the peers, no error estimates), and the default
      ``mocapinterp.fill(trial, "cr")``, which also estimates each fill's error as
      ``auto`` does (the peers have nothing like it: its own row, no ratio to them);
    * kineticstoolkit ``TimeSeries.fill_missing_samples(0, method="cubic")``;
    * scipy ``CubicSpline`` through the same four samples, one gap at a time.
resample (100 Hz -> 200 Hz)
    * ours, array level: ``mocapinterp.resample.resample_points(..., method="cr")``;
    * ours, trial level: ``mocapinterp.resample.resample(trial, rate=200)``;
    * kineticstoolkit ``TimeSeries.resample(200.0, kind="cubic")``.

Run: ``python benchmarks/bench_fill_resample.py [--markers 100 --frames 20000]``.
Prints the best time of a few repeats for each, and the ratios.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _synthetic import synthetic_points  # noqa: E402
from mocapinterp import Trial  # noqa: E402
from mocapinterp.gaps import find_gaps  # noqa: E402
from mocapinterp.interp import fill_paper  # noqa: E402
from mocapinterp.resample import resample, resample_points  # noqa: E402


def best_of(func, repeats: int) -> tuple[float, object]:
    best = float("inf")
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = func()
        best = min(best, time.perf_counter() - t0)
    return best, out


def scipy_per_gap(points: np.ndarray, gaps) -> np.ndarray:
    """Baseline: one scipy CubicSpline per gap through P[s-2], P[s-1], P[e], P[e+1]."""
    from scipy.interpolate import CubicSpline

    out = points.copy()
    for m, s, e in zip(gaps.marker.tolist(), gaps.start.tolist(), gaps.stop.tolist(),
                       strict=True):
        x = np.array([s - 2, s - 1, e, e + 1])
        y = points[x, m]
        if np.isnan(y).any():
            continue
        out[s:e, m] = CubicSpline(x, y, axis=0)(np.arange(s, e))
    return out


def ktk_series(points: np.ndarray, rate: float):
    import kineticstoolkit as ktk

    ts = ktk.TimeSeries(time=np.arange(points.shape[0]) / rate)
    for m in range(points.shape[1]):
        ts.data[f"M{m:03d}"] = np.concatenate(
            [points[:, m], np.ones((points.shape[0], 1))], axis=1)  # ktk's (N, 4) points
    return ts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markers", type=int, default=100)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--new-rate", type=float, default=200.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-ktk", action="store_true", help="skip kineticstoolkit")
    args = ap.parse_args(argv)

    pts = synthetic_points(args.markers, args.frames, rate=args.rate, seed=0)
    gaps = find_gaps(pts)
    inner = gaps.select(gaps.kind == "interior")
    trial = Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                  [f"M{m:03d}" for m in range(args.markers)], rate=args.rate)
    print(f"trial: {args.markers} markers x {args.frames} frames at {args.rate:g} Hz, "
          f"{len(gaps)} gaps ({len(inner)} interior), "
          f"{int(np.isnan(pts[..., 0]).sum())} missing samples")

    rows: list[tuple[str, str, float]] = []

    # ------------------------------------------------------------------ fill
    t, res = best_of(lambda: fill_paper(pts, inner, method="cr"), args.repeats)
    n_filled = sum(r is None for r in res.reasons)
    rows.append(("fill", "ours fill_paper (array, cr)", t))
    try:
        import mocapinterp

        t, _ = best_of(lambda: mocapinterp.fill(trial, "cr", estimate=False), args.repeats)
        rows.append(("fill", "ours mocapinterp.fill (trial, cr, estimate=False)", t))
        t0 = time.perf_counter()
        mocapinterp.fill(trial, "cr")
        print(f"  mocapinterp.fill (trial, cr) with its error estimates: "
              f"{time.perf_counter() - t0:.2f} s (every core)")
    except (AttributeError, ImportError) as exc:  # pragma: no cover
        print(f"  (mocapinterp.fill not available: {exc})")
    t, _ = best_of(lambda: scipy_per_gap(pts, inner), 1)
    rows.append(("fill", "scipy CubicSpline per gap", t))
    ts = None
    if not args.no_ktk:
        try:
            ts = ktk_series(pts, args.rate)
        except ImportError:
            print("  (kineticstoolkit not installed: skipped)")
    if ts is not None:
        t, _ = best_of(lambda: ts.fill_missing_samples(0, method="cubic"), 1)
        rows.append(("fill", "kineticstoolkit fill_missing_samples (cubic)", t))

    # ------------------------------------------------------------------ resample
    t, r = best_of(lambda: resample_points(pts, rate=args.rate, new_rate=args.new_rate,
                                           method="cr"), args.repeats)
    rows.append(("resample", "ours resample_points (array, cr)", t))
    t, _ = best_of(lambda: resample(trial, rate=args.new_rate, method="cr"), args.repeats)
    rows.append(("resample", "ours resample (trial, cr)", t))
    if ts is not None:
        t, _ = best_of(lambda: ts.resample(args.new_rate, kind="cubic"), 1)
        rows.append(("resample", "kineticstoolkit resample (cubic)", t))

    print(f"filled {n_filled} of {len(inner)} interior gaps; resampled to {r.shape[0]} frames "
          f"at {args.new_rate:g} Hz")
    for task in ("fill", "resample"):
        mine = [t for k, n, t in rows if k == task and n.startswith("ours")]
        fastest = min(mine)
        print(f"\n{task}:")
        for k, name, t in rows:
            if k != task:
                continue
            ratio = t / fastest
            print(f"  {name:48s} {t * 1e3:10.1f} ms   {ratio:8.1f} x ours (fastest)")
        for k, name, t in rows:
            if k == task and name.startswith("kineticstoolkit"):
                for kk, nn, tt in rows:
                    if kk == task and nn.startswith("ours"):
                        verdict = "meets" if t / tt >= 20 else "MISSES"
                        print(f"  kineticstoolkit / {nn}: {t / tt:.1f}x ({verdict} the 20x target)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
