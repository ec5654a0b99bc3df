"""All-or-nothing writing of output files.

Commands that write several files (plots, images, reports) build them in a
temporary sibling directory and move them into place only when every file has
been written, so a failure leaves the target exactly as it was.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cabdyn.errors import ModelError


@contextmanager
def staged_directory(out: str | Path) -> Iterator[Path]:
    """Yield a scratch directory whose files land in ``out`` only on success.

    Files already in ``out`` with the same names are replaced; other files in
    ``out`` are left alone.  On an exception nothing in ``out`` changes.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ModelError(f"{out}: output path exists and is not a directory")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelError(f"{out}: cannot create the output directory ({exc.strerror})") from None
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=parent))
    try:
        yield stage
        out.mkdir(exist_ok=True)
        for item in sorted(stage.rglob("*")):
            target = out / item.relative_to(stage)
            if item.is_dir():
                target.mkdir(exist_ok=True)
            else:
                item.replace(target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def dump_json(data: Any) -> str:
    """JSON text with numpy scalars and arrays converted to plain numbers and lists."""
    return json.dumps(data, indent=2, default=_to_builtin, allow_nan=False)


def _to_builtin(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
