"""Domain reader ``outline`` (files ending ``.outline``): a polygon given as one vertex
``x y`` per line, counter-clockwise, ``#`` starting a comment. It shows a DomainReader: the
file endings it takes, a :class:`workbench.geometry.domain.Domain` from the public geometry
layer, and an error naming the file, the line and what was expected."""

from __future__ import annotations

from pathlib import Path

from workbench import DomainReader
from workbench.errors import CaseError
from workbench.geometry.domain import Domain, polygon, polygon_area


class OutlineReader(DomainReader):
    name = "outline"
    description = "a polygon from a text file of x y vertices, one per line (example)"
    suffixes = (".outline",)

    def read(self, path: Path) -> Domain:
        vertices = []
        for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
            text = line.split("#", 1)[0].split()
            if not text:
                continue
            try:
                x, y = (float(v) for v in text)
            except ValueError:
                raise CaseError(f"{path}: line {number}: expected two numbers 'x y', got "
                                f"{line.strip()!r}", key="domain.file") from None
            vertices.append((x, y))
        if len(vertices) < 3 or not polygon_area(vertices) > 0:
            raise CaseError(f"{path}: expected at least 3 vertices, counter-clockwise, "
                            f"enclosing an area; got {len(vertices)}", key="domain.file")
        return polygon(vertices)
