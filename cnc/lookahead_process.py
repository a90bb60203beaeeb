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

Errors come back as they are: bad input (``InputError``) or a planning failure (``PlanError``) raised in
the child is raised again in the parent; a child that dies without a word is a ``PlanError``.
"""

from __future__ import annotations

import multiprocessing
import os
import warnings
from collections import deque
from typing import Iterable, Iterator

from cnc.config import Machine
from cnc.gcode import Diagnostics, iter_items, read_lines
from cnc.lookahead import Lookahead, PlanError, Planned
from cnc.spans import Hold, Span, iter_spans

BATCH = 256                   # committed items per message
# The default (``worth_it``): programs of MIN_BYTES .. MAX_BYTES. Below, the fork and the parent's second
# reading of the program outweigh the overlap (the butterfly: 0.81 s in one process, 1.36 s in two); above,
# reading and cutting (done twice) dominate (the generated 1,000,000-line raster, 25 MB: 4.89 s, 5.27 s).
# Medians of three tools/bench_post.py --jobs 1 2 runs.
MIN_BYTES = 64 * 1024
MAX_BYTES = 4 * 1024 * 1024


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


def _plan_child(conn, path: str, machine: Machine, method: str, lenient: bool) -> None:
    """The child: read, cut and plan ``path``; send batches of (index, profile) / (-1, Planned) / a Hold's
    (index, None), then ("done", statistics) or ("error", exception)."""
    try:
        items = iter_items(read_lines(path), machine, file=path, lenient=lenient, diagnostics=Diagnostics())
        # id -> (index, item) of the cut items not yet committed; holding the item keeps its id unique
        index: dict[int, tuple[int, Span | Hold]] = {}
        order: deque[int] = deque()

        def numbered(stream: Iterable[Span | Hold]) -> Iterator[Span | Hold]:
            for k, x in enumerate(stream):
                index[id(x)] = (k, x)
                order.append(id(x))
                yield x

        la = Lookahead(machine, method)
        batch: list = []
        for item in la.run(numbered(iter_spans(items, machine, []))):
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
        conn.send(("done", {"repairs": la.repairs, "splits": la.splits, "schedules": la.schedules}))
    except KeyboardInterrupt:                      # Ctrl-C reaches both processes: the parent reports it
        pass
    except BaseException as exc:                   # noqa: BLE001 - every failure is reported to the parent
        _report_error(conn, exc)
    finally:
        conn.close()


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


def plan_in_child(path: str, machine: Machine, method: str, lenient: bool, lookahead: Lookahead):
    """Start the child planning ``path``; returns ``pair(spans)``, the generator of its committed items paired
    with the parent's own cut ``spans`` (``iter_spans`` of the same program). The child's statistics are
    copied to ``lookahead`` (repairs, splits, schedules) at the end. Start it before any thread of the
    parent (a progress bar): the child is forked."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_plan_child, args=(send, path, machine, method, lenient), daemon=True)
    with warnings.catch_warnings():      # Python >= 3.12 warns of fork with (numpy's idle) threads
        warnings.simplefilter("ignore", DeprecationWarning)
        proc.start()
    send.close()

    def pair(spans: Iterable[Span | Hold]) -> Iterator[Planned | Hold]:
        own = iter(spans)
        k_next = 0
        try:
            while True:
                try:
                    msg = recv.recv()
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
        finally:
            if proc.is_alive():
                proc.terminate()
            proc.join()
            recv.close()

    return pair
