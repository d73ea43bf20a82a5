"""High-order H1 triangles for the mfem backend: MFEM space and numbering, numpy kernels.

MFEM supplies the reference element (the nodes of its order-p H1 triangle) and the quadrature
rules; the global numbering is MFEM's layout (vertex dofs, then each edge's dofs ordered from
its lower-numbered vertex, then element interiors), built with numpy from the mesh arrays, and
the MFEM mesh and space themselves are made only on request (:meth:`Discretisation.mfem_space`,
which also checks that both numberings couple the same local dofs). The element kernels are
numpy: the nodal basis of MFEM's H1 triangle is re-expressed in Dubiner's
orthogonal basis, so values, gradients and Hessians are evaluated at any batch of reference
points at once (quadrature points of every element, or arbitrary points), and all element
matrices are formed by batched einsum over elements and quadrature points. Fabric enters at
the quadrature points, evaluated in one numpy call for all of them (docs/theory.md §4).

Geometry is isoparametric: each element is mapped by the same order-p Lagrange basis. Edges
on a curved boundary are bent onto the true curve with a Gordon–Hall blend, so a circle is
represented to O(h^{p+1}) and the rates of the formulation are kept.

Everything that depends only on p (the basis, its tables at the quadrature rules, reference
matrices) is computed once per process and order.

mfem is imported inside functions only.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from stressgeo_plugins.meshing.gmsh_mesh import GmshMesher, LinearMesh

#: reference vertices of MFEM's triangle and its local edges (counter-clockwise)
REF_VERTICES = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
LOCAL_EDGES = np.array([[0, 1], [1, 2], [2, 0]])
MAX_RULE_ORDER = 24  # MFEM's triangle rules above this lose accuracy in their weights


def _scaled_legendre(u: np.ndarray, w: np.ndarray, p: int) -> tuple[np.ndarray, ...]:
    """q_n(u, w) = w^n P_n(u/w) (a polynomial, no division) and its partial derivatives
    (u, w, uu, uw, ww), each (p + 1, len(u)), by the Legendre three-term recurrence."""
    z = np.zeros((p + 1,) + u.shape, dtype=u.dtype)
    Q, Qu, Qw, Quu, Quw, Qww = (z.copy() for _ in range(6))
    Q[0] = 1.0
    if p >= 1:
        Q[1] = u
        Qu[1] = 1.0
    for n in range(1, p):
        a, b = (2 * n + 1) / (n + 1), n / (n + 1)
        ww = w * w
        Q[n + 1] = a * u * Q[n] - b * ww * Q[n - 1]
        Qu[n + 1] = a * (Q[n] + u * Qu[n]) - b * ww * Qu[n - 1]
        Qw[n + 1] = a * u * Qw[n] - b * (2 * w * Q[n - 1] + ww * Qw[n - 1])
        Quu[n + 1] = a * (2 * Qu[n] + u * Quu[n]) - b * ww * Quu[n - 1]
        Quw[n + 1] = a * (Qw[n] + u * Quw[n]) - b * (2 * w * Qu[n - 1] + ww * Quw[n - 1])
        Qww[n + 1] = a * u * Qww[n] - b * (2 * Q[n - 1] + 4 * w * Qw[n - 1] + ww * Qww[n - 1])
    return Q, Qu, Qw, Quu, Quw, Qww


def _jacobi(t: np.ndarray, alpha: int, p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Jacobi P_n^(α,0)(t) and its first two derivatives, n = 0..p (three-term recurrence)."""
    z = np.zeros((p + 1,) + t.shape, dtype=t.dtype)
    J, D, D2 = z.copy(), z.copy(), z.copy()
    J[0] = 1.0
    if p >= 1:
        J[1] = ((alpha + 2) * t + alpha) / 2
        D[1] = (alpha + 2) / 2
    for n in range(2, p + 1):
        s = 2 * n + alpha
        c0 = 2 * n * (n + alpha) * (s - 2)
        c1 = (s - 1) * s * (s - 2)
        c2 = (s - 1) * alpha * alpha
        c3 = 2 * (n + alpha - 1) * (n - 1) * s
        J[n] = ((c1 * t + c2) * J[n - 1] - c3 * J[n - 2]) / c0
        D[n] = ((c1 * t + c2) * D[n - 1] + c1 * J[n - 1] - c3 * D[n - 2]) / c0
        D2[n] = ((c1 * t + c2) * D2[n - 1] + 2 * c1 * D[n - 1] - c3 * D2[n - 2]) / c0
    return J, D, D2


