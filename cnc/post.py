"""The post: G-code program -> setpoint stream -> files (setpoints.npz, report.json, csv, plots).

Pipeline, streaming end to end (memory independent of program length)::

    lines -> cnc.gcode.iter_items -> cnc.spans.iter_spans -> cnc.lookahead.plan -> cnc.interpolate

``iter_setpoints`` gives the header and the chunk iterator (for the bus); ``post_program`` writes the
output directory atomically: everything is built in a temporary sibling directory, renamed at the end.
``setpoints.npz`` is written from chunks: each array goes to a raw temporary file, then into the zip
(ZIP_STORED) behind its .npy header, so no array is ever held whole in memory.
"""

from __future__ import annotations

import io
import os
import shutil
import sys
import tempfile
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from cnc.commands import METHODS
from cnc.config import Machine
from cnc.errors import InputError
from cnc.gcode import Diagnostics, iter_items, read_lines, rotary_axes
from cnc.interpolate import CHUNK_ROWS, Interpolator
from cnc import audit
from cnc.lookahead import Lookahead
from cnc.report import Report, StreamStats, build
from cnc.setpoints import SetpointChunk, SetpointHeader
from cnc.blend import BlendStats, blend_segments, default_tolerance
from cnc.blend.stoptime import CornerLimits
from cnc.spans import Hold, iter_spans


PROGRESS_LINES = 20000       # show a progress bar for programs longer than this (on a tty)
STREAM_CHUNK_ROWS = 1000     # rows per chunk for the bus: streaming starts after ~1 s of motion is interpolated


class Pipeline:
    """One post run: its stages, running state and collected warnings (one process, one thread)."""

    def __init__(self, source: str | os.PathLike | Iterable[str], machine: Machine, method: str = "exact",
                 lenient: bool = False, *, chord_error: bool = True, progress: bool = False,
                 chunk_rows: int = CHUNK_ROWS) -> None:
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
        self.machine, self.method, self.lenient = machine, method, lenient
        self.diagnostics = Diagnostics()
        self.warnings: list[str] = []
        self.blend_stats = BlendStats()
        self.lookahead = Lookahead(machine, method)
        self.holds = 0
        self._progress = progress
        if isinstance(source, (str, os.PathLike)):
            self.file = str(source)
            self._lines = None
            rotary = rotary_axes(self.file, machine, file=self.file, lenient=lenient) \
                if not Path(self.file).is_dir() else ()
        else:
            self.file = "<input>"
            self._lines = source if isinstance(source, (list, tuple)) else list(source)
            rotary = rotary_axes(self._lines, machine, file=self.file, lenient=lenient)
        self.interpolator = Interpolator(machine, chord_error=chord_error, chunk_rows=chunk_rows, rotary=rotary)

    @property
    def header(self) -> SetpointHeader:
        return self.interpolator.header

    def _source_lines(self) -> Iterable[str]:
        """The program's lines (called when the stream starts; the file itself is opened on the first line)."""
        if self._lines is not None:
            return self._lines
        if Path(self.file).is_dir():
            raise InputError("cannot read the program: it is a directory", file=self.file, rule="readable file")
        bar = self._bar()
        if bar is None:
            return read_lines(self.file)
        return self._counted_lines(bar)

    def _counted_lines(self, bar) -> Iterator[str]:
        try:
            for i, line in enumerate(read_lines(self.file), 1):
                if i % 5000 == 0:
                    bar.update(5000)
                yield line
        finally:
            bar.close()

    def _bar(self):
        if not self._progress or not sys.stderr.isatty():
            return None
        with open(self.file, "rb") as fh:
            n = sum(block.count(b"\n") for block in iter(lambda: fh.read(1 << 20), b""))
        if n < PROGRESS_LINES:
            return None
        from tqdm import tqdm
        return tqdm(total=n, unit="lines", file=sys.stderr, desc="cnc post", leave=False)

    def _count_holds(self, planned):
        for item in planned:
            if isinstance(item, Hold):
                self.holds += 1
            yield item

    def chunks(self) -> Iterator[SetpointChunk]:
        """The setpoint stream (parse, cut, plan and interpolate lazily)."""
        items = iter_items(self._source_lines(), self.machine, file=self.file, lenient=self.lenient,
                           diagnostics=self.diagnostics)
        items = blend_segments(items, default_tolerance(self.machine), stats=self.blend_stats,
                               warnings=self.warnings, limits=CornerLimits.of_machine(self.machine))
        spans = iter_spans(items, self.machine, self.warnings)
        yield from self.interpolator.run(self._count_holds(self.lookahead.run(spans)))
        self.warnings.extend(str(w) for w in self.diagnostics.warnings)


