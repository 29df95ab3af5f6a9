"""Where an experiment's units run: ``serial``, ``processes`` or ``ray``.

``serial`` runs them in this process; ``processes`` in a
``ProcessPoolExecutor`` (forkserver/spawn, all cores; the default); ``ray``
on a local or remote Ray cluster. Each backend yields
:func:`~tlharl.experiments.units.run_unit`'s results as units finish; a unit
depends on nothing but its task, so all three give identical results.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence

from tlharl.errors import ConfigError, RunFault, debug
from tlharl.experiments.units import UnitTask, run_unit
from tlharl.interrupts import deferred_interrupts
from tlharl.validate import integer

BACKENDS = ("serial", "processes", "ray")
#: How a run stopped by its surroundings ends (units are written as they finish).
UNITS_KEPT = "the finished units are kept; rerun to resume"
#: The one line of a worker process that died mid-run (any backend).
WORKER_DIED = f"a worker died; {UNITS_KEPT}"


#: The variable that keeps Python from putting the working folder first on ``sys.path``.
_SAFE_PATH = "PYTHONSAFEPATH"


@contextlib.contextmanager
def _safe_path() -> Iterator[str | None]:
    """Within the block, the Python processes started (multiprocessing's resource tracker,
    forkserver and spawned workers, all ``python -c``) do not put the working folder first
    on ``sys.path`` (``PYTHONSAFEPATH=1``): a ``pickle.py`` or ``numpy.py`` beside the spec
    being run never shadows the installed module there (docs/security.md). Yields the
    variable's value before, which :func:`_worker_init` restores in each worker (so what a
    provider starts sees the user's own environment)."""
    before = os.environ.get(_SAFE_PATH)
    os.environ[_SAFE_PATH] = "1"
    try:
        yield before
    finally:
        if before is None:
            os.environ.pop(_SAFE_PATH, None)
        else:
            os.environ[_SAFE_PATH] = before


