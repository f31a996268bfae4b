"""Local Dask clusters for sweeps and fits: workers that never see Ctrl-C, a dashboard
on a free port when bokeh is installed, and a quiet shutdown after an interrupt (one
line at the terminal, no Dask tracebacks); the ``workers`` and ``scheduler`` arguments
checked before any work starts (:func:`check_workers`, :func:`check_scheduler`)."""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import re
import signal
import socket
import sys
import threading
import warnings

from coupling import ScenarioError

__all__ = ["MAX_WORKERS_PER_CORE", "check_scheduler", "check_workers", "close_quietly",
           "dashboard_address", "local_client", "max_local_workers"]

# Most local workers per CPU core. A worker is one single-threaded process running
# CPU-bound model runs: past one per core the workers only take turns on the cores, and
# each costs its memory (~80 MB after a small point: Python, numpy, numba's kernels; and
# its nanny process) and its start-up.
# A few per core leave room for a worker waiting on its disk; 100,000 of them kept
# LocalCluster starting processes at 100% CPU, silently, for ever.
MAX_WORKERS_PER_CORE = 4


def _cores() -> int:
    """The CPU cores this process may run on (its affinity: a batch job's share)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def max_local_workers() -> int:
    """The most workers a local cluster takes: :data:`MAX_WORKERS_PER_CORE` per core."""
    return MAX_WORKERS_PER_CORE * _cores()


def check_workers(workers, scheduler: str | None = None, error=ScenarioError) -> int:
    """``workers`` if it is an integer >= 1 and, for a local cluster (no ``scheduler``),
    at most :func:`max_local_workers`; else ``error("workers", ...)``."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise error("workers", f"must be an integer >= 1, got {workers!r}")
    if scheduler is None and workers > max_local_workers():
        raise error("workers", f"{workers} local workers on {_cores()} CPU cores: at most "
                               f"{max_local_workers()} ({MAX_WORKERS_PER_CORE} per core; a "
                               "worker is one single-threaded process, and more than the "
                               "cores only share them); for more, start a Dask cluster "
                               "and give its scheduler")
    return workers


# seconds past Dask's connect timeout that a client is waited for (Dask reports its own
# timeout first, with its reason)
_GRACE = 5.0

# the schemes of a Dask scheduler address whose location is HOST:PORT over TCP
_TCP_SCHEMES = ("tcp", "tls", "ws", "wss")
_EXAMPLE = "e.g. tcp://HOST:8786, as the scheduler prints it"


def _host_port(address: str, error) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address (``inproc``: host and port
    ``""``, 0), or ``error("scheduler", ...)`` saying what is wrong with it."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    def bad(why: str):
        return error("scheduler", f"{address!r} is not a Dask scheduler address ({why}; "
                                  f"{_EXAMPLE})")

    try:
        scheme, loc = parse_address(address, strict=False)
    except ValueError as err:
        raise bad(str(err)) from None
    if scheme not in backends:
        raise bad(f"unknown scheme {scheme!r}; known: {', '.join(sorted(backends))}")
    if scheme == "inproc":  # inproc://HOST/PID/N: a scheduler inside this very process
        m = re.fullmatch(r"[^/]+/(\d+)/\d+", loc)
        if m is None:
            raise bad("an inproc address is inproc://HOST/PID/N")
        if int(m.group(1)) != os.getpid():
            raise error("scheduler", f"{address!r} names a scheduler inside another process "
                                     "(inproc:// reaches one only from the process that "
                                     f"started it; {_EXAMPLE})")
        return scheme, "", 0
    try:
        host, port = parse_host_port(loc)
    except ValueError as err:
        raise bad(str(err)) from None
    if not host or any(c.isspace() for c in host) or "/" in host:
        raise bad("no host" if not host else f"host {host!r}")
    if not isinstance(port, int) or not 1 <= port <= 65535:
        raise bad(f"port {port!r} is not in 1-65535")
    return scheme, host, port


def check_scheduler(scheduler, error=ScenarioError) -> str | None:
    """``scheduler`` (``None``: local workers) if it is a well-formed Dask scheduler
    address, else ``error("scheduler", ...)`` saying why: empty, not a string, malformed,
    an unknown scheme, a port outside 1-65535. Nothing is connected to."""
    if scheduler is None:
        return None
    if not isinstance(scheduler, str):
        raise error("scheduler", f"must be an address string ({_EXAMPLE}), got "
                                 f"{scheduler!r}")
    if not scheduler.strip():
        raise error("scheduler", f"is empty: give a Dask scheduler's address ({_EXAMPLE}), "
                                 "or leave it out for local workers")
    try:
        _host_port(scheduler, error)
    except ImportError:  # no dask: local_client says what to install
        pass
    return scheduler


def connect_timeout() -> float:
    """Seconds a client waits for a scheduler to answer: Dask's
    ``distributed.comm.timeouts.connect`` (30 s unless configured, e.g. by
    ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=10s``)."""
    import dask
    from dask.utils import parse_timedelta

    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"),
                                 default="seconds"))


