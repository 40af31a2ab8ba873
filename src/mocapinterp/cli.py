"""mocapinterp: fill gaps in and resample motion-capture trajectories (C3D in, C3D out).

Every subcommand reads its input with :func:`mocapinterp.read` (C3D, or TRC for a
name ending in ``.trc``; ``fill``, ``resample`` and ``convert`` write TRC for an output
so named) and answers bad input or bad usage with one line, ``error: FILE: what is
wrong``, and exit status 2. Outputs are written atomically and never onto the input.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import io
import json
import os
import re
import sys
import time
from collections.abc import Sequence

import numpy as np

from . import __version__
from ._files import first_frame_written, is_trc, read, read_info, write
from ._json import json_ready
from ._validate import check_labels
from .c3d import C3DError, atomic_write_bytes
from .c3d._writer import _STORAGES
from .fill import COMPUTED_REASON, available_methods, default_method, fill, report_text
from .gaps import find_gaps
from .trc import write_trc

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors in our one-line form."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {self.prog}: {message}\n")
        raise SystemExit(2)


def _warn(trial, path: str) -> None:
    for w in trial.warnings:
        sys.stderr.write(f"warning: {path}: {w}\n")


def _load(path: str):
    t = read(path)  # C3D, or TRC for a name ending in .trc
    _warn(t, path)
    return t


def _save(trial, args: argparse.Namespace) -> None:
    """Write the output: TRC for a name ending in .trc, else C3D (``--storage``)."""
    write(trial, args.output, overwrite=args.force, storage=args.storage)


def _emit(text: str, out: str | None, force: bool) -> None:
    if out is None:
        sys.stdout.write(text)
    else:
        atomic_write_bytes(text.encode(), out, overwrite=force)


def _check_output(args: argparse.Namespace) -> None:
    """Refuse, before any work is done, an output that is the input (even with
    ``--force``: the command line never modifies its input) or that exists (without
    ``--force``)."""
    out = getattr(args, "output", None)
    if out is None:
        return
    if os.path.exists(out):
        if os.path.exists(args.file) and os.path.samefile(out, args.file):
            raise C3DError(out, "is the input file; refusing to overwrite it")
        if not args.force:
            raise C3DError(out, "exists (use --force to replace it)")
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise C3DError(out, f"folder {folder} does not exist")
    if is_trc(out) and getattr(args, "storage", None) is not None:
        raise C3DError(out, "--storage is for C3D outputs; a TRC file is text")


class _Progress:
    """``fill``'s, ``evaluate``'s and ``batch``'s progress on a terminal (stderr): one
    line, rewritten at most twice a second, cleared when the work is done."""

    def __init__(self, name: str, unit: str = "gaps") -> None:
        self.name, self.unit, self.last, self.shown = name, unit, 0.0, False

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if now - self.last >= 0.5 or done == total:
            self.last, self.shown = now, True
            sys.stderr.write(f"\r{self.name}: {done} of {total} {self.unit} done")
            sys.stderr.flush()

    def done(self) -> None:
        if self.shown:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


#: ``fill`` lists the gaps it left one by one up to this many; beyond, one line per reason
LEFT_LISTED = 12


#: ``fill`` names the filled gaps whose estimated error is over this (mm), unless
#: ``--max-error`` already set the bar
DOUBTFUL_MM = 10.0


def _span(r) -> str:
    """'PV2 344..355': a record's marker and gap in the file's frame numbers, first and
    last (inclusive), as ``gaps`` prints them.

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> _span(FillRecord("PV2", 343, 355, 12, "interior", "cr", True))  # first frame 1
    'PV2 344..355'
    """
    ff = r.first_frame
    return f"{r.marker} {r.start + ff}..{r.stop - 1 + ff}"


def _range_text(r) -> str:
    """', 80 % range 12-60' for a record with an estimate's range; '' without one.

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> _range_text(FillRecord("A", 0, 50, 50, "interior", "lpca", True, None, 27.4,
    ...                        estimated_rmse_low=12.1, estimated_rmse_high=61.9))
    ', 80 % range 12.1-61.9'
    """
    lo, hi = r.estimated_rmse_low, r.estimated_rmse_high
    return "" if lo is None or hi is None else f", 80 % range {lo:.3g}-{hi:.3g}"


def _estimates_line(report: Sequence) -> str | None:
    """One line on the filled gaps' estimated errors: their median and the largest, with
    its gap (None when no fill has an estimate).

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> r = [FillRecord("A", 0, 5, 5, "interior", "cr", True, None, 0.42),
    ...      FillRecord("B", 9, 20, 11, "interior", "cr", True, None, 3.1),
    ...      FillRecord("C", 30, 33, 3, "interior", "cr", True, None, 0.2)]
    >>> _estimates_line(r)
    '  estimated errors of the 3 fills: median 0.42 mm, largest 3.1 mm (B 10..20)'
    >>> _estimates_line(r[1:2])
    '  estimated error of the fill: 3.1 mm (B 10..20)'
    >>> _estimates_line(r[:0]) is None
    True
    """
    est = [r for r in report if r.filled and r.estimate_mm is not None]
    if not est:
        return None
    worst = max(est, key=lambda r: r.estimate_mm)
    where = f"({_span(worst)})"
    n = sum(r.filled for r in report)
    if n == 1:
        return f"  estimated error of the fill: {worst.estimate_mm:.3g} mm {where}"
    med = float(np.median([r.estimate_mm for r in est]))
    of = f"the {n} fills" if len(est) == n else f"{len(est)} of the {n} fills"
    return (f"  estimated errors of {of}: median {med:.3g} mm, largest "
            f"{worst.estimate_mm:.3g} mm {where}")


def _doubtful_lines(report: Sequence, max_error: float | None) -> list[str]:
    """What ``fill`` says of the fills that may be far off: those whose estimated error
    is over DOUBTFUL_MM, and those whose estimate could not be made (with why).

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> r = [FillRecord("A", 0, 50, 50, "interior", "lpca", True, None, 27.4),
    ...      FillRecord("B", 9, 90, 81, "interior", "lpca", True, None, 12.0),
    ...      FillRecord("C", 0, 5, 5, "interior", "xpred", True, None, 0.4)]
    >>> (line,) = _doubtful_lines(r, None)
    >>> line[:64]
    '  2 filled gaps have an estimated error over 10 mm (the worst: A'
    >>> line[64:]
    ' 1..50, 27.4 mm); --max-error MM leaves such gaps unfilled'
    >>> _doubtful_lines(r, 30.0)  # the bar is set: nothing more to say
    []
    >>> r = [FillRecord("A", 2, 4, 2, "interior", "cr", True, None, None, "no estimate: "
    ...                 "no valid stretch")]
    >>> _doubtful_lines(r, None)[0][:72]
    '  1 filled gap has no error estimate (e.g. A 3..4: no estimate: no valid'
    """
    if max_error is not None:
        return []
    filled = [r for r in report if r.filled]
    big = [r for r in filled if r.estimate_mm is not None and r.estimate_mm > DOUBTFUL_MM]
    lines = []
    if big:
        w = max(big, key=lambda r: r.estimate_mm)
        lines.append(f"  {len(big)} filled gap{'s have' if len(big) > 1 else ' has'} an "
                     f"estimated error over {DOUBTFUL_MM:g} mm (the worst: {_span(w)}, "
                     f"{w.estimate_mm:.3g} mm{_range_text(w)}); "
                     "--max-error MM leaves such gaps unfilled")
    # an estimate was sought and could not be made (``estimate_how`` says why); with
    # --no-estimate none was sought
    unsure = [r for r in filled if r.estimate_mm is None and r.estimate_how is not None]
    if unsure:
        lines.append(f"  {len(unsure)} filled gap{'s have' if len(unsure) > 1 else ' has'} "
                     f"no error estimate (e.g. {_span(unsure[0])}: {unsure[0].estimate_how}); "
                     "--max-error MM leaves them unfilled")
    return lines


_NUMBER = re.compile(r"\d+(?:\.\d+)?")


def _left_lines(left: Sequence) -> list[str]:
    """What ``fill`` says of the gaps it left: a line each, or, beyond LEFT_LISTED, a line
    per reason (reasons that differ only in their numbers together, the numbers that
    differ from gap to gap as "...") naming the first three gaps.

    Examples
    --------
    >>> from mocapinterp.fill import FillRecord
    >>> r = [FillRecord(f"M{i}", 0, 3 + i % 2, 3 + i % 2, "interior", None, False,
    ...                 f"too long ({3 + i % 2} > 2)") for i in range(13)]
    >>> _left_lines(r[:1])
    ['  left M0 1..3 (3 frames): too long (3 > 2)']
    >>> _left_lines(r)
    ['  left 13 gaps of 13 markers: too long (... > 2); e.g. M0 1..3, M1 1..4, M2 1..3, ...']
    """
    if len(left) <= LEFT_LISTED:
        return [f"  left {_span(r)} ({r.length} frame{'s' if r.length != 1 else ''}): "
                f"{r.reason}" for r in left]
    by_reason: dict[str, list] = {}
    for r in left:
        by_reason.setdefault(_NUMBER.sub("#", str(r.reason)), []).append(r)
    lines = []
    for key, rs in by_reason.items():
        columns = zip(*(_NUMBER.findall(str(r.reason)) for r in rs), strict=True)
        texts = key.split("#")
        reason = texts[0] + "".join((col[0] if len(set(col)) == 1 else "...") + text
                                    for col, text in zip(columns, texts[1:], strict=True))
        eg = ", ".join(_span(r) for r in rs[:3])
        lines.append(f"  left {len(rs)} gaps of {_n_markers(rs)} markers: "
                     f"{reason}; e.g. {eg}{', ...' if len(rs) > 3 else ''}")
    return lines


def _n_markers(records: Sequence) -> int:
    """How many markers ``records`` are of (markers that share a label told apart by their
    index)."""
    return len({(r.marker, r.marker_index) for r in records})


def check_side_output(path: str | os.PathLike | None, inputs: Sequence[str | os.PathLike],
                      force: bool, *, figure: bool = False) -> None:
    """Refuse, before any work, a report or figure file that is one of the inputs (even
    with ``--force``), that exists (without it), or whose folder does not exist; and, for
    a figure (``figure``), a name whose ending is no picture format."""
    if path is None:
        return
    if os.path.exists(path):
        if any(os.path.exists(f) and os.path.samefile(path, f) for f in inputs):
            raise C3DError(path, "is an input file; refusing to overwrite it")
        if not force:
            raise C3DError(path, "exists (use --force to replace it)")
    if figure:
        try:
            importlib.import_module(f"{__package__}.plot").check_figure_path(path)
        except (ValueError, OSError) as exc:  # its text starts with the path
            msg, prefix = str(exc), f"{os.fspath(path)}: "
            raise C3DError(path, msg[len(prefix):] if msg.startswith(prefix) else msg) \
                from None
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise C3DError(path, f"folder {folder} does not exist")


# ------------------------------------------------------------------- commands
def cmd_info(args: argparse.Namespace) -> int:
    info = read_info(args.file)
    for w in info["warnings"]:
        sys.stderr.write(f"warning: {args.file}: {w}\n")
    if args.json:
        print(json.dumps(json_ready(info), indent=2, allow_nan=False))
        return 0
    lines = [
        f"file          {info['file']}",
        f"markers       {info['markers']}",
        f"frames        {info['frames']} (first frame {info['first_frame']}, "
        f"{info['duration_s']:.3f} s)",
        f"point rate    {info['rate']:g} Hz",
        f"analog        {info['analog_channels']} channels at {info['analog_rate']:g} Hz",
        (f"format        {info['processor']} {info['storage']} (scale {info['scale']:g})"
         if info["processor"] != "trc" else "format        TRC text"),
        f"units         {info['units']}",
        f"missing       {info['missing_samples']} samples in {info['gaps']} gaps "
        f"({info['interior_gaps']} interior, {info['leading_gaps']} leading, "
        f"{info['trailing_gaps']} trailing; longest {info['longest_gap']} frames)",
        f"never visible {', '.join(info['never_visible']) or '-'}",
        f"labels        {' '.join(info['labels']) or '-'}",
    ]
    if info["analog_labels"]:
        lines.append(f"analog labels {' '.join(info['analog_labels'])}")
    print("\n".join(lines))
    return 0


_GAP_FIELDS = ["marker", "marker_index", "start", "stop", "start_frame", "stop_frame",
               "length", "kind"]


def cmd_gaps(args: argparse.Namespace) -> int:
    check_side_output(args.plot, [args.file], args.force, figure=True)
    t = _load(args.file)

    keep = set(check_labels("--marker", args.marker, t.labels))  # every marker of a label
    g = find_gaps(t.points)
    rows = []
    for gap in g.to_list(t.labels):
        if gap.marker not in keep:
            continue
        rows.append({"marker": gap.label, "marker_index": gap.marker, "start": gap.start,
                     "stop": gap.stop, "start_frame": gap.start + t.first_frame,
                     "stop_frame": gap.stop + t.first_frame,
                     "length": gap.length, "kind": gap.kind})
    if args.plot is not None:  # written before anything is printed: a closed stdout
        # (`| head`) cannot lose it
        importlib.import_module(f"{__package__}.plot").plot_gaps(t, args.plot,
                                                                 markers=args.marker)
    if args.json:
        print(json.dumps(rows, indent=2))  # ints and strings only
    elif args.csv:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=_GAP_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        sys.stdout.write(buf.getvalue())
    else:
        print(f"{'marker':<10} {'start':>6} {'stop':>6} {'frames':>13} {'length':>6}  kind")
        for r in rows:
            fr = f"{r['start_frame']}..{r['stop_frame'] - 1}"
            print(f"{r['marker']:<10} {r['start']:>6} {r['stop']:>6} {fr:>13} {r['length']:>6}  "
                  f"{r['kind']}")
        print(f"{len(rows)} gaps (start/stop: 0-based samples, stop exclusive; frames: the "
              f"file's own numbers, inclusive)")
    return 0


def cmd_fill(args: argparse.Namespace) -> int:
    _check_output(args)
    named = [os.path.abspath(p) for p in (args.output, args.report, args.plot) if p is not None]
    if len(set(named)) < len(named):
        raise C3DError(args.output, "the output, --report and --plot must be different files")
    # refused before any work, as the output is
    check_side_output(args.report, [args.file], args.force)
    check_side_output(args.plot, [args.file], args.force, figure=True)
    t = _load(args.file)
    show = _Progress(args.file) if sys.stderr.isatty() else None
    try:
        out, report = fill(t, method=args.method, max_gap=args.max_gap, markers=args.markers,
                           max_error=args.max_error, max_error_on=args.max_error_on,
                           extrapolate=args.extrapolate, estimate=not args.no_estimate,
                           progress=show, jobs=args.jobs)
    finally:  # an error's line then starts on a clean line
        if show is not None:
            show.done()
    _save(out, args)
    # the report's frame numbers are those of the file written (a C3D file numbers its
    # frames from 1 to 65535: a TRC input's first frame 0 is 1 there)
    first = first_frame_written(out, args.output)
    for r in report:
        r.first_frame = first
    # every file is written before anything is printed: a closed stdout (`| head`)
    # cannot lose one
    if args.report is not None:
        kind = "csv" if str(args.report).lower().endswith(".csv") else "json"
        atomic_write_bytes(report_text(report, kind).encode(), args.report,
                           overwrite=args.force)
    if args.plot is not None:
        plot = importlib.import_module(f"{__package__}.plot")
        labels = plot.markers_to_show(report, 6) or t.labels[:1]
        plot.plot_fill(t, out, labels, args.plot, report=report)
    print("\n".join(_fill_lines(args, t, out, report)))
    return 0


def _fill_lines(args: argparse.Namespace, t, out, report: Sequence) -> list[str]:
    """What ``fill`` prints once its files are written."""
    method = args.method or default_method()
    if not report:  # the usual line's form, saying why nothing was done
        where = " in the markers chosen" if args.markers else ""
        return [f"{args.output}: filled 0 of 0 gaps (no gaps to fill{where}: every sample "
                f"written as it was); method {method}"]
    n_filled = sum(r.filled for r in report)
    samples = int(out.filled.sum() - t.filled.sum())
    flags = ("flagged with residual 0" if not is_trc(args.output) else
             "TRC holds no flags: " + ("the report names them" if args.report is not None
                                       else "use --report to keep which they are"))
    lines = [f"{args.output}: filled {n_filled} of {len(report)} gaps ({samples} samples, "
             f"{flags}); method {method}"]
    summary = _estimates_line(report)
    if summary:
        lines.append(summary)
    lines += _doubtful_lines(report, args.max_error)
    model = [r for r in report if r.reason == COMPUTED_REASON]
    left = [r for r in report if not r.filled and r.reason != COMPUTED_REASON]
    lines += _left_lines(left)
    if len(left) > LEFT_LISTED and args.report is None:
        lines.append("  --report R.json (or R.csv) lists every gap")
    if model:  # one line for all of them: a model's outputs can be many
        lines.append(f"  left {len(model)} gaps of {_n_markers(model)} computed points "
                     "(model outputs the file lists under POINT): recompute them from the "
                     "filled markers" + ("; --report lists them" if args.report is None
                                         else ""))
    return lines


def cmd_resample(args: argparse.Namespace) -> int:
    _check_output(args)
    t = _load(args.file)
    resample = importlib.import_module(f"{__package__}.resample")
    # a TRC file holds no analog data: the analog rate must not refuse the new rate
    analog = "drop" if is_trc(args.output) else args.analog
    out = resample.resample(t, frames=args.frames, rate=args.rate, method=args.method,
                            analog=analog, boundary=args.boundary)
    _save(out, args)
    # what resample did to the data (analog samples dropped or resampled, frames
    # dropped, a rate taken as a valid one), said as the input's warnings are
    for w in out.warnings:
        if w not in t.warnings:
            sys.stderr.write(f"warning: {args.output}: {w}\n")
    ana = (f"analog {out.n_analog} channels at {out.analog_rate:g} Hz" if out.n_analog else
           "no analog channels" + (" (a TRC file holds none)" if is_trc(args.output) and
                                   t.n_analog else " (left out)" if t.n_analog else ""))
    print(f"{args.output}: {t.n_frames} frames at {t.rate:g} Hz -> {out.n_frames} frames at "
          f"{out.rate:g} Hz ({args.method}); {ana}")
    return 0


def cmd_convert(args: argparse.Namespace) -> int:
    _check_output(args)
    trc_out = is_trc(args.output)
    if trc_out and args.processor is not None:
        raise C3DError(args.output, "--processor is for C3D outputs; a TRC file is text")
    if args.markers is not None and not trc_out:
        raise C3DError(args.output, "--markers is for TRC outputs (a C3D output keeps every "
                                    "point, with its parameters)")
    t = _load(args.file)
    if trc_out:
        write_trc(t, args.output, markers=args.markers, overwrite=args.force)
        n = (len(check_labels("markers", args.markers, t.labels)) if args.markers
             else int((~t.computed).sum()))
        what = f"TRC, {n} marker{'s' if n != 1 else ''}"
    else:
        write(t, args.output, overwrite=args.force, storage=args.storage,
              processor=args.processor)
        # what the writer took (the input's, where not asked): no need to read it back
        what = (f"C3D, {args.processor or t.format.processor} "
                f"{args.storage or t.format.storage}")
    print(f"{args.output}: {t.n_frames} frames of {t.n_markers} points from {args.file} "
          f"({what})")
    return 0


# --------------------------------------------------------------------- parser
def _input_output(s: argparse.ArgumentParser) -> None:
    """The input file and ``-o OUT`` of the commands that write a trial."""
    s.add_argument("file", help="a C3D file (or a TRC file)")
    s.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="the output: C3D, or TRC (OpenSim) for a name ending in .trc")


def _storage_option(s: argparse.ArgumentParser) -> None:
    s.add_argument("--storage", choices=_STORAGES, default=None,
                   help="how the output stores coordinates (default: as the input); float "
                        "where a fill or resample reaches past what the input's 16-bit "
                        "integers at its scale hold")


def max_gap_arg(text: str) -> int | str:
    """``--max-gap``: frames (an int), or a duration with its unit (the text, which
    :func:`~mocapinterp.fill` turns into frames at the trial's rate)."""
    from ._validate import check_max_gap

    try:
        value = check_max_gap("max_gap", text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value if isinstance(value, int) else text


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``mocapinterp`` command."""
    p = _Parser(prog="mocapinterp", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"mocapinterp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    s = sub.add_parser("info", help="summary of a C3D file")
    s.add_argument("file", help="a C3D file (or a TRC file)")
    s.add_argument("--json", action="store_true", help="JSON output")
    s.set_defaults(func=cmd_info)

    s = sub.add_parser("gaps", help="one row per gap")
    s.add_argument("file", help="a C3D file (or a TRC file)")
    s.add_argument("--marker", nargs="+", metavar="LABEL", help="only these markers")
    fmt = s.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true")
    fmt.add_argument("--csv", action="store_true")
    s.add_argument("--plot", metavar="P.png",
                   help="picture of every marker's gaps (of those of --marker)")
    s.add_argument("--force", action="store_true", help="replace an existing plot")
    s.set_defaults(func=cmd_gaps)

    methods = available_methods()
    s = sub.add_parser("fill", help="fill gaps and write a C3D file",
                       epilog="methods: " + "; ".join(f"{k}: {v}" for k, v in methods.items()))
    _input_output(s)
    s.add_argument("--method", default=None,
                   help=f"one of {', '.join(methods)} (default {default_method()})")
    s.add_argument("--max-gap", type=max_gap_arg, metavar="N",
                   help="longest gap to fill: frames, or a duration (0.2s, 200ms)")
    s.add_argument("--markers", nargs="+", metavar="LABEL", help="only these markers")
    s.add_argument("--max-error", type=float, metavar="MM",
                   help="leave gaps whose estimated RMSE (in mm, whatever the file's "
                        "units) is larger")
    s.add_argument("--max-error-on", choices=("estimate", "high"), default="estimate",
                   help="what --max-error is compared with: the estimate (default) or the "
                        "high end of its 80 %% range")
    s.add_argument("--extrapolate", action="store_true",
                   help="also fill leading/trailing gaps (methods that use other markers, except "
                        "lpred and xpred)")
    s.add_argument("--no-estimate", action="store_true",
                   help="do not estimate the errors of a method other than auto (faster; "
                        "by default every fill is estimated as auto does)")
    s.add_argument("--report", metavar="R.json",
                   help="write one record per gap: JSON, or CSV for a name ending in .csv")
    s.add_argument("--plot", metavar="P.png", help="picture of what was filled")
    s.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="processes for auto and the estimates (0: one per core; default: "
                        "one per core for 200 gaps or more); the numbers do not depend on it")
    _storage_option(s)
    s.add_argument("--force", action="store_true", help="replace existing outputs")
    s.set_defaults(func=cmd_fill)

    s = sub.add_parser("resample", help="resample trajectories and write a C3D file")
    _input_output(s)
    how = s.add_mutually_exclusive_group(required=True)
    how.add_argument("--frames", type=_positive_int, metavar="N")
    how.add_argument("--rate", type=float, metavar="HZ")
    s.add_argument("--method", default="cr", help="cr, bp, cmp or cmp-published (default cr)")
    s.add_argument("--analog", default="auto", choices=("auto", "keep", "resample", "drop"),
                   metavar="{auto,keep,resample,drop}",
                   help="keep analog samples as they are (the new rate must divide the analog "
                        "rate), resample them linearly, or auto: keep when possible (default); "
                        "drop: leave the analog channels out (a TRC output always does)")
    s.add_argument("--boundary", default="linear", metavar="{linear,clamp}",
                   help="outer neighbour of a run's end segments: on the line through the last "
                        "two samples (default), or the end sample repeated (the paper's)")
    _storage_option(s)
    s.add_argument("--force", action="store_true", help="replace an existing output")
    s.set_defaults(func=cmd_resample)

    s = sub.add_parser("convert", help="C3D to TRC, TRC to C3D, or C3D to another encoding")
    _input_output(s)
    s.add_argument("--processor", choices=("intel", "dec", "mips"), default=None,
                   help="C3D output: the processor type (default: as the input; intel for a "
                        "TRC input)")
    s.add_argument("--markers", nargs="+", metavar="LABEL",
                   help="TRC output: these markers, in this order (default: every point "
                        "that is not a model output)")
    _storage_option(s)
    s.add_argument("--force", action="store_true", help="replace an existing output")
    s.set_defaults(func=cmd_convert)

    for mod in ("paper", "evaluate", "batch"):
        try:
            m = importlib.import_module(f"{__package__}.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name is None or not exc.name.startswith(__package__):
                raise
            continue
        if hasattr(m, "add_commands"):
            m.add_commands(sub)
    return p


def _where(args: argparse.Namespace) -> str:
    f = getattr(args, "file", None)
    if f is None:
        files = getattr(args, "files", None)
        f = files[0] if files and len(files) == 1 else (getattr(args, "out_dir", None) or
                                                        (files[0] if files else None))
    return str(f) if f is not None else "mocapinterp"


def _silence_stdout() -> None:
    """Point stdout at the null device, so that what is still buffered for a closed pipe
    goes nowhere, without a word at exit (Python's "Exception ignored ... BrokenPipeError")."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        # no file descriptor (a test's capture): replace the object instead
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silences the exit flush


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    np.seterr(all="ignore")
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe is found here, not in the flush at exit
        return status
    except BrokenPipeError:  # the reader of our output went away (e.g. `| head`): every
        # file was written before anything was printed
        _silence_stdout()
        return 0
    except C3DError as exc:
        sys.stderr.write(f"error: {exc}\n")
    except KeyError as exc:
        msg = exc.args[0] if exc.args else str(exc)
        sys.stderr.write(f"error: {_where(args)}: {msg}\n")
    except (ValueError, OSError, FileExistsError) as exc:
        msg = str(exc)
        where = _where(args)
        sys.stderr.write(f"error: {msg}\n" if msg.startswith(where) else
                         f"error: {where}: {msg}\n")
    except MemoryError:
        sys.stderr.write(f"error: {_where(args)}: not enough memory\n")
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except Exception as exc:  # a bug of ours: still one line, never a traceback
        if os.environ.get("MOCAPINTERP_DEBUG"):
            raise
        sys.stderr.write(f"error: {_where(args)}: internal error ({type(exc).__name__}: {exc}); "
                         "please report it (MOCAPINTERP_DEBUG=1 shows the traceback)\n")
    return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
