"""A LAMMPS session holding one lattice, driven quasi-statically from Python.

The session builds the system from a `Lattice` (builders.py), holds boundary groups in
displacement control with `fix setforce` (whose vector is the force the solid exerts on the group,
read before it is zeroed, as the published scripts read the indenter force), and runs energy
minimisations whose convergence is checked on the force norm, not only on energy.

A minimisation that stops for any reason other than meeting the force tolerance raises
`MinimizationFailed` with its statistics; a LAMMPS error (e.g. an inverted element) raises
`LatticeError` carrying LAMMPS's message. No half-converged state is returned as a result.
A graded lattice's hanging nodes are tied to their masters (`ties`), which LAMMPS's minimisers
cannot keep: `minimize` refuses such a lattice, which `newton_min` minimises instead.

On several MPI ranks (`mpi_world`) every rank builds the same session and makes the same calls:
per-atom data are gathered to (and scattered from) every rank by LAMMPS's collective
gather/scatter, positions being set are rank 0's (broadcast, so all ranks hold the same state bit
for bit), and what only rank 0 has (the data file it reads, the log it writes) is made or read on
rank 0 and the outcome broadcast.
"""
from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass

import numpy as np

from . import mpi_world
from .builders import Lattice
from .datafile import coefficient_commands, write_data_file
from .lammps_library import new_lammps
from .ties import has_ties, hanging_dofs

#: Default tolerance on the largest force component, in units of G r0 (substrate G).
DEFAULT_FORCE_TOLERANCE = 1e-8
#: LAMMPS metal units: pressure*volume (bar A^3) per energy unit (eV), to read `compute stress/atom`.
NKTV2P_METAL = 1.6021765e6


class LatticeError(RuntimeError):
    """LAMMPS stopped with an error; the message is LAMMPS's own."""


class MinimizationFailed(RuntimeError):
    """A minimisation ended without meeting the force tolerance. The message ends with what the
    minimiser spent (iterations, force evaluations, factorisations where it made some) and LAMMPS's
    stopping criterion where it was LAMMPS's, read from ``stats`` (a :class:`MinimizationStats` or
    a `lattice.newton_min.NewtonStats`)."""

    def __init__(self, message, stats):
        spent = [f"{stats.iterations} iterations", f"{stats.force_evaluations} force evaluations"]
        if getattr(stats, "factorizations", 0):
            spent.append(f"{stats.factorizations} factorisations")
        if getattr(stats, "stopping_criterion", None):
            spent.append(f"LAMMPS stopped: {stats.stopping_criterion}")
        super().__init__(f"{message}; {', '.join(spent)}")
        self.stats = stats


@dataclass
class MinimizationStats:
    stopping_criterion: str
    iterations: int
    force_evaluations: int
    energy: float
    max_force: float
    force_norm: float


def _id_ranges(ids):
    """Compress sorted atom ids into LAMMPS 'A:B' ranges."""
    ids = np.unique(np.asarray(ids, dtype=np.int64))
    if len(ids) == 0:
        return []
    breaks = np.flatnonzero(np.diff(ids) != 1)
    starts = np.concatenate([[ids[0]], ids[breaks + 1]])
    ends = np.concatenate([ids[breaks], [ids[-1]]])
    return [f"{a}" if a == b else f"{a}:{b}" for a, b in zip(starts, ends)]


def _longest_bond(lattice: Lattice) -> float:
    """Longest bond of the reference lattice, periodic images taken nearest."""
    d = lattice.positions[lattice.bonds[:, 0]] - lattice.positions[lattice.bonds[:, 1]]
    if lattice.periodic_x:
        length = lattice.box[0][1] - lattice.box[0][0]
        d[:, 0] -= length * np.round(d[:, 0] / length)
    return float(np.hypot(d[:, 0], d[:, 1]).max()) if len(d) else 0.0


