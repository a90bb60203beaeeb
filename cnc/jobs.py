"""Independent jobs (one program each) run here, in local worker processes, or on a dask cluster.

``run_jobs(fn, args, jobs=N, cluster=ADDRESS)`` calls ``fn(*a)`` for every ``a`` in ``args`` and yields
``(index, result)`` pairs, where ``result`` is the function's value or the exception it raised: a job
that fails never stops the others. Three executors, one interface (``concurrent.futures.Executor``):

- ``jobs == 1`` and no cluster: in this process, one after the other (no executor at all);
- ``jobs > 1``: a ``ProcessPoolExecutor`` of ``jobs`` workers started with the ``spawn`` method, so that
  a worker starts the same way on Linux, macOS and Windows (a fresh interpreter; nothing inherited);
- ``cluster``: an existing ``dask.distributed`` scheduler at that address, through
  ``Client(address).get_executor()`` (the optional extra ``cnc[cluster]``).

``fn`` and its arguments must be picklable (a module-level function, plain data). Results come in the
order the jobs finish; each carries its index into ``args``.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

from cnc.errors import InputError


class ClusterUnavailable(InputError):
    """The dask extra is not installed, or the cluster cannot be reached: ``cnc: --cluster: <why>``."""

    def __init__(self, message: str) -> None:
        super().__init__(message, file="--cluster")


def _dask_client(address: str):
    try:
        from dask.distributed import Client
    except ImportError:
        raise ClusterUnavailable("needs dask.distributed, which is not installed: pip install 'cnc[cluster]' "
                                 "(or 'dask[distributed]')") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterUnavailable(f"cannot connect to the dask cluster at {address}: {' '.join(str(exc).split())}") from None


@contextmanager
def executor(jobs: int = 1, cluster: str | None = None) -> Iterator[cf.Executor | None]:
    """The executor for ``jobs`` local workers or a dask ``cluster`` address; None for one job at a time
    in this process. Raises ``ClusterUnavailable`` (dask missing, no such cluster)."""
    if cluster:
        client = _dask_client(cluster)
        try:
            with client.get_executor() as ex:
                yield ex
        finally:
            client.close()
    elif jobs > 1:
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
            yield ex
    else:
        yield None


def run_jobs(fn: Callable[..., Any], args: Sequence[tuple], jobs: int = 1,
             cluster: str | None = None) -> Iterator[tuple[int, Any]]:
    """``(i, fn(*args[i]))`` for every job, as the jobs finish; a job's exception is its result."""
    with executor(jobs if len(args) > 1 else 1, cluster) as ex:
        if ex is None:
            for i, a in enumerate(args):
                try:
                    yield i, fn(*a)
                except Exception as exc:  # noqa: BLE001 - this job's failure, reported by the caller
                    yield i, exc
            return
        futures = {ex.submit(fn, *a): i for i, a in enumerate(args)}
        for fut in cf.as_completed(futures):
            try:
                yield futures[fut], fut.result()
            except Exception as exc:  # noqa: BLE001 - raised in the worker (or the worker died)
                yield futures[fut], exc


def map_jobs(fn: Callable[..., Any], args: Sequence[tuple], jobs: int = 1,
             cluster: str | None = None) -> list[Any]:
    """``run_jobs``'s results in ``args`` order (a failed job's exception in its place)."""
    out: list[Any] = [None] * len(args)
    for i, result in run_jobs(fn, args, jobs, cluster):
        out[i] = result
    return out
