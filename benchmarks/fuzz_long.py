"""The long fuzz run of the C3D reader (and, optionally, the writer on what it reads).

The CI suite (``tests/test_fuzz.py``) reads about 2,400 seeded mutants; this
script runs the same mutation engine for as long as you like::

    .venv/bin/python benchmarks/fuzz_long.py --count 20000 --seed 1
    .venv/bin/python benchmarks/fuzz_long.py --minutes 10 --roundtrip --save-failures fails/

Seeds: every C3D file of the corpus (``--corpus``, default ``MOCAPINTERP_CORPUS`` or
``../shared/data/c3d``) plus the bundled sample. For each mutant the reader must
return a consistent trial or raise ``C3DError`` within ``--time-limit`` seconds
(default 2) and ``--mem-limit`` MB of traced memory beyond the file size (default
200; measured with ``tracemalloc``). An input that runs past twice the time limit
is interrupted (SIGALRM) and counted as a hang. With ``--roundtrip`` every trial
that reads is also encoded by the writer (which may refuse with ``ValueError``,
nothing else) and the encoding is read back (same shape, same missing mask).

Failures are grouped by kind and printed with one reproducing description; with
``--save-failures`` the failing inputs are written there (``<kind>-<n>.c3d``).
The exit status is 1 when anything failed.
"""

from __future__ import annotations

