"""The paper's dispersion criterion, with the gradient term of the full linearisation
(docs/theory.md §6, prediction).

Freezing the coefficients of Δ(F:∇∇ψ) = F:∇∇Δψ + 2 ∂_m F_ij ∂_m∂_i∂_j ψ + (ΔF):∇∇ψ at a
point and seeking ψ ∝ exp(i s k̂·r) (|k̂| = 1) gives, with a = k̂·F·k̂, b = k̂_m k̂_i k̂_j ∂_m F_ij
and c = k̂·ΔF·k̂,

    a s² - 2i b s - c = 0,   s = (i b ± √(a c - b²)) / a.

A real wavenumber (a purely oscillatory, hyperbolic-like solution, the paper's meaning) needs
b = 0 and c > 0: along the directions where the cubic form b vanishes (there is always one),
k² = c/a. The paper's own form drops b (its linearisation point has ∇F = 0) and takes
k*² = max over all directions of c/a (the largest generalised eigenvalue of ΔF v = k² F v);
it is reported too, as ``without_gradient``. Both are frozen-coefficient heuristics, justified
only for waves short compared with the length ℓ_F on which F varies; the fraction where
2π/k* < ℓ_F = min(|F|/|∇F|, √(|F|/|ΔF|)) is reported as ``frozen_justified_fraction``.
"""

from __future__ import annotations

import numpy as np

from workbench.continuum.fabric import FabricField, FabricSample

#: ΔF counts as signal only where its spectral norm exceeds this many noise levels
NOISE_SIGMAS = 3.0
#: directions sampled on [0, π] to bracket the zeros of the cubic form b(θ)
DIRECTIONS = 180
#: points per batch of the direction scan
CHUNK = 4096
#: the gradient term counts as absent where 2|b|/(k a) is below this at every direction
NO_GRADIENT = 1e-9


