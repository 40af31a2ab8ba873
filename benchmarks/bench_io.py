"""Read and write speed: mocapinterp against ezc3d, python-c3d and a plain numpy copy.

Generates two trials (written by mocapinterp as Intel float C3D files), then
times, in one run, on the same files:

- reading with mocapinterp, ezc3d and python-c3d, and a plain numpy read of the
  same bytes (the floor: no decoder can beat copying the file into memory);
- writing the same trial with each library, like with like: ours with
  ``durable=True`` (the default: ``fdatasync`` before the atomic rename) against
  each peer's write followed by an ``os.fsync`` of the file, and ours with
  ``durable=False`` against the peer's write as it is (neither python-c3d nor
  ezc3d flushes to the disk). The ratio of our default against the peers as
  they are is printed too.

Every time is measured several times (``--repeat``; the peers, which are much
slower, ``--peer-repeat`` times) and reported as the minimum and the median:
on a shared machine the minimum is the closest to the machine's speed, the
median says how steady it is. The load average is printed with each trial.

Run: ``python benchmarks/bench_io.py [--quick] [--repeat N] [--peer-repeat N]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import mocapinterp  # noqa: E402
from mocapinterp import C3DFormat, Trial  # noqa: E402


def make_trial(n_markers: int, n_frames: int, n_analog: int = 0, rate: float = 100.0,
               analog_rate: float = 1000.0, seed: int = 0) -> Trial:
    """Smooth random trajectories with about 1 % of samples missing in short gaps."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / rate
    base = rng.uniform(-800, 800, size=(1, n_markers, 3))
    freq = rng.uniform(0.5, 2.0, size=(1, n_markers, 3))
    pts = base + 100 * np.sin(2 * np.pi * freq * t[:, None, None])
    n_gaps = n_markers * n_frames // 1000
    m = rng.integers(0, n_markers, n_gaps)
    s = rng.integers(2, max(n_frames - 30, 3), n_gaps)
    L = rng.integers(1, 20, n_gaps)
    for mi, si, li in zip(m, s, L, strict=True):
        pts[si:si + li, mi] = np.nan
    res = np.where(np.isnan(pts[..., 0]), -1.0, 0.5)
    ratio = int(analog_rate / rate) if n_analog else 0
    analog = rng.normal(0, 1, size=(n_analog, n_frames * ratio)) if n_analog else np.zeros((0, 0))
    return Trial(pts, res, [f"M{i:03d}" for i in range(n_markers)], rate=rate, analog=analog,
                 analog_labels=[f"A{i}" for i in range(n_analog)],
                 analog_rate=analog_rate if n_analog else 0.0,
                 format=C3DFormat("intel", "float", 0.1))


def timings(fn, repeat: int = 3) -> list[float]:
    """Wall-clock seconds of ``repeat`` calls of ``fn``."""
    times = []
    for _ in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def best(fn, repeat: int = 3) -> float:
    """The fastest of ``repeat`` calls of ``fn``, in seconds."""
    return min(timings(fn, repeat))


def fsynced(write, path: str):
    """``write(path)`` followed by an ``os.fsync`` of the written file."""
    def run() -> None:
        write(path)
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    return run


