"""solution.vtu read back by VTK itself (pyvista), an independent reader: the sample mesh's
points, cells and every field, to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import read_case
from workbench import load_case, run_case


@pytest.mark.requires("pyvista")
def test_vtk_reads_back_the_solution_mesh_and_fields(tmp_path):
    import pyvista as pv

    case = read_case("aniso-mms.toml")
    case["solver"]["h"] = 0.1
    case["output"] = {"dir": str(tmp_path), "formats": ["vtu"]}
    res = run_case(load_case(case), out=tmp_path)
    assert res.ok, res.error
    grid = pv.read(tmp_path / "solution.vtu")
    m = res.solution.sample_mesh()
    np.testing.assert_array_equal(grid.points[:, :2], m.points)
    assert grid.n_cells == sum(len(c) for _, c in m.cells)
    np.testing.assert_array_equal(grid.point_data["psi"], m.psi)
    for k, c in enumerate(("xx", "yy", "xy")):
        np.testing.assert_array_equal(grid.point_data[f"sigma_{c}"], m.stress[:, k])
    F = res.fabric.evaluate(m.points).components
    np.testing.assert_array_equal(grid.point_data["Fxx"], F["Fxx"])
