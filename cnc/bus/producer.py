"""Setpoint chunks -> packed setpoint frames, in a thread ahead of the streamer.

Row k of the stream is the commanded position at period k (k = 0 the start); the increment of period k >= 1 is
counts[k] - counts[k-1]. Each chunk is checked (continuity, start counts, field width: ``FieldOverflow`` names
the period and axis) and packed whole by ``codec.encode_setpoints`` into one bytes object per setpoint frame
(``config.setpoint_frames``: which field of which frame carries which column).
Errors (including the planner's own ``InputError``) are handed to the streamer, which raises them.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..setpoints import SetpointChunk, SetpointHeader
from .codec import check_increments, encode_setpoints


def frame_fields(inc: np.ndarray, members: tuple[tuple[int, int], ...]) -> np.ndarray:
    """(n, fields) increments of one setpoint frame: column c of ``inc`` in field f for each (f, c) of
    ``members`` (sorted by field), 0 in the fields of axes that are not streamed."""
    out = np.zeros((len(inc), members[-1][0] + 1), dtype=np.int64)
    out[:, [f for f, _ in members]] = inc[:, [c for _, c in members]]
    return out


class StreamError(RuntimeError):
    """The stream could not be carried out (drive not responding, not at start, bad setpoint stream)."""


@dataclass
class Block:
    """Packed setpoint frames of consecutive periods k0 .. k0 + n - 1."""

    k0: int                   # first period in the block
    n: int
    payloads: list[bytes]     # per setpoint frame, n x DLC bytes
    inc_sum: np.ndarray       # (A,) int64


DONE = object()


class Producer(threading.Thread):
    """Chunks -> packed frame blocks, ahead of the streamer (a bounded queue)."""

    def __init__(self, header: SetpointHeader, chunks: Iterable[SetpointChunk],
                 frames: list[tuple[tuple[int, int], ...]], fd: bool) -> None:
        super().__init__(name="setpoint-producer", daemon=True)
        self.header, self.chunks, self.frames, self.fd = header, chunks, frames, fd
        self.out: queue.Queue[Any] = queue.Queue(maxsize=64)
        self.produced = 0                    # last period packed
        self.final: np.ndarray | None = None
        self.done = False
        self.error: BaseException | None = None
        self._stop = threading.Event()

    def run(self) -> None:
        try:
            self._run()
        except BaseException as exc:        # forwarded to the streamer
            self.error = exc
        finally:
            self.done = True
            self._put(DONE)

    def _put(self, item: Any) -> None:
        while not self._stop.is_set():
            try:
                self.out.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def stop(self) -> None:
        self._stop.set()

    def blocks(self, on_wait: Callable[[], None] | None = None, every_s: float = 0.1,
               give_up_s: float = 600.0) -> Iterator[Block]:
        """The packed blocks in order; raises the producer's error at the point where it occurred.
        While the planner has nothing ready, ``on_wait()`` runs every ``every_s`` s (keep the drives alive);
        StreamError after ``give_up_s`` s without a block."""
        while True:
            waited = 0.0
            while True:
                try:
                    item = self.out.get(timeout=every_s)
                    break
                except queue.Empty:
                    waited += every_s
                    if waited >= give_up_s:
                        raise StreamError(f"the planner produced no setpoints for {give_up_s:g} s") from None
                    if on_wait is not None:
                        on_wait()
            if item is DONE:
                if self.error is not None:
                    raise self.error
                return
            yield item

    def _run(self) -> None:
        prev = np.asarray(self.header.start_counts, dtype=np.int64)
        expected = 0
        for chunk in self.chunks:
            if self._stop.is_set():
                return
            counts = np.asarray(chunk.counts, dtype=np.int64)
            if chunk.k0 != expected or counts.ndim != 2 or counts.shape[1] != prev.shape[0]:
                raise StreamError(f"setpoint chunk at k0={chunk.k0} does not continue the stream "
                                  f"(expected k0={expected}, {prev.shape[0]} axes)")
            if expected == 0:
                if not np.array_equal(counts[0], prev):
                    raise StreamError(f"setpoint row k=0 {counts[0].tolist()} differs from the header's "
                                      f"start counts {prev.tolist()}")
                k_first, rows = 1, counts[1:]
                inc = np.diff(counts, axis=0)
            else:
                k_first, rows = chunk.k0, counts
                inc = np.diff(np.vstack([prev[None, :], counts]), axis=0)
            expected = chunk.k0 + len(counts)
            if len(rows) == 0:
                continue
            check_increments(inc, self.fd, k_first, self.header.axes)
            payloads = [encode_setpoints(frame_fields(inc, f), k_first, self.fd) for f in self.frames]
            prev = rows[-1]
            self._put(Block(k_first, len(rows), payloads, inc.sum(axis=0)))
            self.produced = k_first + len(rows) - 1
        self.final = prev
