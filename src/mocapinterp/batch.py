"""Batches: one command over many trials, on every core, one failure never stopping the rest.

``mocapinterp batch fill|resample|info INPUT ... --out-dir DIR`` takes files and
folders (searched for ``*.c3d``, recursively with ``--recursive``), runs the
operation on each in its own process, writes each output (and, for ``fill``,
its per-gap report) into ``DIR``, and a ``summary.csv`` with one row per input.
A bad input gets its ``error: FILE: ...`` line and a row with the error; the
others go on. The exit status is 2 when any input failed.

Each output keeps its input's file name, flat in ``DIR``, unless another input has that
name (letter case and ending aside): those mirror their folders under ``DIR``, from the
folder searched (or the common folder of all the inputs named, files and folders), so
``lab/S01/Session1/walk.c3d`` and ``lab/S02/Session1/walk.c3d`` go to
``DIR/S01/Session1/walk.c3d`` and ``DIR/S02/Session1/walk.c3d``. A folder search never
takes a file under ``DIR``. ``DIR/batch.json`` records each output's name, and
``--resume`` keeps it: a trial added later never renames an earlier output.

``--trc`` writes the outputs as TRC files (OpenSim's marker format) instead of C3D;
TRC inputs named on the command line are read as such (folders give their ``*.c3d``).

``--resume`` takes up a batch that was stopped (or had failures): an input whose
output (and, for ``fill``, the report written after it) is already in ``DIR`` is not
done again (outputs appear whole or not at all, so one there is complete) unless it
failed then or changed since (its size or modification time differs from those
recorded in ``DIR/batch.json`` when its output was made), its row is carried
over from the previous ``summary.csv``, and the summary is written again for every
input. The batch's operation and options are recorded in ``DIR/batch.json`` when it
starts; ``--resume`` with other ones is refused.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ._blas import init_worker, one_blas_thread, workers
from ._validate import check_bool, check_choice, check_int
from .c3d import C3DError, atomic_write_bytes
from .c3d._writer import _STORAGES

__all__ = ["add_commands", "collect_inputs", "output_names", "read_summary", "run_batch"]

_SUMMARY_FIELDS = ["input", "output", "status", "frames", "markers", "gaps", "filled_gaps",
                   "filled_samples", "worst_estimate_mm", "message"]


def collect_inputs(paths: list[str], *, recursive: bool = False,
                   exclude: str | os.PathLike | None = None) -> list[Path]:
    """The C3D files named by ``paths`` (files as given; folders searched for ``*.c3d``).

    ``exclude`` (a batch's output folder): a folder search never takes a file under it,
    when it lies inside the folder searched.

    Raises
    ------
    FileNotFoundError
        When a path does not exist, or nothing is found.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     (Path(d) / "sub").mkdir()
    ...     for name in ("b.c3d", "a.C3D", "notes.txt", "sub/c.c3d"):
    ...         (Path(d) / name).touch()
    ...     found = [p.name for p in collect_inputs([d])]
    ...     n_all = len(collect_inputs([d], recursive=True))
    ...     n_out = len(collect_inputs([d], recursive=True, exclude=Path(d) / "sub"))
    >>> found, n_all, n_out  # sub as the output folder: its files are not taken
    (['a.C3D', 'b.c3d'], 3, 2)
    """
    return [src for src, _ in _collect(paths, recursive, exclude)]


def _collect(paths: list[str], recursive: bool, exclude: str | os.PathLike | None
             ) -> list[tuple[Path, Path]]:
    """:func:`collect_inputs`'s files, each with the folder its output name is made from:
    the folder searched, or the folder of a file named."""
    out: list[tuple[Path, Path]] = []
    real: set[str] = set()  # a file found twice (a folder and a link to it) is one input
    skip = Path(exclude).resolve() if exclude is not None else None
    for p in map(Path, paths):
        if p.is_dir():
            pattern = "**/*" if recursive else "*"
            found = (q for q in p.glob(pattern) if q.is_file() and q.suffix.lower() == ".c3d")
            here = p.resolve()
            if skip is not None and skip != here and skip.is_relative_to(here):
                # the batch's own outputs are never its inputs
                found = (q for q in found if not q.resolve().is_relative_to(skip))
            out.extend((q, p) for q in sorted(found))
        elif p.exists():
            out.append((p, p.parent))
        else:
            raise FileNotFoundError(f"{p}: no such file or folder")
    if not out:
        raise FileNotFoundError(f"{', '.join(paths)}: no .c3d files found")
    kept = []
    for q, root in out:
        key = input_key(q)
        if key not in real:
            real.add(key)
            kept.append((q, root))
    return kept


def output_names(inputs: list[Path], roots: list[Path] | None = None,
                 taken: dict[str, str] | None = None) -> list[str]:
    """Each input's output path, relative to the output folder (``/`` between folders).

    An input whose file name no other input has (letter case and ending aside) keeps it:
    the output folder is flat. Inputs that share a name mirror their folders instead, relative to
    the common parent of ``roots`` (each input's folder searched, or a named file's
    folder; by default each input's folder): ``lab/S01/Session1/walk.c3d`` and
    ``lab/S02/Session1/walk.c3d`` from ``lab`` are ``S01/Session1/walk.c3d`` and
    ``S02/Session1/walk.c3d``. ``taken`` (a resumed batch's names, by input) keeps an
    earlier output's name whatever the inputs now are, and a new input whose name one of
    them has is mirrored: a trial added later never renames an earlier output.

    Examples
    --------
    >>> from pathlib import Path
    >>> ins = [Path("lab/S01/Session1/walk.c3d"), Path("lab/S02/Session1/walk.c3d"),
    ...        Path("lab/S02/Session1/run.c3d")]
    >>> output_names(ins, [Path("lab")] * 3)
    ['S01/Session1/walk.c3d', 'S02/Session1/walk.c3d', 'run.c3d']
    >>> output_names(ins[1:], [Path("lab")] * 2, {"lab/S01/Session1/walk.c3d": "walk.c3d"})
    ['S02/Session1/walk.c3d', 'run.c3d']
    """
    roots = [p.parent for p in inputs] if roots is None else roots
    taken = taken or {}
    base = os.path.commonpath([os.path.abspath(r) for r in roots]) if roots else ""
    # by stem: a.c3d and a.trc would share a report (and, with --trc, an output)
    names = [p.stem.lower() for p in inputs]
    used = {Path(v).stem.lower() for v in taken.values()}
    # the earlier outputs' names, without ending and letter case: a new name is never
    # one of them (lab/x.c3d added beside a kept x.c3d from lab/S1 is x_2.c3d)
    given = {Path(v).with_suffix("").as_posix().lower() for v in taken.values()}
    out = []
    for src, name in zip(inputs, names, strict=True):
        key = input_key(src)
        if key in taken or str(src) in taken:  # (a record of another spelling's time)
            out.append(taken.get(key, taken.get(str(src))))
            continue
        if names.count(name) == 1 and name not in used:
            new = src.name
        else:
            new = Path(os.path.relpath(os.path.abspath(src), base)).as_posix()
        stem, k = Path(new).with_suffix("").as_posix(), 2
        while stem.lower() in given:  # (new names that collide among themselves, as
            stem = f"{Path(new).with_suffix('').as_posix()}_{k}"  # a.c3d and a.trc of one
            k += 1  # folder, are left for the caller to refuse)
        out.append(stem + Path(new).suffix)
    return out


def input_key(src: str | os.PathLike) -> str:
    """How a batch's record names an input: its real path, so that the same file given
    another way (from another folder, absolute or relative, through a link) is the same
    input to ``--resume``.

    Examples
    --------
    >>> import os
    >>> input_key("a.c3d") == os.path.join(os.path.realpath("."), "a.c3d")
    True
    """
    return os.path.realpath(src)


def _one(task: tuple) -> dict:
    """Process one input (in a worker process); never raises."""
    op, src, dst, options, force, force_report, storage = task  # force: of the output
    from ._files import first_frame_written, read, write  # C3D, or TRC (.trc)
    from .fill import fill, report_text

    row = {"input": src, "output": "", "status": "ok", "message": ""}
    try:
        t = read(src)
        row.update(frames=t.n_frames, markers=t.n_markers)
        if t.warnings:
            row["message"] = "; ".join(t.warnings)
        if op == "info":
            from .gaps import find_gaps

            row["gaps"] = len(find_gaps(t.points))
            return row
        if op == "fill":
            out, report = fill(t, **options)
            # the largest estimated error of a filled gap: the trial to look at first
            est = [r.estimate_mm for r in report if r.filled and r.estimate_mm is not None]
            row.update(gaps=len(report), filled_gaps=sum(r.filled for r in report),
                       filled_samples=int(out.filled.sum() - t.filled.sum()),
                       worst_estimate_mm=f"{max(est):.3g}" if est else "")
            write(out, dst, overwrite=force, storage=storage)
            # the report's frame numbers are those of the file written (a C3D file numbers
            # its frames from 1 to 65535), as fill's are; it is written once the output
            # is there, so a --resume redoes an output without its report
            first = first_frame_written(out, dst)
            for r in report:
                r.first_frame = first
            atomic_write_bytes(report_text(report).encode(),
                               Path(dst).with_suffix(".report.json"), overwrite=force_report)
            row["output"] = dst
            return row
        from .resample import resample

        out = resample(t, **options)
        row.update(frames=out.n_frames)
        # what resample did to the data (analog samples dropped or resampled, frames
        # dropped, a rate taken as a valid one), after the input's own warnings
        said = [w for w in out.warnings if w not in t.warnings]
        if said:
            row["message"] = "; ".join([m for m in [row["message"]] if m] + said)
        write(out, dst, overwrite=force, storage=storage)
        row["output"] = dst
    except (C3DError, ValueError, KeyError, OSError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        row.update(status="error", message=msg if msg.startswith(src) else f"{src}: {msg}")
    except MemoryError:
        row.update(status="error", message=f"{src}: not enough memory")
    except Exception as exc:  # noqa: BLE001 - one trial's failure must not end the batch
        row.update(status="error",
                   message=f"{src}: internal error ({type(exc).__name__}: {exc}); please report")
    return row


def run_batch(op: str, inputs: list[Path], out_dir: Path, options: dict, *, jobs: int = 0,
              force: bool = False, storage: str | None = None, trc: bool = False,
              resume: bool = False,
              previous: dict[str, dict] | None = None,
              roots: list[Path] | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Run ``op`` ("fill", "resample" or "info") on every input; one summary row each.

    Parameters
    ----------
    op : str
    inputs : list of Path
    out_dir : Path
        Receives the outputs (created if needed).
    options : dict
        Keyword arguments of :func:`mocapinterp.fill` or :func:`mocapinterp.resample`.
    jobs : int
        Worker processes (0: one per core).
    force : bool
        Replace existing outputs.
    storage : {"int", "float"}, optional
        How the outputs store coordinates (default: as each input).
    trc : bool
        Write the outputs as TRC files (``NAME.trc``; not with ``storage``).
    resume : bool
        Skip an input whose output already exists (status ``"kept"``); its row is
        ``previous[input]`` when given (the earlier summary's row for it), with
        ``status`` ``"kept"``. Not with ``force``.
    previous : dict, optional
        The earlier summary's rows by their ``input`` (:func:`read_summary`).
    roots : list of Path, optional
        The folder each input was found in (or a named file's own folder): inputs
        that share a file name mirror their folders from these folders' common parent
        (see :func:`output_names`; a resumed batch keeps its earlier outputs' names).
    progress : callable, optional
        Called as ``progress(done, total)`` (trials) as the work goes on.

    Raises
    ------
    C3DError
        Before any work, when an output would be one of the inputs (``out_dir`` is an
        input's folder): a batch never replaces its inputs, even with ``force``.

    Examples
    --------
    >>> import mocapinterp, tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     rows = run_batch("fill", [mocapinterp.sample_path()], Path(d), {"method": "cr"},
    ...                      jobs=1)
    >>> rows[0]["status"], rows[0]["filled_gaps"]
    ('ok', 1)
    """
    jobs = check_int("jobs", jobs, minimum=0)
    if storage is not None:
        check_choice("storage", storage, _STORAGES)
    check_bool("trc", trc)
    if trc and (storage is not None or op == "info"):
        raise ValueError("trc: not with storage (a TRC file is text), and not for info")
    if resume and (force or op == "info"):
        raise ValueError("resume: not with force, and not for info (it writes no outputs)")
    if trc and op == "resample":  # a TRC file holds no analog data: the rate is free
        options = {**options, "analog": "drop"}
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict | None] = []
    tasks, todo = [], []
    record = {"op": op, "options": options, "storage": storage, "trc": trc}
    # by input: its output's name, and its size and modification time (ns) when that
    # output was made from it (--resume redoes a trial when either differs)
    made = _check_record(out_dir, record, resume, force) if op != "info" else {}
    made = {input_key(k): v for k, v in made.items()}  # (older records: as typed)
    taken = {k: v["output"] for k, v in made.items() if isinstance(v, dict)
             and isinstance(v.get("output"), str)}
    names = output_names(inputs, roots, taken)
    if trc:  # (a name taken before has its ending already)
        names = [n if input_key(src) in taken else Path(n).with_suffix(".trc").as_posix()
                 for src, n in zip(inputs, names, strict=True)]
    dsts = [str(out_dir / n) if op != "info" else "" for n in names]
    seen: dict[str, Path] = {}
    for src, dst in zip(inputs, dsts, strict=True):
        # an output, and for fill its report beside it (a.c3d and a.trc share one)
        if not dst:
            continue
        for path in [dst, str(Path(dst).with_suffix(".report.json"))][:2 if op == "fill" else 1]:
            if path in seen:
                raise ValueError(f"{seen[path]} and {src} would both write {path}")
            seen[path] = src
    ids = {(st.st_dev, st.st_ino) for st in map(_stat, inputs) if st is not None}
    for dst in dsts:  # a batch never writes onto an input, even with force
        st = _stat(dst) if dst else None
        if st is not None and (st.st_dev, st.st_ino) in ids:
            raise C3DError(dst, "is an input file; refusing to overwrite it")
    if op != "info":
        for src, n in zip(inputs, names, strict=True):
            entry = made.get(input_key(src))
            made[input_key(src)] = {**(entry if isinstance(entry, dict) else {}), "output": n}
        _write_record(out_dir, {**record, "inputs": made})
    stats = []  # taken before the input is read: a change after that is seen next time
    for src, dst in zip(inputs, dsts, strict=True):
        old = (previous or {}).get(str(src))
        try:
            st: os.stat_result | None = os.stat(src)
        except OSError:  # gone since it was found: its row will say so
            st = None
        redo = False
        if resume and os.path.exists(dst):
            # done before, unless it failed then, its input changed since, or (fill) it
            # was stopped before it wrote the report, which follows the output
            redo = (old is not None and old.get("status") == "error") or \
                _changed(st, made.get(input_key(src)), dst) or \
                (op == "fill" and not Path(dst).with_suffix(".report.json").exists())
            if not redo and st is not None:
                made[input_key(src)].update(_stat_entry(st))
                rows.append({**(old or _row_from_report(dst, op)), "input": str(src),
                             "output": dst, "status": "kept",
                             "message": "output exists from an earlier run; not done again"})
                continue
        todo.append(len(rows))
        rows.append(None)
        stats.append(st)
        Path(dst).parent.mkdir(parents=True, exist_ok=True)  # a mirrored folder
        # with resume, a report without its output is a stopped run's: replaced
        tasks.append((op, str(src), dst, options, force or redo, force or resume, storage))
    done: list[dict] = []
    try:
        _run(tasks, jobs, done, progress)
    finally:  # even when stopped: what was done is known to the next --resume
        if op != "info":
            for st, row in zip(stats, done, strict=False):
                if row["status"] == "ok" and st is not None:
                    made[input_key(row["input"])].update(_stat_entry(st))
            _write_record(out_dir, {**record, "inputs": made})
    for i, row in zip(todo, done, strict=True):
        rows[i] = row
    return rows  # type: ignore[return-value]


def _run(tasks: list[tuple], jobs: int, done: list[dict],
         progress: Callable[[int, int], None] | None) -> None:
    """Run ``tasks`` with :func:`_one`, appending each row to ``done`` in order."""
    n_workers = workers(jobs)
    if n_workers == 1 or len(tasks) <= 1:
        with one_blas_thread():  # as in a worker: the same numbers whatever --jobs
            for t in tasks:
                done.append(_one(t))
                if progress is not None:
                    progress(len(done), len(tasks))
    else:
        with ProcessPoolExecutor(max_workers=min(n_workers, len(tasks)),
                                 initializer=init_worker) as pool:
            chunk = max(1, len(tasks) // (8 * n_workers))
            for row in pool.map(_one, tasks, chunksize=chunk):
                done.append(row)
                if progress is not None:
                    progress(len(done), len(tasks))


def _stat(path: str | os.PathLike) -> os.stat_result | None:
    try:
        return os.stat(path)
    except OSError:
        return None


def _stat_entry(st: os.stat_result) -> dict:
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}


def _changed(st: os.stat_result | None, entry: dict | None, dst: str) -> bool:
    """Whether an input changed since its output was made: its size or modification time
    differs from those recorded then (a file put back with an older time, by ``cp -p``,
    ``rsync -a`` or an archive, is seen too); without a record (a batch stopped before it
    made one), whether the input is newer than its output."""
    if st is None:  # gone since it was found: done again, and its row says so
        return True
    if isinstance(entry, dict) and {"size", "mtime_ns"} <= entry.keys():
        return (st.st_size, st.st_mtime_ns) != (entry["size"], entry["mtime_ns"])
    return st.st_mtime_ns > os.stat(dst).st_mtime_ns


#: the batch's operation and options, in its output folder, for --resume to check
RECORD_NAME = "batch.json"


def _write_record(out_dir: Path, record: dict) -> None:
    import json

    from ._json import json_ready

    text = json.dumps(json_ready(record), sort_keys=True, indent=1)
    atomic_write_bytes((text + "\n").encode(), out_dir / RECORD_NAME, overwrite=True)


def _check_record(out_dir: Path, record: dict, resume: bool, force: bool) -> dict:
    """Check that the operation and options of the batch being resumed, recorded in
    ``out_dir``, are ``record``'s. A new batch into a folder that holds another's record
    needs ``force``: else a later ``--resume`` could keep the other batch's outputs as
    its own. (The caller writes the record.)

    Returns the record's ``inputs`` (each input's output name, and its size and
    modification time when that output was made) of the batch being resumed; {} for a
    new batch."""
    import json

    from ._json import json_ready

    path = out_dir / RECORD_NAME
    text = json.dumps(json_ready(record), sort_keys=True)
    try:
        before = json.loads(path.read_text())
    except (OSError, ValueError):
        before = None
    made = before.pop("inputs", None) if isinstance(before, dict) else None
    if isinstance(before, dict) and before.get("op") == "resample" and \
            isinstance(before.get("options"), dict):  # a record from before --analog and
        before["options"].setdefault("analog", "auto")  # --boundary: their defaults
        before["options"].setdefault("boundary", "linear")
    same = before is not None and json.dumps(before, sort_keys=True) == text
    if resume:
        if before is None:
            raise C3DError(path, "no record of the batch to resume (its operation and "
                                 "options); run it again with --force")
        if not same:
            raise C3DError(path, f"the batch being resumed ran with other options: "
                                 f"{before}; now {json.loads(text)} (run it again with "
                                 "--force)")
        return dict(made) if isinstance(made, dict) else {}
    if before is not None and not same and not force:
        raise C3DError(path, f"the folder holds the outputs of another batch ({before}); "
                             "use --force to replace them, or another --out-dir")
    return {}


def _row_from_report(dst: str, op: str) -> dict:
    """A kept ``fill`` output's gap counts from the report beside it, for a batch that
    was stopped before it wrote its summary ({} for ``resample``, or without a report)."""
    import json

    rep = Path(dst).with_suffix(".report.json")
    if op != "fill" or not rep.exists():
        return {}
    try:
        recs = json.loads(rep.read_text())
        filled = [r for r in recs if r["filled"]]
        est = [r["estimated_rmse"] for r in filled if r.get("estimated_rmse") is not None]
        return {"gaps": len(recs), "filled_gaps": len(filled),
                "filled_samples": sum(int(r["length"]) for r in filled),
                "worst_estimate_mm": f"{max(est):.3g}" if est else ""}
    except (ValueError, KeyError, TypeError, OSError):
        return {}


def read_summary(path: str | os.PathLike) -> dict[str, dict]:
    """An earlier ``summary.csv``'s rows by their ``input`` ({} when there is none, or it
    cannot be read as one).

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "summary.csv")
    ...     _ = open(p, "w").write("input,output,status\\na.c3d,out/a.c3d,ok\\n")
    ...     read_summary(p)["a.c3d"]["status"]
    'ok'
    """
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return {r["input"]: r for r in csv.DictReader(f) if r.get("input")}
    except (OSError, UnicodeDecodeError, csv.Error):  # none, or not ours: rows from reports
        return {}


def _options(args: argparse.Namespace) -> dict:
    """The operation's keyword arguments, checked once, before any file is touched."""
    from ._validate import check_max_gap, check_positive_float
    from .fill import available_methods, check_estimate_options, default_method

    check_int("--jobs", args.jobs, minimum=0)
    if args.op != "resample" and (args.analog is not None or args.boundary is not None):
        raise ValueError(f"batch {args.op}: --analog and --boundary are for resample")
    if args.op == "fill":
        method = args.method or default_method()
        check_choice("method", method, available_methods())
        if isinstance(check_max_gap("max_gap", args.max_gap), int):  # else a duration's text
            args.max_gap = int(args.max_gap)
        max_error, extrapolate, estimate = check_estimate_options(
            args.max_error, args.max_error_on, args.extrapolate, not args.no_estimate)
        return {"method": method, "max_gap": args.max_gap, "max_error": max_error,
                "max_error_on": args.max_error_on, "extrapolate": extrapolate,
                "estimate": estimate}
    if args.op == "resample":
        from .resample import ANALOG_MODES, BOUNDARIES, PAPER_METHODS

        if (args.frames is None) == (args.rate is None):
            raise ValueError("batch resample needs exactly one of --frames and --rate")
        check_int("frames", args.frames, minimum=2, allow_none=True)
        check_positive_float("rate", args.rate, allow_none=True)
        method = args.method or "cr"
        check_choice("method", method, PAPER_METHODS)
        analog, boundary = args.analog or "auto", args.boundary or "linear"
        check_choice("analog", analog, ANALOG_MODES)
        check_choice("boundary", boundary, BOUNDARIES)
        return {"frames": args.frames, "rate": args.rate, "method": method,
                "analog": analog, "boundary": boundary}
    return {}


def _cmd_batch(args: argparse.Namespace) -> int:
    options = _options(args)
    found = _collect(args.files, args.recursive, args.out_dir)
    inputs, roots = [f for f, _ in found], [r for _, r in found]
    out_dir = Path(args.out_dir)
    summary = out_dir / "summary.csv"
    if args.resume and (args.force or args.op == "info"):
        raise ValueError("batch --resume: not with --force, and not for info "
                         "(it writes no outputs)")
    if summary.exists() and not (args.force or args.resume):
        raise C3DError(summary, "exists (use --force to replace the batch's outputs, "
                                "or --resume to finish the batch)")
    previous = read_summary(summary) if args.resume else None
    from .cli import _Progress

    show = _Progress("batch", unit="trials") if sys.stderr.isatty() else None
    try:
        rows = run_batch(args.op, inputs, out_dir, options, jobs=args.jobs, force=args.force,
                         storage=args.storage, trc=args.trc, resume=args.resume,
                         previous=previous, roots=roots,
                         progress=show)
    finally:
        if show is not None:
            show.done()
    failed = [r for r in rows if r["status"] == "error"]
    kept = sum(r["status"] == "kept" for r in rows)
    for r in failed:
        sys.stderr.write(f"error: {r['message']}\n")
    text = _summary_csv(rows)
    atomic_write_bytes(text.encode(), summary, overwrite=True)
    print(f"{len(rows) - len(failed) - kept} of {len(rows)} trials done, "
          f"{f'{kept} kept from before, ' if kept else ''}{len(failed)} failed; "
          f"summary in {summary}")
    return 2 if failed else 0


def _summary_csv(rows: list[dict]) -> str:
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_SUMMARY_FIELDS, extrasaction="ignore",
                       lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``batch`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "batch", help="fill, resample or summarise many trials on every core",
        description=__doc__.splitlines()[0])
    p.add_argument("op", choices=["fill", "resample", "info"])
    p.add_argument("files", nargs="+", metavar="INPUT", help="C3D files or folders")
    p.add_argument("--out-dir", required=True, metavar="DIR")
    p.add_argument("--recursive", action="store_true", help="search folders recursively")
    p.add_argument("--jobs", type=int, default=0,
                   help="worker processes (default 0: one per core)")
    p.add_argument("--method", default=None, help="fill or resample method")
    p.add_argument("--max-gap", metavar="N",
                   help="fill: longest gap to fill: frames, or a duration (0.2s, 200ms), "
                        "which each trial turns into frames at its own rate")
    p.add_argument("--max-error", type=float, metavar="MM", help="fill: largest estimate")
    p.add_argument("--max-error-on", choices=("estimate", "high"), default="estimate",
                   help="fill: --max-error against the estimate or its 80 %% range's high end")
    p.add_argument("--extrapolate", action="store_true",
                   help="fill: also leading/trailing gaps (methods that use other markers)")
    p.add_argument("--no-estimate", action="store_true",
                   help="fill: no error estimates for a method other than auto (faster)")
    p.add_argument("--frames", type=int, metavar="N", help="resample: frame count")
    p.add_argument("--rate", type=float, metavar="HZ", help="resample: new rate")
    p.add_argument("--analog", choices=("auto", "keep", "resample", "drop"), default=None,
                   help="resample: keep analog samples as they are (the new rate must divide "
                        "the analog rate), resample them linearly, or auto: keep when possible "
                        "(default); drop: leave the analog channels out (--trc always does)")
    p.add_argument("--boundary", choices=("linear", "clamp"), default=None,
                   help="resample: outer neighbour of a run's end segments: on the line "
                        "through the last two samples (default), or the end sample repeated")
    p.add_argument("--storage", choices=_STORAGES, default=None,
                   help="fill, resample: how outputs store coordinates (default: as each input)")
    p.add_argument("--trc", action="store_true",
                   help="fill, resample: write the outputs as TRC files (OpenSim's format)")
    p.add_argument("--force", action="store_true", help="replace existing outputs")
    p.add_argument("--resume", action="store_true",
                   help="fill, resample: finish a stopped batch: inputs whose output exists "
                        "are not done again, their summary rows are kept")
    p.set_defaults(func=_cmd_batch)