def largest_generalised_eigenvalue(D: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Largest real μ with det(D - μF) = 0 for 2×2 symmetric D and definite F, per point."""
    a = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] ** 2
    b = -(D[:, 0, 0] * F[:, 1, 1] + D[:, 1, 1] * F[:, 0, 0] - 2 * D[:, 0, 1] * F[:, 0, 1])
    c = D[:, 0, 0] * D[:, 1, 1] - D[:, 0, 1] ** 2
    disc = np.maximum(b * b - 4 * a * c, 0.0)  # real for definite F (symmetric-definite pencil)
    return (-b + np.sqrt(disc)) / (2 * a)


def fabric_gradient(fabric: FabricField, points: np.ndarray, step: float) -> np.ndarray:
    """∂_m F_ij at points, (N, 2, 2, 2) with the derivative index first, by central
    differences of F (the fields are smooth on the scale of ``step``)."""
    G = np.empty((len(points), 2, 2, 2))
    for m in range(2):
        e = np.zeros(2)
        e[m] = step
        G[:, m] = (fabric.evaluate(points + e).F - fabric.evaluate(points - e).F) / (2 * step)
    return G


def _forms(F, D, G, theta):
    """a, b, c of the module docstring at directions theta (T,), per point: (N, T) each."""
    k = np.stack([np.cos(theta), np.sin(theta)], 1)                  # (T, 2)
    kk = np.einsum("ti,tj->tij", k, k).reshape(len(k), 4)
    kkk = np.einsum("tm,ti,tj->tmij", k, k, k).reshape(len(k), 8)
    # contractions over the tensor indices as matrix products (BLAS)
    a = F.reshape(len(F), 4) @ kk.T
    c = D.reshape(len(D), 4) @ kk.T
    b = G.reshape(len(G), 8) @ kkk.T
    return a, b, c


def _b_at(F, G, theta):
    """b at one direction per point."""
    k = np.stack([np.cos(theta), np.sin(theta)], 1)                  # (N, 2)
    return np.einsum("nm,ni,nj,nmij->n", k, k, k, G)


def _ac_at(F, D, theta):
    k = np.stack([np.cos(theta), np.sin(theta)], 1)
    return np.einsum("ni,nij,nj->n", k, F, k), np.einsum("ni,nij,nj->n", k, D, k)


def wavenumbers(fs: FabricSample, G: np.ndarray) -> dict[str, np.ndarray]:
    """Per point (definite F): k* with the gradient term, k* without it (the paper's form),
    the gradient term's weight 2|b|/(k a) along the paper's direction, and ℓ_F."""
    F, D = fs.F, fs.lap
    mu0 = largest_generalised_eigenvalue(D, F)
    k0 = np.sqrt(np.maximum(mu0, 0.0))
    theta = np.linspace(0.0, np.pi, DIRECTIONS + 1)
    a, b, c = _forms(F, D, G, theta)
    # k² = c/a where b = 0 and c > 0: grid directions where b is negligible, and the zeros of
    # b bracketed between neighbouring grid directions
    scale = np.maximum(k0, 1e-300)[:, None] * a
    flat = np.abs(2 * b) <= NO_GRADIENT * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        ca = c / a
    k2 = np.where(flat & (c > 0), ca, 0.0).max(axis=1)
    sign_change = (np.sign(b[:, :-1]) * np.sign(b[:, 1:]) < 0)
    pi_, ti = np.nonzero(sign_change)
    if len(pi_):
        lo, hi = theta[ti], theta[ti + 1]
        t0, t1 = lo.copy(), hi.copy()
        f0 = _b_at(F[pi_], G[pi_], t0)
        for _ in range(40):
            tm = 0.5 * (t0 + t1)
            fm = _b_at(F[pi_], G[pi_], tm)
            same = np.sign(fm) == np.sign(f0)
            t0, f0, t1 = np.where(same, tm, t0), np.where(same, fm, f0), np.where(same, t1, tm)
        ar, cr = _ac_at(F[pi_], D[pi_], 0.5 * (t0 + t1))
        np.maximum.at(k2, pi_, np.where(cr > 0, cr / ar, 0.0))
    k = np.sqrt(k2)
    # the gradient term's weight at the paper's direction (the eigenvector of the pencil)
    w0 = np.argmax(np.where(a > 0, ca, -np.inf), axis=1)
    rows = np.arange(len(F))
    weight = np.where(k0 > 0, 2 * np.abs(b[rows, w0]) / (np.maximum(k0, 1e-300) * a[rows, w0]),
                      0.0)
    nF = np.linalg.norm(F, axis=(1, 2))
    nG = np.sqrt((G ** 2).sum(axis=(1, 2, 3)))
    nD = np.linalg.norm(D, axis=(1, 2))
    with np.errstate(divide="ignore"):
        lF = np.minimum(np.where(nG > 0, nF / np.where(nG > 0, nG, 1), np.inf),
                        np.where(nD > 0, np.sqrt(nF / np.where(nD > 0, nD, 1)), np.inf))
    return {"k": k, "k_without_gradient": k0, "gradient_weight": weight,
            "variation_length": lF}


def _fractions(k, definite, significant, L, lcg):
    """Boolean masks: oscillatory (2π/k* in [lcg, L], ΔF above noise), unresolved
    (2π/k* < lcg), noise (fits and resolved, but ΔF within the noise)."""
    with np.errstate(divide="ignore"):
        wavelength = np.where(k > 0, 2 * np.pi / np.where(k > 0, k, 1), np.inf)
    fits = definite & (wavelength <= L)
    return {"oscillatory": fits & (wavelength >= lcg) & significant,
            "unresolved": definite & (wavelength < lcg),
            "noise": fits & (wavelength >= lcg) & ~significant}, wavelength


def predict(fabric: FabricField, fs: FabricSample, points: np.ndarray, definite: np.ndarray,
            L: float, lcg: float, area_threshold: float) -> tuple[dict, dict]:
    """The prediction's report numbers and its per-point arrays (for maps)."""
    from workbench.continuum.fabric import spectral_norm

    noise = fabric.laplacian_noise(points)
    significant = spectral_norm(fs.lap) > NOISE_SIGMAS * noise
    step = 1e-4 * max(L, 10 * lcg)
    G = fs.grad if fs.grad is not None else fabric_gradient(fabric, points, step)
    n = len(points)
    k = {key: np.zeros(n) for key in ("k", "k_without_gradient", "gradient_weight",
                                      "variation_length")}
    # where ∇F = 0 and ΔF = 0 the forms b and c vanish: k* = 0 and ℓ_F = ∞ exactly, no
    # direction scan needed (a constant fabric skips it everywhere)
    varies = (G != 0).any(axis=(1, 2, 3)) | (fs.lap != 0).any(axis=(1, 2))
    k["variation_length"][definite & ~varies] = np.inf
    idx = np.nonzero(definite & varies)[0]
    for lo in range(0, len(idx), CHUNK):   # (points × directions) arrays stay small
        sel = idx[lo:lo + CHUNK]
        sub = FabricSample(fs.F[sel], fs.div[sel], fs.lap[sel])
        for key, v in wavenumbers(sub, G[sel]).items():
            k[key][sel] = v
    masks, wavelength = _fractions(k["k"], definite, significant, L, lcg)
    masks0, _ = _fractions(k["k_without_gradient"], definite, significant, L, lcg)
    frac = {name: float(m.sum() / n) for name, m in masks.items()}
    frac0 = {name: float(m.sum() / n) for name, m in masks0.items()}
    justified = masks["oscillatory"] & (wavelength < k["variation_length"])
    finite = wavelength[np.isfinite(wavelength)]
    fires = frac["oscillatory"] > area_threshold
    osc = masks["oscillatory"]
    has_k0 = k["k_without_gradient"] > 0
    numbers = {
        "fires": bool(fires),
        "k_star_max": float(k["k"].max()),
        "max_kL_over_2pi": float(k["k"].max() * L / (2 * np.pi)),
        "min_wavelength": float(finite.min()) if finite.size else None,
        "oscillatory_area_fraction": frac["oscillatory"],
        "unresolved_area_fraction": frac["unresolved"],
        "noise_area_fraction": frac["noise"],
        "laplacian_noise": noise,
        "noise_sigmas": NOISE_SIGMAS,
        "frozen_justified_fraction": float(justified.sum() / n),
        "median_wavelength_over_variation_length": (
            float(np.median(wavelength[osc] / k["variation_length"][osc])) if osc.any()
            else None),
        "gradient_weight_median": (float(np.median(k["gradient_weight"][has_k0]))
                                   if has_k0.any() else None),
        "without_gradient": {
            "k_star_max": float(k["k_without_gradient"].max()),
            "oscillatory_area_fraction": frac0["oscillatory"],
            "unresolved_area_fraction": frac0["unresolved"],
            "noise_area_fraction": frac0["noise"],
            "fires": bool(frac0["oscillatory"] > area_threshold),
        },
    }
    region = np.zeros(n, dtype=int)          # 0: no real wavenumber in range
    region[masks["noise"]] = 3
    region[masks["unresolved"]] = 2
    region[osc] = 1
    arrays = {"k_star": k["k"], "k_star_without_gradient": k["k_without_gradient"],
              "prediction_region": region}
    return numbers, arrays
