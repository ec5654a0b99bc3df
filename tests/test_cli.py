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
    # `cabdyn lumped modes --json | head -c 1`: the reader closes the pipe early.
    cmd = f"{sys.executable} -m cabdyn lumped modes --json | head -c 1 >/dev/null"
    proc = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True)
    assert "Traceback" not in proc.stderr
