"""Command-line interface: parses, calls the library, prints.

One module per subcommand (``cli/<name>.py``), each with ``add_parser(subparsers)``
returning its parser and ``run(args) -> int``; :mod:`biped_balance.cli.common` holds
the shared argument types and option groups. Every bad input ends with exit code 2
and one line on stderr naming the problem; nothing is written before the inputs are
known to be valid. Ctrl-C ends any command with exit code 130 and one line
(``biped-balance: interrupted``), leaving no partial output.
"""

from __future__ import annotations

import _thread
import argparse
import sys
import threading
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

from biped_balance.cli import (
    animate,
    basin,
    bound,
    design,
    explore,
    export,
    polar,
    reproduce,
    robot,
    robots,
    robustness,
    simulate,
    stepping,
    strategies,
    sweep,
    tune,
    validate,
    walk,
)
from biped_balance.cli.common import PROG, Parser, UsageError

__all__ = ["COMMANDS", "main", "parser"]

COMMANDS: tuple[ModuleType, ...] = (
    design,
    simulate,
    animate,
    strategies,
    polar,
    basin,
    bound,
    stepping,
    robustness,
    export,
    validate,
    robot,
    robots,
    sweep,
    tune,
    reproduce,
    explore,
    walk,
)
"""The subcommand modules, in ``--help`` order."""


def parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``biped-balance`` parser with every subcommand of :data:`COMMANDS`.

    Parameters
    ----------
    argv : sequence of str or None
        The command line about to be parsed. When it names a subcommand, only that
        subcommand's options are built (the others are listed with their help line):
        building an option group may import the library, and ``--help`` and
        ``--version`` should not wait for it. None builds every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        The top-level parser.
    """
    from biped_balance import __version__

    names = [command.__name__.rsplit(".", 1)[1] for command in COMMANDS]
    chosen = None if argv is None else next((a for a in argv if not a.startswith("-")), None)
    top = Parser(prog=PROG, description="Balance analysis and control of a sagittal two-link biped.")
    top.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, command in zip(names, COMMANDS, strict=True):
        if argv is None or name == chosen:
            command.add_parser(sub).set_defaults(run=command.run)
        else:  # listed in --help; never parsed (the chosen command is another one)
            sub.add_parser(name, help=command.HELP, add_help=False)
    return top


def _errors() -> tuple[type[Exception], ...]:
    """Exceptions that mean bad input (one line, exit 2)."""
    from biped_balance.control.analysis import DesignError
    from biped_balance.io.files import OutputConflict
    from biped_balance.model.params import ParameterError
    from biped_balance.sim.grid import SimulationError

    return (UsageError, ParameterError, DesignError, SimulationError, OutputConflict)


class _KeepInterrupts:
    """``sys.unraisablehook`` that re-raises a Ctrl-C Python could not raise where it landed.

    A SIGINT that arrives while Python runs a callback that cannot raise (a weakref
    callback of the import system's module locks, a ``__del__``) is reported as
    "Exception ignored in ..." and lost, and the command would run on. The hook
    re-delivers it to the main thread (``_thread.interrupt_main``) 50 ms later, from a
    timer thread: by then the callback has returned, so it ends the command as any
    Ctrl-C does (delivered at once, it would land in this hook and be lost again).
    Reports within those 50 ms are one lost Ctrl-C, re-delivered once; a report after
    the re-delivery is a new loss (the re-delivered interrupt, or the user's next
    Ctrl-C, landed in such a callback again) and is re-delivered again. Nothing is
    re-delivered after :meth:`close` (the command has ended; a late one would kill
    the exiting process). Every other unraisable exception goes to ``hook``.
    """

    def __init__(self, hook: Callable[[Any], object]) -> None:
        self.hook = hook
        self.lock = threading.Lock()
        self.timer: threading.Timer | None = None
        self.closed = False

    def __call__(self, unraisable: Any) -> object:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            with self.lock:
                if self.timer is None and not self.closed:
                    self.timer = threading.Timer(0.05, self._redeliver)
                    self.timer.daemon = True
                    self.timer.start()
            return None
        return self.hook(unraisable)

    def _redeliver(self) -> None:
        with self.lock:
            self.timer = None  # a later report is a later loss
            if not self.closed:
                _thread.interrupt_main()

    def close(self) -> None:
        """The command has ended: no re-delivery from now on."""
        with self.lock:
            self.closed = True
            if self.timer is not None:
                self.timer.cancel()


def _forget_nested_interrupts() -> None:
    """Let the exit code be ours after a Ctrl-C that landed in code run from a string.

    CPython 3.11 notes a KeyboardInterrupt that ends any ``exec(source_string)`` (the
    functions that ``dataclasses`` and ``collections.namedtuple`` build are run that
    way) in a process-wide flag, even when a caller catches it, and ``python -m``
    then ends the process by SIGINT (exit -2) instead of with the code it was given
    (bpo-1054041 added the flag for uncaught interrupts). Each ``exec`` of a string
    clears the flag first, so one that completes leaves it clear.
    """
    exec("None")  # a constant string, run only to clear the flag


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``biped-balance`` console script; returns the exit code.

    Parameters
    ----------
    argv : sequence of str or None
        The arguments after the program name; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: the subcommand's (0 on success), 2 for bad input (one line on stderr,
        ``biped-balance: error: ...``), 130 after Ctrl-C (``biped-balance: interrupted``).

    Examples
    --------
    Bad input is one line on stderr and exit code 2:

    >>> import contextlib, io
    >>> with contextlib.redirect_stderr(io.StringIO()) as err:
    ...     code = main(["robots", "--bogus"])
    >>> code
    2
    >>> print(err.getvalue(), end="")
    biped-balance: error: unrecognized arguments: --bogus
    """
    hook = sys.unraisablehook
    keeper = _KeepInterrupts(hook)
    sys.unraisablehook = keeper
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        args = parser(argv).parse_args(argv)
        return int(args.run(args))
    except SystemExit:  # --help, --version: before _errors(), whose imports they should not wait for
        raise
    except _errors() as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        if "biped-balance[" not in str(exc):
            raise  # not a missing extra: a bug, keep its traceback
        print(f"{PROG}: error: {exc}", file=sys.stderr)  # the extra to install, in one line
        return 2
    except OSError as exc:  # e.g. an output path that cannot be created: say which, no traceback
        where = f": {exc.filename}" if exc.filename else ""
        print(f"{PROG}: error: cannot write output ({exc.strerror or exc}){where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's code for SIGINT; a partial output was removed
        pass
    finally:
        keeper.close()
        sys.unraisablehook = hook
        _forget_nested_interrupts()
    # after the except block: its traceback is gone, so a progress bar it held has closed (and drawn its last line)
    print(f"{PROG}: interrupted", file=sys.stderr)
    return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
