"""Clumps (rigid molecules) as grains: a rigid body of several spheres is one grain.

DEM engines build non-spherical grains from spheres held rigid (LAMMPS ``fix rigid`` with a
``mol`` per-atom column, YADE clumps). Pairs of spheres inside one body are internal: they
carry no force between grains (their listed forces are round-off of the rigid constraint), so
they are not contacts. Every other contact joins two bodies at the contact point of its two
spheres (the middle of their overlap along the line of centres), and the body is one grain at
the area-weighted centroid of its spheres, without a disk radius. Two bodies may touch at
several points: each is a contact of its own (their contact points differ).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from workbench.errors import PackingError
from workbench.geometry.periodic import minimum_image
from workbench.grains.packing import Packing, contact_offset


def merge_clumps(packing: Packing, body: np.ndarray) -> Packing:
    """The packing whose grains are the bodies ``body[k]`` of its spheres (an id per sphere;
    spheres of one body share it). Internal pairs are counted in ``dropped_entries`` as
    ``internal``; ``provenance["clumps"]`` says how many spheres, bodies and internal pairs."""
    src = packing.provenance.get("file", "packing")
    body = np.asarray(body).reshape(-1)
    if body.shape != (packing.n_grains,):
        raise PackingError(f"{src}: {len(body)} body ids for {packing.n_grains} spheres")
    ids, grain = np.unique(body, return_inverse=True)
    if len(ids) == packing.n_grains:          # every body a single sphere: nothing to merge
        packing.provenance["clumps"] = {"spheres": packing.n_grains, "bodies": len(ids),
                                        "internal_pairs": 0}
        return packing
    c, r = packing.centers, packing.radii
    box = packing.periodic_box
    w = np.ones(len(c)) if r is None else r ** 2
    # centroid of each body, its spheres unwrapped around the body's first sphere
    first = np.zeros(len(ids), np.int64)
    first[grain[::-1]] = np.arange(len(c))[::-1]
    rel = minimum_image(c - c[first[grain]], box)
    wsum = np.bincount(grain, weights=w)
    cen = np.stack([np.bincount(grain, weights=w * rel[:, k]) for k in range(2)], 1)
    centers = c[first] + cen / wsum[:, None]
    if box is not None:
        centers = box.wrap(centers)
    fields: dict = {}
    internal = 0
    if packing.contacts is not None:
        ij = packing.contacts
        wall = ij[:, 1] < 0
        gi = grain[ij[:, 0]]
        gj = np.where(wall, ij[:, 1], grain[np.where(wall, 0, ij[:, 1])])
        inside = ~wall & (gi == gj)
        internal = int(inside.sum())
        pts = packing.contact_points
        if pts is None:        # the spheres' own contact points, before they are merged
            pts = c[ij[:, 0]].copy()
            g = ~wall
            d = minimum_image(c[ij[g, 1]] - c[ij[g, 0]], box)
            pts[g] = c[ij[g, 0]] + contact_offset(d, None if r is None else r[ij[g, 0]],
                                                  None if r is None else r[ij[g, 1]])
            if wall.any():
                pts[wall] = _wall_points(packing, ij[wall])
        nrm = packing.normals
        if nrm is None:
            g = ~wall
            nrm = np.zeros((len(ij), 2))
            d = minimum_image(c[ij[g, 1]] - c[ij[g, 0]], box)
            nrm[g] = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)[:, None]
            if wall.any():
                dv = pts[wall] - c[ij[wall, 0]]
                nrm[wall] = dv / np.maximum(np.hypot(dv[:, 0], dv[:, 1]), 1e-300)[:, None]
        keep = ~inside
        fields = {"contacts": np.stack([gi, gj], 1)[keep], "contact_points": pts[keep],
                  "normals": nrm[keep],
                  "forces": None if packing.forces is None else packing.forces[keep]}
    prov = dict(packing.provenance)
    for key, v in packing.provenance.items():      # per-sphere arrays: their body's first
        if isinstance(v, np.ndarray) and v.shape[:1] == (packing.n_grains,):
            prov[key] = v[first]
    prov["sphere_ids"] = packing.provenance.get("ids")
    prov["ids"] = ids
    dropped = dict(prov.get("dropped_entries", {}))
    dropped["internal"] = dropped.get("internal", 0) + internal
    prov["dropped_entries"] = dropped
    prov["clumps"] = {"spheres": packing.n_grains, "bodies": len(ids),
                      "internal_pairs": internal,
                      "rule": "pairs of spheres of one body are internal, not contacts; a "
                              "body is one grain at its spheres' area-weighted centroid"}
    return replace(packing, centers=centers, radii=None, provenance=prov, **fields)


def _wall_points(packing: Packing, ij: np.ndarray) -> np.ndarray:
    """Foot of each sphere's centre on its wall (the contact point of a sphere and a plane)."""
    c = packing.centers[ij[:, 0]]
    out = c.copy()
    for k, w in enumerate(packing.walls):
        sel = ij[:, 1] == -1 - k
        n = np.asarray(w.normal, float)
        n = n / np.hypot(*n)
        h = (c[sel] - np.asarray(w.point, float)) @ n
        out[sel] = c[sel] - h[:, None] * n
    return out
