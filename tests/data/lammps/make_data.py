"""Regenerate the LAMMPS test data: run in.pack2d with LAMMPS, then write the same packing as
tables with plain text processing (independent of stressgeo's importers).

    python tests/data/lammps/make_data.py [OUTDIR]     (default: this folder)

Needs LAMMPS (`pip install 'lammps[mpi]'`, which provides the `lmp` executable). Writes
pack2d.atoms (two frames), pack2d.contacts (local dump at the last frame), pack2d_grains.txt
(whitespace, "# x y r" header comment, one row per atom in id order: row k is atom id k + 1)
and pack2d_contacts.csv (i,j,fx,fy with the total force on i = normal + tangential part;
every other contact is written reversed, j,i with the force negated, as adjacency lists do).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def last_block(lines: list[str], item: str) -> tuple[list[str], list[str]]:
    """Column names and data lines of the last frame's `ITEM: <item>` section."""
    k = max(i for i, ln in enumerate(lines) if ln.startswith(f"ITEM: {item}"))
    count = int(lines[k - 5])     # the line after "ITEM: NUMBER OF ...", 5 above
    return lines[k].split()[2:], lines[k + 1:k + 1 + count]


def main(outdir: Path) -> None:
    lmp = shutil.which("lmp") or str(Path(sys.executable).with_name("lmp"))
    outdir.mkdir(parents=True, exist_ok=True)
    subprocess.run([lmp, "-in", str(HERE / "in.pack2d"), "-var", "outdir", str(outdir),
                    "-log", "none", "-screen", "none"], check=True, cwd=outdir)
    atoms = (outdir / "pack2d.atoms").read_text().splitlines()
    cols, rows = last_block(atoms, "ATOMS")
    table = sorted((r.split() for r in rows), key=lambda f: int(f[cols.index("id")]))
    ids = [int(f[cols.index("id")]) for f in table]
    assert ids == list(range(1, len(ids) + 1)), "atom ids are expected to be 1..N"
    with open(outdir / "pack2d_grains.txt", "w") as fh:
        fh.write("# x y r\n")
        for f in table:
            fh.write(f"{f[cols.index('x')]} {f[cols.index('y')]} {f[cols.index('radius')]}\n")
    local = (outdir / "pack2d.contacts").read_text().splitlines()
    cols, rows = last_block(local, "ENTRIES")
    with open(outdir / "pack2d_contacts.csv", "w") as fh:
        fh.write("i,j,fx,fy\n")
        for k, r in enumerate(rows):
            f = r.split()
            i, j = int(f[0]), int(f[1])
            fx = float(f[2]) + float(f[5])      # pair/local fx + p1
            fy = float(f[3]) + float(f[6])      # pair/local fy + p2
            if k % 2:
                i, j, fx, fy = j, i, -fx, -fy
            fh.write(f"{i},{j},{fx!r},{fy!r}\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
