"""The look-ahead stage in a second process, so that planning and interpolation run on two cores.

``cnc post`` spends most of its time in two stages of similar cost: the look-ahead (``cnc.lookahead``) and
the interpolator with the output writers. On a machine with two or more cores the post runs the look-ahead
in a forked child process, which reads and cuts the program itself and plans it, while the parent reads
and cuts it too (cheap: about a tenth of the planning) and interpolates what the child has committed.

What crosses the pipe is small. Both processes cut the same program with the same code, so the child refers
to a span the cutter made by its index in the cut stream and sends only its ``Profile``; only spans the
look-ahead itself changed (split, merged or capped by a repair; 78 of LHchips4's 8,306) are sent whole. The
parent pairs each index with its own span of that index. The result is the serial pipeline's exactly
(tests/test_lookahead_process.py compares the two bit for bit).

For `exact` programs of up to SPECULATE_MAX_BYTES the parent cuts the program whole *before* the fork
(``Cut``; the child inherits the spans and reads nothing) and, in the time it would wait for the child,
plans the program's last stretches ahead of it (``_Ahead``, cnc.speculate); the child learns those
scheduler results (``Lookahead.learn``), which cannot change its plan.

Errors come back as they are: bad input (``InputError``) or a planning failure (``PlanError``) raised in
the child is raised again in the parent; a child that dies without a word is a ``PlanError``.
"""

from __future__ import annotations

import multiprocessing
import os
import time
import warnings
from collections import deque
from typing import Iterable, Iterator

from cnc.blend import blend_segments, default_tolerance
from cnc.config import Machine
from cnc.gcode import Diagnostics, iter_items, read_lines
from cnc.lookahead import Lookahead, PlanError, Planned
from cnc.spans import Hold, Span, iter_spans
from cnc.speculate import STRETCH, Speculator

BATCH = 256                   # committed items per message
# The default (``worth_it``): programs of MIN_BYTES .. MAX_BYTES. Below, the fork and the parent's second
# reading of the program outweigh the overlap (the butterfly: 0.81 s in one process, 1.36 s in two); above,
# reading and cutting (done twice) dominate (the generated 1,000,000-line raster, 25 MB: 4.89 s, 5.27 s).
# Medians of three tools/bench_post.py --jobs 1 2 runs.
MIN_BYTES = 64 * 1024
MAX_BYTES = 4 * 1024 * 1024
# The parent plans stretches ahead of the child in its spare time (cnc.speculate) for `exact` programs up to
# this size: it holds the whole cut program for that (about 64 bytes per byte of G-code: 12 MB for
# LHchips4's 190 KB, <= 64 MB here).
SPECULATE_MAX_BYTES = 1024 * 1024
HINTED = 0.1                  # the child's time on a span planned ahead, relative (LHchips4: 0.10 s / 1.1 s)
OWN_MARGIN = 1.2              # the parent's remaining work is counted this much higher (its end: writers)
MEASURE_SPANS = 256           # the parent plans ahead freely until the child has committed this many
LEAVE = 0.08                  # the last this fraction of the program's spans is not planned ahead (see _Ahead)
HINT_POLL = 16                # the child takes the parent's results in every this many spans it plans
PIPE_BYTES = 1 << 20          # pipe capacity asked for (Linux): a busy reader does not stall the writer


_disabled = False


def disable() -> None:
    """Plan every later post of this process in the process itself (for workers that already run posts
    side by side, as ``cnc regress --jobs N`` does)."""
    global _disabled
    _disabled = True


def available() -> bool:
    """True when a second process can plan: not ``disable`` d, the 'fork' start method exists, there are
    >= 2 cores and this process may have children (a daemon may not)."""
    return (not _disabled and "fork" in multiprocessing.get_all_start_methods()
            and _cores() >= 2 and not multiprocessing.current_process().daemon)


def _cores() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one, e.g. a container's cpuset)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def worth_it(path: str) -> bool:
    """True for programs whose size (MIN_BYTES .. MAX_BYTES) makes a second process pay (see above)."""
    try:
        return MIN_BYTES <= os.path.getsize(path) <= MAX_BYTES
    except OSError:
        return False


def _widen(conn) -> None:
    """Ask for a PIPE_BYTES pipe behind ``conn`` (Linux F_SETPIPE_SZ); elsewhere, or refused, it stays."""
    try:
        import fcntl
        fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
    except (ImportError, AttributeError, OSError):
        pass


