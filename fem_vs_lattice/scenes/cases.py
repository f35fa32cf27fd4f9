"""Named parameter sets of the scenes that the studies and the report share: the quick report's
small scenes, the cross-check scenes both solvers run, and the cases the ladders and the
stability matrix vary. One place, so a study and the section that shows it cannot drift apart.
Each is a dict of scene overrides (a solver reads only its own parameters)."""

#: the paper's bilayer (Sec. 3): Gf / Gs = 100, lam = 20 G, film of 2 rows
PAPER_BILAYER = dict(Gs=2.0, lam_s=40.0, Gf=200.0, lam_f=4000.0, h=2)

#: small scenes of the quick report
WRINKLE_QUICK = {"L": 84, "H": 30, "lattice_H": 30, "strain_max": 0.06, "strain_step": 0.004}
#: R = 20 on a 46 x 24 block (also the JKR rows of the stability matrix)
JKR_QUICK = {"R": 20.0, "L": 46, "H": 24, "max_depth": 3.0}
#: two wrinkles of the paper's h = 2 bilayer, a small cylinder
PULLOFF_QUICK = {"h": 2, "L": 84, "H": 16, "R": 20, "eps": 0.5, "strain": 0.08, "max_depth": 4.0,
                 "min_step": 0.02, "force_deviation": 0.5, "cells_per_wavelength": 32}

#: the JKR case of the error ladder: R = 50 on a 100 x 50 block
JKR_LADDER = dict(G=2.0, lam=40.0, R=50.0, eps=0.5, sigma=1.5, rc=6.0, L=100, H=50, initial_gap=6.0,
                  max_depth=4.5)

#: the small pull-off cross-check scene (one wrinkle of the paper's h = 2 bilayer in contact):
#: two wrinkles of 42 on an 84 x 20 cell, R = 30; the ladder's, the sweeps' and the stability
#: matrix's pull-off case
PULLOFF_SMALL = dict(h=2, L=84, H=20, R=30.0, eps=0.5, strain=0.08, max_depth=4.5)
#: the FEM's own setting of the pull-off cross-check scenes: 32 intervals per wavelength, finer
#: than the scene's default (16, set for the paper's R = 2000) for their smaller cylinders
CROSSCHECK_FEM = {"cells_per_wavelength": 32}
#: the cross-check scene both solvers run, reduced so that the lattice fits this machine: eight
#: wrinkles of the paper's h = 2 bilayer at the paper's strain 0.1 on the lattice's reduced depth,
#: under a cylinder wide enough to touch four of them; travel 6.2, the reference travel (the
#: report's preload study of this scene runs deeper ones)
CROSSCHECK = {"h": 2, "L": 337, "H": 30, "R": 1000, "eps": 0.5, "strain": 0.1, "max_depth": 6.2}
