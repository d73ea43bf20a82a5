"""solution.vtu as VTK lays it out: read back by meshio (an independent reader) to the same
numbers, and each inline array a byte count followed by exactly that many bytes."""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
from stressgeo_plugins.reporters.vtu_file import write_vtu


def _mesh():
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(7, 2))
    cells = [("triangle", np.array([[0, 1, 2], [2, 3, 4]])),
             ("quad", np.array([[1, 2, 5, 6], [0, 3, 4, 6], [6, 5, 4, 3]]))]
    data = {"psi": rng.normal(size=7), "sigma_xx": np.arange(7.0) * 1e-300,
            "Fxy": np.array([np.pi, -0.0, 1e300, -1e-10, 2.0, 3.0, 4.0])}
    return pts, cells, data


def test_meshio_reads_back_the_same_points_cells_and_data(tmp_path):
    pts, cells, data = _mesh()
    write_vtu(tmp_path / "m.vtu", pts, cells, data)
    m = meshio.read(tmp_path / "m.vtu")
    np.testing.assert_array_equal(m.points[:, :2], pts)
    np.testing.assert_array_equal(m.points[:, 2], 0.0)
    assert [(c.type, c.data.tolist()) for c in m.cells] == [(k, c.tolist()) for k, c in cells]
    assert list(m.point_data) == list(data)
    for k, v in data.items():
        np.testing.assert_array_equal(m.point_data[k], v)


def test_each_array_is_a_byte_count_then_the_bytes(tmp_path):
    pts, cells, data = _mesh()
    write_vtu(tmp_path / "m.vtu", pts, cells, data)
    root = ET.parse(tmp_path / "m.vtu").getroot()
    assert root.get("type") == "UnstructuredGrid" and root.get("header_type") == "UInt64"
    piece = root.find("UnstructuredGrid/Piece")
    assert (piece.get("NumberOfPoints"), piece.get("NumberOfCells")) == ("7", "5")
    size = {"Float64": 8, "Int64": 8, "UInt8": 1}
    arrays = {a.get("Name"): a for a in root.iter("DataArray")}
    for name, count in [("Points", 21), ("connectivity", 18), ("offsets", 5), ("types", 5),
                        ("psi", 7)]:
        raw = base64.b64decode(arrays[name].text)
        n = int(np.frombuffer(raw[:8], dtype="<u8")[0])
        assert n == len(raw) - 8 == count * size[arrays[name].get("type")]
    offsets = np.frombuffer(base64.b64decode(arrays["offsets"].text)[8:], dtype="<i8")
    types = np.frombuffer(base64.b64decode(arrays["types"].text)[8:], dtype="u1")
    assert offsets.tolist() == [3, 6, 10, 14, 18] and types.tolist() == [5, 5, 9, 9, 9]


def test_point_data_of_the_wrong_length_is_refused(tmp_path):
    pts, cells, _ = _mesh()
    with pytest.raises(ValueError, match="point data 'psi' has shape"):
        write_vtu(tmp_path / "m.vtu", pts, cells, {"psi": np.zeros(6)})
