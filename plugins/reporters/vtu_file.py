"""A VTK XML unstructured-grid file (.vtu) of triangles and quads with point data.

Written here rather than with meshio because importing meshio loads every one of its formats
and its command line (rich included): 40 ms of a 0.6 s run, for one file layout. The layout is
VTK's XML format with inline base64 "binary" arrays, each a UInt64 byte count followed by the
little-endian values, as meshio's own uncompressed writer lays it out; meshio reads it back
(tests/outputs/test_vtu_file.py).
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

#: VTK cell type numbers
VTK_CELL = {"triangle": 5, "quad": 9}
_TYPES = {np.dtype("<f8"): "Float64", np.dtype("<i8"): "Int64", np.dtype("u1"): "UInt8"}


def _array(name: str, values: np.ndarray, components: int | None = None) -> str:
    data = np.ascontiguousarray(values)
    raw = data.tobytes()
    text = base64.b64encode(np.array(len(raw), dtype="<u8").tobytes() + raw).decode("ascii")
    comp = f' NumberOfComponents="{components}"' if components else ""
    return (f'<DataArray type="{_TYPES[data.dtype]}" Name="{name}"{comp} format="binary">'
            f"{text}</DataArray>\n")


def write_vtu(path: str | Path, points: np.ndarray, cells: list[tuple[str, np.ndarray]],
              point_data: dict[str, np.ndarray]) -> None:
    """Write points (N, 2 or 3), cells [(kind, (M, k) vertex indices)] with kind "triangle"
    or "quad", and scalar point data (N,) each."""
    pts = np.asarray(points, dtype="<f8")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    conn = [np.asarray(c, dtype="<i8") for _, c in cells]
    sizes = np.concatenate([np.full(len(c), c.shape[1], dtype="<i8") for c in conn]) \
        if conn else np.zeros(0, dtype="<i8")
    types = np.concatenate([np.full(len(c), VTK_CELL[kind], dtype="u1")
                            for (kind, _), c in zip(cells, conn, strict=True)]) \
        if conn else np.zeros(0, dtype="u1")
    flat = np.concatenate([c.ravel() for c in conn]) if conn else np.zeros(0, dtype="<i8")
    parts = ['<?xml version="1.0"?>\n',
             '<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian" '
             'header_type="UInt64">\n<UnstructuredGrid>\n',
             f'<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(types)}">\n<Points>\n',
             _array("Points", pts, 3), "</Points>\n<Cells>\n",
             _array("connectivity", flat), _array("offsets", np.cumsum(sizes, dtype="<i8")),
             _array("types", types), "</Cells>\n<PointData>\n"]
    for name, values in point_data.items():
        v = np.asarray(values, dtype="<f8")
        if v.shape != (len(pts),):
            raise ValueError(f"point data {name!r} has shape {v.shape}, expected ({len(pts)},)")
        parts.append(_array(name, v))
    parts.append("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    Path(path).write_text("".join(parts), encoding="ascii")
