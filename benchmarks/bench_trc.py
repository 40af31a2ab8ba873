"""TRC files: our ``write_trc`` and ``read_trc`` against OpenSim's own reader and writer.

Generates the 100-marker x 20,000-frame benchmark trial (``_synthetic``, about 3,000
gaps), writes it as TRC with ``mocapinterp.write_trc``, and times, in one run and on the
same file:

- ours: ``write_trc`` and ``read_trc`` (minimum and median of ``--repeat`` runs);
- OpenSim (``opensim``, when installed): ``TimeSeriesTableVec3(path)`` (its reader) and
  ``TRCFileAdapter().write`` of the table it read (its writer).

and prints the ratios. OpenSim runs in a child process, so that a crash of its bindings
leaves the figures of ours.

Run: ``python benchmarks/bench_trc.py [--markers 100 --frames 20000] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _synthetic import synthetic_points  # noqa: E402
from mocapinterp import Trial, read_trc, write_trc  # noqa: E402

_OPENSIM = """
import json, sys, time
import opensim as osim
path, out, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
reads, writes = [], []
for _ in range(repeat):
    t0 = time.perf_counter()
    tab = osim.TimeSeriesTableVec3(path)
    reads.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    osim.TRCFileAdapter().write(tab, out)
    writes.append(time.perf_counter() - t0)
print(json.dumps({"read": reads, "write": writes}))
"""


def _stats(xs: list[float]) -> tuple[float, float]:
    return min(xs), float(np.median(xs))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markers", type=int, default=100)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    pts = synthetic_points(a.markers, a.frames, rate=100.0, seed=0, gaps=True)
    trial = Trial(pts, np.where(np.isnan(pts[..., 0]), -1.0, 1.0),
                  [f"M{i:03d}" for i in range(a.markers)], rate=100.0)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.trc"
        writes, reads = [], []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            write_trc(trial, path, overwrite=True)
            writes.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            back = read_trc(path)
            reads.append(time.perf_counter() - t0)
        assert np.array_equal(back.missing, trial.missing)
        size = path.stat().st_size / 1e6
        print(f"trial {a.markers} x {a.frames}, {int(trial.missing.sum())} missing samples; "
              f"TRC file {size:.1f} MB")
        ours = {"write": _stats(writes), "read": _stats(reads)}
        for op in ("write", "read"):
            print(f"ours    {op:5s} min {ours[op][0]:.2f} s, median {ours[op][1]:.2f} s")
        r = subprocess.run([sys.executable, "-c", _OPENSIM, str(path), str(Path(d) / "os.trc"),
                            str(a.repeat)], capture_output=True, text=True)
        if r.returncode != 0:
            why = "not installed" if "No module named" in r.stderr else r.stderr.strip()[-300:]
            print(f"OpenSim: skipped ({why})")
            return 0
        theirs = json.loads(r.stdout.strip().splitlines()[-1])
        for op in ("write", "read"):
            lo, med = _stats(theirs[op])
            print(f"OpenSim {op:5s} min {lo:.2f} s, median {med:.2f} s  "
                  f"(ours x {lo / ours[op][0]:.1f} faster on the minimums)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