def _plan_child(conn, source, machine: Machine, method: str, hints=None) -> None:
    """The child: plan the cut items ``source()`` gives; send batches of (index, profile) / (-1, Planned) /
    a Hold's (index, None), then ("done", statistics) or ("error", exception). ``hints``: a connection the
    parent sends scheduler results on (cnc.speculate), taken in as they come."""
    try:
        # id -> (index, item) of the cut items not yet committed; holding the item keeps its id unique
        index: dict[int, tuple[int, Span | Hold]] = {}
        order: deque[int] = deque()

        def numbered(stream: Iterable[Span | Hold]) -> Iterator[Span | Hold]:
            for k, x in enumerate(stream):
                index[id(x)] = (k, x)
                order.append(id(x))
                if hints is not None and k % HINT_POLL == 0:
                    _take_hints(hints, la)
                yield x

        la = Lookahead(machine, method)
        batch: list = []
        for item in la.run(numbered(source())):
            x = item if isinstance(item, Hold) else item.span
            hit = index.get(id(x))
            if hit is not None and hit[1] is x:
                while order and index[order[0]][0] <= hit[0]:   # it and every item before it are done
                    del index[order.popleft()]
                batch.append((hit[0], None if isinstance(item, Hold) else item.profile))
            else:
                batch.append((-1, item))          # a span the look-ahead made (repair): sent whole
            if len(batch) >= BATCH:
                conn.send(batch)
                batch = []
        conn.send(batch)
        conn.send(("done", {"repairs": la.repairs, "splits": la.splits, "schedules": la.schedules,
                               "hinted": la.hinted}))
    except KeyboardInterrupt:                      # Ctrl-C reaches both processes: the parent reports it
        pass
    except BaseException as exc:                   # noqa: BLE001 - every failure is reported to the parent
        _report_error(conn, exc)
    finally:
        conn.close()


def _take_hints(hints, la: Lookahead) -> None:
    """Learn every batch of results waiting on ``hints`` (the parent's; a closed pipe ends them)."""
    try:
        while hints.poll():
            la.learn(hints.recv())
    except (OSError, EOFError):
        pass


def _report_error(conn, exc: BaseException) -> None:
    """Send ("error", exc) to the parent; an exception that does not pickle goes as a PlanError naming it,
    and a parent that is gone (a closed pipe) gets nothing."""
    for payload in (exc, PlanError(f"look-ahead process failed: {exc!r}")):
        try:
            conn.send(("error", payload))
            return
        except (OSError, EOFError):                # the parent has stopped reading
            return
        except Exception:                          # noqa: BLE001 - pickling failed: try the plain message
            continue


def speculates(path: str, method: str) -> bool:
    """True when the parent plans ahead for the child (cnc.speculate): `exact`, up to SPECULATE_MAX_BYTES."""
    try:
        return method == "exact" and os.path.getsize(path) <= SPECULATE_MAX_BYTES
    except OSError:
        return False


class Cut:
    """A program cut whole (``Pipeline`` does so before the fork when the parent speculates): its items and
    the failure (bad input) that ended the cut, if any; ``replay`` gives the items, then raises it."""

    def __init__(self, spans: Iterable[Span | Hold]) -> None:
        self.items: list[Span | Hold] = []
        self.failure: BaseException | None = None
        try:
            self.items.extend(spans)
        except Exception as exc:                   # noqa: BLE001 - raised again in its place by replay
            self.failure = exc

    def replay(self) -> Iterator[Span | Hold]:
        yield from self.items
        if self.failure is not None:
            raise self.failure


