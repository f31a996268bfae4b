"""Local Dask clusters for sweeps and fits: workers that never see Ctrl-C, a dashboard
on a free port when bokeh is installed, and a quiet shutdown after an interrupt (one
line at the terminal, no Dask tracebacks)."""

from __future__ import annotations

import contextlib
import logging
import signal
import warnings

__all__ = ["close_quietly", "dashboard_address", "local_client"]


def local_client(scheduler: str | None, workers: int, preload: str, missing: Exception):
    """``(client, cluster)``: a client of the Dask scheduler at ``scheduler`` (``cluster``
    ``None``), else of a new local cluster of ``workers`` single-threaded processes
    (``preload``: the module its workers import first). ``missing`` is raised when
    dask is not installed."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - depends on the install
        raise missing from err
    if scheduler:
        return Client(scheduler), None
    # The workers must not see Ctrl-C: at the terminal it reaches the whole process
    # group, and only this process is to act on it (stopping the workers quietly), not
    # each worker with its own traceback. They are forked from a fork server started
    # with SIGINT ignored, a disposition it keeps and hands to every worker (a Ctrl-C
    # meanwhile still interrupts this process). The workers log errors only
    # (silence_logs), and the scheduler's HTTP server takes any free local port (no
    # "port 8787 in use" warning).
    import multiprocessing.forkserver

    try:  # the dashboard needs bokeh: on a free local port when it is there, else none
        import bokeh  # noqa: F401

        dashboard = "127.0.0.1:0"
    except ImportError:
        dashboard = None

    import dask

    method = dask.config.get("distributed.worker.multiprocessing-method")
    if "forkserver" in multiprocessing.get_all_start_methods():  # POSIX
        method = "forkserver"
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([preload])
        with _sigint_ignored():
            multiprocessing.forkserver.ensure_running()
    # a Ctrl-C while the cluster starts is held until it is up, then stops it quietly
    with dask.config.set({"distributed.worker.multiprocessing-method": method}), \
            _sigint_held() as held:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard, silence_logs=logging.ERROR)
        client = Client(cluster)
    if held:
        close_quietly(client, cluster, {})
        raise KeyboardInterrupt
    return client, cluster


@contextlib.contextmanager
def _sigint_held():
    """Ctrl-C (SIGINT) recorded, not raised, during the block: the list it yields is
    non-empty afterwards if one came. A no-op off the main thread."""
    held: list[int] = []
    try:
        old = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    except ValueError:  # not the main thread: signals are not ours to handle
        yield held
        return
    try:
        yield held
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored in this process (and the processes it starts) for the block; a
    no-op off the main thread, where signals cannot be handled."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def close_quietly(client, cluster, futures) -> None:
    """Stop the work of a sweep or a fit after a Ctrl-C: cancel what is pending and close the client
    and the local cluster with Dask's loggers silenced (its shutdown warnings and
    tracebacks are not the user's), further Ctrl-C ignored until done."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        with _sigint_ignored(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with contextlib.suppress(Exception):
                client.cancel(list(futures), force=True)
            with contextlib.suppress(Exception):
                client.close(timeout=5)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=5)
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def dashboard_address(client) -> str | None:
    """The Dask dashboard's address of ``client``'s scheduler, or ``None`` without one."""
    services = client.scheduler_info().get("services", {})
    if "dashboard" not in services:
        return None
    try:
        import bokeh  # noqa: F401  (the scheduler serves no dashboard pages without it)
    except ImportError:
        return None
    return client.dashboard_link
