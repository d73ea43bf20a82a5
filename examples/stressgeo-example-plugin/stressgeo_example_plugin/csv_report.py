"""Reporter ``csv`` (``[output] formats = ["csv"]``): stress.csv, ψ and σ at the solution's
sample points, one row each. It shows a Reporter: ``write`` reads the run's result through
its public members and writes through the services layer's atomic write, so an interrupted
run leaves no half-written file."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from workbench import Reporter
from workbench.services.outputs import atomic_write_text


class CSVReporter(Reporter):
    name = "csv"
    description = "stress.csv: x, y, psi, sigma_xx, sigma_yy, sigma_xy at the sample points"

    def write(self, result, outdir: Path, params) -> list[Path]:
        if result.solution is None:
            return []
        m = result.solution.sample_mesh()
        table = np.column_stack([m.points[:, :2], m.psi, m.stress])
        text = io.StringIO()
        np.savetxt(text, table, delimiter=",", fmt="%.17g",
                   header="x,y,psi,sigma_xx,sigma_yy,sigma_xy", comments="")
        return [atomic_write_text(Path(outdir) / "stress.csv", text.getvalue())]
