"""FV16 with CalculiX ``ccx`` (element S4, consistent mass), one mesh size per process.

Writes the ``.inp`` deck in a scratch directory under the system temporary directory,
runs ``ccx`` on it (SPOOLES shift-invert with ARPACK, as built by Debian's
``calculix-ccx``) and reads the eigenvalues from the ``.dat`` file.  CalculiX expands
every S4 shell into a C3D8I brick internally, so it solves a larger system than the
6-DOF shell codes; ``ccx`` prints no per-phase timing, so its whole run is the solve.

Usage: ``python benchmarks/fv16_calculix.py --n 64``
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from fv16_common import NU, RHO, THICKNESS, E, Timer, clamped_nodes, emit, parse_args, plate_mesh

EIGEN_HEADER = "E I G E N V A L U E   O U T P U T"
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$")


def write_deck(path: Path, coords: np.ndarray, conn: np.ndarray, modes: int) -> None:
    """Write the FV16 frequency deck (1-based node and element numbers)."""
    nodes = "\n".join(
        f"{i + 1}, {x:.12g}, {y:.12g}, {z:.12g}" for i, (x, y, z) in enumerate(coords)
    )
    elems = "\n".join(f"{e + 1}, " + ", ".join(str(v + 1) for v in c) for e, c in enumerate(conn))
    fixed = clamped_nodes(coords) + 1
    nset = "\n".join(", ".join(str(v) for v in fixed[i : i + 16]) for i in range(0, fixed.size, 16))
    path.write_text(
        "*HEADING\nNAFEMS FV16 cantilevered thin square plate\n"
        f"*NODE\n{nodes}\n*ELEMENT, TYPE=S4, ELSET=PLATE\n{elems}\n"
        f"*NSET, NSET=CLAMPED\n{nset}\n"
        f"*MATERIAL, NAME=STEEL\n*ELASTIC\n{E:.12g}, {NU}\n*DENSITY\n{RHO}\n"
        f"*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n{THICKNESS}\n"
        "*BOUNDARY\nCLAMPED, 1, 6\n"
        f"*STEP\n*FREQUENCY\n{modes}\n*END STEP\n"
    )


def read_frequencies(dat: Path) -> np.ndarray:
    """Frequencies [Hz] from the eigenvalue table of a ccx ``.dat`` file."""
    text = dat.read_text()
    if EIGEN_HEADER not in text:
        raise RuntimeError(f"no eigenvalue table in {dat}")
    rows = []
    for line in text.split(EIGEN_HEADER, 1)[1].splitlines():
        match = ROW.match(line)
        if match:
            rows.append(float(match.group(4)))
        elif rows and line.strip():
            break
    return np.array(rows)


def main() -> None:
    args = parse_args(__doc__.splitlines()[0])
    ccx = shutil.which("ccx")
    if ccx is None:
        raise SystemExit("ccx not found: apt-get install calculix-ccx")
    timer = Timer()
    coords, conn = plate_mesh(args.n)
    with tempfile.TemporaryDirectory(prefix="fv16_ccx_") as tmp:
        deck = Path(tmp) / "fv16.inp"
        with timer.phase("deck"):
            write_deck(deck, coords, conn, args.modes)
        with timer.phase("solve"):
            run = subprocess.run(
                [ccx, "-i", "fv16"], cwd=tmp, capture_output=True, text=True, check=False
            )
        if run.returncode != 0 or "Job finished" not in run.stdout:
            raise SystemExit(f"ccx failed:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
        freqs = read_frequencies(Path(tmp) / "fv16.dat")
    emit("calculix", args.n, 6 * len(coords), freqs, timer, element="S4 (expanded to C3D8I)")


if __name__ == "__main__":
    main()