def plan_in_child(path: str, machine: Machine, method: str, lenient: bool, lookahead: Lookahead,
                  cut: Cut | None = None):
    """Start the child planning ``path``; returns ``pair(spans)``, the generator of its committed items paired
    with the parent's own cut ``spans`` (``iter_spans`` of the same program). The child's statistics are
    copied to ``lookahead`` (repairs, splits, schedules) at the end. Start it before any thread of the
    parent (a progress bar): the child is forked.

    ``cut``: the program already cut whole by the parent; the child plans those items (the fork copies them)
    and the parent, while it waits, plans ahead for it (cnc.speculate): the items are the same. None: the
    child reads and cuts ``path`` itself."""
    if cut is None:
        def source() -> Iterator[Span | Hold]:
            items = iter_items(read_lines(path), machine, file=path, lenient=lenient, diagnostics=Diagnostics())
            return iter_spans(blend_segments(items, default_tolerance(machine)), machine, [])
    else:
        source = cut.replay
    speculate = cut is not None and cut.failure is None
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    hints_in, hints_out = ctx.Pipe(duplex=False) if speculate else (None, None)
    for c in (send, hints_out):
        if c is not None:
            _widen(c)
    proc = ctx.Process(target=_plan_child, args=(send, source, machine, method, hints_in), daemon=True)
    with warnings.catch_warnings():      # Python >= 3.12 warns of fork with (numpy's idle) threads
        warnings.simplefilter("ignore", DeprecationWarning)
        proc.start()
    send.close()
    if hints_in is not None:
        hints_in.close()
    ahead = _Ahead(cut.items, machine, method, hints_out) if speculate else None

    def pair(spans: Iterable[Span | Hold]) -> Iterator[Planned | Hold]:
        own = iter(spans)
        k_next = 0
        pending: deque = deque()
        try:
            while True:
                try:
                    if ahead is not None:
                        ahead.work(recv, pending, k_next)
                    msg = pending.popleft() if pending else recv.recv()
                except EOFError:
                    raise PlanError("the look-ahead process ended without a result") from None
                if type(msg) is tuple:
                    kind, data = msg
                    if kind == "error":
                        raise data
                    for name, value in data.items():
                        setattr(lookahead, name, value)
                    return
                for k, x in msg:
                    if k < 0:
                        yield x
                        continue
                    while True:                       # skip the cut items the look-ahead replaced
                        y = next(own, None)
                        if y is None:
                            raise PlanError("internal: the look-ahead process planned past the program's end")
                        k_next += 1
                        if k_next - 1 == k:
                            break
                    yield y if x is None else Planned(y, x)
                    if ahead is not None:
                        ahead.passed += 1
        finally:
            if proc.is_alive():
                proc.terminate()
            proc.join()
            recv.close()
            if hints_out is not None:
                hints_out.close()

    return pair


class _Ahead:
    """The parent's planning ahead (cnc.speculate) between the child's messages.

    Free while the parent waits for the child; with messages waiting (interpolation to do) only while the
    estimates say the parent still finishes first: the parent's remaining work (its measured time per
    item, times the items left) plus the next stretch against the child's (its measured time per span
    over the spans not planned ahead, HINTED of it over those that are).

    The program's last LEAVE of spans is not planned ahead: the child passes a stretch planned ahead about
    ten times faster than it plans, so the interpolator gets it all at once, and it takes it in while the
    child plans that last part (LHchips4: the parent ended 0.08-0.15 s after the child without, 0.01-0.016 s
    with 8 %)."""

    def __init__(self, items, machine: Machine, method: str, hints) -> None:
        self.n = len(items)
        self.spec = Speculator(items, machine, method, hints.send, leave=int(LEAVE * self.n))
        self.frontier = 0          # highest span index the child has committed (in the messages read)
        self.t0, self.cpu0 = time.perf_counter(), time.process_time()
        self.spent = 0.0           # s of CPU, planning ahead
        self.passed = 0            # items passed on to the interpolator

    def work(self, recv, pending: deque, k_next: int) -> None:
        """Read every waiting message into ``pending``; plan ahead while it pays."""
        if self.spec is None:
            return
        try:
            while True:
                while recv.poll():
                    msg = recv.recv()
                    pending.append(msg)
                    if type(msg) is tuple:              # the child is done
                        self.spec = None
                        return
                    for k, _ in reversed(msg):
                        if k >= 0:
                            self.frontier = max(self.frontier, k)
                            break
                if pending and not self._pays(k_next):
                    return
                t = time.process_time()
                more = self.spec.step(self.frontier)
                self.spent += time.process_time() - t
                if not more:
                    self.spec = None
                    return
        except (OSError, EOFError):            # the child has finished (or gone): nothing to plan for
            self.spec = None

    def _pays(self, k_next: int) -> bool:
        spec, frontier = self.spec, self.frontier
        if frontier < MEASURE_SPANS:
            return True                        # the child's pace is not known yet
        c_child = (time.perf_counter() - self.t0) / frontier
        ahead = spec.top - spec.end            # spans planned ahead (whole stretches counted)
        c_ahead = self.spent / ahead if ahead else c_child
        own = time.process_time() - self.cpu0 - self.spent       # s, the parent's own work so far
        c_own = own / self.passed if self.passed else 0.5 * c_ahead
        child = (max(spec.end - frontier, 0) + (self.n - spec.top) + HINTED * ahead) * c_child
        parent = (self.n - k_next) * c_own * OWN_MARGIN
        return parent + STRETCH * c_ahead < child - (1.0 - HINTED) * STRETCH * c_child