class Closing:
    """`with` support for objects that own a LAMMPS instance and release it in close()."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LatticeSession(Closing):
    """One LAMMPS instance with one lattice (and optionally extra atoms, e.g. an indenter).

    box: ((xlo, xhi), (ylo, yhi)) overriding lattice.box (e.g. room above for an indenter);
    y is shrink-wrapped unless given, x is periodic when the lattice is.
    max_step: the largest atom move of a line-search trial (LAMMPS's `min_modify dmax`).
    """

    def __init__(self, lattice: Lattice, box=None, workdir=None, min_style="cg",
                 force_tolerance=DEFAULT_FORCE_TOLERANCE, extra_setup=(), cmdargs=None,
                 max_step=0.1):
        self.lattice = lattice
        self._tmp = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="fem_vs_lattice-lmp-")
            workdir = self._tmp.name
        self.workdir = workdir
        self.log_path = os.path.join(workdir, "log.lammps")
        args = ["-log", self.log_path, "-screen", "none", "-nocite"] if cmdargs is None else cmdargs
        self.lmp = new_lammps(args)
        self.min_style = min_style
        self.force_tolerance = force_tolerance
        self.force_evaluations = 0
        self._fix_count = 0
        self._stress_compute = False
        self._groups = {}                                   # name -> zero-based atom indices
        self._held = np.zeros((lattice.n_atoms, 2), dtype=bool)  # dofs under `hold`
        self._untracked_holds = []
        # one data file, written by rank 0 before any rank reaches read_data (the broadcast
        # waits for it); every rank must name a file that exists, rank 0 reads it
        data_path = None
        if mpi_world.rank() == 0:
            data_path = os.path.join(workdir, "lattice.data")
            write_data_file(data_path, lattice, box)
        data_path = mpi_world.bcast_object(data_path)
        x_boundary = "p" if lattice.periodic_x else "s"
        self.commands(
            "units metal",
            "dimension 2",
            f"boundary {x_boundary} s p",
            "atom_style molecular",
            "atom_modify map array sort 0 0.0",
            "bond_style harmonic",
            "improper_style neohookean",
            *extra_setup,
            f"read_data {data_path}",
            *coefficient_commands(lattice),
            # bonded neighbours must be ghost atoms: 3 covers the uniform lattice's diagonals
            # (sqrt 2) stretched by half; a graded lattice's coarse ones need more
            f"comm_modify cutoff {max(3.0, 1.5 * _longest_bond(lattice)):.6g}",
            "neighbor 0.5 bin",
            "neigh_modify delay 0 every 1 check yes",
            "thermo_style custom step pe fmax fnorm",
            "thermo_modify norm no",
            f"min_style {min_style}",
        )
        # the tolerance is on the largest force component; hftn refuses `min_modify norm` and
        # stops on the two-norm, which bounds the largest component from above
        if min_style != "hftn":
            self.commands("min_modify norm max")
        # largest atom move of a line-search trial (LAMMPS's dmax, default 0.1). A stiff film
        # needs it smaller: on a Gf/Gs = 100 bilayer column compressed 2 %, CG with 0.1 stalled
        # at max force 0.34 after 1e5 iterations; with 0.01 it converged in 2294 iterations.
        self.commands(f"min_modify dmax {max_step:.6g}")
        for name, indices in lattice.groups.items():
            self.define_group(name, np.asarray(indices) + 1)

    # -- commands and state -------------------------------------------------------------
    def commands(self, *cmds):
        for cmd in cmds:
            try:
                self.lmp.command(cmd)
            except Exception as exc:  # LAMMPS raises a bare Exception with its message
                raise LatticeError(f"LAMMPS failed on '{cmd}': {exc}") from exc

    def evaluate(self):
        """One force evaluation (`run 0`) at the current positions.

        A `run` clears only the forces of the `atom_modify first` group when `neigh_modify
        include` is set (LAMMPS's Verlet::force_clear; the minimisers clear all atoms), so the
        bonded forces of the other atoms would pile up from one `run 0` to the next (seen: the
        indentation block's forces away from the surface grew by the same 12 per `run 0` at fixed
        positions). The energy is unaffected; the forces are cleared here first.
        """
        f = self.lmp.numpy.extract_atom("f")
        if f is not None:
            f[:] = 0.0
        self.commands("run 0 post no")

    def define_group(self, name, atom_ids):
        ranges = _id_ranges(atom_ids)
        if not ranges:
            raise ValueError(f"group {name} would be empty")
        members = np.asarray(atom_ids, dtype=np.int64) - 1
        self._groups[name] = np.union1d(self._groups.get(name, members), members)
        for k in range(0, len(ranges), 500):
            self.commands(f"group {name} id " + " ".join(ranges[k:k + 500]))

    def positions(self) -> np.ndarray:
        """(n, 2) positions ordered by atom id (unwrapped in x through image flags)."""
        n = self.lmp.get_natoms()
        x = np.ctypeslib.as_array(self.lmp.gather_atoms("x", 1, 3)).reshape(n, 3)
        image = np.ctypeslib.as_array(self.lmp.gather_atoms("image", 0, 1)).astype(np.int64)
        ix = (image & 1023) - 512
        (xlo, xhi), _ = self.box()
        x[:, 0] += ix * (xhi - xlo)
        return x[:, :2].copy()

    def forces(self) -> np.ndarray:
        """(n, 2) forces ordered by atom id, after a fresh evaluation."""
        self.evaluate()
        return self.last_forces()

    def last_forces(self) -> np.ndarray:
        """(n, 2) forces ordered by atom id at the last evaluation (no new one)."""
        n = self.lmp.get_natoms()
        return np.ctypeslib.as_array(self.lmp.gather_atoms("f", 1, 3)).reshape(n, 3)[:, :2].copy()

    def set_positions(self, positions):
        """Move every atom to `positions` (n, 2), ordered by id. In a periodic x the positions are
        wrapped into the box here and the image flags cleared (LAMMPS itself only wraps atoms
        that are less than one period outside)."""
        n = self.lmp.get_natoms()
        x = np.zeros((n, 3))
        x[:, :2] = mpi_world.bcast_array(positions)
        if self.lattice.periodic_x:
            (xlo, xhi), _ = self.box()
            x[:, 0] = xlo + np.mod(x[:, 0] - xlo, xhi - xlo)
        self.lmp.scatter_atoms("x", 1, 3, np.ctypeslib.as_ctypes(x.ravel()))
        image = np.full(n, 512 | (512 << 10) | (512 << 20), dtype=np.int32)  # all flags zero
        self.lmp.scatter_atoms("image", 0, 1, np.ctypeslib.as_ctypes(image))
        self.evaluate()

    def box(self):
        lo, hi, *_ = self.lmp.extract_box()
        return (lo[0], hi[0]), (lo[1], hi[1])

    def hold(self, group, x=True, y=True) -> str:
        """Hold a group's x and/or y in place (displacement control); returns the fix id whose
        vector is the force the rest of the system exerts on the group."""
        self._fix_count += 1
        fid = f"hold{self._fix_count}_{group}"
        fx = "0.0" if x else "NULL"
        fy = "0.0" if y else "NULL"
        self.commands(f"fix {fid} {group} setforce {fx} {fy} 0.0")
        if group in self._groups:
            self._held[self._groups[group], 0] |= x
            self._held[self._groups[group], 1] |= y
        else:  # a group made by a raw LAMMPS command: its atoms are unknown here
            self._untracked_holds.append(group)
        return fid

    def free_dofs(self) -> np.ndarray:
        """Indices into the (2n,) position vector (dof 2i + c: atom i, axis c) of the dofs that no
        `hold` fixes and no tie makes follow others (a graded lattice's hanging nodes): the
        unknowns of a minimisation done outside LAMMPS (newton_min)."""
        if self._untracked_holds:
            raise LatticeError(f"held groups {self._untracked_holds} were not defined through "
                               f"define_group: their dofs are unknown")
        return np.setdiff1d(np.flatnonzero(~self._held.ravel()), hanging_dofs(self.lattice))

    def held_force(self, fix_id) -> np.ndarray:
        """(fx, fy) exerted on the held group at the last force evaluation."""
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR
        return np.array([self.lmp.extract_fix(fix_id, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, k)
                         for k in (0, 1)])

    def pair_energy(self) -> float:
        """The pair styles' energy (LAMMPS's ``evdwl``) at the last force evaluation, without a
        new one; LAMMPS refuses if that evaluation did not tally energy."""
        try:
            return float(self.lmp.get_thermo("evdwl"))
        except Exception as exc:
            raise LatticeError(f"LAMMPS could not report the pair energy: {exc}") from exc

    def write_dump(self, path):
        """Append a frame (id type x y fx fy sxx syy sxy) of the current state to a LAMMPS text
        dump at `path` (OVITO and ParaView read it); one force evaluation.

        s?? is `compute stress/atom` (virial stress times volume, bar A^3 in metal units): divide
        by NKTV2P_METAL x the atom's area for a stress, tensile positive.
        Collective: every rank calls it, rank 0 writes.
        """
        if not self._stress_compute:
            self.commands("compute fvl_stress all stress/atom NULL",
                          "compute fvl_stress_sum all reduce sum c_fvl_stress[2]")
            self._stress_compute = True
        # a thermo output that needs the per-atom virial makes LAMMPS tally it in this run 0
        self.commands("thermo_style custom step pe fmax fnorm c_fvl_stress_sum")
        self.evaluate()
        self.commands(f"write_dump all custom {path} id type x y fx fy c_fvl_stress[1] "
                      f"c_fvl_stress[2] c_fvl_stress[4] modify sort id append yes",
                      "thermo_style custom step pe fmax fnorm")

    def energy(self) -> float:
        self.evaluate()
        return float(self.lmp.get_thermo("pe"))

    # -- minimisation --------------------------------------------------------------------
    def minimize(self, force_tolerance=None, max_iterations=100000,
                 max_force_evaluations=None, restarts=5) -> MinimizationStats:
        """Minimise the energy until the largest force component is below the tolerance.

        CG's line search works on energy differences; on large lattices (~1e5 atoms) these drown
        in round-off before the forces are small ("linesearch alpha is zero"). A fresh start of
        the minimiser (new search direction, fresh line search) then still makes progress, so up
        to `restarts` restarts are made while the largest force keeps falling.

        Refused (LatticeError) on a lattice with hanging nodes: LAMMPS's minimisers would move
        them off their masters' interpolation, where the graded lattice is no longer the
        discretisation of the continuum (its affine patch test fails).
        """
        if has_ties(self.lattice):
            raise LatticeError(f"LAMMPS's min_style {self.min_style} cannot keep the "
                               f"{len(self.lattice.ties.hanging)} hanging nodes of this graded "
                               f"lattice tied to their masters: minimise it with "
                               f"lattice.newton_min.newton_minimize")
        ftol = self.force_tolerance if force_tolerance is None else force_tolerance
        max_eval = max_force_evaluations or 10 * max_iterations
        total_iter = total_eval = 0
        best = np.inf
        for _ in range(restarts + 1):
            self.commands(f"minimize 0.0 {ftol:.6g} {max_iterations} {max_eval}")
            stats = self._last_minimization_stats()
            total_iter += stats.iterations
            total_eval += stats.force_evaluations
            self.force_evaluations += stats.force_evaluations
            if (stats.max_force <= ftol or not np.isfinite(stats.max_force)
                    or "alpha is zero" not in stats.stopping_criterion
                    or stats.max_force >= best):
                break
            best = stats.max_force
        stats.iterations, stats.force_evaluations = total_iter, total_eval
        if not np.isfinite(stats.max_force) or stats.max_force > ftol:
            raise MinimizationFailed(
                f"minimisation stopped with max force {stats.max_force:.3e} > tolerance {ftol:.1e}",
                stats)
        return stats

    def _last_minimization_stats(self) -> MinimizationStats:
        """Read from LAMMPS's log, which only rank 0 writes; every rank gets rank 0's reading
        (or its error), so that all take the same branch after a minimisation."""
        outcome = None
        if mpi_world.rank() == 0:
            try:
                outcome = self._read_minimization_stats()
            except LatticeError as exc:
                outcome = exc
        outcome = mpi_world.bcast_object(outcome)
        if isinstance(outcome, LatticeError):
            raise outcome
        return outcome

    def _read_minimization_stats(self) -> MinimizationStats:
        with open(self.log_path) as fh:
            text = fh.read()
        block = text[text.rfind("Minimization stats:"):]
        crit = re.search(r"Stopping criterion = (.*)", block)
        iters = re.search(r"Iterations, force evaluations = (\d+) (\d+)", block)
        fnorm = re.search(r"Force two-norm initial, final = \S+ (\S+)", block)
        fmax = re.search(r"Force max component initial, final = \S+ (\S+)", block)
        energy = re.search(r"Energy initial, next-to-last, final =\s*\n\s*\S+\s+\S+\s+(\S+)", block)
        if not (crit and iters and fnorm and fmax and energy):
            raise LatticeError(f"could not read LAMMPS's minimisation statistics from {self.log_path}")
        return MinimizationStats(
            stopping_criterion=crit.group(1).strip(),
            iterations=int(iters.group(1)),
            force_evaluations=int(iters.group(2)),
            energy=float(energy.group(1)),
            max_force=float(fmax.group(1)),
            force_norm=float(fnorm.group(1)),
        )

    def close(self):
        if self.lmp is not None:
            self.lmp.close()
            self.lmp = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
