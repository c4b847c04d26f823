"""The ``commsim`` command line.

Each subcommand lives in :mod:`commsim.cli` as a module with ``add_parser`` and
``main``. Every error a user can cause ends the same way: one line on stderr,
``commsim: error: WHAT: why``, and exit status 2 (1 when the machine, not the input, is
at fault: a full disk, no memory, a file that could not be written). A misspelt command,
option, key or approach name gets the nearest valid name.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import errno
import importlib
import io
import os
import re
import shlex
import signal
import sys
import threading
import warnings

from commsim.cli import notes
from commsim.cli.common import add_common_flags, setup
from commsim.config.errors import ConfigError, ConfigWarning

__all__ = ["COMMANDS", "FULL", "NUMBER", "SIMULATING", "Parser", "UsageError", "build_parser",
           "hint", "main"]

COMMANDS = ["run", "sweep", "report", "reproduce", "study", "plot_topology", "animate", "view",
            "layout", "options"]
"""The subcommands, in ``--help`` order; each is the module ``commsim.cli.<name>``."""

NUMBER = re.compile(r"^-(\d+\.?\d*([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?|inf|infinity|nan)$",
                    re.IGNORECASE)
"""A negative number, ``-inf`` and ``-nan`` included: a value, never an option."""

FULL = (errno.ENOSPC, errno.EDQUOT)
"""``errno`` values reported as a full disk (exit status 1)."""


class UsageError(Exception):
    """A command line that argparse cannot parse; carries the parser's ``prog``."""

    def __init__(self, prog: str, message: str):
        super().__init__(prog, message)
        self.prog = prog
        self.message = message


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are exceptions (one line in :func:`main`), that
    reads ``-inf`` as a number and suggests the nearest valid choice."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NUMBER

    def error(self, message: str):
        """Raise :class:`UsageError` instead of printing the usage and exiting.

        Parameters
        ----------
        message : str
            argparse's message.

        Raises
        ------
        UsageError
            Always, with this parser's ``prog``.
        """
        raise UsageError(self.prog, message)

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(action, f"invalid choice: {value!r}"
                                         f"{hint(value, action.choices)}")
        return super()._check_value(action, value)