def iter_setpoints(path_or_lines: str | os.PathLike | Iterable[str], machine: Machine, method: str = "exact",
                   lenient: bool = False, chunk_rows: int = STREAM_CHUNK_ROWS,
                   ) -> tuple[SetpointHeader, Iterator[SetpointChunk]]:
    """(header, chunk iterator) of a program: rows k = 0..N, t = k Ts, s mm, positions mm, counts.

    Chunks hold at most ``chunk_rows`` rows (default ~1 s of motion, so a consumer starts early).
    Bad input raises ``cnc.errors.InputError`` while the iterator runs (the stream is lazy).
    """
    pipe = Pipeline(path_or_lines, machine, method, lenient, chord_error=False, chunk_rows=chunk_rows)
    return pipe.header, pipe.chunks()


# -- npz from chunks ---------------------------------------------------------------------------------------

class NpzStream:
    """Appends chunk arrays to raw files in ``tmpdir``; ``close`` writes them into an .npz (ZIP_STORED)."""

    STREAMED = (("t", np.float64), ("s", np.float64), ("position", np.float64), ("counts", np.int64))

    def __init__(self, tmpdir: Path, n_axes: int) -> None:
        self.dir, self.n_axes, self.rows = tmpdir, n_axes, 0
        self.fh = {name: open(tmpdir / f"{name}.raw", "wb") for name, _ in self.STREAMED}

    def append(self, chunk: SetpointChunk) -> None:
        for name, dtype in self.STREAMED:
            np.ascontiguousarray(getattr(chunk, name), dtype=dtype).tofile(self.fh[name])
        self.rows += len(chunk)

    def flush(self) -> None:
        for fh in self.fh.values():
            fh.flush()

    def memmap(self, name: str) -> np.ndarray:
        """Read-only view of a streamed array (for plots)."""
        self.flush()
        dtype = dict(self.STREAMED)[name]
        shape = (self.rows, self.n_axes) if name in ("position", "counts") else (self.rows,)
        if self.rows == 0:
            return np.empty(shape, dtype)
        return np.memmap(self.dir / f"{name}.raw", dtype=dtype, mode="r", shape=shape)

    def close(self, path: Path, extra: dict[str, np.ndarray]) -> None:
        for fh in self.fh.values():
            fh.close()
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name, dtype in self.STREAMED:
                shape = (self.rows, self.n_axes) if name in ("position", "counts") else (self.rows,)
                raw = self.dir / f"{name}.raw"
                with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
                    np.lib.format.write_array_header_2_0(out, {
                        "descr": np.lib.format.dtype_to_descr(np.dtype(dtype)),
                        "fortran_order": False, "shape": shape})
                    with open(raw, "rb") as src:
                        shutil.copyfileobj(src, out, 1 << 20)
                raw.unlink()
            for name, arr in extra.items():
                buf = io.BytesIO()
                np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
                zf.writestr(f"{name}.npy", buf.getvalue())


class CsvStream:
    """setpoints.csv: k, t (s), s (mm), one column per axis (mm)."""

    def __init__(self, path: Path, axes: tuple[str, ...]) -> None:
        self.fh = open(path, "w")
        self.fh.write("k,t_s,s_mm," + ",".join(f"{a}_{'deg' if a in 'ABC' else 'mm'}" for a in axes) + "\n")
        self.fmt = "%d,%.6f,%.9f," + ",".join(["%.9f"] * len(axes))

    def append(self, chunk: SetpointChunk) -> None:
        k = np.arange(chunk.k0, chunk.k0 + len(chunk))
        data = np.column_stack([k, chunk.t, chunk.s, chunk.position])
        np.savetxt(self.fh, data, fmt=self.fmt)

    def close(self) -> None:
        self.fh.close()


MARKER = ".cnc-post"          # in every output directory: "cnc-post 1", "cnc <version>", then the files
MARKER_FORMAT = "cnc-post 1"


OUTPUT_FILES = {"setpoints.npz", "report.json", "setpoints.csv", "profile.png", "path.png"}


def is_post_output(d: Path) -> bool:
    """True if directory ``d`` holds nothing but a ``cnc post`` output: its marker and the files it lists;
    or, as versions before the marker wrote it, only post output files, among them its report.json."""
    try:
        names = {e.name for e in os.scandir(d)}
        if MARKER not in names:
            return "report.json" in names and names <= OUTPUT_FILES and _is_report(d / "report.json")
    except OSError:
        return False
    return not _foreign(d, names)