def _connect(scheduler: str, error):
    """A client of the scheduler at ``scheduler``, or ``error("scheduler", ...)`` in one
    line: nothing listening, an unknown host, no answer within :func:`connect_timeout`,
    or whatever else Dask's client raises trying (a TLS address without TLS set up)."""
    from dask.distributed import Client

    scheme, host, port = _host_port(scheduler, error)
    timeout = connect_timeout()
    if scheme in _TCP_SCHEMES:  # is anything there? (a plain TCP connection first: a
        try:  # client that fails to connect leaves Dask tracebacks when it is collected)
            socket.create_connection((host, port), timeout=timeout).close()
        except OSError as err:
            why = ("nothing listens there (connection refused)"
                   if isinstance(err, ConnectionRefusedError) else
                   f"unknown host {host!r}" if isinstance(err, socket.gaierror) else
                   f"no answer within {timeout:g} s (distributed.comm.timeouts.connect)"
                   if isinstance(err, TimeoutError) else err.strerror or str(err))
            raise error("scheduler", f"cannot reach a Dask scheduler at {scheduler!r}: "
                                     f"{why}") from None
    # Dask's client waits on a peer that accepts the connection but never answers (any
    # other server on that port) for ever, whatever its timeout: it is made in a thread
    # of its own, given up after the timeout and _GRACE (for Dask to report its own).
    box: dict = {}
    given_up = threading.Event()

    def make():
        try:
            client = Client(scheduler, timeout=timeout)
        except Exception as err:  # noqa: BLE001 - Dask's client raises OSError, ValueError,
            # TypeError, even AssertionError, for a scheduler it cannot talk to
            box["why"] = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
            return
        if given_up.is_set():  # connected after all, too late: not ours to keep
            with contextlib.suppress(Exception):
                client.close()
        else:
            box["client"] = client

    # a client that fails to connect closes itself when it is collected, with a
    # traceback ("Exception ignored in: Client.__del__"): Dask's, not the user's
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        thread = threading.Thread(target=make, name="tropism-connect", daemon=True)
        thread.start()
        thread.join(timeout + _GRACE)
        given_up.set()
        gc.collect()  # (a failed client, now: its traceback is released)
    finally:
        sys.unraisablehook = hook
    if "client" in box:
        return box["client"]
    if "why" in box:
        raise error("scheduler", f"cannot connect to a Dask scheduler at {scheduler!r} "
                                 f"({box['why']})")
    raise error("scheduler", f"cannot connect to a Dask scheduler at {scheduler!r}: no Dask "
                             f"answer within {timeout + _GRACE:g} s (Dask's connect timeout "
                             f"{timeout:g} s + {_GRACE:g}; is another server on that port?)")


def local_client(scheduler: str | None, workers: int, preload: str, missing: Exception,
                 error=ScenarioError):
    """``(client, cluster)``: a client of the Dask scheduler at ``scheduler`` (``cluster``
    ``None``), else of a new local cluster of ``workers`` single-threaded processes
    (``preload``: the module its workers import first). ``missing`` is raised when
    dask is not installed; ``error("scheduler", ...)`` when the scheduler cannot be
    reached, ``error("workers", ...)`` for more workers than :func:`check_workers`
    takes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - depends on the install
        raise missing from err
    check_scheduler(scheduler, error)
    check_workers(workers, scheduler, error)
    if scheduler is not None:
        client = _connect(scheduler, error)
        _check_workers_import(client, None, preload, "scheduler", error)
        return client, None
    # The workers must not see Ctrl-C: at the terminal it reaches the whole process
    # group, and only this process is to act on it (stopping the workers quietly), not
    # each worker with its own traceback. They are forked from a fork server started
    # with SIGINT ignored, a disposition it keeps and hands to every worker (a Ctrl-C
    # meanwhile still interrupts this process). The workers log critical errors only
    # (silence_logs): a worker whose heartbeat meets the scheduler closing after a Ctrl-C
    # logged "Failed to communicate with scheduler" (an ERROR, with its traceback) under
    # the one line; a point's or a start's own failure reaches this process through its
    # future. The scheduler's HTTP server takes any free local port (no "port 8787 in
    # use" warning).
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
    # a Ctrl-C (or SIGTERM) while the cluster starts is held until it is up, then stops it
    # quietly
    with dask.config.set({"distributed.worker.multiprocessing-method": method}), \
            _signals_held() as held:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard, silence_logs=logging.CRITICAL)
        client = Client(cluster)
    if held:
        close_quietly(client, cluster, {})
        if signal.SIGTERM in held:  # taken now as it would have been (the CLI: Terminated)
            os.kill(os.getpid(), signal.SIGTERM)
        raise KeyboardInterrupt
    _check_workers_import(client, cluster, preload, "workers", error)
    return client, cluster


def _check_workers_import(client, cluster, module: str, key: str, error) -> None:
    """Every worker imports ``module``, or ``error(key, ...)`` in one line: a worker
    that cannot read a task (another environment, a package hidden by a folder) logged
    tracebacks and left the sweep or fit waiting for ever. ``exec`` is sent by
    reference, so the check itself needs nothing of the project on the worker."""
    try:
        client.run(exec, f"import {module}")
    except Exception as err:  # noqa: BLE001 - whatever the workers' import raised
        close_quietly(client, cluster, {})
        raise error(key, f"the Dask workers cannot import {module} "
                         f"({type(err).__name__}: {err}); install the project in their "
                         "environment") from None


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C (SIGINT) and SIGTERM recorded, not acted on, during the block: the list it
    yields holds those that came. A no-op off the main thread."""
    held: list[int] = []
    old = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, lambda signum, frame: held.append(signum))
    except ValueError:  # not the main thread: signals are not ours to handle
        yield held
        return
    try:
        yield held
    finally:
        for sig, handler in old.items():  # (None: a handler set from C; the default then)
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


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