import argparse
import collections
import faulthandler
import importlib.util
import signal
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _engine():
    """The mutation engine of the CI suite (tests/test_fuzz.py)."""
    sys.path.insert(0, str(REPO / "tests"))
    spec = importlib.util.spec_from_file_location("test_fuzz", REPO / "tests" / "test_fuzz.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["test_fuzz"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


class _Hang(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - only on a hang
    raise _Hang()


def roundtrip(trial) -> str | None:
    """None when the writer encodes ``trial`` (or refuses with ValueError) and it reads back."""
    import mocapinterp
    from mocapinterp.c3d._writer import encode

    try:
        chunks = encode(trial)
    except ValueError:
        return None
    except Exception as exc:  # noqa: BLE001
        return f"writer: {type(exc).__name__}: {exc}"
    data = b"".join(bytes(c) if not isinstance(c, bytes) else c for c in chunks)
    try:
        back = mocapinterp.c3d.read("roundtrip.c3d", _buf=data)
    except Exception as exc:  # noqa: BLE001
        return f"re-read: {type(exc).__name__}: {exc}"
    if back.points.shape != trial.points.shape:
        return f"re-read shape {back.points.shape} != {trial.points.shape}"
    if not np.array_equal(back.missing, trial.missing):
        return "re-read missing mask differs"
    return None


def cli_round(data: bytes, folder: Path, limit: float = 20.0) -> str | None:
    """Run info, gaps (also with its plot), fill (also with a duration, a CSV report and a
    plot) and resample on ``data`` through ``cli.main``: exit 0 or 2 only.

    Each command gets ``limit`` seconds (SIGALRM) before it counts as a hang.
    """
    import contextlib
    import io

    from mocapinterp.cli import main as cli_main

    src = folder / "mutant.c3d"
    src.write_bytes(data)
    commands = [["info", src], ["gaps", src, "--json"],
                ["gaps", src, "--plot", folder / "gaps.png", "--force"],
                ["fill", src, "-o", folder / "f.c3d", "--method", "linear", "--force"],
                ["fill", src, "-o", folder / "p.c3d", "--method", "linear", "--max-gap", "0.1s",
                 "--report", folder / "r.csv", "--plot", folder / "p.png", "--force"],
                ["fill", src, "-o", folder / "g.c3d", "--force"],
                ["resample", src, "-o", folder / "r.c3d", "--frames", "7", "--force"]]
    for argv in commands:
        err = io.StringIO()
        signal.setitimer(signal.ITIMER_REAL, limit)
        try:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                code = cli_main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
        except _Hang:
            return f"cli {' '.join(str(a) for a in argv[:1] + argv[2:])}: hang (over {limit:g} s)"
        except Exception as exc:  # noqa: BLE001 - what we hunt for
            return f"cli {argv[0]}: {type(exc).__name__}: {str(exc)[:80]}"
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        errors = [ln for ln in err.getvalue().splitlines() if ln.startswith("error: ")]
        if code not in (0, 2) or (code == 2) != (len(errors) == 1):
            return f"cli {argv[0]}: exit {code} with {len(errors)} error lines"
        if code == 2 and argv[0] == "info":
            return None  # unreadable: the others refuse the same way
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=20000, help="mutants to try (default 20000)")
    ap.add_argument("--minutes", type=float, default=None, help="stop after this long")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--corpus", type=Path, default=None)
    ap.add_argument("--time-limit", type=float, default=2.0, help="seconds per read")
    ap.add_argument("--mem-limit", type=float, default=200.0, help="MB beyond the file size")
    ap.add_argument("--roundtrip", action="store_true", help="also write what reads, re-read")
    ap.add_argument("--cli", type=int, default=0, metavar="N",
                    help="every Nth mutant also goes through info/gaps/fill/resample")
    ap.add_argument("--watchdog", type=float, default=300.0, metavar="S",
                    help="print all stacks and stop if one input takes this long (300)")
    ap.add_argument("--save-failures", type=Path, default=None, metavar="DIR")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)

    F = _engine()
    import mocapinterp

    F.TIME_LIMIT_S = args.time_limit
    F.MEM_LIMIT_BYTES = int(args.mem_limit * 2**20)
    if args.corpus is not None:
        import os

        os.environ["MOCAPINTERP_CORPUS"] = str(args.corpus)
    files = F.seed_files()
    seeds = [(p.name, p.read_bytes()) for p in files]
    seeds.append(("Eb015pi.c3d (bundled)", mocapinterp.sample_path().read_bytes()))
    print(f"seeds: {len(seeds)} files; count {args.count}; seed {args.seed}; limits "
          f"{args.time_limit:g} s, {args.mem_limit:g} MB beyond the file size", flush=True)
    if args.save_failures:
        args.save_failures.mkdir(parents=True, exist_ok=True)

    signal.signal(signal.SIGALRM, _alarm)
    tally: collections.Counter = collections.Counter()
    kinds: collections.Counter = collections.Counter()
    example: dict[str, str] = {}
    worst_t, worst_m = (0.0, ""), (0, "")
    t_start = time.monotonic()
    n = 0
    rng = np.random.default_rng(args.seed)
    layouts = [(name, data, F.describe(data)) for name, data in seeds]
    while n < args.count:
        if args.minutes is not None and time.monotonic() - t_start > 60 * args.minutes:
            break
        name, data, lay = layouts[n % len(layouts)]
        mutant, desc = F.mutate(data, lay, rng)
        n += 1
        # A watchdog outside Python: if anything below gets stuck where SIGALRM cannot
        # interrupt it (C code, a lock), print every thread's stack and stop.
        faulthandler.dump_traceback_later(args.watchdog, exit=True)
        signal.setitimer(signal.ITIMER_REAL, 2 * args.time_limit + 1)
        try:
            o = F.run_one(mutant, name)
        except _Hang:
            o = F.Outcome(f"BUG: hang (over {2 * args.time_limit + 1:g} s)", 99.0, 0)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        problem = None
        if o.result.startswith("BUG"):
            problem = o.result.split(":", 2)[1].strip() + ": " + o.result.split(":", 2)[-1][:80]
        elif o.seconds > args.time_limit:
            problem = "over the time limit"
        elif o.peak_bytes > F.MEM_LIMIT_BYTES + len(mutant):
            problem = "over the memory limit"
        elif o.result == "trial" and args.roundtrip:
            problem = roundtrip(mocapinterp.c3d.read(name, _buf=mutant))
        if problem is None and args.cli and n % args.cli == 0:
            import tempfile

            with tempfile.TemporaryDirectory() as d:
                problem = cli_round(mutant, Path(d))
        tally["trial" if o.result == "trial" else "C3DError" if o.result == "C3DError"
              else "bug"] += 1
        if o.seconds > worst_t[0]:
            worst_t = (o.seconds, f"{name} [{desc}]")
        if o.peak_bytes - len(mutant) > worst_m[0]:
            worst_m = (o.peak_bytes - len(mutant), f"{name} [{desc}]")
        if problem:
            kinds[problem] += 1
            example.setdefault(problem, f"{name} [{desc}]")
            if args.save_failures:
                (args.save_failures / f"{len(kinds):03d}-{kinds[problem]}.c3d").write_bytes(mutant)
        faulthandler.cancel_dump_traceback_later()
        if not args.quiet and n % 1000 == 0:
            el = time.monotonic() - t_start
            print(f"  {n} inputs, {el:.0f} s, {dict(tally)}, {sum(kinds.values())} failures",
                  flush=True)
    el = time.monotonic() - t_start
    print(f"\n{n} inputs in {el:.0f} s ({n / max(el, 1e-9):.0f}/s): "
          f"{tally['trial']} read, {tally['C3DError']} refused with C3DError, "
          f"{sum(kinds.values())} failures")
    print(f"slowest read {worst_t[0] * 1e3:.0f} ms: {worst_t[1]}")
    print(f"largest traced peak beyond the file size {worst_m[0] / 2**20:.1f} MB: {worst_m[1]}")
    for k, v in kinds.most_common():
        print(f"FAIL x{v}: {k}\n    e.g. {example[k]}")
    return 1 if kinds else 0


if __name__ == "__main__":
    raise SystemExit(main())
