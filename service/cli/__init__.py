"""The ``brdfdiff`` command: one module per command group, registered from :data:`COMMANDS`.

Every command module has ``register(sub)``, which adds its subcommand(s) to the top-level
subparsers and sets ``func``; a command parses its arguments, calls the library and reports.
Numerics and file formats live below (``brdfdiff.engine``, ``brdfdiff.precompute``, ...).

Exit codes: 0 success, 1 a check failed (``check``), 2 bad input or usage (one line on
stderr, no traceback: :class:`brdfdiff.errors.InvalidInput`, :class:`~brdfdiff.errors.NotFound`,
an unreadable file), 3 an internal error (a bug: the traceback on stderr), 130 interrupted by
Ctrl-C (SIGINT; one line on stderr, no traceback; worker processes are terminated).
``serve`` exits 0 when stopped by SIGINT or SIGTERM (``docs/service.md``).

To add a command: a new module here with ``register(sub)``, and one line in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from brdfdiff.errors import InvalidInput, NotFound

__all__ = ["main", "build_parser", "UsageError", "COMMANDS", "EXIT_BAD_INPUT",
           "EXIT_INTERNAL"]

#: Exit status of bad input or usage (one line on stderr).
EXIT_BAD_INPUT = 2
#: Exit status of an internal error, a bug (the traceback on stderr).
EXIT_INTERNAL = 3

#: The command modules, in the order ``brdfdiff --help`` lists them.
COMMANDS = ("tables", "compare", "check", "serve", "experiment", "warmup")


class UsageError(InvalidInput):
    """Bad usage: reported as one line on stderr with exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(f"{self.prog}: {message}")


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("brdfdiff")
    except metadata.PackageNotFoundError:
        return "0+source"


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every command of :data:`COMMANDS`."""
    parser = _Parser(
        prog="brdfdiff",
        description="Compare BRDFs from single optimized images (Havran, Filip, Myszkowski 2016).",
        epilog="Exit codes: 0 success, 1 a check failed, 2 bad input or usage, 3 internal error "
        "(a bug; traceback on stderr), 130 interrupted (Ctrl-C); serve exits 0 when stopped by "
        "SIGINT or SIGTERM.",
    )
    parser.add_argument("--version", action="version", version=f"brdfdiff {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def _log_progress_to_stderr(quiet: bool = False) -> None:
    """brdfdiff's INFO lines (first-use kernels, table builds, long phases:
    :mod:`brdfdiff.progress`) on stderr, ``brdfdiff: ...``: the command owns its process.
    On a terminal, the phases also draw a bar; in a pipe or a CI log, one line per phase.
    ``--quiet`` (where a command has it) keeps warnings only."""
    import logging

    logger = logging.getLogger("brdfdiff")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("brdfdiff: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.WARNING if quiet else logging.INFO)


def main(argv: list[str] | None = None) -> int:
    """Run the ``brdfdiff`` command line; returns the exit code.

    The command owns its process, so it sets what a library import does not: glibc's heap
    thresholds (:func:`brdfdiff.infra.allocator.tune_allocator`).  (brdfdiff's kernels
    cache in the user cache directory in every process, with no process-wide setting:
    :mod:`brdfdiff.infra.kernel_cache`.)
    """
    # deferred: start-up time of the command line
    from brdfdiff.infra.allocator import tune_allocator

    tune_allocator()  # before the first large buffer: image buffers stay in the heap
    parser = build_parser()
    interrupted = False
    try:
        args = parser.parse_args(argv)
        if args.command != "serve":  # serve configures logging itself (time-stamped lines)
            _log_progress_to_stderr(quiet=bool(getattr(args, "quiet", False)))
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"brdfdiff: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (InvalidInput, NotFound, OSError) as exc:  # the user's to fix: one line
        msg = str(exc) or exc.__class__.__name__
        if isinstance(exc, OSError) and exc.filename:
            msg = f"{exc.filename}: {exc.strerror}"
        print(f"brdfdiff: error: {msg.splitlines()[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # Ctrl-C: one line, the shell's status for SIGINT
        interrupted = True
    except Exception:  # a bug, never bad input: the traceback, and a status of its own
        import traceback

        traceback.print_exc(file=sys.stderr)
        print(f"brdfdiff: internal error (a bug in brdfdiff {_version()}: please report it "
              "with the traceback above)", file=sys.stderr)
        return EXIT_INTERNAL
    if interrupted:
        # the interrupted frames may hold a process pool in a reference cycle; collect it
        # now, so that its queues' semaphores are released before the interpreter exits
        # (else multiprocessing's resource tracker warns of leaked semaphores)
        import gc

        gc.collect()
        print("brdfdiff: interrupted", file=sys.stderr)
        return 130
