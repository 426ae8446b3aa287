"""Where the points of a sweep run: in this process, a local process pool, any Executor, or a Dask cluster."""

from __future__ import annotations

import os
from concurrent import futures as _futures

import numpy as np

from jointdyn.sweep.point import evaluate_point


def _is_dask_client(executor) -> bool:
    return type(executor).__module__.split(".")[0] == "distributed" and hasattr(executor, "submit")


def _dask():
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("a Dask scheduler needs dask.distributed: pip install 'jointdyn[dask]'") from None
    return Client, as_completed


def _process_context():
    """Worker start method: forkserver where available (fork is unsafe with threads running, e.g. a Dask client).

    The fork server also imports this module (besides its default
    ``__main__``) before it forks workers, so they start with numpy and scipy
    loaded; that only takes effect if the server has not started yet.
    """
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return None  # spawn (Windows, and macOS by default)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["__main__", "jointdyn.sweep.point"])
    return context


def _serial(spec, pending):
    for point in pending:
        yield evaluate_point(spec, point)


def _on_executor(executor, spec, pending):
    submitted = [executor.submit(evaluate_point, spec, point) for point in pending]
    try:
        for future in _futures.as_completed(submitted):
            yield future.result()
    finally:
        for future in submitted:
            future.cancel()


def _on_pool(workers, spec, pending):
    pool = _futures.ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=_process_context())
    try:
        yield from _on_executor(pool, spec, pending)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _on_dask(client, spec, pending):
    _, as_completed = _dask()
    shipped = client.scatter(spec, hash=False)  # a key of its own: another sweep's release cannot drop it
    submitted = [client.submit(evaluate_point, shipped, point, pure=False) for point in pending]
    try:
        for future in as_completed(submitted, loop=client.loop):
            yield future.result()
    finally:
        client.cancel([future for future in submitted if not future.done()])


def _on_scheduler(address, spec, pending):
    Client, _ = _dask()
    client = Client(address, set_as_default=False)
    try:
        yield from _on_dask(client, spec, pending)
    finally:
        client.close()


def results(executor, workers, spec, pending):
    """Rows of `pending` points in completion order, from the chosen executor."""
    if executor is None:
        workers = (os.cpu_count() or 1) if workers is None else workers
        if workers == 1 or len(pending) <= 1:
            return _serial(spec, pending)
        return _on_pool(workers, spec, pending)
    if isinstance(executor, str):
        if executor == "serial":
            return _serial(spec, pending)
        return _on_scheduler(executor, spec, pending)
    if isinstance(executor, _futures.Executor):
        return _on_executor(executor, spec, pending)
    return _on_dask(executor, spec, pending)


def check_executor(executor, workers):
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise ValueError(f"`workers` must be an integer >= 1, got {workers!r}")
        if executor is not None:
            raise ValueError("`workers` sizes the default process pool; it cannot be combined with `executor`")
    if executor is None or isinstance(executor, _futures.Executor) or _is_dask_client(executor):
        return
    if isinstance(executor, str):
        if executor == "serial" or ":" in executor:
            if executor != "serial":
                _dask()
            return
        raise ValueError(f"`executor` must be 'serial' or a Dask scheduler address like 'tcp://HOST:PORT', "
                         f"got {executor!r}")
    raise TypeError("`executor` must be None, 'serial', a scheduler address, a concurrent.futures.Executor or a "
                    f"dask.distributed.Client, got {type(executor).__name__}")


