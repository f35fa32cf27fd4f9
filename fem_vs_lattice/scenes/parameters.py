"""Parameter groups that several scenes declare identically (paper symbols, units, bounds)."""
from __future__ import annotations

from fem_vs_lattice.scenes.base import Parameter


def bilayer_parameters(h):
    """Film on substrate (paper Sec. 3 and 5): the paper's moduli, film thickness `h` rows."""
    return (
        Parameter("Gs", 2.0, "e/r0^2", "substrate shear modulus", minimum=0),
        Parameter("lam_s", 40.0, "e/r0^2", "substrate Lame lambda", minimum=0),
        Parameter("Gf", 200.0, "e/r0^2", "film shear modulus", minimum=0),
        Parameter("lam_f", 4000.0, "e/r0^2", "film Lame lambda", minimum=0),
        Parameter("h", h, "r0", "film thickness (element rows)", kind=int, minimum=0),
    )


def adhesion_parameters(eps):
    """The indenter's Lennard-Jones particles (paper Sec. 4 and 5): well depth `eps`."""
    return (
        Parameter("eps", eps, "e", "L-J well depth", minimum=0),
        Parameter("sigma", 1.5, "r0", "L-J length", minimum=0),
        Parameter("rc", 6.0, "r0", "L-J cutoff", minimum=0),
    )