def _worker_init(parent_pid: int, safe_path: str | None = None) -> None:
    """Set up a pool worker: leave Ctrl-C to the parent, exit when the parent is gone, and
    give it the user's ``PYTHONSAFEPATH`` back (``safe_path``: its value before
    :func:`_safe_path`).

    A parent killed with SIGKILL cannot stop its workers; each one polls for it and
    exits instead of finishing (and then idling on) a unit nobody will collect.
    """
    if safe_path is None:
        os.environ.pop(_SAFE_PATH, None)
    else:
        os.environ[_SAFE_PATH] = safe_path
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # ignored now: drop it

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if not _alive(parent_pid):
                os._exit(1)

    threading.Thread(target=watch, name="tlharl-parent-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process took the pid
        return False
    try:  # a killed parent not yet reaped is a zombie: gone for our purpose
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[-1].split()[0] != b"Z"
    except OSError:
        return True


def _serial(tasks: Sequence[UnitTask], workers: int, address: str | None) -> Iterator[tuple]:
    for task in tasks:
        yield run_unit(task)


def _processes(tasks: Sequence[UnitTask], workers: int, address: str | None) -> Iterator[tuple]:
    from concurrent.futures.process import BrokenProcessPool

    if not tasks:
        return
    pool = PoolMap(run_unit, tasks, workers)
    try:
        for _, result in pool:
            yield result
    except BrokenProcessPool as exc:
        raise RunFault(
            f"{WORKER_DIED} (killed, out of memory, or a script that runs experiments "
            'without an `if __name__ == "__main__":` guard)'
        ) from exc
    finally:
        pool.close()


#: The ``-W`` filter that keeps the resource tracker's "leaked semaphore" note quiet.
_TRACKER_QUIET = "ignore:resource_tracker:UserWarning"


#: Items in flight per worker (:class:`PoolMap`, the ``ray`` backend): enough to keep every
#: worker busy while this process writes the results, few enough that a plan of a million
#: units never exists as a million tasks or futures at once.
WINDOW_PER_WORKER = 4


class PoolMap:
    """``fn`` over ``items`` in a pool of ``workers`` processes, started at once.

    The one pool set-up of the ``processes`` backend (its units) and of the
    runner's heuristic providers: forkserver (tlharl's engine preloaded) or
    spawn, Ctrl-C left to the parent, workers that exit when the parent is gone.
    At most ``window`` items (default ``4 × workers``) are in flight: the items
    are drawn from ``items`` in order, the first window when the pool starts and
    one more as each result comes in. Iterating yields ``(index, fn(item))`` as
    results come in (a worker's exception is raised there); :meth:`close` waits
    for a pool that finished and otherwise drops queued items and stops the
    running ones. ``fn`` must be a module-level function and the items picklable.
    """

    def __init__(self, fn, items: Sequence, workers: int, window: int | None = None) -> None:
        import multiprocessing as mp

        # A worker killed mid-unit leaves its queue's semaphores to multiprocessing's resource
        # tracker, which frees them and then prints a warning of its own that would follow
        # the command's one error line: the tracker (started with this interpreter's -W
        # options) is told not to.
        if _TRACKER_QUIET not in sys.warnoptions:
            sys.warnoptions.append(_TRACKER_QUIET)
        methods = mp.get_all_start_methods()
        ctx = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        if ctx.get_start_method() == "forkserver":
            ctx.set_forkserver_preload(["tlharl.experiments.units", "tlharl.learn"])
        # Ctrl-C reaches the whole process group: block it while the workers (and the
        # forkserver they fork from) start, so that none dies of it before _worker_init
        # ignores it (they inherit the mask; the pending signal is then dropped). The
        # resource tracker starts first: starting it *unblocks* SIGINT (the standard
        # library blocks it around the tracker's own start, then unblocks it), which
        # inside the block let the forkserver start with SIGINT open and die of a Ctrl-C
        # with a traceback while it imports tlharl.
        from multiprocessing import resource_tracker

        self._clean = False
        self._fn = fn
        self._window = max(1, WINDOW_PER_WORKER * workers if window is None else window)
        self._items = enumerate(iter(items))
        self._futures: dict = {}
        with _safe_path() as safe_path:  # every process started here: no working folder first
            resource_tracker.ensure_running()
            self._start(items, workers, ctx, safe_path)

    def _start(self, items: Sequence, workers: int, ctx, safe_path: str | None) -> None:
        """Start the pool and submit the first window of items (:meth:`__init__`).

        All the pool's workers start here, inside the block below: the first window holds
        at least ``max_workers`` items, and the pool starts a worker per item submitted
        until it has them all (the later submissions, in :meth:`__iter__`, start none)."""
        from concurrent.futures import ProcessPoolExecutor

        try:
            # this process's own Ctrl-C is held back too: raised in the middle of the start
            # (by a library thread that took the signal), it left a worker being started
            # that the pool did not know yet, to fail with a traceback once the queues it
            # was unpickling were gone; raised after, the pool is stopped whole (close)
            with deferred_interrupts():
                blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
                try:
                    self._pool = ProcessPoolExecutor(
                        max_workers=max(1, min(workers, self._window, len(items))),
                        mp_context=ctx,
                        initializer=_worker_init,
                        initargs=(os.getpid(), safe_path),
                    )
                    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # kept, whatever ran
                    self._submit(self._window)
                finally:
                    signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        except BaseException:  # Ctrl-C while the pool started, or a failure: stop what started
            if hasattr(self, "_pool"):
                self.close()
            raise

    def _submit(self, n: int) -> None:
        """Submit the next ``n`` items (fewer when ``items`` runs out)."""
        for i, item in itertools.islice(self._items, n):
            self._futures[self._pool.submit(self._fn, item)] = i

    def __iter__(self) -> Iterator[tuple[int, object]]:
        from concurrent.futures import FIRST_COMPLETED, wait

        while self._futures:
            done, _ = wait(self._futures, return_when=FIRST_COMPLETED)
            for fut in done:
                index = self._futures.pop(fut)
                result = fut.result()  # a worker's exception: raised before more are sent
                self._submit(1)  # the window stays full while the result is written
                yield index, result
        self._clean = True

    def close(self) -> None:
        if self._clean:
            self._pool.shutdown(wait=True)
            return
        for proc in list(getattr(self._pool, "_processes", {}).values()):
            proc.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)


def _check_reachable(address: str) -> None:
    """Fail fast (one line) when a Ray address does not answer on TCP."""
    if address == "auto":
        return
    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise ConfigError(f"--address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=5):
            pass
    except OSError as exc:
        raise ConfigError(
            f"cannot reach the Ray cluster at {address}: {exc.strerror or exc}; "
            "start one with `ray start --head` or omit --address for a local "
            "instance"
        ) from None


def _ray(tasks: Sequence[UnitTask], workers: int, address: str | None) -> Iterator[tuple]:
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray backend needs Ray: pip install 'tlharl[ray]'") from None
    if not tasks:
        return
    here = os.getcwd()
    with contextlib.ExitStack() as stack:
        stack.enter_context(_driver_quiet(ray))  # left last: after ray.shutdown below
        if not ray.is_initialized():
            if address is None:  # a local instance: its processes end with this one
                stack.enter_context(_reaped())
            private = tempfile.mkdtemp(prefix="tlharl-ray-")  # removed after the shutdown
            stack.callback(shutil.rmtree, private, ignore_errors=True)
            with _working_folder(private):
                _ray_init(ray, workers, address)
            stack.callback(ray.shutdown)
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_unit)
        queued = iter(tasks)  # at most the window in flight, as PoolMap, on every CPU there
        cpus = int(ray.cluster_resources().get("CPU", workers))
        window = WINDOW_PER_WORKER * max(workers, cpus)
        refs = [remote.remote(t, here) for t in itertools.islice(queued, window)]
        try:
            while refs:
                done, refs = ray.wait(refs, num_returns=1)
                for ref in done:
                    result = _ray_result(ray, ref)
                    refs.extend(remote.remote(t, here) for t in itertools.islice(queued, 1))
                    yield result
        finally:
            for ref in refs:
                ray.cancel(ref, force=True)


