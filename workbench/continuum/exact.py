"""Exact stress fields of homogeneous fabrics under the behaviour tests' loads (docs/theory.md
§6): the references a solve is checked against.

All in the loaded side's frame: a along the side, z depth into the body, F given as
(F_aa, F_az, F_zz). For homogeneous F the equation Δ(F:∇∇ψ) = 0 has the modes
ψ = e^{i(q a + μ z)} with (q² + μ²)(k·F·k) = 0, k = (q, μ) complex; for q > 0 the roots are
μ = q m with m_L = ±i (the Laplacian factor) and m_F = (-F_az ± i√det F)/F_zz (the fabric
factor). The decaying pair (Im m > 0) is written in divided-difference form, so that the
isotropic double root (m_F = m_L) is the limit of the same formulas, not a special case.

- ``half_plane_patch``: a uniform pressure on a patch of the surface of a half-plane, in closed
  form (the q-integral of the harmonic solutions done exactly: the anisotropic Flamant
  solution, integrated over the patch).
- ``layer_harmonic``: one harmonic e^{iqa} of pressure on the top and bottom of a layer of
  finite thickness H (a 4 × 4 solve per q); with H = None, the half-plane.
- ``layer_patch``: a row of patches one period L apart on the top of a layer, balanced by a
  uniform reaction on its bottom (the point-load test's finite layer, its side edges replaced
  by periodicity), summed over harmonics exactly on a uniform grid (an aliased inverse FFT).
"""

from __future__ import annotations

import numpy as np

#: harmonics are summed until e^{-q z rate} falls below this
HARMONIC_FLOOR = 1e-13
#: at most this many harmonics per layer sum (a finer request is refused)
MAX_HARMONICS = 2_000_000


def _phi1(x: np.ndarray) -> np.ndarray:
    """(e^x - 1)/x, stable at x → 0."""
    x = np.asarray(x, complex)
    small = np.abs(x) < 1e-8
    return np.where(small, 1 + x / 2, np.expm1(x) / np.where(small, 1, x))


