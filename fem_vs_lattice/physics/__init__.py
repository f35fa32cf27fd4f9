"""What both solvers' results are measured with, identically: the closed-form references, the
adhesion law derived from the lattice's structure, the contact definition, surface spectra."""
