"""Domains read from mesh files, polar-angle tractions and breakpoints found in the loads."""

import numpy as np
import pytest
from stressgeo_plugins.meshing.domain_files import MeshioDomainReader

from workbench import load_case, run_case
from workbench.continuum.boundary_data import ExpressionTraction, TractionBoundaryData
from workbench.errors import CaseError, LoadingError
from workbench.geometry.domain import rectangle

# every test here meshes with gmsh (and most solve with mfem)
pytestmark = pytest.mark.requires("mfem", "gmsh")


def square_msh(path, with_groups=True):
    import gmsh

    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    g = gmsh.model.geo
    p = [g.addPoint(x, y, 0, 0.25) for x, y in [(0, 0), (2, 0), (2, 1), (0, 1)]]
    lines = [g.addLine(p[k], p[(k + 1) % 4]) for k in range(4)]
    g.addPlaneSurface([g.addCurveLoop(lines)])
    g.synchronize()
    if with_groups:
        for name, line in zip(["floor", "east", "roof", "west"], lines, strict=True):
            gmsh.model.addPhysicalGroup(1, [line], name=name)
        gmsh.model.addPhysicalGroup(2, [1], name="block")
    gmsh.model.mesh.generate(2)
    gmsh.write(str(path))
    gmsh.finalize()
    return path


def test_msh_domain_has_the_file_parts_and_geometry(tmp_path):
    d = MeshioDomainReader().read(square_msh(tmp_path / "block.msh"))
    assert set(d.parts) == {"floor", "east", "roof", "west"}
    assert d.diameter == pytest.approx(np.sqrt(5))
    assert d.bbox == pytest.approx((0, 0, 2, 1))
    assert d.contains(np.array([[1.0, 0.5], [2.5, 0.5], [-0.1, 0.2]])).tolist() == [True, False,
                                                                                  False]
    # the outer loop runs counter-clockwise: the outward normal of the floor points down
    floor = next(p for p in d.pieces if p.part == "floor")
    assert floor.normal(np.array([0.5]))[0] == pytest.approx([0.0, -1.0])


def test_file_case_runs_with_tractions_on_named_parts(tmp_path):
    square_msh(tmp_path / "block.msh")
    case = {"domain": {"shape": "file", "file": "block.msh"},
            "fabric": {"estimator": "expression", "Fxx": 1.0, "Fxy": 0.2, "Fyy": 0.4},
            "loading": {"kind": "traction", "roof": {"ty": 2.0}, "floor": {"ty": -2.0}},
            "solver": {"backend": "mfem", "h": 0.25, "order": 3}}
    (tmp_path / "c.toml").write_text(
        '[domain]\nshape = "file"\nfile = "block.msh"\n'
        '[fabric]\nestimator = "expression"\nFxx = 1.0\nFxy = 0.2\nFyy = 0.4\n'
        '[loading]\nkind = "traction"\n[loading.roof]\nty = 2.0\n[loading.floor]\nty = -2.0\n'
        '[solver]\nbackend = "mfem"\nh = 0.25\norder = 3\n')
    res = run_case(tmp_path / "c.toml", write=False)
    assert res.ok, res.error
    q = res.solution.quadrature()
    np.testing.assert_allclose(q.stress, np.tile([0.0, 2.0, 0.0], (len(q.stress), 1)),
                               atol=1e-9)
    case["loading"] = {"kind": "traction", "top": {"ty": 1.0}}
    with pytest.raises(CaseError, match=r"unknown boundary part 'top'.*floor"):
        load_case({**case, "domain": {"shape": "file", "file": str(tmp_path / "block.msh")}})


def test_untagged_mesh_has_one_boundary_part(tmp_path):
    import meshio

    msh = square_msh(tmp_path / "plain.msh", with_groups=False)
    m = meshio.read(msh)
    tris = m.cells_dict["triangle"]
    meshio.write(tmp_path / "plain.vtu", meshio.Mesh(m.points, [("triangle", tris)]))
    d = MeshioDomainReader().read(tmp_path / "plain.vtu")
    assert d.parts == ["boundary"] and d.diameter == pytest.approx(np.sqrt(5))


def test_missing_domain_file_is_a_case_error(tmp_path):
    case = {"domain": {"shape": "file", "file": str(tmp_path / "none.msh")},
            "fabric": {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0},
            "loading": {"kind": "traction", "roof": {"ty": 1.0}},
            "solver": {"backend": "mfem", "h": 0.25}}
    with pytest.raises(CaseError, match=r"\[domain\] file: domain file .* does not exist"):
        load_case(case)


def test_theta_only_on_curved_parts():
    base = {"fabric": {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0},
            "solver": {"backend": "mfem", "h": 0.3}}
    ok = {**base, "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": 1.0},
          "loading": {"kind": "traction",
                      "boundary": {"tx": "cos(theta)", "ty": "sin(theta)"}}}
    load_case(ok)
    bad = {**base, "domain": {"shape": "rectangle", "bounds": [0.0, 0.0, 1.0, 1.0]},
           "loading": {"kind": "traction", "top": {"ty": "cos(theta)"}}}
    with pytest.raises(CaseError, match=r"\[loading.top\] ty: theta .* 'top' is straight"):
        load_case(bad)


def test_breakpoints_are_found_in_the_load():
    d = rectangle([-1, -1, 1, 0])
    top = next(p for p in d.pieces if p.part == "top")  # runs from x = 1 to x = -1
    t = ExpressionTraction(0, "heaviside(0.05 - abs(x - 0.1))*10")
    u = np.array(t.breakpoints(top))
    x = np.sort(top.point(u)[:, 0])
    # the patch edges, and the kink of abs at 0.1 (harmless: one more quadrature node)
    assert x == pytest.approx([0.05, 0.1, 0.15], abs=1e-13)


def test_narrow_patch_from_a_case_balances_exactly():
    """A patch of width 0.1 written with heaviside, balanced by a uniform reaction: the
    quadrature respects the patch edges, so the net force is round-off."""
    d = rectangle([-2, -2, 2, 0])
    loads = {"top": ExpressionTraction(0, "10*heaviside(0.05 - abs(x - 0.013))"),
             "bottom": ExpressionTraction(0, "-0.25")}
    # off centre by 0.013: the moment of the unit patch force is found to 6 digits
    with pytest.raises(LoadingError, match=r"\(Fx, Fy\) = \(0, 0\).* M = 0\.013 "):
        TractionBoundaryData(d, loads)
    case = {"domain": {"shape": "rectangle", "bounds": [-2.0, -2.0, 2.0, 0.0]},
            "fabric": {"estimator": "expression", "Fxx": 1.0, "Fyy": 1.0},
            "loading": {"kind": "traction", "top": {"ty": "10*heaviside(0.05 - abs(x))"},
                        "bottom": {"ty": "-0.25"}},
            "solver": {"backend": "fd", "h": 0.05}}
    res = run_case(load_case(case), write=False)
    assert res.ok, res.error
