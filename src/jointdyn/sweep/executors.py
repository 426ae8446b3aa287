"""Where the points of a sweep run: in this process, a local process pool, any Executor, or a Dask cluster.

Workers of the local pool ignore Ctrl-C (the main process handles it and
stops them) and end themselves within :data:`PARENT_CHECK_S` seconds when the
main process is gone (killed with ``kill -9``), so none outlives a sweep.
A scheduler address is connected to with a timeout of
:data:`SCHEDULER_TIMEOUT_S` seconds.
"""

from __future__ import annotations

import os
import signal
import threading
import time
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

    The fork server also imports the point evaluation (besides its default
    ``__main__``) before it forks workers, so they start with numpy and scipy
    loaded; that only takes effect if the server has not started yet.
    """
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return None  # spawn (Windows, and macOS by default)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["__main__", "jointdyn.sweep.point"])
    _start_fork_server()
    return context


def _start_fork_server() -> None:
    """Start the fork server (and the resource tracker) ignoring Ctrl-C for good.

    They inherit the ignored disposition (Python keeps a SIGINT its parent
    ignored), so a Ctrl-C, which a terminal sends to the whole process
    group, cannot kill them with a traceback in the middle of their start-up
    (the fork server imports numpy and scipy for a second or so); the
    workers the server forks inherit it too. The main process ignores Ctrl-C
    only for the few milliseconds of the two spawns.
    """
    from multiprocessing import forkserver

    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)


#: How often a pool worker checks that the main process is alive (s).
PARENT_CHECK_S = 1.0

#: How long connecting to a Dask scheduler may take (s).
SCHEDULER_TIMEOUT_S = 5.0


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_S)
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:  # a process of another user took the id: the parent is gone
            os._exit(1)


def _worker_start(parent: int) -> None:
    """Initializer of a pool worker: ignore Ctrl-C, end when the main process `parent` is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="jointdyn-parent-watch").start()


def connect(address: str):
    """A Dask client of the scheduler at `address`; ValueError within :data:`SCHEDULER_TIMEOUT_S` if unreachable."""
    Client, _ = _dask()
    try:
        return Client(address, set_as_default=False, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError) as error:
        raise ValueError(f"cannot reach the Dask scheduler at {address} within {SCHEDULER_TIMEOUT_S:g} s "
                         f"({' '.join(str(error).split()) or type(error).__name__})") from None


def _serial(spec, pending):
    for point in pending:
        yield evaluate_point(spec, point)


def _on_executor(executor, spec, pending):
    yield from _completed([executor.submit(evaluate_point, spec, point) for point in pending])


def _completed(submitted):
    """Results of `submitted` futures as they complete; the others cancelled when stopped."""
    try:
        for future in _futures.as_completed(submitted):
            yield future.result()
    finally:
        for future in submitted:
            future.cancel()


def _start_workers(pool, count: int) -> None:
    """Have the pool start its `count` workers, with a Ctrl-C of that moment held back until they are up.

    A worker stopped in the middle of its start-up prints a traceback; so a
    Ctrl-C that comes while they start is recorded and raised once they run.
    """
    held = []
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum)) if in_main_thread else None
    try:
        _futures.wait([pool.submit(os.getpid) for _ in range(count)])
    finally:
        if in_main_thread:
            signal.signal(signal.SIGINT, previous)
    if held:
        raise KeyboardInterrupt


def _on_pool(workers, spec, pending):
    count = min(workers, len(pending))
    pool = _futures.ProcessPoolExecutor(max_workers=count, mp_context=_process_context(),
                                        initializer=_worker_start, initargs=(os.getpid(),))
    stopped = False
    try:
        _start_workers(pool, count)
        submitted = [pool.submit(evaluate_point, spec, point) for point in pending]
        yield from _completed(submitted)
    except BaseException:  # interrupted, stopped or failed: do not wait for the points still running
        stopped = True
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if not stopped:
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


def results(executor, workers, spec, pending):
    """Rows of `pending` points in completion order, from the chosen executor."""
    if executor is None:
        workers = (os.cpu_count() or 1) if workers is None else workers
        if workers == 1 or len(pending) <= 1:
            return _serial(spec, pending)
        return _on_pool(workers, spec, pending)
    if isinstance(executor, str):  # "serial"; a scheduler address is connected to by the caller (`connect`)
        return _serial(spec, pending)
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


