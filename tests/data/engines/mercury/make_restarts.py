"""Write the MercuryDPM restart files of the tests in the layout MercuryDPM's Kernel writes.

The layout is ``DPMBase::write`` (MercuryDPM Kernel/DPMBase.cc): a first line ``MercuryDPM
<version> name <name> ...``, the output-file settings, ``xMin .. zMax ..``, ``timeStep ..``,
``systemDimensions ..``, then the handlers ``Species``, ``Walls``, ``Boundaries``,
``Particles`` and ``Interactions``, one object per line: ``InfiniteWall::write`` (through
``BaseInteractable::write``: ``id indSpecies position orientation velocity angularVelocity
force torque``; the outward normal is the orientation quaternion's rotation of (1, 0, 0)),
``LeesEdwardsBoundary::write`` (``left right down up shift vel``), ``BaseParticle::write``
(``... radius invMass``) and ``BaseInteraction::write`` (``particleIds P I`` or
``particleWallIds P W``, ``timeStamp``, ``contactPoint``, ``force`` on P, ``torque``, then the
species' own history, here ``slidingSpring``).

* ``square25.restart``: 25 disks of radius 1/2 in a 5 x 5 square column stack on the floor of
  a 5 x 5 box (four InfiniteWalls), under gravity g = 1 with mass 1 each: the contact below
  the k-th row from the top carries k, the floor 5 per column; overlaps F / stiffness.
* ``lees_edwards233.restart``: a jammed cell of 233 disks (``in.cell``, run with LAMMPS:
  ``lmp -in in.cell``), its contacts with LAMMPS' forces, in a LeesEdwardsBoundary cell
  15 x 15 whose shift (60 = 4 widths) leaves no offset at the time written.

Run: ``python make_restarts.py`` (needs ``lmp`` of the dem extra for the second file).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STIFFNESS = 20000.0


def header(name: str, box: tuple, steps: int, dt: float, gravity: tuple) -> list[str]:
    x0, x1, y0, y1, z0, z1 = box
    files = [f"{f} fileType ONE_FILE saveCount 100 counter 1 lastSavedTimeStep {steps}"
             for f in ("dataFile   ", "fStatFile  ", "eneFile    ", "restartFile")]
    return [f"MercuryDPM 0.14 name {name} revision 0 repository none", *files,
            "statFile    fileType ONE_FILE saveCount 100 counter 0",
            "interactionFile fileType NO_FILE saveCount 0 counter 0",
            f"xMin {x0:g} xMax {x1:g} yMin {y0:g} yMax {y1:g} zMin {z0:g} zMax {z1:g}",
            f"timeStep {dt:g} time {dt * steps:.10g} ntimeSteps {steps} timeMax {dt * steps:g}",
            f"systemDimensions 2 particleDimensions 2 gravity {gravity[0]:g} {gravity[1]:g} 0 "
            "writeVTK 0 NO_FILE NO_FILE random  0 1103515245 12345 1073741824 607 273 784607267",
            "Species 1",
            f"LinearViscoelasticSlidingFrictionSpecies id 0 density 1.27323954473516 stiffness "
            f"{STIFFNESS:g} dissipation 0 slidingStiffness 0 slidingDissipation 0 "
            "slidingFrictionCoefficient 0.5 slidingFrictionCoefficientStatic 0.5"]


def wall(k: int, point: tuple, angle: float) -> str:
    """An InfiniteWall through point whose outward normal is at angle (radians) in x-y."""
    q = (np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2))
    return (f"InfiniteWall id {k} indSpecies 0 position {point[0]:.10g} {point[1]:.10g} 0 "
            f"orientation {q[0]:.15g} {q[1]:.15g} {q[2]:.15g} {q[3]:.15g} velocity 0 0 0 "
            "angularVelocity 0 0 0 force 0 0 0 torque 0 0 0")


def particle(k: int, x: float, y: float, r: float, inv_mass: float) -> str:
    return (f"BaseParticle id {k} indSpecies 0 position {x:.10g} {y:.10g} 0 orientation 1 0 0 0 "
            "velocity 0 0 0 angularVelocity 0 0 0 force 0 0 0 torque 0 0 0 "
            f"radius {r:.10g} invMass {inv_mass:.10g}")


def interaction(kind: str, p: int, i: int, step: int, cp, f) -> str:
    return (f"LinearViscoelasticSlidingFrictionInteraction {kind} {p} {i} timeStamp {step} "
            f"contactPoint {cp[0]:.10g} {cp[1]:.10g} 0 force {f[0]:.10g} {f[1]:.10g} 0 "
            "torque 0 0 0 slidingSpring 0 0 0")


def square25() -> str:
    r, n, steps = 0.5, 5, 5000
    lines = header("Square25", (0, 5, 0, 5, -0.5, 0.5), steps, 2e-4, (0, -1))
    lines += ["Walls 4", wall(0, (0, 0), np.pi), wall(1, (5, 0), 0.0),
              wall(2, (0, 0), -np.pi / 2), wall(3, (0, 5), np.pi / 2), "Boundaries 0",
              f"Particles {n * n}"]
    ys = [r - n / STIFFNESS]                       # the floor carries the whole column
    for k in range(n - 1):                         # contact above row k carries n-1-k
        ys.append(ys[-1] + 2 * r - (n - 1 - k) / STIFFNESS)
    for c in range(n):
        for k in range(n):
            lines.append(particle(n * c + k, r + 2 * r * c, ys[k], r, 1.0))
    inter = []
    for c in range(n):
        x = r + 2 * r * c
        d = n / STIFFNESS
        inter.append(interaction("particleWallIds", n * c, 2, steps, (x, ys[0] - r + d / 2),
                                 (0.0, float(n))))
        for k in range(n - 1):
            f = n - 1 - k
            d = f / STIFFNESS
            inter.append(interaction("particleIds", n * c + k, n * c + k + 1, steps,
                                     (x, ys[k] + r - d / 2), (0.0, -float(f))))
    return "\n".join(lines + [f"Interactions {len(inter)}", *inter]) + "\n"


def lees_edwards233(workdir: Path) -> str:
    lmp = shutil.which("lmp") or str(Path(sys.executable).with_name("lmp"))
    shutil.copy(HERE / "in.cell", workdir)
    subprocess.run([lmp, "-in", "in.cell", "-log", "none", "-screen", "none"], cwd=workdir,
                   check=True)
    a = np.loadtxt(workdir / "cell.atoms", skiprows=9)
    p = np.loadtxt(workdir / "cell.pairs", skiprows=9)
    a = a[np.argsort(a[:, 0])]
    ids = a[:, 0].astype(int)
    pos = {int(v): k for k, v in enumerate(ids)}
    L, steps = 15.0, 4000
    lines = header("LeesEdwards233", (0, L, 0, L, 0, 1), steps, 1e-3, (0, 0))
    lines += ["Walls 0", "Boundaries 1",
              f"LeesEdwardsBoundary id 0 left 0 right {L:g} down 0 up {L:g} shift "
              f"{4 * L:.10g} vel {L:g}", f"Particles {len(a)}"]
    for k, (_, x, y, r) in enumerate(a):
        lines.append(particle(k, x, y, r, 1 / (np.pi * r * r)))
    inter = []
    for row in p:
        i, j = pos[int(row[0])], pos[int(row[1])]
        f = np.array([row[3] + row[6], row[4] + row[7]])       # force on atom patom1
        if not np.hypot(*f) > 0:
            continue
        d = a[j, 1:3] - a[i, 1:3]
        d -= L * np.round(d / L)
        dist = np.hypot(*d)
        ri, rj = a[i, 3], a[j, 3]
        cp = a[i, 1:3] + d / dist * (ri - (ri + rj - dist) / 2)
        inter.append(interaction("particleIds", i, j, steps + 1, cp, f))
    return "\n".join(lines + [f"Interactions {len(inter)}", *inter]) + "\n"


if __name__ == "__main__":
    (HERE / "square25.restart").write_text(square25())
    with tempfile.TemporaryDirectory() as tmp:
        (HERE / "lees_edwards233.restart").write_text(lees_edwards233(Path(tmp)))
