"""The command-line dispatcher: exit statuses and messages, never a traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

from cabdyn.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("cabdyn ")


def test_unknown_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["fly"])
    assert exc.value.code == 2  # argparse's usage-error status
    assert "invalid choice" in capsys.readouterr().err


def test_model_error_exits_2_with_one_line(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    proc = subprocess.run(
        [sys.executable, "-m", "cabdyn", "lumped", "modes", str(missing)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"cabdyn: error: {missing}: model file not found"


def test_closed_stdout_pipe_is_quiet() -> None:
    # `cabdyn ... --json | head`: the reader has gone before cabdyn writes, so the
    # write fails with EPIPE whatever the output size.
    proc = subprocess.Popen(
        [sys.executable, "-m", "cabdyn", "lumped", "modes", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert "Traceback" not in err and "BrokenPipeError" not in err


def _console(body: str) -> subprocess.CompletedProcess:
    """Run ``console()`` in a fresh interpreter with ``cabdyn.cli.main`` replaced."""
    code = f"import atexit, sys\nimport cabdyn.cli as c\n{body}\nc.console()\n"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, timeout=60)


def test_console_ends_with_mains_status_after_every_exit_handler() -> None:
    # The command skips only the module teardown: handlers registered while it ran
    # still run (and print), buffered output is flushed, and the status is main's.
    proc = _console("def main():\n"
                    "    atexit.register(lambda: print('handler ran', file=sys.stderr))\n"
                    "    sys.stdout.write('x' * 200000)\n"
                    "    return 3\n"
                    "c.main = main")
    assert proc.returncode == 3
    assert proc.stdout == "x" * 200000  # larger than any pipe buffer: all of it arrives
    assert proc.stderr == "handler ran\n"


def test_console_output_that_cannot_be_written_is_not_a_success() -> None:
    # The last part of stdout is written by the exit handler's flush: on a full disk it
    # fails, and the command must then say so and not end with 0 (Python's own: 120).
    proc = _console("import io\n"
                    "class Full(io.TextIOBase):\n"
                    "    def writable(self): return True\n"
                    "    def write(self, s): return len(s)\n"
                    "    def flush(self): raise OSError(28, 'No space left on device')\n"
                    "c.main = lambda: (setattr(sys, 'stdout', Full()), 0)[1]")
    assert proc.returncode == 120
    assert proc.stderr == ("cabdyn: error: the output could not be written: "
                           "No space left on device\n")


def test_console_keeps_argparse_and_uncaught_error_statuses() -> None:
    usage = _console("c.main = lambda: c.build_parser().parse_args(['fly'])")
    assert usage.returncode == 2 and "invalid choice" in usage.stderr
    version = _console("c.main = lambda: c.build_parser().parse_args(['--version'])")
    assert version.returncode == 0 and version.stdout.startswith("cabdyn ")
    bug = _console("c.main = lambda: 1 / 0")  # a bug, not a user mistake: Python's status
    assert bug.returncode == 1 and "ZeroDivisionError" in bug.stderr


def test_solver_failures_are_one_line_messages(monkeypatch, capsys):
    # a solver that runs out of memory or fails internally is not a traceback either
    from cabdyn import cli_lumped
    from cabdyn.cli import main
    from cabdyn.core.errors import SolverError, SolverMemoryError

    for error, text in ((SolverMemoryError("PARDISO error -2"), "out of memory"),
                        (SolverError("PARDISO error -3"), "the solver failed")):
        def fail(*_args, error=error, **_kw):
            raise error

        monkeypatch.setattr(cli_lumped, "load", fail)
        assert main(["lumped", "modes"]) == 1
        err = capsys.readouterr().err
        assert err.startswith("cabdyn: error: ") and text in err and "Traceback" not in err


def test_missing_required_option_shows_a_working_example(capsys):
    # every example parses as given (so it cannot rot), and a missing option prints it
    import pytest as _pytest

    from cabdyn.cli import EXAMPLES, build_parser, main

    parser = build_parser()
    for prog, example in EXAMPLES.items():
        assert example.startswith(prog + " ")
        parser.parse_args(example.split()[1:])
    with _pytest.raises(SystemExit) as exit_info:
        main(["render"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "required: --out" in err and "example: cabdyn render --out images" in err