def load() -> str:
    """The load averages (1, 5, 15 min), as ``uptime`` prints them."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def peak_mb(fn) -> float:
    gc.collect()
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def read_ezc3d(path: str) -> None:
    import ezc3d

    c = ezc3d.c3d(path)
    _ = c["data"]["points"]


def read_pyc3d(path: str) -> None:
    import c3d

    with warnings.catch_warnings(), open(path, "rb") as fh:
        warnings.simplefilter("ignore")
        r = c3d.Reader(fh)
        pts = [p[:, :3].copy() for _, p, _ in r.read_frames()]
        np.stack(pts)


def write_ezc3d(trial: Trial, path: str) -> None:
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [trial.rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = trial.labels
    pts = np.ones((4, trial.n_markers, trial.n_frames))
    pts[:3] = trial.points.transpose(2, 1, 0)
    c["data"]["points"] = pts
    if trial.n_analog:
        c["parameters"]["ANALOG"]["RATE"]["value"] = [trial.analog_rate]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = trial.analog_labels
        c["data"]["analogs"] = trial.analog[None]
    c.write(path)


def write_pyc3d(trial: Trial, path: str) -> None:
    import c3d

    w = c3d.Writer(point_rate=trial.rate, analog_rate=trial.analog_rate or trial.rate,
                   point_scale=-1.0)
    w.set_point_labels(trial.labels)
    if trial.n_analog:
        w.set_analog_labels(trial.analog_labels)
    ratio = int(trial.analog_rate / trial.rate) if trial.n_analog else 0
    pts = np.zeros((trial.n_frames, trial.n_markers, 5), dtype=np.float32)
    pts[..., :3] = np.nan_to_num(trial.points)
    ana = trial.analog.reshape(trial.n_analog, trial.n_frames, ratio) if ratio else None
    frames = [(pts[i], ana[:, i, :] if ratio else np.zeros((0, 0), np.float32))
              for i in range(trial.n_frames)]
    w.add_frames(frames)
    with open(path, "wb") as fh:
        w.write(fh)


def numpy_copy(path: str) -> None:
    np.fromfile(path, dtype=np.uint8).copy()


def run(n_markers: int, n_frames: int, n_analog: int, folder: str, skip_pyc3d_write: bool,
        repeat: int = 7, peer_repeat: int = 3) -> None:
    print(f"\n== {n_markers} markers x {n_frames} frames"
          + (f", {n_analog} analog channels at 1 kHz" if n_analog else "") + " ==")
    trial = make_trial(n_markers, n_frames, n_analog)
    path = os.path.join(folder, f"bench_{n_markers}x{n_frames}.c3d")
    mocapinterp.write(trial, path, overwrite=True)
    size = os.path.getsize(path) / 2**20
    print(f"file: {size:.0f} MB")
    rows = {}
    rows["numpy copy of the bytes"] = best(lambda: numpy_copy(path))
    rows["mocapinterp read"] = best(lambda: mocapinterp.read(path))
    ours_peak = peak_mb(lambda: mocapinterp.read(path))
    rows["ezc3d read"] = best(lambda: read_ezc3d(path), repeat=1)
    rows["python-c3d read"] = best(lambda: read_pyc3d(path), repeat=1)
    u = mocapinterp.read(path)
    import ezc3d

    ez_frames = ezc3d.c3d(path)["data"]["points"].shape[2]
    for k, v in rows.items():
        print(f"  {k:28s} {v:8.3f} s")
    ours = rows["mocapinterp read"]
    fastest_peer = min(rows["ezc3d read"], rows["python-c3d read"])
    print(f"  read: {fastest_peer / ours:.1f}x faster than the faster peer; "
          f"{ours / rows['numpy copy of the bytes']:.1f}x the numpy copy; "
          f"peak memory {ours_peak:.0f} MB for a {size:.0f} MB file")
    if ez_frames != u.n_frames:
        print(f"  note: ezc3d returned {ez_frames} frames of {u.n_frames}")
    out = os.path.join(folder, "w.c3d")
    print(f"  write, {repeat} runs each ({peer_repeat} for the peers); load average {load()}:")
    w: dict[str, list[float]] = {}
    w["mocapinterp, durable (fdatasync)"] = timings(
        lambda: mocapinterp.write(u, out, overwrite=True), repeat)
    w["mocapinterp, durable=False"] = timings(
        lambda: mocapinterp.write(u, out, overwrite=True, durable=False), repeat)
    peers = {"ezc3d": write_ezc3d}
    if not skip_pyc3d_write:
        peers["python-c3d"] = write_pyc3d
    for name, fn in peers.items():
        w[f"{name}, as is (no fsync)"] = timings(lambda fn=fn: fn(u, out), peer_repeat)
        w[f"{name} + os.fsync"] = timings(fsynced(lambda p, fn=fn: fn(u, p), out), peer_repeat)
    for k, v in w.items():
        print(f"  {k:34s} min {min(v):8.3f} s   median {statistics.median(v):8.3f} s")
    for stat, f in (("min", min), ("median", statistics.median)):
        durable = f(w["mocapinterp, durable (fdatasync)"])
        fast = f(w["mocapinterp, durable=False"])
        for name in peers:
            print(f"  write ratio ({stat}s) vs {name}: "
                  f"like for like {f(w[f'{name} + os.fsync']) / durable:.1f}x (both flushed), "
                  f"{f(w[f'{name}, as is (no fsync)']) / fast:.1f}x (neither); "
                  f"our default vs as is {f(w[f'{name}, as is (no fsync)']) / durable:.1f}x")
    print(f"  load average after: {load()}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the 100 x 20,000 trial")
    ap.add_argument("--repeat", type=int, default=7, help="runs of each of our writes")
    ap.add_argument("--peer-repeat", type=int, default=3, help="runs of each peer's write")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        run(100, 20_000, 16, d, skip_pyc3d_write=False, repeat=args.repeat,
            peer_repeat=args.peer_repeat)
        if not args.quick:
            run(200, 100_000, 0, d, skip_pyc3d_write=False, repeat=args.repeat,
                peer_repeat=args.peer_repeat)


if __name__ == "__main__":
    main()