class TriangleBasis:
    """MFEM's nodal H1 basis of order p on the reference triangle, evaluated with numpy."""

    def __init__(self, order: int):
        import mfem.ser as mfem

        self.order = order
        self.fec = mfem.H1_FECollection(order, 2)
        self.fe = self.fec.FiniteElementForGeometry(mfem.Geometry.TRIANGLE)
        ir = self.fe.GetNodes()
        self.nodes = np.array([[ir.IntPoint(i).x, ir.IntPoint(i).y]
                               for i in range(ir.GetNPoints())])
        self.ndof = len(self.nodes)
        self.modes = np.array([(a, b) for a in range(order + 1) for b in range(order + 1 - a)])
        self.coef = self._nodal_coefficients()  # nodal basis = modes @ coef (V coef = I)
        lam = barycentric(self.nodes)
        #: barycentric coordinates of the nodes; local dofs 0, 1, 2 are the vertices
        self.node_lam = lam
        # local dofs lying on each local edge (both vertices and the edge interior)
        self.edge_dofs = [np.nonzero(np.abs(lam[:, 3 - i - j]) < 1e-12)[0]
                          for i, j in LOCAL_EDGES]
        # element-interior ("bubble") dofs, owned by one element (static condensation)
        self.interior = np.nonzero(lam.min(axis=1) > 1e-12)[0]
        self.skeleton = np.nonzero(lam.min(axis=1) <= 1e-12)[0]
        #: interior dofs of each local edge (i, j), ordered from vertex i to vertex j
        self.edge_inner = []
        for le, (_, j) in enumerate(LOCAL_EDGES):
            k = np.setdiff1d(self.edge_dofs[le], [0, 1, 2])
            k = k[np.argsort(lam[k, j])]
            t = lam[k, j]
            if not np.allclose(t, 1.0 - t[::-1], atol=1e-12):  # pragma: no cover
                raise ValueError("edge nodes not symmetric: edge dofs cannot be shared")
            self.edge_inner.append(k)
        self._tables: dict[object, tuple[np.ndarray, ...]] = {}

    def table(self, key, make) -> tuple[np.ndarray, ...]:
        """The arrays ``make()`` returns, computed once per basis (that is, per order) and
        key and kept read-only: quadrature tables, reference matrices, edge tables."""
        if key not in self._tables:
            arrays = tuple(make())
            for a in arrays:
                a.flags.writeable = False
            self._tables[key] = arrays
        return self._tables[key]

    def at_rule(self, rule_order: int) -> tuple[np.ndarray, ...]:
        """(R, w, B, dB, HB): the triangle rule of that order and the basis tables there."""
        def make():
            R, w = triangle_rule(rule_order)
            return (R, w, *self.eval(R))

        return self.table(("rule", rule_order), make)

    def _nodal_coefficients(self) -> np.ndarray:
        """inv(V) of the Vandermonde matrix V of the modes at the nodes, refined by two
        Newton–Schulz steps with residuals in extended precision: cond(V) reaches 1e6 at
        p = 8, and a plain float inverse leaves basis errors of that many ulps, which the
        Hessians (σ) then carry."""
        V = self._modes(self.nodes.astype(np.longdouble))[0]
        C = np.linalg.inv(V.astype(float)).astype(np.longdouble)
        eye = np.eye(len(V), dtype=np.longdouble)
        for _ in range(2):
            C = C + C @ (eye - V @ C)
        return C.astype(float)

    def _modes(self, R: np.ndarray):
        """Dubiner's orthogonal modes q_a(u, w) P_b^(2a+1,0)(t) on the triangle (u = 2ξ + η - 1,
        w = 1 - η, t = 2η - 1): values (n, m), gradients (n, m, 2), Hessians (n, m, 3). Their
        Vandermonde matrix at MFEM's nodes has condition 62 at p = 8 (a Legendre product basis
        had 9e5, and its cancellations cost the Hessians four digits)."""
        p = self.order
        xi, eta = R[:, 0], R[:, 1]
        u, w, t = 2 * xi + eta - 1, 1 - eta, 2 * eta - 1
        Q, Qu, Qw, Quu, Quw, Qww = _scaled_legendre(u, w, p)
        nm = len(self.modes)
        val = np.empty((len(R), nm), dtype=R.dtype)
        grad = np.empty((len(R), nm, 2), dtype=R.dtype)
        hess = np.empty((len(R), nm, 3), dtype=R.dtype)
        for a in range(p + 1):  # p + 1 blocks of modes, vectorised over points
            J, D, D2 = _jacobi(t, 2 * a + 1, p - a)
            idx = np.nonzero(self.modes[:, 0] == a)[0]
            b = self.modes[idx, 1]
            q, qu, qw = Q[a][:, None], Qu[a][:, None], Qw[a][:, None]
            quu, quw, qww = Quu[a][:, None], Quw[a][:, None], Qww[a][:, None]
            Jb, Db, D2b = J[b].T, D[b].T, D2[b].T
            val[:, idx] = q * Jb
            grad[:, idx, 0] = 2 * qu * Jb
            grad[:, idx, 1] = (qu - qw) * Jb + 2 * q * Db
            hess[:, idx, 0] = 4 * quu * Jb
            hess[:, idx, 1] = 2 * (quu - quw) * Jb + 4 * qu * Db
            hess[:, idx, 2] = (quu - 2 * quw + qww) * Jb + 4 * (qu - qw) * Db + 4 * q * D2b
        return val, grad, hess

    def eval(self, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Basis values (n, ndof), gradients (n, ndof, 2) and Hessians (n, ndof, 3: ξξ, ξη,
        ηη) at reference points R (n, 2)."""
        val, grad, hess = self._modes(np.asarray(R, dtype=float))
        # contractions over the modes as BLAS products (einsum here ran without BLAS)
        return (val @ self.coef,
                np.tensordot(grad, self.coef, axes=([1], [0])).transpose(0, 2, 1),
                np.tensordot(hess, self.coef, axes=([1], [0])).transpose(0, 2, 1))


@cache
def triangle_basis(order: int) -> TriangleBasis:
    """The order-p basis, built once per process (its set-up is independent of the mesh)."""
    return TriangleBasis(order)


def barycentric(R: np.ndarray) -> np.ndarray:
    """(λ0, λ1, λ2) = (1 - ξ - η, ξ, η) of reference points R (n, 2)."""
    return np.column_stack([1.0 - R[:, 0] - R[:, 1], R[:, 0], R[:, 1]])


@cache
def triangle_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """MFEM's triangle quadrature of the given order: points (n, 2), weights (n,) (read-only,
    read from MFEM once per order)."""
    import mfem.ser as mfem

    ir = mfem.IntRules.Get(mfem.Geometry.TRIANGLE, min(order, MAX_RULE_ORDER))
    pts = [ir.IntPoint(i) for i in range(ir.GetNPoints())]
    return _frozen(np.array([[q.x, q.y] for q in pts]), np.array([q.weight for q in pts]))


@cache
def segment_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """MFEM's Gauss rule on [0, 1]: points (n,), weights (n,) (read-only, once per order)."""
    import mfem.ser as mfem

    ir = mfem.IntRules.Get(mfem.Geometry.SEGMENT, order)
    pts = [ir.IntPoint(i) for i in range(ir.GetNPoints())]
    return _frozen(np.array([q.x for q in pts]), np.array([q.weight for q in pts]))


