"""Many trials at once: ``mocapinterp batch fill`` against the per-file loops labs write.

Generates ``--trials`` C3D files (default 100; 40 markers x 2,000 frames at 100 Hz,
about 1 % of the samples missing in short gaps, each file with its own seed) in a
temporary folder, then fills every interior gap of every file and writes it back, in
one run:

- ours: ``mocapinterp batch fill DIR --out-dir OUT --method cr --no-estimate`` with
  ``--jobs 1`` and ``--jobs 2`` (a process per core, one BLAS thread each; every filled
  sample flagged, residual 0, a report per trial and ``summary.csv``; like the peers,
  no error estimates), and the default, which also estimates every fill's error as
  ``auto`` does, with ``--jobs 2`` (its own row: the peers have nothing like it);
- ezc3d + scipy: a loop that reads each file with ezc3d, fills each gap with a scipy
  ``CubicSpline`` through its two samples on each side (the four samples ``cr`` reads;
  the curve is the cubic through them, not Catmull-Rom's) and writes the file with
  ezc3d, on one core and on a ``multiprocessing`` pool of two;
- kineticstoolkit: ``read_c3d`` -> ``TimeSeries.fill_missing_samples(0,
  method="cubic")`` -> ``write_c3d``, one core (skipped when it is not installed).

The time is the wall time from the first file read to the last file written (ours
includes starting the command). The peak memory is the largest resident set of any
process that took part (``ru_maxrss`` of the children, or of this process for the
in-process loops). Peers that are not installed are skipped and said so.

Run: ``python benchmarks/bench_batch.py [--trials 100] [--markers 40] [--frames 2000]``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[0] / "src"))
sys.path.insert(0, str(HERE))

import mocapinterp  # noqa: E402
from bench_io import make_trial  # noqa: E402


def make_files(folder: Path, n: int, n_markers: int, n_frames: int) -> list[Path]:
    """``n`` trials, each with its own motion and gaps, as Intel float C3D files."""
    paths = []
    for i in range(n):
        p = folder / f"trial_{i:05d}.c3d"
        mocapinterp.write(make_trial(n_markers, n_frames, seed=i), p)
        paths.append(p)
    return paths


def ours(src: Path, out: Path, jobs: int, estimate: bool = False) -> float:
    """Wall time of ``mocapinterp batch fill`` in a fresh process."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "mocapinterp", "batch", "fill", str(src), "--out-dir", str(out),
           "--method", "cr", "--jobs", str(jobs)] + ([] if estimate else ["--no-estimate"])
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _spline_fill(points: np.ndarray) -> np.ndarray:
    """points: frames x markers x 3 with NaN; each interior gap by one CubicSpline through
    its two samples on each side (gaps with fewer are left)."""
    from scipy.interpolate import CubicSpline

    missing = np.isnan(points).any(axis=2)
    n = points.shape[0]
    for m in range(points.shape[1]):
        col = missing[:, m]
        if not col.any():
            continue
        edges = np.diff(np.concatenate([[0], col.astype(np.int8), [0]]))
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            if s < 2 or e + 2 > n:
                continue
            x = np.array([s - 2, s - 1, e, e + 1])
            y = points[x, m]
            if np.isnan(y).any():
                continue
            points[s:e, m] = CubicSpline(x, y, axis=0)(np.arange(s, e))
    return points


def ezc3d_one(args: tuple[str, str]) -> None:
    """Read with ezc3d, fill with scipy, write with ezc3d (what a lab's script does)."""
    import ezc3d

    src, dst = args
    c = ezc3d.c3d(src)
    pts = c["data"]["points"]  # 4 x markers x frames, NaN where missing
    xyz = np.ascontiguousarray(np.transpose(pts[:3], (2, 1, 0)))
    xyz = _spline_fill(xyz)
    pts[:3] = np.transpose(xyz, (2, 1, 0))
    c["data"]["points"] = pts
    c.write(dst)


def ezc3d_loop(paths: list[Path], out: Path, jobs: int) -> float:
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    work = [(str(p), str(out / p.name)) for p in paths]
    t0 = time.perf_counter()
    if jobs == 1:
        for w in work:
            ezc3d_one(w)
    else:
        with multiprocessing.get_context("spawn").Pool(jobs) as pool:
            pool.map(ezc3d_one, work, chunksize=8)
    return time.perf_counter() - t0


def ktk_loop(paths: list[Path], out: Path) -> float:
    import warnings

    import kineticstoolkit as ktk

    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for p in paths:
            pts = ktk.read_c3d(str(p))["Points"]
            pts = pts.fill_missing_samples(0, method="cubic")
            ktk.write_c3d(str(out / p.name), points=pts)
    return time.perf_counter() - t0


def peak_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024


def available(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--markers", type=int, default=40)
    ap.add_argument("--frames", type=int, default=2000)
    args = ap.parse_args(argv)
    print(f"{args.trials} trials of {args.markers} markers x {args.frames} frames; "
          f"{os.cpu_count()} cores; load {os.getloadavg()[0]:.2f}")
    rows: list[tuple[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "in"
        src.mkdir()
        paths = make_files(src, args.trials, args.markers, args.frames)
        size = sum(p.stat().st_size for p in paths) / 1e6
        print(f"{size:.0f} MB of C3D in {src}")
        for jobs in (1, 2):
            rows.append((f"mocapinterp batch fill --method cr --no-estimate --jobs {jobs}",
                         ours(src, tmp / f"ours{jobs}", jobs)))
        t_est = ours(src, tmp / "ours_est", 2, estimate=True)
        print(f"  (with every fill's error estimated, the default, --jobs 2: {t_est:.1f} s)")
        print(f"  (peak memory of a batch process: {peak_mb(resource.RUSAGE_CHILDREN):.0f} MB)")
        if available("ezc3d"):
            rows.append(("ezc3d read + scipy CubicSpline per gap + ezc3d write, 1 process",
                         ezc3d_loop(paths, tmp / "ez1", 1)))
            print(f"  (peak memory of this process after the ezc3d loop: "
                  f"{peak_mb(resource.RUSAGE_SELF):.0f} MB)")
            rows.append(("the same on a pool of 2 processes", ezc3d_loop(paths, tmp / "ez2", 2)))
        else:
            print("ezc3d not installed: skipped (pip install ezc3d)")
        if available("kineticstoolkit"):
            rows.append(("kineticstoolkit read_c3d + fill_missing_samples + write_c3d",
                         ktk_loop(paths, tmp / "ktk")))
            print(f"  (peak memory of this process after the kineticstoolkit loop: "
                  f"{peak_mb(resource.RUSAGE_SELF):.0f} MB)")
        else:
            print("kineticstoolkit not installed: skipped (pip install kineticstoolkit)")
    base = rows[1][1]
    width = max(len(name) for name, _ in rows)
    print()
    for name, t in rows:
        print(f"{name:<{width}}  {t:8.2f} s  {args.trials / t:7.1f} trials/s  "
              f"x {t / base:6.2f} of ours on 2 cores")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