@contextlib.contextmanager
def _working_folder(folder: str) -> Iterator[None]:
    """Within the block, this process works in ``folder``.

    ``ray.init`` adds the driver's working folder to the front of every worker's
    ``sys.path`` (and a local instance's processes start in it): connected from a fresh
    empty folder of ours, no ``numpy.py`` or ``pyarrow.py`` beside the spec being run is
    ever imported by a worker (docs/security.md). :func:`_ray_unit` works in the driver's
    folder again."""
    here = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(here)


def _ray_unit(task: UnitTask, folder: str) -> tuple:
    """:func:`~tlharl.experiments.units.run_unit` in a Ray worker, working in the driver's
    folder ``folder`` (when this machine has it) as the other backends' units do."""
    try:
        current: str | None = os.getcwd()
    except OSError:  # a working folder removed under the worker
        current = None
    if current != folder and os.path.isdir(folder):
        os.chdir(folder)
    return run_unit(task)


@contextlib.contextmanager
def _driver_quiet(ray) -> Iterator[None]:
    """Within the block, the driver prints nothing of Ray's own on standard output.

    ``log_to_driver=False`` keeps the workers' output away, but the driver's error
    listener still prints what the raylet reports — "(raylet) A worker died or was
    killed ..." when a worker is killed — on standard output, whatever ``ray.init``'s
    options (Ray 2.x). Ray's own switch for those lines (``_worker_logs_enabled``, what
    ``ray.util.rpdb`` turns off while a debugger holds the terminal) is turned off
    here; the run's one line on standard error already says a worker died.
    ``TLHARL_DEBUG=1`` leaves Ray's lines on.
    """
    worker = getattr(getattr(ray, "_private", None), "worker", None)
    if worker is None or not hasattr(worker, "_worker_logs_enabled") or debug():
        yield
        return
    before = worker._worker_logs_enabled
    worker._worker_logs_enabled = False
    try:
        yield
    finally:
        worker._worker_logs_enabled = before


def _ray_init(ray, workers: int, address: str | None) -> None:
    try:
        if address is None:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(
            f"cannot start or join Ray at {address or 'a local instance'}: {first}"
        ) from None


def _ray_result(ray, ref) -> tuple:
    """``ray.get(ref)``: a unit's own exception as itself, a lost worker as one RunFault."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:  # the unit raised: its own error, unwrapped
        cause = getattr(exc, "cause", None)
        if isinstance(cause, BaseException):
            raise cause from exc
        raise
    except ray.exceptions.OutOfMemoryError as exc:
        raise RunFault(
            f"out of memory (Ray's memory monitor stopped a worker); {UNITS_KEPT}, "
            "with fewer --workers or more memory"
        ) from exc
    except ray.exceptions.RayError as exc:  # a worker, its raylet or the node died
        raise RunFault(f"{WORKER_DIED} ({type(exc).__name__})") from exc


@contextlib.contextmanager
def _reaped() -> Iterator[None]:
    """Within the block, the processes this one starts end with it, even when it is killed
    with SIGKILL (:mod:`tlharl.experiments.reaper`)."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).with_name("reaper.py")
    guard = subprocess.Popen(
        [sys.executable, "-I", str(script), str(os.getpid())],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        yield
    finally:
        assert guard.stdin is not None
        guard.stdin.close()  # the watchdog ends what is left of the instance, then exits
        with contextlib.suppress(subprocess.TimeoutExpired):
            guard.wait(timeout=30)


_BACKENDS = {"serial": _serial, "processes": _processes, "ray": _ray}


def run_units(
    backend: str, tasks: Sequence[UnitTask], workers: int, address: str | None
) -> Iterator[tuple]:
    """Run ``tasks`` on ``backend``; yields ``run_unit``'s results as units finish."""
    return _BACKENDS[backend](tasks, workers, address)


def check_backend(backend: str, address: str | None = None, workers: int | None = None) -> int:
    """Check the backend options before anything is written; returns the worker count.

    Raises:
        ConfigError: unknown backend, ``address`` without Ray, a bad worker
            count, Ray not installed, or a Ray address that does not answer.
    """
    if backend not in _BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
    if address is not None and backend != "ray":
        raise ConfigError("--address applies only to --backend ray")
    if workers is None:
        workers = os.cpu_count() or 1
    workers = integer("workers", workers, low=1)
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ConfigError("the ray backend needs Ray: pip install 'tlharl[ray]'") from None
        if address is not None:
            _check_reachable(address)
    return workers