def _frozen(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for a in arrays:
        a.flags.writeable = False
    return arrays


@dataclass
class Geometry:
    """Isoparametric map at a set of points: physical x, Jacobian, its inverse and det."""

    x: np.ndarray      # (..., 2)
    J: np.ndarray      # (..., 2, 2): J[d, a] = ∂x_d/∂ξ_a
    Jinv: np.ndarray   # (..., 2, 2): Jinv[a, d] = ∂ξ_a/∂x_d
    det: np.ndarray    # (...)


def inv2(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and determinant of 2×2 matrices (..., 2, 2) in closed form."""
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    inv = np.empty_like(J)
    inv[..., 0, 0] = J[..., 1, 1] / det
    inv[..., 1, 1] = J[..., 0, 0] / det
    inv[..., 0, 1] = -J[..., 0, 1] / det
    inv[..., 1, 0] = -J[..., 1, 0] / det
    return inv, det


def _physical_hessian(corr: np.ndarray, Ji: np.ndarray) -> np.ndarray:
    """(xx, yy, xy) of J^{-T} Ĥ J^{-1} from the reference Hessian Ĥ (ξξ, ξη, ηη) (..., 3),
    written out entry by entry (batched 2×2 matmuls are several times slower)."""
    a, b, c, d = Ji[..., 0, 0], Ji[..., 0, 1], Ji[..., 1, 0], Ji[..., 1, 1]
    h0, h1, h2 = corr[..., 0], corr[..., 1], corr[..., 2]
    return np.stack([a * a * h0 + 2 * a * c * h1 + c * c * h2,
                     b * b * h0 + 2 * b * d * h1 + d * d * h2,
                     a * b * h0 + (a * d + b * c) * h1 + c * d * h2], axis=-1)


class Discretisation:
    """The order-p H1 space on a (curved) triangle mesh: numbering, nodes, boundary."""

    def __init__(self, mesher: GmshMesher, order: int, curved: bool = True):
        lm: LinearMesh = mesher.mesh
        self.linear = lm
        self.mesher = mesher
        self.order = order
        self.basis = triangle_basis(order)
        ne = len(lm.triangles)
        self.ne = ne
        self.dofs, self.ndofs = self._numbering()
        # element nodes: affine images of the reference nodes, then the curved edges bent
        V = lm.vertices[lm.triangles]                                   # (ne, 3, 2)
        lam = self.basis.node_lam                                       # (nd, 3)
        X = np.matmul(lam[None], V)
        self.edge_elem, self.edge_local = self._edge_parents()
        #: boundary edges whose true boundary is curved, and those bent onto it (curved)
        self.boundary_curved = mesher.curved_edges()
        self.curved_edges = self.boundary_curved if curved else np.zeros(0, dtype=int)
        if len(self.curved_edges):
            X = self._bend(X, mesher, lam)
        self.X = X
        #: elements with a bent edge: only their map from the reference triangle is not affine
        self.curved_elem = np.zeros(ne, dtype=bool)
        self.curved_elem[self.edge_elem[self.curved_edges]] = True
        self.coords = np.empty((self.ndofs, 2))
        self.coords[self.dofs] = X
        bd = np.concatenate([self.dofs[self.edge_elem[self.edge_local == le]]
                             [:, self.basis.edge_dofs[le]].ravel() for le in range(3)])
        self.boundary = np.zeros(self.ndofs, dtype=bool)
        self.boundary[bd.ravel()] = True

    def _numbering(self) -> tuple[np.ndarray, int]:
        """(ne, nd) global dof of each local node and the number of dofs, in MFEM's layout:
        vertex dofs (the vertex index), then p - 1 dofs per edge ordered from its lower-
        numbered vertex to the higher (so two elements sharing an edge agree on its nodes
        whatever their orientation), then each element's interior dofs."""
        tri = self.linear.triangles
        nv, ne, p = len(self.linear.vertices), len(tri), self.order
        bas = self.basis
        ends = tri[:, LOCAL_EDGES]                                       # (ne, 3, 2)
        _, edge_id = np.unique(np.sort(ends, axis=2).reshape(-1, 2), axis=0,
                               return_inverse=True)
        edge_id = edge_id.reshape(ne, 3)
        n_edges = int(edge_id.max()) + 1
        dofs = np.empty((ne, bas.ndof), dtype=np.int64)
        dofs[:, :3] = tri
        k = np.arange(p - 1)
        for le in range(3):
            forward = ends[:, le, 0] < ends[:, le, 1]
            pos = np.where(forward[:, None], k[None, :], (p - 2 - k)[None, :])
            dofs[:, bas.edge_inner[le]] = nv + edge_id[:, le, None] * (p - 1) + pos
        nb = len(bas.interior)
        first = nv + n_edges * (p - 1)
        dofs[:, bas.interior] = first + np.arange(ne)[:, None] * nb + np.arange(nb)[None, :]
        return dofs, first + ne * nb

    def mfem_space(self):
        """The MFEM mesh and order-p H1 space of this discretisation (with the curved order-p
        nodes, so that it prints as curved), built on request; raises if MFEM's element dofs
        couple local dofs differently from :attr:`dofs`."""
        import mfem.ser as mfem

        lm = self.linear
        nv, ne, nb = len(lm.vertices), len(lm.triangles), len(lm.edges)
        mesh = mfem.Mesh(2, nv, ne, nb, 2)
        for x, y in lm.vertices:
            mesh.AddVertex([float(x), float(y)])
        for tri in lm.triangles:
            mesh.AddTriangle([int(v) for v in tri], 1)
        for (a, b), part in zip(lm.edges, lm.edge_part, strict=True):
            mesh.AddBdrSegment([int(a), int(b)], int(part) + 1)
        # no refinement reordering and counter-clockwise input: element k keeps the vertex
        # order of lm.triangles[k], which the numpy geometry relies on
        mesh.FinalizeTriMesh(1, 0, True)
        space = mfem.FiniteElementSpace(mesh, self.basis.fec)
        theirs = np.array([space.GetElementDofs(e) for e in range(ne)], dtype=np.int64)
        theirs = np.where(theirs < 0, -1 - theirs, theirs)
        relabel = np.full(space.GetNDofs(), -1, dtype=np.int64)
        relabel[theirs.ravel()] = self.dofs.ravel()
        if space.GetNDofs() != self.ndofs or not np.array_equal(relabel[theirs], self.dofs):
            raise RuntimeError("mfem: the numpy dof numbering disagrees with MFEM's")
        mesh.SetCurvature(self.order, False, 2, mfem.Ordering.byNODES)
        arr = mesh.GetNodes().GetDataArray()
        if arr.size == 2 * self.ndofs:
            coords = np.empty((self.ndofs, 2))
            coords[relabel] = self.coords
            arr[:] = coords.T.ravel()
        return mesh, space

    def _edge_parents(self) -> tuple[np.ndarray, np.ndarray]:
        """Element and local edge (0: v0v1, 1: v1v2, 2: v2v0) of each boundary edge."""
        tri, edges = self.linear.triangles, self.linear.edges
        n = len(self.linear.vertices)
        loc = np.sort(tri[:, LOCAL_EDGES], axis=2)                        # (ne, 3, 2)
        keys = (loc[..., 0] * n + loc[..., 1]).ravel()
        order = np.argsort(keys)
        be = np.sort(edges, axis=1)
        bkeys = be[:, 0] * n + be[:, 1]
        pos = order[np.searchsorted(keys[order], bkeys)]
        return pos // 3, pos % 3

    def _bend(self, X: np.ndarray, mesher: GmshMesher, lam: np.ndarray) -> np.ndarray:
        """Smooth edge blend (Zlámal/Šolín): for a curved edge (i, j) with offset d(t) of
        the true curve from its chord (t ∈ [0, 1] along the chord), a node with barycentric
        λ moves by λ_i λ_j φ(λ_j - λ_i), φ(τ) = d(t)/(t(1 - t)), t = (1 + τ)/2. The edge
        lands on the curve, the other two edges stay straight, and the map stays smooth
        inside (a blend in λ_j/(λ_i + λ_j) is singular at the opposite vertex and caps the
        rates; so does moving the edge nodes alone)."""
        X = X.copy()
        for le, (i, j) in enumerate(LOCAL_EDGES):
            sel = self.curved_edges[self.edge_local[self.curved_edges] == le]
            if len(sel) == 0:
                continue
            e = self.edge_elem[sel]
            tau = lam[:, j] - lam[:, i]
            t = 0.5 * (1.0 + tau)
            den = 1.0 - tau**2
            factor = np.where(den > 1e-13, 4.0 * lam[:, i] * lam[:, j] / np.where(
                den > 1e-13, den, 1.0), 0.0)
            Xi, Xj = X[e, i], X[e, j]                                   # (m, 2)
            chord = Xi[:, None, :] * (1 - t)[None, :, None] + Xj[:, None, :] * t[None, :, None]
            edge_of = np.repeat(sel, len(t))
            curve = mesher.project(chord.reshape(-1, 2), edge_of).reshape(chord.shape)
            X[e] += factor[None, :, None] * (curve - chord)
        return X

    def project_boundary(self, points: np.ndarray, edges: np.ndarray) -> np.ndarray:
        """Points near boundary edges moved onto the true boundary (for boundary data)."""
        return self.mesher.project(points, edges)

    # -- evaluation ---------------------------------------------------------------------------
    def geometry(self, elems: np.ndarray, B: np.ndarray, dB: np.ndarray,
                 shared: bool) -> Geometry:
        """Map at reference points: shared (B (r, nd): same points in every element, output
        (e, r, ...)) or per point (B (n, nd) with elems (n,), output (n, ...))."""
        Xe = self.X[elems]
        if shared:  # batched matmuls (einsum without BLAS is several times slower here)
            x = np.matmul(B[None], Xe)
            J = np.stack([np.matmul(dB[None, :, :, a], Xe) for a in range(2)], axis=-1)
        else:
            x = np.einsum("nk,nkd->nd", B, Xe)
            J = np.einsum("nka,nkd->nda", dB, Xe)
        Jinv, det = inv2(J)
        return Geometry(x, J, Jinv, det)

    def fields(self, coef: np.ndarray, elems: np.ndarray, R: np.ndarray,
               shared: bool) -> tuple[Geometry, np.ndarray, np.ndarray, np.ndarray]:
        """Geometry, u, ∇u and ∇∇u (xx, yy, xy) of the FE function with dof values coef.

        The physical Hessian of a curved element (docs/theory.md §1: σ from ∇∇ψ):
        ∇∇u = J^{-T} (∇̂∇̂u - Σ_d (∂u/∂x_d) ∇̂∇̂x_d) J^{-1}; on a straight element the map is
        affine, ∇̂∇̂x = 0 and J is one matrix per element (the fast path of ``shared``).
        """
        B, dB, HB = self.basis.eval(R)
        if shared and not self.curved_elem[elems].any():
            return self._affine_fields(coef, elems, R, B, dB, HB)
        g = self.geometry(elems, B, dB, shared)
        ue = coef[self.dofs[elems]]
        Xe = self.X[elems]
        # Hessians from the parts of u and of the map that are not affine in ξ: the affine
        # part has zero Hessian, and keeping it makes the sum over the dofs cancel from
        # O(|u|) down to O(h² |∇∇u|), which loses digits as h^-2 (at p = 8 on 8×8 squares
        # the σ error of the interpolant of a smooth ψ was 1e-8 instead of 1e-10)
        lam = self.basis.node_lam
        ue_h = ue - ue[..., :3] @ lam.T
        Xe_h = Xe - np.einsum("kv,...vd->...kd", lam, Xe[..., :3, :])
        if shared:
            u = ue @ B.T
            gref = np.stack([ue @ dB[:, :, a].T for a in range(2)], axis=-1)
            href = np.stack([ue_h @ HB[:, :, c].T for c in range(3)], axis=-1)
            hx = np.stack([np.matmul(HB[None, :, :, c], Xe_h) for c in range(3)], axis=-1)
        else:
            u = np.einsum("nk,nk->n", B, ue)
            gref = np.einsum("nka,nk->na", dB, ue)
            href = np.einsum("nkc,nk->nc", HB, ue_h)
            hx = np.einsum("nkc,nkd->ndc", HB, Xe_h)
        Ji = g.Jinv
        grad = Ji[..., 0, :] * gref[..., 0, None] + Ji[..., 1, :] * gref[..., 1, None]
        corr = href - (grad[..., 0, None] * hx[..., 0, :] + grad[..., 1, None] * hx[..., 1, :])
        return g, u, grad, _physical_hessian(corr, Ji)

    def _affine_fields(self, coef, elems, R, B, dB, HB):
        """:meth:`fields` on straight elements at shared points: J from the vertices."""
        V = self.X[elems, :3]                                            # (e, 3, 2)
        J = np.stack([V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]], axis=-1)     # (e, 2, 2)
        Ji, det = inv2(J)
        lam = self.basis.node_lam
        x = np.matmul(barycentric(R)[None], V)                            # (e, r, 2)
        ue = coef[self.dofs[elems]]
        ue_h = ue - ue[:, :3] @ lam.T        # the affine part: exact zero Hessian (see fields)
        u = ue @ B.T
        gref = np.stack([ue @ dB[:, :, a].T for a in range(2)], axis=-1)  # (e, r, 2)
        href = np.stack([ue_h @ HB[:, :, c].T for c in range(3)], axis=-1)
        grad = np.matmul(gref, Ji)                                        # (e, r, 2)
        r = B.shape[0]
        shape = (len(elems), r)
        g = Geometry(x, np.broadcast_to(J[:, None], shape + (2, 2)),
                     np.broadcast_to(Ji[:, None], shape + (2, 2)),
                     np.broadcast_to(det[:, None], shape))
        return g, u, grad, _physical_hessian(href, Ji[:, None])

    def locate(self, points: np.ndarray, tree=None, k: int = 12
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Element, reference coordinates and inside-ness (min barycentric) of each point:
        nearest element centroids as candidates, Newton on the isoparametric map."""
        from scipy.spatial import cKDTree

        cent = self.X[:, :3].mean(axis=1)
        tree = tree if tree is not None else cKDTree(cent)
        k = min(k, self.ne)
        _, cand = tree.query(points, k=k)
        cand = cand.reshape(len(points), k)
        best_e = cand[:, 0].copy()
        best_R = np.zeros((len(points), 2))
        best_in = np.full(len(points), -np.inf)
        todo = np.arange(len(points))
        for c in range(k):
            if len(todo) == 0:
                break
            e = cand[todo, c]
            R = self._invert(e, points[todo])
            inside = barycentric(R).min(axis=1)
            better = inside > best_in[todo]
            best_e[todo[better]] = e[better]
            best_R[todo[better]] = R[better]
            best_in[todo[better]] = inside[better]
            todo = todo[best_in[todo] < -1e-10]
        return best_e, best_R, best_in

    def _invert(self, elems: np.ndarray, points: np.ndarray, iters: int = 12) -> np.ndarray:
        V = self.X[elems, :3]
        A = np.stack([V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]], axis=-1)     # affine start
        Ainv, _ = inv2(A)
        R = np.einsum("nad,nd->na", Ainv, points - V[:, 0])
        bent = np.nonzero(self.curved_elem[elems])[0]  # the affine start is exact elsewhere
        if len(bent) == 0:
            return R
        Rb, eb, pb = R[bent], elems[bent], points[bent]
        for _ in range(iters):
            B, dB, _ = self.basis.eval(Rb)
            g = self.geometry(eb, B, dB, shared=False)
            step = np.einsum("nad,nd->na", g.Jinv, g.x - pb)
            Rb = Rb - step
            if np.abs(step).max() < 1e-14:
                break
        R[bent] = Rb
        return R
