"""Write the LIGGGHTS, YADE, MercuryDPM and VTK test files from the LAMMPS pour data.

    python tests/data/engines/make_engine_files.py

These cross-engine files are written from the last frame of tests/data/lammps-pour (the
grains with x < 30, their pair contacts and floor and side-wall contacts) in the layout each
engine's documentation and source give (cited in the importers' docstrings), so that every
importer can be compared with lammps-dump on the same grains. What LIGGGHTS and YADE write
themselves is in the sibling folders beside the inputs that wrote it (liggghts3d, yade3d;
liggghts2d and yade2d are run by the slow tests). Plain text processing only, independent
of stressgeo: the tests compare what each importer reads with what lammps-dump reads from
the LAMMPS files.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
POUR = HERE.parent / "lammps-pour"
XMAX = 30.0


def last_block(path: Path) -> tuple[list[str], list[list[str]]]:
    lines = path.read_text().splitlines()
    k = max(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS")
            or ln.startswith("ITEM: ENTRIES"))
    count = int(lines[k - 5])
    return lines[k].split()[2:], [ln.split() for ln in lines[k + 1:k + 1 + count]]


def frame() -> tuple[dict, list, list]:
    cols, rows = last_block(POUR / "pour.xyr")
    atoms = {int(r[0]): (float(r[2]), float(r[3]), float(r[4]), int(r[1])) for r in rows
             if float(r[2]) < XMAX}
    _, prs = last_block(POUR / "pour.pairs")
    pairs = []
    for r in prs:
        i, j = int(r[0]), int(r[1])
        fx, fy = float(r[3]) + float(r[6]), float(r[4]) + float(r[7])
        if i in atoms and j in atoms and (fx, fy) != (0.0, 0.0):
            pairs.append((i, j, fx, fy))
    wcols, wrows = last_block(POUR / "pour.walls")
    walls = []   # (atom, wall index 0 = x = 0, 1 = y = 0, fx, fy, cx, cy)
    for r in wrows:
        a = int(r[0])
        if a not in atoms:
            continue
        v = dict(zip(wcols, r, strict=True))
        for fix, w in (("xwalls", 0), ("ywalls", 1)):
            if float(v[f"f_{fix}[1]"]) != 0:
                walls.append((a, w, float(v[f"f_{fix}[2]"]), float(v[f"f_{fix}[3]"]),
                              float(v[f"f_{fix}[5]"]), float(v[f"f_{fix}[6]"])))
    return atoms, pairs, walls


def dump_header(step: int, n: int, what: str, cols: str) -> str:
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF {what}\n{n}\nITEM: BOX BOUNDS ff ff pp\n"
            f"0 {XMAX}\n0 50\n-0.5 0.5\nITEM: {what} {cols}\n")


def liggghts(atoms, pairs, walls) -> None:
    out = HERE / "liggghts"
    out.mkdir(exist_ok=True)
    cols = "id type x y z ix iy iz vx vy vz fx fy fz omegax omegay omegaz radius"
    with open(out / "pour.liggghts", "w") as fh:
        fh.write(dump_header(25000, len(atoms), "ATOMS", cols))
        for a, (x, y, r, t) in sorted(atoms.items()):
            fh.write(f"{a} {t} {x} {y} 0 0 0 0 0 0 0 0 0 0 0 0 0 {r}\n")
    # compute pair/gran/local default keywords: pos vel id force torque history(3) contactArea
    names = " ".join(f"c_pgl[{k}]" for k in range(1, 26))
    with open(out / "pairs.local", "w") as fh:
        fh.write(dump_header(25000, len(pairs), "ENTRIES", names))
        for i, j, fx, fy in pairs:
            (xi, yi, _, _), (xj, yj, _, _) = atoms[i], atoms[j]
            fh.write(f"{xi} {yi} 0 {xj} {yj} 0 0 0 0 0 0 0 {i} {j} 0 {fx} {fy} 0 0 0 0 "
                     "0.001 0 0 0.01\n")
    names = " ".join(f"c_wgl[{k}]" for k in range(1, 26))
    with open(out / "walls.local", "w") as fh:
        fh.write(dump_header(25000, len(walls), "ENTRIES", names))
        for a, w, fx, fy, cx, cy in walls:
            x, y, _, _ = atoms[a]
            fh.write(f"{cx} {cy} 0 {x} {y} 0 0 0 0 0 0 0 {w} {7 + a % 5} {a} {fx} {fy} 0 "
                     "0 0 0 0 0 0 0.01\n")
    # dump custom/vtk to a .vtk name: legacy VTK unstructured grid of vertex cells with point
    # data arrays (the .vtp form is PolyData, which meshio does not read)
    n = len(atoms)
    with open(out / "pour.vtk", "w") as fh:
        fh.write(f"# vtk DataFile Version 2.0\nLIGGGHTS dump custom/vtk\nASCII\n"
                 f"DATASET UNSTRUCTURED_GRID\nPOINTS {n} float\n")
        for _, (x, y, _, _) in sorted(atoms.items()):
            fh.write(f"{x} {y} 0\n")
        fh.write(f"CELLS {n} {2 * n}\n" + "".join(f"1 {k}\n" for k in range(n)))
        fh.write(f"CELL_TYPES {n}\n" + "1\n" * n)
        fh.write(f"POINT_DATA {len(atoms)}\nSCALARS radius float 1\nLOOKUP_TABLE default\n")
        for _, (_, _, r, _) in sorted(atoms.items()):
            fh.write(f"{r}\n")


def yade(atoms, pairs, walls) -> None:
    out = HERE / "yade"
    out.mkdir(exist_ok=True)
    # body ids: the two walls first (0 = side, 1 = floor), then the spheres (atom id + 1)
    with open(out / "spheres.txt", "w") as fh:
        fh.write("#format id_x_y_z_r_matId\n# LAMMPS pour frame 25000, x < 30\n")
        for a, (x, y, r, _) in sorted(atoms.items()):
            fh.write(f"{a + 1}\t{x}\t{y}\t0\t{r}\t0\n")
    with open(out / "interactions.txt", "w") as fh:
        fh.write("# id1 id2 fx fy fz cx cy cz\n")
        for i, j, fx, fy in pairs:
            fh.write(f"{i + 1} {j + 1} {fx} {fy} 0 0 0 0\n")
        for a, w, fx, fy, cx, cy in walls:   # the wall as id1: the force on it is -f
            fh.write(f"{w} {a + 1} {-fx} {-fy} 0 {cx} {cy} 0\n")
    # VTKRecorder spheres file: VTK XML UnstructuredGrid, vertex cells, "radii" point data
    pts = " ".join(f"{x} {y} 0" for _, (x, y, _, _) in sorted(atoms.items()))
    rad = " ".join(f"{r}" for _, (_, _, r, _) in sorted(atoms.items()))
    n = len(atoms)
    (out / "pour.spheres.25000.vtu").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" '
        'byte_order="LittleEndian">\n<UnstructuredGrid>\n'
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n<Points>\n'
        f'<DataArray type="Float64" NumberOfComponents="3" format="ascii">{pts}</DataArray>\n'
        '</Points>\n<Cells>\n'
        f'<DataArray type="Int64" Name="connectivity" format="ascii">'
        f'{" ".join(map(str, range(n)))}</DataArray>\n'
        f'<DataArray type="Int64" Name="offsets" format="ascii">'
        f'{" ".join(map(str, range(1, n + 1)))}</DataArray>\n'
        f'<DataArray type="UInt8" Name="types" format="ascii">{" ".join(["1"] * n)}'
        '</DataArray>\n</Cells>\n<PointData>\n'
        f'<DataArray type="Float64" Name="radii" format="ascii">{rad}</DataArray>\n'
        '</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n')


def mercury(atoms) -> None:
    out = HERE / "mercury"
    out.mkdir(exist_ok=True)
    order = sorted(atoms.items())
    # .data of an insertion run: the first time step holds no particle
    with open(out / "insertion.data", "w") as fh:
        fh.write(f"0 0 0 0 {XMAX} 50 \n")
        fh.write(f"{len(order)} 0.5 0 0 {XMAX} 50 \n")
        for _, (x, y, r, _) in order:
            fh.write(f"{x} {y} 0 0 {r} 0 0 0\n")
    # .restart (DPMBase::write): header lines, handlers, one particle per line
    with open(out / "pour.restart", "w") as fh:
        fh.write("restart_version 1.0 name pour\n")
        fh.write("dataFile name pour.data fileType ONE_FILE saveCount 100 counter 2 "
                 "nextSavedTimeStep 200\n")
        fh.write(f"xMin 0 xMax {XMAX} yMin 0 yMax 50 zMin -0.5 zMax 0.5\n")
        fh.write("timeStep 0.001 time 25 ntimeSteps 25000 timeMax 25\n")
        fh.write("systemDimensions 2 particleDimensions 2 gravity 0 -1 0\n")
        fh.write("Species 1\nLinearViscoelasticSpecies id 0 density 1 stiffness 4000 "
                 "dissipation 100\n")
        fh.write("Walls 0\nBoundaries 0\n")
        fh.write(f"Particles {len(order)}\n")
        for k, (_, (x, y, r, _)) in enumerate(order):
            fh.write(f"BaseParticle id {k} indSpecies 0 position {x} {y} 0 orientation 1 0 0 0 "
                     f"velocity 0 0 0 angularVelocity 0 0 0 force 0 0 0 torque 0 0 0 "
                     f"radius {r} invMass 1\n")
        fh.write("Interactions 0\n")


def main() -> None:
    atoms, pairs, walls = frame()
    liggghts(atoms, pairs, walls)
    yade(atoms, pairs, walls)
    mercury(atoms)


if __name__ == "__main__":
    main()
