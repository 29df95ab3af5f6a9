"""The ``tlharl`` command: one module per sub-command, each with ``add_parser(subparsers)``.

Bad input of any kind, and any fault of a run (a provider that raises, a
worker that dies, memory exhausted), ends in one line on standard error and
exit code 2, never a traceback (:func:`main`; ``TLHARL_DEBUG=1`` prints the
traceback too). Ctrl-C at any moment — from this module's import to the
command's last write — ends in one line and exit code 130 (:class:`_Interrupts`).
"""

from __future__ import annotations

import signal
import sys


def _run_as_program() -> bool:
    """Whether this process is the ``tlharl`` command (the console script or
    ``python -m tlharl.cli``), not a program that imports it."""
    main_file = getattr(sys.modules.get("__main__"), "__file__", None) or ""
    # while ``python -m tlharl.cli`` imports this package, sys.argv[0] is still "-m"
    return main_file.endswith(("/tlharl", "tlharl/cli/__main__.py")) or sys.argv[:1] == ["-m"]


def _interrupted_at_start(signum, frame) -> None:  # nothing is written yet: just leave
    sys.stderr.write("tlharl: interrupted\n")
    sys.stderr.flush()
    import os

    os._exit(130)


if _run_as_program():
    signal.signal(signal.SIGINT, _interrupted_at_start)
    # tabular learners need no BLAS threads; OpenBLAS's per-thread buffers are what it
    # fails to allocate first when memory is short, and then it ends the process itself
    import os as _os

    _os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402  (after the handler: Ctrl-C during these imports is covered)
import importlib  # noqa: E402
import os  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Sequence  # noqa: E402

from tlharl import __version__  # noqa: E402
from tlharl.errors import (  # noqa: E402
    TlharlError,
    TlharlWarning,
    debug,
    is_out_of_memory,
    one_line,
    out_of_memory,
)

#: Sub-command modules under ``tlharl.cli``, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = ("learn", "casebase", "reproduce", "bench", "export")


def _print_error(message: object) -> None:
    """The one place that prints an error: one line, capped (:func:`tlharl.errors.one_line`)."""
    sys.stderr.write(f"tlharl: error: {one_line(message)}\n")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """tlharl's own warnings as one line (``tlharl: warning: ...``); others as Python shows them."""
    if issubclass(category, TlharlWarning):
        sys.stderr.write(f"tlharl: warning: {one_line(message)}\n")
    else:
        _PYTHON_SHOWWARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOWWARNING = warnings.showwarning


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (``tlharl: error: ...``) and exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        _print_error(f"{message} (see '{self.prog} --help')")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tlharl",
        description="Transfer Learning Heuristically Accelerated Reinforcement Learning "
        "(Bianchi et al., 2017).",
    )
    parser.add_argument("--version", action="version", version=f"tlharl {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"tlharl.cli.{name}").add_parser(subparsers)
    return parser


class _Interrupts:
    """Ctrl-C during a command: the first SIGINT raises KeyboardInterrupt (so the run
    stops, keeps its finished units and removes what it must), later ones only count (a
    cleanup under way is not cut short). Any SIGINT seen makes the exit code 130, even
    one that library code caught and swallowed.

    A KeyboardInterrupt raised inside a callback from C code (the JIT compiler's, as
    Numba compiles) cannot propagate: Python reports it as "Exception ignored" and goes
    on. :meth:`unraisable` keeps that report off standard error and raises the interrupt
    again a moment later, where it can propagate."""

    #: Seconds before a lost KeyboardInterrupt is raised again.
    AGAIN = 0.05

    def __init__(self) -> None:
        self.seen = 0
        self.armed = True

    def __call__(self, signum, frame) -> None:
        self.seen += 1
        if self.armed:
            self.armed = False
            raise KeyboardInterrupt

    def quiet(self, signum, frame) -> None:
        self.seen += 1

    def unraisable(self, unraisable) -> None:
        """``sys.unraisablehook`` during the command."""
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            _PYTHON_UNRAISABLEHOOK(unraisable)
            return
        import threading

        self.armed = True  # the interrupt was lost: the signal sent again raises it again
        again = threading.Timer(self.AGAIN, os.kill, (os.getpid(), signal.SIGINT))
        again.daemon = True
        again.start()


_PYTHON_UNRAISABLEHOOK = sys.unraisablehook


def _debug_traceback(error: BaseException) -> None:
    """With ``TLHARL_DEBUG=1``, the traceback of ``error`` on standard error."""
    if debug():
        import traceback

        traceback.print_exception(error)


def _fault(error: BaseException) -> int:
    """Print the one line of ``error`` (the traceback first with TLHARL_DEBUG=1); 2."""
    _debug_traceback(error)
    if isinstance(error, TlharlError):
        _print_error(error)
    elif is_out_of_memory(error):  # whatever library said so
        _print_error(out_of_memory(error))
    elif isinstance(error, OSError):  # a path that cannot be used: missing, a loop, no space
        where = f": {error.filename}" if error.filename else ""
        _print_error(f"{error.strerror or error}{where}")
    else:  # a fault in code tlharl runs (its own or a user's): one line, traceback on demand
        _print_error(f"{type(error).__name__}: {error} (TLHARL_DEBUG=1 shows the traceback)")
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0, 2 on bad input or a fault, 130 on
    Ctrl-C at any moment)."""
    interrupts = _Interrupts()
    program = _run_as_program()
    previous = signal.signal(signal.SIGINT, interrupts)
    previous_hook, sys.unraisablehook = sys.unraisablehook, interrupts.unraisable
    code: int | str | None
    said = "interrupted"
    try:
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            said = getattr(args, "interrupted", said)
            with warnings.catch_warnings():
                warnings.showwarning = _show_warning
                code = int(args.handler(args) or 0)
        except SystemExit as exit_:  # argparse: --help, --version, a usage error
            code = exit_.code
        except KeyboardInterrupt:
            code = 130
        except Exception as error:
            if interrupts.seen:  # what the Ctrl-C cut short (an import: "initialization failed")
                code = 130
                _debug_traceback(error)
            else:
                code = _fault(error)
            if program and is_out_of_memory(error):  # no shutdown that needs memory it lacks
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        finally:
            signal.signal(signal.SIGINT, interrupts.quiet)
        if interrupts.seen or code == 130:
            sys.stderr.write(f"tlharl: {said}\n")
            code = 130
        code = code if isinstance(code, int) else (0 if code is None else 2)
    except KeyboardInterrupt:  # pragma: no cover - the handler above no longer raises
        code = 130
    finally:
        if not program:  # a program that called main() gets its handlers back
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = previous_hook
    if program:  # the handler stays to the end: a late Ctrl-C is counted, never fatal
        _exit_now(code)
    return code


def _exit_now(code: int) -> None:
    """End the ``tlharl`` process with ``code``: run the exit hooks (pools, Ray), flush,
    and ``os._exit``, without the interpreter's shutdown.

    That shutdown first gives SIGINT its default action back, then tears down modules
    while library threads (pyarrow's) still accept the signal: a Ctrl-C then killed the
    process by the signal (a parent saw -2, not 130) after the command had finished.
    Ending here keeps :class:`_Interrupts` the handler up to the last instruction, so a
    Ctrl-C after the command's last write only counts: the exit code stays the
    command's own (0, 2, or 130 if it was interrupted before).
    """
    import atexit

    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to say
            pass
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