def _foreign(d: Path, names: set[str]) -> set[str]:
    """The entries of ``d`` (``names``) that its marker does not list (all of them without a valid marker)."""
    try:
        lines = (d / MARKER).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return names
    if not lines or lines[0] != MARKER_FORMAT:
        return names
    return names - set(lines[2:]) - {MARKER}


def _is_report(path: Path) -> bool:
    """True if ``path`` is a report.json written by ``cnc post``."""
    import json
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and {"program", "method", "period_s", "limits_held"} <= set(data)


def check_outdir(outdir: Path, *, force: bool = False, keep: Iterable[str | os.PathLike] = ()) -> None:
    """InputError unless ``outdir`` may be created, or replaced: only a previous ``cnc post`` output is
    replaced (any directory with ``force``), never a file, ``/``, the home directory, the current directory
    or one of its ancestors, nor a directory holding one of the ``keep`` paths (the program posted)."""
    where = str(outdir)
    r, cwd = outdir.resolve(), Path.cwd().resolve()
    if r == cwd or r in cwd.parents or r == Path.home().resolve():
        what = "the current directory" if r == cwd else "the home directory" if r == Path.home().resolve() \
            else "an ancestor of the current directory"
        raise InputError(f"output directory refused: it is {what}, which is never replaced", file=where)
    if outdir.is_symlink() or (outdir.exists() and not outdir.is_dir()):
        raise InputError("output directory refused: the path exists and is not a directory "
                         "(a file is never replaced)", file=where)
    if not outdir.parent.is_dir():
        raise InputError(f"output directory refused: its parent directory {outdir.parent} does not exist", file=where)
    if any(r == Path(k).resolve() or r in Path(k).resolve().parents for k in keep):
        raise InputError("output directory refused: it holds the program being posted", file=where)
    if outdir.is_dir() and not force and not is_post_output(outdir):
        try:
            names = {e.name for e in os.scandir(outdir)}
        except OSError as exc:
            raise InputError(f"output directory cannot be read: {exc.strerror}", file=where) from None
        held = sorted(_foreign(outdir, names) or names)
        if held:
            shown = ", ".join(held[:3]) + (f" and {len(held) - 3} more" if len(held) > 3 else "")
            raise InputError(f"output directory refused: it exists and is not a cnc post output (holds "
                             f"{shown}); choose another directory, or --force to replace it", file=where)


@contextmanager
def atomic_dir(outdir: Path, *, force: bool = False, keep: Iterable[str | os.PathLike] = ()):
    """Yield a new temporary sibling directory; on success it replaces ``outdir`` (allowed by
    ``check_outdir``) by renames, on any error it is removed and ``outdir`` is left as it was."""
    outdir = Path(outdir)
    check_outdir(outdir, force=force, keep=keep)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.tmp-", dir=outdir.parent))
    except OSError as exc:
        raise InputError(f"cannot create the output directory: {exc.strerror}", file=str(outdir)) from None
    try:
        try:
            yield tmp
            check_outdir(outdir, force=force, keep=keep)      # again: it may have changed meanwhile
            _swap_in(tmp, outdir)
        except OSError as exc:
            raise InputError(f"cannot write the output: {exc.strerror or exc}", file=str(outdir)) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _swap_in(tmp: Path, outdir: Path) -> None:
    """Rename ``tmp`` to ``outdir``; an existing ``outdir`` is renamed aside first, restored if that fails."""
    if not outdir.exists():
        os.rename(tmp, outdir)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-", dir=outdir.parent))
    os.rename(outdir, old)                   # onto the empty directory just made
    try:
        os.rename(tmp, outdir)
    except BaseException:
        os.rename(old, outdir)
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_marker(d: Path, files: list[str]) -> None:
    """The marker by which a later post recognises ``d`` as its own output (and may replace it)."""
    from cnc import __version__
    (d / MARKER).write_text("\n".join([MARKER_FORMAT, f"cnc {__version__}", *files]) + "\n", encoding="utf-8")


def check_program(path: str | os.PathLike) -> None:
    """InputError unless ``path`` is a readable file (the messages of ``cnc parse``)."""
    if Path(path).is_dir():
        raise InputError("cannot read the program: it is a directory", file=str(path), rule="readable file")
    try:
        open(path, "rb").close()
    except OSError as exc:
        raise InputError(f"cannot read the program: {exc.strerror or exc}", file=str(path),
                         rule="readable file") from None


def default_outdir(program: str | os.PathLike) -> Path:
    """``<program>.post/`` beside the program."""
    p = Path(program)
    return p.with_name(p.name + ".post")