def hint(value: object, known) -> str:
    """``"; did you mean 'x'?"`` for the nearest of ``known``, else ``" (choose from ...)"``.

    Parameters
    ----------
    value : object
        What the user typed.
    known : iterable
        The valid values.

    Returns
    -------
    str
        A suffix for an error message.

    Examples
    --------
    >>> hint("rnu", ["run", "sweep"])
    "; did you mean 'run'?"
    """
    known = [str(k) for k in known]
    near = difflib.get_close_matches(str(value), known, n=1)
    if near:
        return f"; did you mean {near[0]!r}?"
    return f" (choose from {', '.join(known)})"


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available subcommand.

    Returns
    -------
    argparse.ArgumentParser
        A :class:`Parser` with ``--version``, the common flags and one subparser per
        entry of :data:`COMMANDS`; each sets ``_main`` to its module's ``main``.
    """
    from commsim.config.version import __version__

    parser = Parser(
        prog="commsim",
        description="Sweep coverage by ground robots and UAVs under imperfect communication.")
    parser.add_argument("--version", action="version", version=f"commsim {__version__}",
                        help="print the version and exit")
    add_common_flags(parser, top=True)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        mod = importlib.import_module(f"commsim.cli.{name}")
        p = mod.add_parser(sub)
        add_common_flags(p)
        p.set_defaults(_main=mod.main, _parser=p)
    return parser


def _parse(parser: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """Parse ``argv``; unknown arguments are an error naming the nearest option."""
    try:
        args, extra = parser.parse_known_args(argv)
    except UsageError as exc:
        given = sys.argv[1:] if argv is None else argv
        unknown = [a for a in given if a.startswith("-") and a not in ("-h", "--help")]
        if exc.prog == parser.prog and "required: COMMAND" in exc.message and unknown:
            raise UsageError(parser.prog, f"unrecognized arguments: {' '.join(unknown)}"
                                          ) from None
        raise
    if extra:
        sub = getattr(args, "_parser", parser)
        options = [o for a in sub._actions for o in a.option_strings]
        near = difflib.get_close_matches(extra[0].split("=")[0], options, n=1) \
            if extra[0].startswith("-") else []
        raise UsageError(sub.prog, f"unrecognized arguments: {' '.join(extra)}"
                                   + (f"; did you mean {near[0]!r}?" if near else ""))
    return args


def _fail(message: str, status: int) -> int:
    print(f"commsim: error: {message}", file=sys.stderr)
    return status


SIMULATING = ("run", "sweep", "reproduce", "study", "animate", "plot_topology")
"""Commands that run trials, and may therefore compile the simulation kernels."""


def _say_compiling() -> None:
    print("commsim: compiling the simulation kernels for this machine (once; later runs "
          "load them from the cache)...", file=sys.stderr, flush=True)


def _reader_gone() -> int:
    """The reader of stdout went away (``commsim run --json | head -1``): stop quietly.

    As the Python documentation advises for SIGPIPE, stdout is pointed at ``os.devnull``
    so that the interpreter's last flush at exit does not fail once more; the exit
    status is 1, like any output that could not be written.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass  # stdout is not a file (a test's buffer): nothing will flush it at exit
    return 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script: run one command, turn errors into one line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``commsim``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 2 for invalid input, 1 when the machine failed (disk full, out of
        memory, an output that could not be written, stdout closed by its reader), 130
        when interrupted (Ctrl-C), 143 when terminated (SIGTERM, handled as Ctrl-C). A
        command's own status passes through (``commsim sweep`` returns 1 when trials
        failed). Errors are printed as one line, never raised; an interrupted sweep says
        how many trials it wrote and the command that resumes it.

    Examples
    --------
    A misspelt command is an input error (stderr: ``commsim: error: argument COMMAND:
    invalid choice: 'rnu'; did you mean 'run'? ...``):

    >>> main(["rnu"])
    2
    """
    from commsim.experiments.provenance import set_command

    set_command(["commsim", *(sys.argv[1:] if argv is None else argv)])
    parser = build_parser()
    with warnings.catch_warnings():
        warnings.simplefilter("default", ConfigWarning)
        warnings.showwarning = notes.show
        with _sigterm_interrupts() as received:
            return _run(parser, argv, received)


@contextlib.contextmanager
def _sigterm_interrupts():
    """While a command runs, SIGTERM (``kill``, a batch system's stop) interrupts it as
    Ctrl-C does, so that a sweep stops its workers and keeps its finished trials; yields
    the list of the signals received (empty for a plain Ctrl-C)."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received  # only the main thread may set handlers
        return

    def interrupt(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield received
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def _interrupted(exc: KeyboardInterrupt, argv: list[str] | None, received: list[int]) -> int:
    """One line for an interrupt; the status is 128 + the signal (130 for Ctrl-C)."""
    from commsim.experiments.run import SweepInterrupted

    signum = received[-1] if received else signal.SIGINT
    if isinstance(exc, SweepInterrupted):
        given = sys.argv[1:] if argv is None else list(argv)
        again = shlex.join(["commsim", *given, *([] if "--resume" in given else ["--resume"])])
        print(f"commsim: interrupted: {exc.written} of {exc.total} trials written to "
              f"{exc.folder}; resume with: {again}", file=sys.stderr)
    else:
        print("commsim: interrupted", file=sys.stderr)
    return 128 + int(signum)


def _run(parser: argparse.ArgumentParser, argv: list[str] | None,
         received: list[int]) -> int:
    try:
        args = _parse(parser, argv)
        if args.command in SIMULATING:
            from commsim.physics.jit import on_compile

            on_compile(_say_compiling)
        setup(args)
        status = int(args._main(args) or 0)
        sys.stdout.flush()  # a reader that went away is seen here, not at exit
        return status
    except UsageError as exc:
        return _fail(f"{exc.message} (see '{exc.prog} --help')", 2)
    except ConfigError as exc:
        return _fail(str(exc).replace("\n", " "), 2)
    except KeyboardInterrupt as exc:
        return _interrupted(exc, argv, received)
    except BrokenPipeError:
        return _reader_gone()
    except MemoryError:
        return _fail("out of memory: the machine cannot hold this trial; use a smaller "
                     "scenario or fewer workers", 1)
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        if exc.errno in FULL or "No space left on device" in str(exc):
            return _fail(f"disk full: {where}{exc.strerror} (files written before are intact; "
                         "a sweep continues with --resume once there is space)", 1)
        return _fail(f"{where}{exc.strerror or exc}", 1)


if __name__ == "__main__":
    sys.exit(main())
