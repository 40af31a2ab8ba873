"""Speed of ``auto``: fill a 100 x 20,000 trial, and run ``evaluate`` on the seven gait trials.

1. ``fill --method auto`` on the synthetic benchmark trial
   (``_synthetic.synthetic_points(100, 20000, rate=100, seed=0)``, about 3,000 gaps):
   the array-level filler ``mocapinterp.auto.fill_auto`` on every interior gap, with
   one process and with two, and the trial-level ``mocapinterp.fill(trial, "auto")``
   when available.
2. ``evaluate`` (default lengths) on Eb015pi, pyCGM2_lower_limb_CGM24_Walking01, BTS,
   Walking_Hybrid_1_1, codamotion_gaitwands_19970212, newwalk and Qualisys from the
   corpus (``MOCAPINTERP_CORPUS``, default ``../shared/data/c3d``), skipped when absent,
   with ``--eval-jobs`` processes (default 0: one per core, as the command line).

The machine's speed varies by up to 3x between windows of the day, so the script also
times, before and after, a fixed mix of the small numpy and LAPACK steps ``auto`` is made
of (``machine_reference``, CPU seconds of one process with one BLAS thread): a slow
window shows there. It is a rough guide, not a yardstick: two runs on the same code gave
212 and 161 times the reference taken before them, as the window changed during the run.

Run: ``python benchmarks/bench_auto.py [--markers 100 --frames 20000] [--per-length 30]
[--skip-evaluate] [--eval-jobs N]``. Prints wall-clock times.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _synthetic import synthetic_points  # noqa: E402
from mocapinterp.auto import fill_auto  # noqa: E402
from mocapinterp.gaps import find_gaps  # noqa: E402

GAIT = ["Eb015pi", "pyCGM2_lower_limb_CGM24_Walking01", "BTS", "Walking_Hybrid_1_1",
        "codamotion_gaitwands_19970212", "newwalk", "Qualisys"]


def machine_reference(reps: int = 400, seed: int = 0) -> float:
    """CPU seconds for a fixed mix of the small-array steps ``auto`` spends its time in
    (Gram matrices and solves of ~40 unknowns, a 33 x 33 eigendecomposition, einsum
    norms, np.take, partition, cumsum), in this process with one BLAS thread: about
    0.26 s on the project machine in a fast window (2026-12-22)."""
    from mocapinterp._blas import one_blas_thread

    rng = np.random.default_rng(seed)
    a = rng.normal(size=(900, 37))
    s = a.T @ a
    b = rng.normal(size=(900, 5))
    w = rng.normal(size=(120, 25, 3))
    idx = rng.integers(0, 120, size=(300, 5))
    with one_blas_thread():
        t0 = time.process_time()
        for _ in range(reps):
            g = (a * 1.01).T @ a
            np.linalg.eigh(s[:33, :33])
            np.linalg.solve(g + np.eye(37), a.T @ b)
            np.linalg.inv(g + np.eye(37))
            np.einsum("ij,ij->i", a, a)
            np.sqrt(np.einsum("...k,...k->...", w, w))
            np.take(w, idx, axis=0)
            np.partition(a[:, 0], 450)
            np.cumsum(a, axis=0)
            np.concatenate([a, a], axis=1)
        return time.process_time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markers", type=int, default=100)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--per-length", type=int, default=30)
    ap.add_argument("--skip-evaluate", action="store_true")
    ap.add_argument("--skip-serial", action="store_true")
    ap.add_argument("--eval-jobs", type=int, default=0)
    a = ap.parse_args(argv)

    pts = synthetic_points(a.markers, a.frames, rate=100.0, seed=0, gaps=True)
    gaps = find_gaps(pts)
    interior = gaps.select(gaps.kind == "interior")
    print(f"trial {a.markers} x {a.frames}: {len(gaps)} gaps, {len(interior)} interior, "
          f"{int(interior.length.sum())} missing samples")
    ref0 = machine_reference()
    print(f"machine reference (a fixed mix of auto's small steps, 1 process): {ref0:.3f} s")
    runs = [("auto, 2 processes", 2)] + ([] if a.skip_serial else [("auto, 1 process", 1)])
    for name, jobs in runs:
        t0 = time.perf_counter()
        res = fill_auto(pts, interior, rate=100.0, jobs=jobs)
        dt = time.perf_counter() - t0
        filled = sum(r is None for r in res.reasons)
        used: dict[str, int] = {}
        for u in res.used:
            used[u] = used.get(u, 0) + 1
        top = ", ".join(f"{k}: {v}" for k, v in sorted(used.items(), key=lambda kv: -kv[1])[:6])
        print(f"{name}: {dt:.1f} s ({1000 * dt / max(len(interior), 1):.1f} ms/gap, "
              f"{dt / ref0:.0f} x the machine reference), "
              f"{filled}/{len(interior)} filled; chosen {top}")
    try:
        import mocapinterp

        trial = mocapinterp.Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                                  [f"M{i}" for i in range(a.markers)], 100.0)
        t0 = time.perf_counter()
        mocapinterp.fill(trial, method="auto")
        print(f"mocapinterp.fill(trial, 'auto'): {time.perf_counter() - t0:.1f} s")
        print(f"machine reference after: {machine_reference():.3f} s")
    except (AttributeError, TypeError, ImportError) as exc:
        print(f"mocapinterp.fill(trial, 'auto') not timed: {exc}")

    if not a.skip_evaluate:
        corpus = Path(os.environ.get("MOCAPINTERP_CORPUS",
                                     Path(__file__).resolve().parents[1] / "../shared/data/c3d"))
        files = [corpus / f"{f}.c3d" for f in GAIT]
        if not all(f.is_file() for f in files):
            print(f"evaluate skipped: the gait trials are not in {corpus}")
            return 0
        from mocapinterp.evaluate import evaluate, format_table

        t0 = time.perf_counter()
        res = evaluate(files, per_length=a.per_length, seed=0, jobs=a.eval_jobs)
        dt = time.perf_counter() - t0
        print(format_table(res))
        per = {}
        for r in res["records"]:
            per[r["method"]] = per.get(r["method"], 0.0) + r["seconds"]
        print(f"evaluate on the seven gait trials (jobs={a.eval_jobs}): {dt:.1f} s; "
              "per method (summed over the processes): "
              + ", ".join(f"{k} {v:.1f} s" for k, v in sorted(per.items())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
