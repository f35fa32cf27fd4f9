"""Closed-form references: every analytic formula the project compares against lives here.

Sources: PHYSICS.md and the paper (Eqs. 3-6). Units: stress in units of the (substrate) shear
modulus G, length in lattice spacings r0, 2D force per unit out-of-plane thickness.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def neo_hookean_energy_density(F, G, lam):
    """2D compressible neo-Hookean energy per reference area (PHYSICS.md):

        W(F) = G/2 (I1 - 2) - G ln J + lam/2 (ln J)^2,   I1 = tr(F^T F), J = det F.

    F has shape (..., 2, 2); returns shape (...). J <= 0 is refused.
    """
    F = np.asarray(F, dtype=float)
    J = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    if np.any(J <= 0):
        raise ValueError(f"det F must be positive, got min J = {np.min(J)}")
    I1 = np.sum(F * F, axis=(-2, -1))
    lnJ = np.log(J)
    return 0.5 * G * (I1 - 2.0) - G * lnJ + 0.5 * lam * lnJ**2


def first_piola_stress(F, G, lam):
    """P = dW/dF = G F + (lam ln J - G) F^-T for the energy above."""
    F = np.asarray(F, dtype=float)
    J = np.linalg.det(F)
    if np.any(J <= 0):
        raise ValueError(f"det F must be positive, got min J = {np.min(J)}")
    FinvT = np.swapaxes(np.linalg.inv(F), -1, -2)
    return G * F + (lam * np.log(J) - G)[..., None, None] * FinvT


def uniaxial_plane_strain(G, lam, stretch):
    """Homogeneous plane-strain uniaxial state F = diag(stretch, t) with free lateral faces.

    The lateral stretch t solves P_yy = 0, i.e. G (t^2 - 1) + lam ln(stretch t) = 0, and the
    nominal (first Piola) stress is P_xx = G stretch + (lam ln J - G) / stretch, J = stretch t.
    Returns dict(stretch, lateral_stretch, nominal_stress).
    """
    if G <= 0 or lam <= 0 or stretch <= 0:
        raise ValueError(f"need G > 0, lam > 0, stretch > 0; got G={G}, lam={lam}, stretch={stretch}")

    def lateral_residual(t):
        return G * (t * t - 1.0) + lam * np.log(stretch * t)

    # the residual increases monotonically in t; bracket the root generously
    lo, hi = 1e-6, 1.0
    while lateral_residual(hi) < 0:
        hi *= 2.0
    t = brentq(lateral_residual, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500)
    J = stretch * t
    P_xx = G * stretch + (lam * np.log(J) - G) / stretch
    return {"stretch": float(stretch), "lateral_stretch": float(t), "nominal_stress": float(P_xx)}


# ----------------------------------------------------------------------------------------------
# Wrinkling of a stiff film on a soft substrate (paper Sec. 3, Eq. 3).

def wrinkle_onset_strain(Gs, Gf):
    """Critical compressive strain, paper Eq. (3): eps_w = 1/4 (3 Gs / Gf)^(2/3)."""
    return 0.25 * (3.0 * Gs / Gf) ** (2.0 / 3.0)


def wrinkle_wavelength(h, Gs, Gf):
    """Onset wavelength, paper Eq. (3): lambda_w = 2 pi h (Gf / (3 Gs))^(1/3)."""
    return 2.0 * np.pi * h * (Gf / (3.0 * Gs)) ** (1.0 / 3.0)


# ----------------------------------------------------------------------------------------------
# 2D (cylindrical) JKR contact on an incompressible half space (paper Sec. 4, Eqs. 4-6), per unit
# out-of-plane thickness; P > 0 compressive, a the contact half-width. In terms of the plane-strain
# modulus E* = E/(1 - nu^2) = 4G (nu = 1/2) these are the usual pi E* a^2/(4R) - sqrt(2 pi E* a gamma).

def jkr_force(a, G, R, gamma):
    """Paper Eq. (4): P = pi G a^2 / R - 2 sqrt(2 pi G a gamma)."""
    a = np.asarray(a, dtype=float)
    return np.pi * G * a * a / R - 2.0 * np.sqrt(2.0 * np.pi * G * a * gamma)


def jkr_pull_off_force(G, R, gamma):
    """Magnitude of the pull-off force, paper Eq. (5): |P_cr| = 3 (pi G gamma^2 R / 4)^(1/3).

    The paper's P_cr = -jkr_pull_off_force(...): the minimum of Eq. (4) over a (load control).
    """
    return 3.0 * (np.pi * G * gamma * gamma * R / 4.0) ** (1.0 / 3.0)


def jkr_pull_off_contact_radius(G, R, gamma):
    """Contact half-width at pull-off, paper Eq. (6): a_cr = (gamma / (2 pi G))^(1/3) R^(2/3)."""
    return (gamma / (2.0 * np.pi * G)) ** (1.0 / 3.0) * R ** (2.0 / 3.0)


def fit_jkr_gamma(a, P, G, R, weights=None):
    """Least-squares gamma from (a, P) points and Eq. (4), G and R given (the paper's fit, Sec. 4).

    Eq. (4) is linear in q = sqrt(gamma): P = A(a) - B(a) q with A = pi G a^2/R and
    B = 2 sqrt(2 pi G a), so minimising sum w (P - A + B q)^2 over q >= 0 is closed form,
    q = max(0, sum w B (A - P) / sum w B^2); returns gamma = q^2. ``weights`` w: one per point
    (default 1).
    """
    a = np.asarray(a, dtype=float)
    P = np.asarray(P, dtype=float)
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float)
    if a.shape != P.shape or w.shape != a.shape or a.size == 0 or np.any(a < 0) or np.any(w < 0):
        raise ValueError(f"need matching non-empty a >= 0, P and weights >= 0, got shapes {a.shape}, "
                         f"{P.shape}, {w.shape}")
    A = np.pi * G * a * a / R
    B = 2.0 * np.sqrt(2.0 * np.pi * G * a)
    q = max(0.0, float(np.sum(w * B * (A - P)) / np.sum(w * B * B)))
    return q * q


def plane_strain_modulus(G, lam):
    """Plane-strain modulus E* = E / (1 - nu^2) = 2 G / (1 - nu) of the linearised energy above,
    nu = lam / (2 (lam + G)) (lam the 3D Lame parameter, as in W(F)):

        E* = 4 G (lam + G) / (lam + 2 G),   which is 4 G for lam -> infinity (Eqs. 4-6).

    Linear theory puts E*/4 in place of G in Eqs. 4-6 for a compressible half space.
    """
    if G <= 0 or lam <= 0:
        raise ValueError(f"need G > 0 and lam > 0, got G={G}, lam={lam}")
    return 4.0 * G * (lam + G) / (lam + 2.0 * G)


def tabor_parameter(R, gamma, E_star, z0):
    """Tabor's parameter mu = (R gamma^2 / (E*^2 z0^3))^(1/3) (D. Tabor, J. Colloid Interface
    Sci. 58, 2 (1977); D. Maugis, J. Colloid Interface Sci. 150, 243 (1992) uses
    lambda = 1.16 mu): the elastic neck height at the contact edge, (R gamma^2 / E*^2)^(1/3),
    over the interaction range z0 (here the adhesion law's equilibrium gap). JKR (Eqs. 4-6)
    is the limit mu >> 1 (in practice mu > ~5); for mu ~ 1 the finite range of the attraction
    matters (Maugis-Dugdale regime; for cylinders: J. M. Baney and C.-Y. Hui, J. Adhesion Sci.
    Technol. 11, 393 (1997)). E* is the plane-strain modulus (`plane_strain_modulus`).
    """
    if min(R, gamma, E_star, z0) <= 0:
        raise ValueError(f"need R, gamma, E*, z0 > 0, got {R}, {gamma}, {E_star}, {z0}")
    return (R * gamma * gamma / (E_star * E_star * z0 ** 3)) ** (1.0 / 3.0)
