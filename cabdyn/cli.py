"""The ``cabdyn`` command line.

Each command group lives in its own module (``cabdyn.cli_<group>``) exposing
``register(subparsers)``; this module only dispatches and turns a
:class:`~cabdyn.core.errors.ModelError` into a one-line message and exit status 2.
Heavy imports happen inside the command handlers, so ``cabdyn --help`` is fast.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
from collections.abc import Sequence

from cabdyn import __version__
from cabdyn.core.errors import ModelError, SolverError

#: Modules that add command groups; each defines ``register(subparsers)``.
COMMAND_MODULES: tuple[str, ...] = (
    "cabdyn.cli_lumped",
    "cabdyn.cli_fem",
    "cabdyn.cli_xcheck",
    "cabdyn.cli_signal",
    "cabdyn.cli_response",
    "cabdyn.cli_reduce",
)


#: A working example per command with required options, shown when one is missing.
EXAMPLES = {
    "cabdyn render": "cabdyn render --out images",
    "cabdyn run": "cabdyn run --out results",
    "cabdyn reduce": "cabdyn reduce meshes/br400/cab.toml --method craig-bampton "
                     "--masters mounts --modes 30 --out cab_cb.npz",
    "cabdyn lumped sweep": "cabdyn lumped sweep --set mounts.rear.stiffness_scale=1,1.25",
    "cabdyn lumped identify": "cabdyn lumped identify trial.toml --fit "
                              "mounts.front.stiffness_scale --fit mounts.rear.stiffness_scale",
    "cabdyn fem study": "cabdyn fem study meshes/br400/cab.toml --vary "
                        "mounts.*.stiffness_scale=normal:1:0.15 --samples 20",
    "cabdyn fem export": "cabdyn fem export meshes/br400/cab.toml --format bdf --out cab.bdf",
    "cabdyn lumped export": "cabdyn lumped export --out cab_lumped.bdf",
    "cabdyn lumped simulate": "cabdyn lumped simulate --duration 60 --seed 1",
}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose 'required' errors end with a working example."""

    def error(self, message: str):  # type: ignore[override]
        example = EXAMPLES.get(self.prog)
        if example and "required" in message:
            message = f"{message}\nexample: {example}"
        super().error(message)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered command."""
    parser = _Parser(
        prog="cabdyn",
        description="Analysis and selection of vehicle cab suspensions.",
    )
    parser.add_argument("--version", action="version", version=f"cabdyn {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ModelError as exc:
        print(f"cabdyn: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError as exc:  # a solver's (SolverMemoryError) or numpy's allocation
        detail = f" ({exc})" if str(exc) else ""
        print(f"cabdyn: error: out of memory{detail}; a smaller model, fewer modes or a "
              "machine with more memory is needed", file=sys.stderr)
        return 1
    except SolverError as exc:
        print(f"cabdyn: error: the solver failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("cabdyn: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (``cabdyn ... --json | head``): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except OSError as exc:
        # The file system refused a read or write (permissions, disk full, ...).
        name = f"{exc.filename}: " if exc.filename else ""
        print(f"cabdyn: error: {name}{exc.strerror or exc}", file=sys.stderr)
        return 2


_EXIT_STATUS = [1]  # what the process ends with: 1 unless main returns or exits


def _end_without_teardown() -> None:
    """The last exit handler: flush the standard streams and end the process.

    It runs after the interpreter has joined its threads and run every other exit
    handler; what it skips is only the teardown of the loaded modules (0.2-0.3 s with
    scipy and matplotlib loaded, measured), which a finished command does not need.
    Output that cannot be written (a full disk) makes a successful status 120, as
    Python's own exit does, with one line on stderr; a reader that has gone (a closed
    pipe) makes it 1, quietly, as :func:`main` does.
    """
    status = _EXIT_STATUS[0]
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        status = status or 1
    except (OSError, ValueError) as exc:
        status = status or 120
        try:
            print(f"cabdyn: error: the output could not be written: "
                  f"{getattr(exc, 'strerror', None) or exc}", file=sys.stderr)
        except (OSError, ValueError):
            pass
    try:
        sys.stderr.flush()
    except (OSError, ValueError):  # nowhere left to say anything
        pass
    os._exit(status)


def console() -> None:
    """The ``cabdyn`` command (console script and ``python -m cabdyn``): :func:`main`,
    ending with its status without the interpreter's module teardown."""
    atexit.register(_end_without_teardown)  # registered first, so it runs last
    try:
        _EXIT_STATUS[0] = main()
    except SystemExit as exc:  # argparse: usage errors, --help, --version
        code = exc.code
        _EXIT_STATUS[0] = code if isinstance(code, int) else 0 if code is None else 1
        raise
    sys.exit(_EXIT_STATUS[0])


if __name__ == "__main__":  # pragma: no cover
    console()
