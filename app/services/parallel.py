"""Spreading one job's independent pieces over the Dask cluster it runs on.

Imports nothing of the service, so computations import it at the top (jobs -> results ->
computations -> a computation module -> this module runs one way).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable


def _in_dask_task() -> bool:
    try:
        from distributed import get_worker
    except ImportError:  # pragma: no cover - dask not installed
        return False
    try:
        get_worker()
    except ValueError:
        return False
    return True


def parallel_map(fn: Callable[[Any], Any], items: Iterable[Any], *,
                 progress: Callable[[float], None] | None = None) -> list[Any]:
    """``[fn(x) for x in items]``, spread over the Dask cluster when called inside a Dask job.

    Use it for independent pieces of one job (the candidates of a diagnosis, the grid points or
    samples of a study, chunks of speeds). ``fn`` and the items must pickle (a module-level function;
    bind constants with :func:`functools.partial`). Inside a Dask task the calling task leaves its
    worker's thread slot while it waits (``worker_client``), so the pieces run on every worker,
    its own included; anywhere else (local engine, the CLI, a test) it is a plain loop in order.

    ``progress(fraction)`` is called after each piece (in completion order); when it raises (a
    job's progress callback raises :class:`JobCancelled` once the job is cancelled), the pieces not
    started are cancelled and the exception propagates. A piece's exception propagates too.
    Returns the results in the order of ``items``.
    """
    items = list(items)
    n = len(items)
    if n < 2 or not _in_dask_task():
        out = []
        for k, item in enumerate(items):
            out.append(fn(item))
            if progress is not None:
                progress((k + 1) / n)
        return out
    from distributed import as_completed, worker_client

    with worker_client() as client:
        futures = client.map(fn, items, pure=False)
        try:
            for k, _ in enumerate(as_completed(futures), start=1):
                if progress is not None:
                    progress(k / n)
            return client.gather(futures)
        except BaseException:
            client.cancel(futures)
            raise
