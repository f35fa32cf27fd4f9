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
