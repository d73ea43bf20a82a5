"""Floquet–Bloch exponents of Δ(F:∇∇ψ) for a fabric periodic along one axis (docs/theory.md §6,
"Floquet–Bloch exponents of a periodic fabric").

With F = F(s) of period P along the periodic axis s and t the other axis, the equation has
solutions ψ = e^{λt} e^{iθs} p(s) with p P-periodic. On the Fourier basis p = Σ c_n e^{2πins/P},
n = -M..M, ∂_s acts as D = diag(i k_n), k_n = 2πn/P + θ, multiplication by a component of F
as the Toeplitz matrix of its Fourier coefficients, and Δ(F:∇∇ψ) = 0 becomes the quartic
pencil (D² + λ²)(T_ss D² + 2λ T_st D + λ² T_tt) c = 0, solved by companion linearisation.
The exponents are the spectrum; |Re λ|/|λ| = 0 with λ ≠ 0 is a mode that neither grows nor
decays across the layer (a propagating, hyperbolic mode).

The exponents are trusted only where the basis resolves them: the spectrum at N modes is
compared with the one at 2N, and the report keeps the window |λ| < Λ in which every exponent
agrees to a relative tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.continuum.fabric import FabricField, eigenvalues
from workbench.errors import FabricError

#: exponents of the N-mode and the 2N-mode spectra agreeing to this (relative) are resolved
MATCH_TOLERANCE = 1e-5
#: |λ| below this times 2π/P counts as λ = 0 (a four-fold exponent at θ = 0, whose Jordan
#: block the eigensolver splits by ~ε^{1/4} ≈ 1e-4 of the scale)
ZERO_TOLERANCE = 1e-3
#: exponents listed in the report, smallest |λ| first
LISTED = 12
#: points at which the extremal mode is tabulated in the report
MODE_POINTS = 33


@dataclass(frozen=True)
class Profile:
    """F along one period, in the frame (s, t) with s the periodic axis: (Q, 3) columns
    F_ss, F_st, F_tt at s_j = s0 + j P / Q."""

    period: float
    F: np.ndarray

    @property
    def definite(self) -> bool:
        lmin, _ = eigenvalues(_tensor(self.F))
        return bool(np.all(lmin > 0))

    def coefficients(self) -> np.ndarray:
        """Fourier coefficients (3, Q) of the three components, index n at position n mod Q."""
        return np.fft.fft(self.F, axis=0).T / len(self.F)

    def short_wave_ratio(self) -> float | None:
        """The |Re λ|/|λ| that WKB gives for |λ| → ∞ on a definite fabric: with
        A = ∮ F_st/F_ss ds and B = ∮ √det F / F_ss ds, the exponents approach
        λ_n = 2πin/(-A ± iB), whose ratio is B/√(A² + B²) (docs/theory.md §6)."""
        if not self.definite:
            return None
        ss, st, tt = self.F.T
        A, B = np.mean(st / ss), np.mean(np.sqrt(ss * tt - st**2) / ss)
        return float(B / np.hypot(A, B))


def _tensor(F3: np.ndarray) -> np.ndarray:
    return np.stack([np.stack([F3[:, 0], F3[:, 1]], -1), np.stack([F3[:, 1], F3[:, 2]], -1)], -2)


def periodic_profile(fabric: FabricField, period: float, axis: str = "x",
                     origin: tuple[float, float] = (0.0, 0.0),
                     across: tuple[float, float] = (-1.0, 1.0), samples: int = 512) -> Profile:
    """F sampled over one period along ``axis`` from ``origin``, after checking that it is
    P-periodic along that axis and constant across it (at five lines spanning ``across``, the
    other coordinate's range): a Floquet analysis of any other field would describe a
    different fabric."""
    s = origin[0 if axis == "x" else 1] + period * np.arange(samples) / samples
    t_lines = np.linspace(across[0], across[1], 5)

    def points(s_vals, t_val):
        t = np.full_like(s_vals, t_val)
        return np.column_stack([s_vals, t] if axis == "x" else [t, s_vals])

    base = fabric.evaluate(points(s, t_lines[2])).F
    scale = float(np.abs(base).max()) or 1.0
    tol = 1e-8 * scale
    for t in t_lines:
        for shift, what in ((0.0, f"across the periodic axis (at {'y' if axis == 'x' else 'x'}"
                                  f" = {t:.6g})"), (period, f"after one period {period:g}")):
            F = fabric.evaluate(points(s + shift, t)).F
            bad = float(np.abs(F - base).max())
            if not bad <= tol:
                raise FabricError(
                    f"the fabric is not a function of {axis} alone with period "
                    f"{period:g}: it changes by {bad:.3g} (of |F| {scale:.3g}) {what}; the "
                    "Floquet analysis needs a fabric periodic along its axis and constant "
                    "across it")
    ss, st, tt = ((0, 0), (0, 1), (1, 1)) if axis == "x" else ((1, 1), (0, 1), (0, 0))
    return Profile(period, np.column_stack([base[:, ss[0], ss[1]], base[:, st[0], st[1]],
                                            base[:, tt[0], tt[1]]]))


@dataclass(frozen=True)
class Spectrum:
    """The Bloch exponents at one quasi-momentum θ, with their modes."""

    exponents: np.ndarray      # (4N,) complex λ (non-finite ones dropped)
    modes: np.ndarray | None   # (N, 4N) Fourier coefficients c_n of p for each λ
    harmonics: np.ndarray      # (N,) n = -M..M
    period: float
    bloch: float               # θ

    def mode_values(self, j: int, s: np.ndarray) -> np.ndarray:
        """p(s) of exponent j (normalised to max |p| = 1)."""
        p = np.exp(2j * np.pi * np.outer(s, self.harmonics) / self.period) @ self.modes[:, j]
        return p / np.abs(p).max()


def pencil(profile: Profile, modes: int, bloch: float = 0.0):
    """The five coefficient matrices A_0..A_4 of Σ λ^j A_j c = 0 and the wavenumbers k_n."""
    M = modes // 2
    n = np.arange(-M, M + 1)
    coef = profile.coefficients()
    if len(profile.F) < 4 * M + 1:
        raise ValueError(f"the profile has {len(profile.F)} samples; {modes} modes need "
                         f"at least {4 * M + 1}")
    T = [c[(n[:, None] - n[None, :]) % len(profile.F)] for c in coef]   # Toeplitz
    k = 2 * np.pi * n / profile.period + bloch
    d = 1j * k                                          # D = diag(d)
    Tss, Tst, Ttt = T
    A0 = (d**2)[:, None] * Tss * (d**2)[None, :]        # D² T_ss D²
    A1 = 2 * (d**2)[:, None] * Tst * d[None, :]         # 2 D² T_st D
    A2 = (d**2)[:, None] * Ttt + Tss * (d**2)[None, :]  # D² T_tt + T_ss D²
    A3 = 2 * Tst * d[None, :]                           # 2 T_st D
    return [A0, A1, A2, A3, Ttt], k, n


def spectrum(profile: Profile, modes: int, bloch: float = 0.0,
             vectors: bool = True) -> Spectrum:
    """All exponents for 2⌊modes/2⌋+1 Fourier modes: the first companion form of the quartic
    pencil, with λ scaled by the largest |k_n| so that the blocks are of one size. The last
    block row is multiplied by A_4⁻¹ (A_4 = T_tt, the Toeplitz matrix of F_tt) so that a
    standard eigenproblem is solved; the generalised one (QZ) only if A_4 is singular."""
    import scipy.linalg as sl

    A, k, n = pencil(profile, modes, bloch)
    s = max(float(np.abs(k).max()), 2 * np.pi / profile.period)
    A = [a / s ** (4 - j) for j, a in enumerate(A)]   # λ = s μ
    m = len(k)
    Z, ident = np.zeros((m, m)), np.eye(m)
    top = np.block([[Z, ident, Z, Z], [Z, Z, ident, Z], [Z, Z, Z, ident]])
    last = -np.hstack(A[:4])
    try:
        C = np.vstack([top, np.linalg.solve(A[4], last)])
        mu, V = (np.linalg.eig(C) if vectors else (np.linalg.eigvals(C), None))
    except np.linalg.LinAlgError:
        C, B = np.vstack([top, last]), sl.block_diag(ident, ident, ident, A[4])
        mu, V = sl.eig(C, B, right=vectors) if vectors else (sl.eig(C, B, right=False), None)
    keep = np.isfinite(mu)
    return Spectrum(mu[keep] * s, None if V is None else V[:m, keep], n, profile.period,
                    bloch)


def _resolved_window(fine: np.ndarray, coarse: np.ndarray, zero: float) -> float:
    """The largest Λ such that every non-zero exponent of the coarse spectrum with |λ| < Λ
    is found in the fine one to MATCH_TOLERANCE."""
    lam = coarse[np.abs(coarse) > zero]
    if len(lam) == 0:
        return 0.0
    dist = np.abs(lam[:, None] - fine[None, :]).min(axis=1)
    bad = dist > MATCH_TOLERANCE * np.maximum(np.abs(lam), zero / ZERO_TOLERANCE)
    return float(np.abs(lam[bad]).min()) if bad.any() else float(np.inf)


def _ratio(lam: np.ndarray) -> np.ndarray:
    return np.abs(lam.real) / np.abs(lam)


def analyse(profile: Profile, modes: int = 64, bloch: tuple[float, ...] = (0.0,),
            oscillatory_tolerance: float = 1e-6) -> dict:
    """The spectrum summary for the report: per quasi-momentum θ = b·2π/P (b in ``bloch``),
    the exponents at N = ``modes`` and 2N modes, the window in which they agree, and in it
    min |Re λ|/|λ| over the non-zero exponents and the count of purely oscillatory ones
    (|Re λ| ≤ oscillatory_tolerance |λ|)."""
    P = profile.period
    k1 = 2 * np.pi / P
    zero = ZERO_TOLERANCE * k1
    per_bloch, best = [], None
    for b in bloch:
        theta = b * k1
        coarse = spectrum(profile, modes, theta)
        fine = spectrum(profile, 2 * modes, theta, vectors=False)
        lam = coarse.exponents
        window = _resolved_window(fine.exponents, lam, zero)
        is_zero = np.abs(lam) <= zero
        inside = ~is_zero & (np.abs(lam) < window)
        ratio = _ratio(np.where(is_zero, 1.0, lam))
        outside = ~is_zero & ~inside
        entry = {
            "bloch": float(b),
            "zero_exponents": int(is_zero.sum()),
            "resolved_window": window if np.isfinite(window) else None,
            "resolved": int(inside.sum()),
            "unresolved": int(outside.sum()),
            "min_decay_ratio": float(ratio[inside].min()) if inside.any() else None,
            "oscillatory_modes": int((inside & (ratio <= oscillatory_tolerance)).sum()),
            # what the raw spectrum says beyond the window (not evidence: not converged)
            "min_decay_ratio_unresolved": (float(ratio[outside].min()) if outside.any()
                                           else None),
        }
        per_bloch.append(entry)
        if inside.any():
            j = int(np.flatnonzero(inside)[np.argmin(ratio[inside])])
            if best is None or ratio[j] < best[0]:
                best = (float(ratio[j]), coarse, j)
        if b == bloch[0]:
            order = np.flatnonzero(inside)[np.argsort(np.abs(lam[inside]))][:LISTED]
            lowest = [{"exponent": [float(lam[j].real), float(lam[j].imag)],
                       "decay_ratio": float(ratio[j]),
                       "harmonic": int(coarse.harmonics[np.argmax(np.abs(coarse.modes[:, j]))])}
                      for j in order]
    ratios = [e["min_decay_ratio"] for e in per_bloch if e["min_decay_ratio"] is not None]
    out = {
        "period": float(P),
        "modes": 2 * (modes // 2) + 1,
        "check_modes": 2 * modes + 1,
        "definite": profile.definite,
        "min_decay_ratio": min(ratios) if ratios else None,
        "oscillatory_modes": sum(e["oscillatory_modes"] for e in per_bloch),
        "oscillatory_tolerance": oscillatory_tolerance,
        "match_tolerance": MATCH_TOLERANCE,
        "zero_tolerance": zero,
        "short_wave_ratio": profile.short_wave_ratio(),
        "bloch": per_bloch,
        "lowest": lowest,
    }
    if best is not None:
        r, spec, j = best
        s = P * np.arange(MODE_POINTS) / (MODE_POINTS - 1)
        p = spec.mode_values(j, s)
        lam = spec.exponents[j]
        out["extremal"] = {"exponent": [float(lam.real), float(lam.imag)], "decay_ratio": r,
                           "bloch": float(spec.bloch / k1), "s": s.tolist(),
                           "re": p.real.tolist(), "im": p.imag.tolist()}
    return out


def analyse_fabric(fabric: FabricField, period: float, modes: int = 64, axis: str = "x",
                   bloch: tuple[float, ...] = (0.0,), oscillatory_tolerance: float = 1e-6,
                   origin: tuple[float, float] = (0.0, 0.0),
                   across: tuple[float, float] = (-1.0, 1.0)) -> dict:
    """:func:`analyse` of a fabric field periodic along ``axis`` (see :func:`periodic_profile`)."""
    samples = max(512, 8 * modes + 16)   # Fourier coefficients up to 2·2N, unaliased
    prof = periodic_profile(fabric, period, axis, origin, across, samples)
    out = analyse(prof, modes, tuple(bloch), oscillatory_tolerance)
    return {"axis": axis, **out}
