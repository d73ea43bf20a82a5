"""Packing source ``auto``: the importer that recognises the file's content.

Every installed packing source is asked ``can_open(path)``; each sniffs the first lines (or
bytes) of the file, not only its extension. Specific formats (LAMMPS dumps, MercuryDPM files,
VTK point clouds) win over catch-all ones (a source with ``generic = True``, such as
``table``, which recognises any consistent numeric table): the generic ones are used only when
no specific one recognises the file. When none or several recognise it, a PackingError names
the file and lists every importer tried and which said yes.

The chosen importer gets the file as its main file parameter (its ``file_key``: ``atoms``,
``data``, ``grains``, ``file``), ``contacts`` as its contact-file parameter (``contacts_key``;
both declared by the FileImporter capability), and ``options`` as its other parameters,
validated by its own schema::

    [packing]
    source = "auto"
    file = "pack.atoms"
    contacts = "pack.contacts"
    options = { frame = 0, columns = { id1 = "c_1[1]", id2 = "c_1[2]" } }

``slab = [z0, z1]`` is passed on to the chosen importer (every file importer takes it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from workbench import Context, PackingSource, Params, hookimpl
from workbench.case.messages import render
from workbench.grains.packing import Packing
from workbench.plugin.capabilities import FileImporter

from ._text import fail, head_lines


class AutoParams(Params):
    file: str
    contacts: str | None = None
    #: [z0, z1]: read a 3D packing as the grains whose centres lie in this slab
    slab: list[float] | None = None
    options: dict[str, Any] = {}


def packing_importers() -> list[type[PackingSource]]:
    """Every installed packing source that reads files (all but ``auto`` itself), by name."""
    from workbench.plugin.registry import default_registry

    entries = default_registry().entries["packing"]
    return [e.component for name, e in sorted(entries.items())
            if name != AutoSource.name and isinstance(e.component, FileImporter)]


def choose_importer(path: Path, importers: list[type[PackingSource]],
                    said: dict[str, bool] | None = None) -> type[PackingSource]:
    """The one importer that recognises ``path``; PackingError listing the ones tried.
    ``said`` (when given) is filled with each importer's answer."""
    said = {} if said is None else said
    for comp in importers:
        try:
            said[comp.name] = bool(comp.can_open(path))
        except Exception:       # a sniffer that crashes does not recognise the file
            said[comp.name] = False
    yes = [c for c in importers if said[c.name]]
    specific = [c for c in yes if not c.generic]
    chosen = specific or yes
    tried = ", ".join(f"{c.name} ({'yes' if said[c.name] else 'no'})" for c in importers)
    if not chosen:
        first = next((ln.strip() for ln in head_lines(path, 10) if ln.strip()), "")
        shown = f"; it starts with {first[:60]!r}" if first else ""
        raise fail(path, f"no importer recognises this file's content{shown}; tried: "
                         f"{tried or 'none installed'}. Name one with source = ...")
    if len(chosen) > 1:
        raise fail(path, f"several importers recognise this file: "
                         f"{', '.join(c.name for c in chosen)} (tried: {tried}); name one "
                         "with source = ...")
    return chosen[0]


class AutoSource(PackingSource):
    """Picks the importer from the file's content."""

    name = "auto"
    description = "picks the importer that recognises the file's content"
    Params = AutoParams
    file_key = "file"
    contacts_key = "contacts"

    def load(self, params: AutoParams, context: Context) -> Packing:
        path = context.resolve(params.file)
        if not path.is_file():
            raise fail(path, "file not found")
        said: dict[str, bool] = {}
        comp = choose_importer(path, packing_importers(), said)
        keys = dict(params.options)
        keys[comp.file_key] = params.file
        if params.slab is not None:
            keys["slab"] = params.slab
        if params.contacts is not None:
            cparam = comp.contacts_key
            if cparam is None:
                raise fail(path, f"importer {comp.name!r} reads no separate contacts file; "
                                 "remove contacts = ...")
            keys[cparam] = params.contacts
        try:
            sub = comp.Params.model_validate(keys)
        except ValidationError as exc:
            msgs, _ = render(exc, comp.Params, ("packing", "options"))
            raise fail(path, f"options for importer {comp.name!r} are not valid: {msgs} "
                             f"(it takes {', '.join(comp.Params.model_fields)})") from None
        packing = comp().load(sub, context)
        packing.provenance["importer"] = comp.name
        packing.provenance["importers_tried"] = said
        return packing


@hookimpl
def stressgeo_packing_sources():
    return [AutoSource]