def run_stream(pipe: Pipeline, sinks: list) -> tuple[StreamStats, float]:
    """Drive the pipeline into ``sinks`` (objects with ``append(chunk)``); returns stats and wall time."""
    t0 = time.perf_counter()
    m, rotary = pipe.machine, pipe.interpolator.rotary
    stats = StreamStats(m.motion.period_s, len(pipe.header.axes), audit.axis_limits(m, rotary),
                        audit.path_limits(m, rotary))
    for chunk in pipe.chunks():
        stats.update(chunk)
        for sink in sinks:
            sink.append(chunk)
    return stats, time.perf_counter() - t0


def _report(pipe: Pipeline, stats: StreamStats, elapsed: float) -> Report:
    ip = pipe.interpolator
    return build(program=pipe.file, method=pipe.method, machine=pipe.machine, stats=stats,
                 span_s_end=np.asarray(ip.span_s_end), span_length=np.asarray(ip.span_length),
                 holds=pipe.holds, max_chord_error=ip.max_chord_error_mm, elapsed=elapsed,
                 warnings=pipe.warnings, repairs=pipe.lookahead.repairs,
                 contour_deviation=ip.contour_deviation_mm, contour_tolerance=ip.contour_tolerance_mm,
                 rotary=ip.rotary, synchronized_moves=pipe.diagnostics.synchronized_moves,
                 corners=corner_counts(pipe.blend_stats))


def corner_counts(stats: BlendStats) -> dict[str, int]:
    """report.json's ``corners``: what the blending stage did with the program's corners."""
    return {"blended": stats.blended, "stopped": stats.stopped, "not_blended": stats.kept,
            "arcs_absorbed": stats.absorbed, "polylines_fitted": stats.fitted}


def post_program(path: str | os.PathLike, outdir: str | os.PathLike | None, machine: Machine,
                 method: str = "exact", plot: bool = False, csv: bool = False, lenient: bool = False,
                 progress: bool = False, force: bool = False) -> Report:
    """Post ``path`` into ``outdir`` (default ``<program>.post/``): setpoints.npz, report.json and,
    on request, setpoints.csv, profile.png and path.png, with the marker ``.cnc-post``. An existing
    ``outdir`` is replaced only if it is a previous post output (any directory with ``force``; see
    ``check_outdir``). Raises InputError for bad input (nothing written)."""
    check_program(path)
    outdir = Path(outdir) if outdir is not None else default_outdir(path)
    if plot:
        from cnc import plots
        plots.require()
    pipe = Pipeline(path, machine, method, lenient, progress=progress)
    with atomic_dir(outdir, force=force, keep=[path]) as tmp:
        axes = pipe.header.axes
        npz = NpzStream(tmp, len(axes))
        sinks: list = [npz]
        csvs = CsvStream(tmp / "setpoints.csv", axes) if csv else None
        if csvs is not None:
            sinks.append(csvs)
        try:
            stats, elapsed = run_stream(pipe, sinks)
        finally:
            if csvs is not None:
                csvs.close()
        report = _report(pipe, stats, elapsed)
        ip = pipe.interpolator
        files = ["setpoints.npz", "report.json"] + (["setpoints.csv"] if csv else [])
        if plot:
            from cnc import plots
            plots.profile_png(tmp / "profile.png", npz.memmap("t"), npz.memmap("s"),
                              np.asarray(ip.span_end, dtype=np.int64), machine, title=f"{Path(path).name} ({method})")
            plots.path_png(tmp / "path.png", npz.memmap("position"), npz.memmap("s"), machine.motion.period_s,
                           title=f"{Path(path).name} ({method})")
            files += ["profile.png", "path.png"]
        npz.close(tmp / "setpoints.npz", {
            "axes": np.array(axes, dtype=str),
            "span_end": np.asarray(ip.span_end, dtype=np.int64),
            "span_length": np.asarray(ip.span_length, dtype=np.float64),
            **audit.npz_extra(machine, ip.contour_deviation_mm, ip.contour_tolerance_mm, ip.rotary)})
        report.write(tmp / "report.json")
        write_marker(tmp, files)
    report.outdir, report.files = outdir, files
    return report


def post_stats(path_or_lines, machine: Machine, method: str = "exact", lenient: bool = False,
               sinks: Iterable = ()) -> Report:
    """Post without writing files: the report's figures; every chunk also goes to each sink's ``append``
    (e.g. a digest of the counts stream, as ``cnc regress`` uses)."""
    pipe = Pipeline(path_or_lines, machine, method, lenient)
    stats, elapsed = run_stream(pipe, list(sinks))
    return _report(pipe, stats, elapsed)
