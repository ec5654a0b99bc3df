"""cabdyn against CalculiX on the generated BR-400 cab refined towards 1 M DOF.

For each generated cab (``python -m cabdyn.meshes.generate_br400 --element-size H --out
DIR``, or an existing ``DIR/cab.toml`` given with ``--models``), each a fresh process under
``/usr/bin/time -v`` (:func:`bigcab.timed_process`: wall, CPU, peak RSS of the process tree,
load average before and after):

1. ``cabdyn fem modes CAB.toml --json``: the model's ``[modes] count`` modes;
2. ``cabdyn fem export CAB.toml --format ccx --out cab.inp``: the deck CalculiX 2.20 runs
   (``*FREQUENCY`` with the same mode count);
3. ``ccx -i cab`` (Debian ``calculix-ccx``, a peer of the benchmark, never a dependency of
   cabdyn) under ``timeout``, both cores (``OMP_NUM_THREADS``,
   ``CCX_NPROC_EQUATION_SOLVER``); its frequencies from the ``.dat`` file and its system
   size (equations, non-zeros) from its log.

CalculiX expands every S4 shell into a C3D8I brick one element thick and every beam into
bricks (B32R: C3D20R), so its system is several times larger than cabdyn's and its shells
are much stiffer on coarse meshes (``results/calculix_box.md``).

    python benchmarks/calculix_cab.py --models /tmp/work/h0.1/cab.toml ... \\
        --json benchmarks/results/calculix_cab.json

The machine is shared: the load average goes with every timing.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bigcab import _ccx_frequencies, machine, timed_process, versions  # noqa: E402


def ccx_size(log: str) -> dict:
    """Number of equations and non-zeros of CalculiX's system (from its stdout)."""
    found = {}
    for key, pattern in (("equations", r"number of equations\s*\n\s*(\d+)"),
                         ("nonzeros", r"number of nonzero lower triangular matrix elements"
                                      r"\s*\n\s*(\d+)")):
        m = re.search(pattern, log)
        if m:
            found[key] = int(m.group(1))
    return found


def run_one(model: Path, work: Path, limit: float, timeout_s: int, n_freq: int,
            cabdyn_modes: bool = True) -> dict:
    """cabdyn fem modes (unless ``cabdyn_modes`` is false), the ccx export and ccx on one
    model file."""
    cabdyn = [sys.executable, "-m", "cabdyn"]
    rec: dict = {"model": str(model)}
    if cabdyn_modes:
        r = timed_process([*cabdyn, "fem", "modes", str(model), "--json"], limit)
        if r["returncode"] == 0:
            data = json.loads(r["stdout"])
            rec["dof"] = data["ndof_total"]
            rec["mode_count"] = len(data["frequencies_hz"])
            r["frequencies_hz"] = data["frequencies_hz"][:n_freq]
        for k in ("stamps", "stdout"):
            r.pop(k)
        rec["cabdyn_modes"] = r
        print(json.dumps(r), flush=True)
    folder = work / model.parent.name
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    deck = folder / "cab.inp"
    r = timed_process([*cabdyn, "fem", "export", str(model), "--format", "ccx", "--out",
                       str(deck)], limit)
    r["deck_mib"] = round(deck.stat().st_size / 2**20, 1) if deck.exists() else None
    for k in ("stamps", "stdout"):
        r.pop(k)
    rec["export"] = r
    print(json.dumps(r), flush=True)
    ccx = shutil.which("ccx")
    if ccx is None:
        rec["ccx"] = {"skipped": "ccx not found (apt-get install calculix-ccx)"}
        return rec
    if r["returncode"] != 0:
        rec["ccx"] = {"skipped": "the export failed"}
        return rec
    cores = str(os.cpu_count())
    env = dict(os.environ, OMP_NUM_THREADS=cores, CCX_NPROC_EQUATION_SOLVER=cores)
    c = timed_process(["timeout", str(timeout_s), ccx, "-i", deck.stem], limit, env=env,
                      cwd=folder)
    c["timed_out"] = c["returncode"] == 124
    c.update(ccx_size(c["stdout"]))
    dat = deck.with_suffix(".dat")
    if dat.exists():
        c["frequencies_hz"] = _ccx_frequencies(dat.read_text(), n_freq)
    c["stdout_tail"] = c["stdout"].strip().splitlines()[-8:]
    for k in ("stamps", "stdout"):
        c.pop(k)
    rec["ccx"] = c
    print(json.dumps(c), flush=True)
    for p in folder.iterdir():  # the deck and ccx's result files are large: not kept
        p.unlink()
    folder.rmdir()
    return rec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, nargs="+", required=True,
                        help="generated cab model files (cab.toml)")
    parser.add_argument("--work", type=Path, default=Path("/tmp/calculix_cab"),
                        help="scratch directory for the decks")
    parser.add_argument("--limit-gb", type=float, default=20.0,
                        help="kill a run whose process tree passes this RSS [GB]")
    parser.add_argument("--timeout", type=int, default=1200, help="ccx time limit [s]")
    parser.add_argument("--frequencies", type=int, default=30,
                        help="frequencies recorded per run")
    parser.add_argument("--ccx-only", action="store_true",
                        help="only the export and ccx (cabdyn fem modes already recorded)")
    parser.add_argument("--label", default="")
    parser.add_argument("--json", type=Path, help="append the record to this JSON list")
    args = parser.parse_args()
    record = {"label": args.label, "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": machine(), "versions": versions(), "runs": []}
    for model in args.models:
        record["runs"].append(run_one(model, args.work, args.limit_gb * 1e9, args.timeout,
                                      args.frequencies, not args.ccx_only))
    record = json.loads(json.dumps(record).replace(sys.executable, "python"))
    if args.json:
        old = json.loads(args.json.read_text()) if args.json.exists() else []
        args.json.write_text(json.dumps([*old, record], indent=1) + "\n")


if __name__ == "__main__":
    main()