def _dlog(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(log x - log y)/(x - y) for x, y in the open upper half-plane, stable at x → y."""
    r = (x - y) / y
    small = np.abs(r) < 1e-6
    safe = np.where(small, 1.0, r)
    return np.where(small, (1 - r / 2 + r * r / 3) / y, np.log1p(safe) / (x - y + small))


def check_definite(F_local) -> tuple[float, float, float]:
    Faa, Faz, Fzz = (float(v) for v in F_local)
    if not (Fzz > 0 and Faa * Fzz - Faz ** 2 > 0):
        raise ValueError(f"the fabric {F_local} is not positive definite")
    return Faa, Faz, Fzz


def slopes(F_local) -> tuple[complex, complex]:
    """The decaying roots over q (q > 0): m_L = i, m_F = (-F_az + i√det)/F_zz."""
    Faa, Faz, Fzz = check_definite(F_local)
    return 1j, complex(-Faz, np.sqrt(Faa * Fzz - Faz ** 2)) / Fzz


def decay_rate(F_local) -> float:
    """min Im m over the decaying roots: a harmonic q decays like e^{-q z rate}; its inverse
    is how far a load spreads sideways per unit depth relative to the isotropic medium."""
    return float(min(1.0, slopes(F_local)[1].imag))


def half_plane_patch(F_local, a: np.ndarray, z: np.ndarray, width: float,
                     force: float = 1.0) -> np.ndarray:
    """(σ_aa, σ_zz, σ_az), shape (3, N), under a pressure force/width on |a| ≤ width/2 of the
    surface z = 0 (compressive positive, a measured from the patch centre, z > 0).

    A line force f at the origin gives σ = (f/π) Re[...] of the divided differences of
    i/(a + m z) over the two roots; integrating over the patch turns them into logarithms
    (every a + m z stays in the upper half-plane, so the principal branch is continuous)."""
    mL, mF = slopes(F_local)
    a, z = np.broadcast_arrays(np.asarray(a, float), np.asarray(z, float))
    if np.any(z <= 0):
        raise ValueError("depths must be positive")
    out = np.zeros((3,) + a.shape)
    for s, sign in ((width / 2, 1.0), (-width / 2, -1.0)):
        # antiderivatives in u = a - s (the offset from the source point), evaluated at the
        # patch edges: ∫ over the source = F(a + b/2) - F(a - b/2) in u
        u = a + s
        xL, xF = u + mL * z, u + mF * z
        dl = _dlog(xL, xF)
        lzz = 1j * np.log(xL) - 1j * mL * z * dl              # ∫ i/ξL + i mL z/(ξL ξF)
        laa = -1j * mL * mF * (np.log(xF) + mL * z * dl)      # ∫ -i u mL mF/(ξL ξF)
        laz = 1j * mL * mF * z * dl                            # -∫ i z mL mF/(ξL ξF)
        out += sign * np.stack([laa.real, lzz.real, laz.real])
    return force / (np.pi * width) * out


def _pair(m1: complex, m2: complex, q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Two modes e^{iq m1 t} and the divided difference (e^{iq m2 t} - e^{iq m1 t})/(q(m2 -
    m1)), with their first two t-derivatives: shape (2, 3, ...). The slower-decaying root
    goes first, so that the divided difference never overflows."""
    if m2.imag < m1.imag:
        m1, m2 = m2, m1
    mu1, mu2 = q * m1, q * m2
    b1 = np.exp(1j * mu1 * t)
    p = 1j * t * _phi1(1j * (mu2 - mu1) * t)
    b2 = b1 * p
    return np.array([[b1, 1j * mu1 * b1, -mu1 ** 2 * b1],
                     [b2, 1j * b1 * (1 + mu2 * p), -b1 * (mu1 + mu2 + mu2 ** 2 * p)]])


def layer_harmonic(F_local, q, z, thickness: float | None = None, top=1.0,
                   bottom=0.0) -> np.ndarray:
    """Complex amplitudes (σ_aa, σ_zz, σ_az) of the harmonic e^{iqa} (q > 0), shape
    (3, len(q), len(z)), under pressures top·e^{iqa} on z = 0 and bottom·e^{iqa} on z = H,
    no shear on either; thickness None: the half-plane (bottom ignored).

    ψ = e^{iqa} Φ(z): σ_aa = Φ'', σ_zz = -q²Φ, σ_az = -iqΦ'. Φ is a sum of the modes decaying
    from the top (in z) and from the bottom (in H - z, the roots of the mirrored fabric)."""
    q = np.atleast_1d(np.asarray(q, float))[:, None]
    z = np.atleast_1d(np.asarray(z, float))[None, :]
    top = np.broadcast_to(np.asarray(top, complex), q.shape[:1])
    bottom = np.broadcast_to(np.asarray(bottom, complex), q.shape[:1])
    mL, mF = slopes(F_local)
    if thickness is None:
        basis = _pair(mL, mF, q, z)                                   # (2, 3, nq, nz)
        at0 = _pair(mL, mF, q[:, 0], np.zeros(1))                    # (2, 3, nq)
        M = np.stack([-q[:, 0] ** 2 * at0[:, 0], at0[:, 1]], axis=0)  # (eq, mode, nq)
        rhs = np.stack([top, np.zeros_like(top)], axis=-1)
    else:
        H = float(thickness)
        mLb, mFb = slopes((F_local[0], -F_local[1], F_local[2]))
        up, dn = _pair(mL, mF, q, z), _pair(mLb, mFb, q, H - z)
        dn = dn * np.array([1, -1, 1])[None, :, None, None]         # d/dz = -d/d(H - z)
        basis = np.concatenate([up, dn])                              # (4, 3, nq, nz)
        ends = np.array([0.0, H])
        u0 = _pair(mL, mF, q[:, 0, None], ends[None, :])              # (2, 3, nq, 2)
        d0 = _pair(mLb, mFb, q[:, 0, None], H - ends[None, :]) * \
            np.array([1, -1, 1])[None, :, None, None]
        b = np.concatenate([u0, d0])                                  # (4, 3, nq, 2)
        qq = q[:, 0] ** 2
        M = np.stack([-qq * b[:, 0, :, 0], b[:, 1, :, 0],
                      -qq * b[:, 0, :, 1], b[:, 1, :, 1]], axis=0)    # (eq, mode, nq)
        rhs = np.stack([top, np.zeros_like(top), bottom, np.zeros_like(top)], axis=-1)
    c = np.linalg.solve(np.moveaxis(M, -1, 0), rhs[..., None])[..., 0]  # (nq, modes)
    Phi = np.einsum("qm,mdqz->dqz", c, basis)
    qz = q * np.ones_like(z)
    return np.stack([Phi[2], -qz ** 2 * Phi[0], -1j * qz * Phi[1]])


def harmonics_needed(F_local, period: float, z_min: float) -> int:
    """Harmonics 2πn/period until the slowest decay e^{-q z_min rate} reaches the floor."""
    rate = decay_rate(F_local)
    n = int(np.ceil(-np.log(HARMONIC_FLOOR) * period / (2 * np.pi * z_min * rate))) + 1
    if n > MAX_HARMONICS:
        raise ValueError(f"{n} harmonics needed for depth {z_min:g} at decay rate {rate:.3g} "
                         f"(at most {MAX_HARMONICS}): use deeper depths")
    return n


def layer_patch(F_local, period: float, thickness: float, width: float, force: float,
                offset: float, a_step: float, samples: int, z) -> np.ndarray:
    """(σ_aa, σ_zz, σ_az), shape (3, len(z), samples), on the uniform grid a_j = offset + j
    a_step (a measured from a patch centre; period/a_step an integer) of a layer of thickness
    H under patches force/width wide repeated every period on top, balanced by the uniform
    pressure force/period on the bottom.

    Harmonic n carries 2 (force/period) sinc(q_n width/2) on top; the sum is folded modulo
    the grid's points per period and inverted by one FFT per depth, so that it is exact at
    the grid points (no interpolation), with harmonics up to the floor."""
    per = period / a_step
    M = int(round(per))
    if abs(per - M) > 1e-9 * per:
        raise ValueError("the period must be a whole number of grid steps")
    z = np.atleast_1d(np.asarray(z, float))
    N = harmonics_needed(F_local, period, float(z.min()))
    out = np.zeros((3, len(z), samples))
    mean = force / period
    out[1] += mean                                   # q = 0: the uniform part, σ_zz only
    chunk = max(1, 2_000_000 // max(len(z), 1))
    j = np.arange(samples)
    for n0 in range(1, N + 1, chunk):
        n = np.arange(n0, min(N + 1, n0 + chunk))
        q = 2 * np.pi * n / period
        top = 2 * mean * np.sinc(q * width / (2 * np.pi))
        amp = layer_harmonic(F_local, q, z, thickness, top=top, bottom=0.0)  # (3, nq, nz)
        amp = amp * np.exp(1j * q * offset)[None, :, None]
        folded = np.zeros((3, M, len(z)), complex)
        np.add.at(folded, (slice(None), n % M), amp)
        field = M * np.fft.ifft(folded, axis=1)          # (3, M, nz) at j = 0..M-1
        out += np.moveaxis(field.real[:, j % M, :], 2, 1)
    return out


def layer_patch_normal_profiles(F_local, period, thickness, width, force, a, centre,
                                z) -> np.ndarray:
    """σ_zz (len(z), len(a)) of layer_patch on a uniform grid a (with the patch at centre)."""
    a = np.asarray(a, float)
    step = float(a[1] - a[0])
    return layer_patch(F_local, period, thickness, width, force, float(a[0] - centre), step,
                       len(a), z)[1]


def local_fabric(F: np.ndarray, along: int, depth_axis: int,
                 inward: int) -> tuple[float, float, float]:
    """(F_aa, F_az, F_zz) of a 2 × 2 F in a side's frame (z = inward × the depth axis)."""
    return float(F[along, along]), float(inward * F[along, depth_axis]), \
        float(F[depth_axis, depth_axis])


def sides_frame_to_xy(sigma_local: np.ndarray, along: int, inward: int) -> np.ndarray:
    """(σ_aa, σ_zz, σ_az) of the side frame as [xx, yy, xy] (z = inward × the depth axis)."""
    s_aa, s_zz, s_az = sigma_local
    xx, yy = (s_aa, s_zz) if along == 0 else (s_zz, s_aa)
    return np.stack([xx, yy, inward * s_az], axis=-1)
