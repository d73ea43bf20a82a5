"""Reporter ``vtu``: solution.vtu (VTK's XML format, read by ParaView and meshio) with ψ, σ
and F as point data.

Without a solve (verdict-only cases) the fabric alone is written on the verdict's sample grid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench import Reporter, hookimpl
from workbench.continuum.verdict import sample_points
from workbench.services.outputs import atomic_write


def _grid_mesh(result):
    """Quads of the verdict sample grid whose four corners are all inside the domain."""
    domain = result.domain
    x0, y0, x1, y1 = domain.bbox
    _, (nx, ny) = sample_points(domain, result.case.model.verdict.grid_points)
    xs, ys = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    idx = np.arange(len(pts)).reshape(nx + 1, ny + 1)
    quads = np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                      idx[:-1, 1:].ravel()], axis=1)
    inside = domain.contains(pts)
    quads = quads[inside[quads].all(axis=1)]
    return pts, [("quad", quads)]


class VTUReporter(Reporter):
    name = "vtu"
    description = "solution.vtu: psi, sigma_xx, sigma_yy, sigma_xy, Fxx, Fxy, Fyy (point data)"

    def write(self, result, outdir: Path, params) -> list[Path]:
        import meshio

        data: dict[str, np.ndarray] = {}
        if result.solution is not None:
            m = result.solution.sample_mesh()
            pts, cells = m.points, m.cells
            data["psi"] = m.psi
            for k, c in enumerate(("xx", "yy", "xy")):
                data[f"sigma_{c}"] = m.stress[:, k]
        else:
            pts, cells = _grid_mesh(result)
        if result.fabric is not None:
            data.update(result.fabric.evaluate(pts).components)
        pts3 = np.column_stack([pts, np.zeros(len(pts))])
        mesh = meshio.Mesh(pts3, cells, point_data=data)
        path = Path(outdir) / "solution.vtu"
        return [atomic_write(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))]


@hookimpl
def stressgeo_reporters():
    return [VTUReporter]
