/* ----------------------------------------------------------------------
   improper_style neohookean

   Area term of the neo-Hookean square lattice (PHYSICS.md, "The lattice
   model").  One improper per square element; its four atoms are listed in
   the order of the published data files:

       i1 = bottom-left, i2 = top-right, i3 = top-left, i4 = bottom-right

   so (i1,i2) is one diagonal and (i3,i4) the other.  The signed area is

       A = 1/2 (x_i1 - x_i2) x (x_i4 - x_i3)        (z component)

   which is positive for an element that is not inverted.  With J = A/A0
   the element energy is

       E = lam/2 (ln J)^2 A0 - G ln J A0 - G A0

   The constant -G A0 is part of the published style.  The element's
   zero-rest-length springs (bond_style harmonic, r0 = 0) store exactly
   +G A0 in the reference state, so with this constant the total element
   energy (springs + area term) vanishes in the stress-free reference
   configuration, and for any affine deformation F it equals W(F) A0 with
   the 2D compressible neo-Hookean W(F) = G/2 (I1 - 2) - G ln J
   + lam/2 (ln J)^2.  The constant changes no force and no stress.

   Forces: f_k = -dE/dA dA/dx_k with dE/dA = (lam ln J - G) / J.
   Energy, per-atom energy and (per-atom) virial go through
   Improper::ev_tally(), whose geometry arguments are
       vb1 = x1 - x2, vb2 = x3 - x2, vb3 = x4 - x3
   and whose force arguments are the forces on atoms 1, 3 and 4.

   An element with A <= 0 (inverted, or degenerate) has no finite energy:
   the style stops with an error naming the element's atom IDs instead of
   producing NaN.  The error is raised on every MPI rank (error->all after
   a reduction of the ranks' findings): a caller that catches it and tries
   another state then goes on on every rank, where an error on the one
   rank holding the element (error->one) leaves the others waiting in the
   next collective call.
------------------------------------------------------------------------- */

#include "improper_neohookean.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"

#include <cmath>

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

ImproperNeoHookean::ImproperNeoHookean(LAMMPS *_lmp) :
    Improper(_lmp), shear(nullptr), lambda(nullptr), area0(nullptr)
{
  writedata = 1;      // coefficients are written to data files
  reinitflag = 0;     // no extract(): not usable with fix adapt
  born_matrix_enable = 0;
}

/* ---------------------------------------------------------------------- */

ImproperNeoHookean::~ImproperNeoHookean()
{
  if (allocated && !copymode) {
    memory->destroy(setflag);
    memory->destroy(shear);
    memory->destroy(lambda);
    memory->destroy(area0);
  }
}

/* ---------------------------------------------------------------------- */

void ImproperNeoHookean::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  double **f = atom->f;
  int **improperlist = neighbor->improperlist;
  const int nimproperlist = neighbor->nimproperlist;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;

  double f1[3], f3[3], f4[3];
  f1[2] = f3[2] = f4[2] = 0.0;
  int inverted = -1;    // this rank's first inverted element (index into improperlist)
  double inverted_area = 0.0;

  for (int n = 0; n < nimproperlist; n++) {
    const int i1 = improperlist[n][0];
    const int i2 = improperlist[n][1];
    const int i3 = improperlist[n][2];
    const int i4 = improperlist[n][3];
    const int type = improperlist[n][4];

    // the bonded neighbor list already refers to the closest periodic
    // images of the four atoms, so plain differences of x (owned + ghost
    // atoms) are minimum-image vectors, as in every LAMMPS bonded style

    // diagonal d = x1 - x2 (= vb1), diagonal e = x4 - x3 (= vb3)
    const double dx = x[i1][0] - x[i2][0];
    const double dy = x[i1][1] - x[i2][1];
    const double dz = x[i1][2] - x[i2][2];
    const double ex = x[i4][0] - x[i3][0];
    const double ey = x[i4][1] - x[i3][1];
    const double ez = x[i4][2] - x[i3][2];

    const double area = 0.5 * (dx * ey - dy * ex);

    // "!(area > 0)" also catches NaN coordinates
    if (!(area > 0.0)) {
      if (inverted < 0) {
        inverted = n;
        inverted_area = area;
      }
      continue;
    }

    const double a0 = area0[type];
    const double J = area / a0;
    const double lnJ = std::log(J);

    // dE/dA = (lam ln J - G) A0 / A
    const double dEdA = (lambda[type] * lnJ - shear[type]) / J;

    // dA/dx1 = -dA/dx2 = 1/2 (ey, -ex);  dA/dx4 = -dA/dx3 = 1/2 (-dy, dx)
    const double h = 0.5 * dEdA;
    f1[0] = -h * ey;
    f1[1] = h * ex;
    f4[0] = h * dy;
    f4[1] = -h * dx;
    f3[0] = -f4[0];
    f3[1] = -f4[1];
    // f2 = -f1

    if (newton_bond || i1 < nlocal) {
      f[i1][0] += f1[0];
      f[i1][1] += f1[1];
    }
    if (newton_bond || i2 < nlocal) {
      f[i2][0] -= f1[0];
      f[i2][1] -= f1[1];
    }
    if (newton_bond || i3 < nlocal) {
      f[i3][0] += f3[0];
      f[i3][1] += f3[1];
    }
    if (newton_bond || i4 < nlocal) {
      f[i4][0] += f4[0];
      f[i4][1] += f4[1];
    }

    if (evflag) {
      double eimproper = 0.0;
      if (eflag) eimproper = a0 * (0.5 * lambda[type] * lnJ * lnJ - shear[type] * lnJ - shear[type]);
      // vb2 = x3 - x2
      const double vb2x = x[i3][0] - x[i2][0];
      const double vb2y = x[i3][1] - x[i2][1];
      const double vb2z = x[i3][2] - x[i2][2];
      ev_tally(i1, i2, i3, i4, nlocal, newton_bond, eimproper, f1, f3, f4, dx, dy, dz, vb2x, vb2y,
               vb2z, ex, ey, ez);
    }
  }

  int found = inverted >= 0 ? 1 : 0, found_anywhere = 0;
  MPI_Allreduce(&found, &found_anywhere, 1, MPI_INT, MPI_MAX, world);
  if (found_anywhere) inverted_element(inverted, inverted_area);
}

/* ----------------------------------------------------------------------
   stop on every rank on an inverted or degenerate element, naming the
   atoms of the first one found on the lowest rank that found one
   (n: its index in this rank's improperlist, -1 if this rank found none)
------------------------------------------------------------------------- */

void ImproperNeoHookean::inverted_element(int n, double area)
{
  int mine = n >= 0 ? comm->me : comm->nprocs, reporter = 0;
  MPI_Allreduce(&mine, &reporter, 1, MPI_INT, MPI_MIN, world);
  tagint ids[4] = {0, 0, 0, 0};
  if (comm->me == reporter)
    for (int k = 0; k < 4; k++) ids[k] = atom->tag[neighbor->improperlist[n][k]];
  MPI_Bcast(ids, 4, MPI_LMP_TAGINT, reporter, world);
  MPI_Bcast(&area, 1, MPI_DOUBLE, reporter, world);
  error->all(FLERR,
             "Improper neohookean: element with atoms {} {} {} {} has non-positive area {:.8g} "
             "(inverted) on step {}; the area term ln(A/A0) is undefined. Likely causes: a load "
             "step too large for the minimiser (smaller increments of stretch, strain or depth), "
             "an extreme stretch or compression, or (a hand-built lattice) the atom order "
             "(bottom-left, top-right, top-left, bottom-right)",
             ids[0], ids[1], ids[2], ids[3], area + 0.0, update->ntimestep);    // -0 -> 0
}

/* ---------------------------------------------------------------------- */

void ImproperNeoHookean::allocate()
{
  allocated = 1;
  const int n = atom->nimpropertypes;

  memory->create(shear, n + 1, "improper:shear");
  memory->create(lambda, n + 1, "improper:lambda");
  memory->create(area0, n + 1, "improper:area0");
  memory->create(setflag, n + 1, "improper:setflag");
  for (int i = 0; i <= n; i++) {
    setflag[i] = 0;
    shear[i] = lambda[i] = area0[i] = 0.0;
  }
}

/* ----------------------------------------------------------------------
   improper_coeff TYPE G lam A0   (also the "Improper Coeffs" data section)
------------------------------------------------------------------------- */

void ImproperNeoHookean::coeff(int narg, char **arg)
{
  if (narg != 4)
    error->all(FLERR,
               "Incorrect args for improper coefficients: improper style neohookean expects "
               "'improper_coeff TYPE G lam A0' (4 values), got {}",
               narg);
  if (!allocated) allocate();

  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nimpropertypes, ilo, ihi, error);

  const double G = utils::numeric(FLERR, arg[1], false, lmp);
  const double lam = utils::numeric(FLERR, arg[2], false, lmp);
  const double A0 = utils::numeric(FLERR, arg[3], false, lmp);

  if (!(G > 0.0) || !(lam >= 0.0) || !(A0 > 0.0))
    error->all(FLERR,
               "Illegal improper_coeff {} for improper style neohookean: G = {}, lam = {}, "
               "A0 = {}; need shear modulus G > 0, lam >= 0 (lam = K - 2G/3) and reference "
               "area A0 > 0",
               arg[0], arg[1], arg[2], arg[3]);

  for (int i = ilo; i <= ihi; i++) set_type(i, G, lam, A0);
}

/* ---------------------------------------------------------------------- */

void ImproperNeoHookean::set_type(int type, double G, double lam, double A0)
{
  shear[type] = G;
  lambda[type] = lam;
  area0[type] = A0;
  setflag[type] = 1;
}

/* ----------------------------------------------------------------------
   proc 0 writes/reads the coefficients to/from a restart file
------------------------------------------------------------------------- */

void ImproperNeoHookean::write_restart(FILE *fp)
{
  const int n = atom->nimpropertypes;
  fwrite(&shear[1], sizeof(double), n, fp);
  fwrite(&lambda[1], sizeof(double), n, fp);
  fwrite(&area0[1], sizeof(double), n, fp);
}

void ImproperNeoHookean::read_restart(FILE *fp)
{
  allocate();
  const int n = atom->nimpropertypes;

  if (comm->me == 0) {
    utils::sfread(FLERR, &shear[1], sizeof(double), n, fp, nullptr, error);
    utils::sfread(FLERR, &lambda[1], sizeof(double), n, fp, nullptr, error);
    utils::sfread(FLERR, &area0[1], sizeof(double), n, fp, nullptr, error);
  }
  MPI_Bcast(&shear[1], n, MPI_DOUBLE, 0, world);
  MPI_Bcast(&lambda[1], n, MPI_DOUBLE, 0, world);
  MPI_Bcast(&area0[1], n, MPI_DOUBLE, 0, world);

  for (int i = 1; i <= n; i++) setflag[i] = 1;
}

/* ----------------------------------------------------------------------
   proc 0 writes the "Improper Coeffs" section of a data file
------------------------------------------------------------------------- */

void ImproperNeoHookean::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nimpropertypes; i++)
    fprintf(fp, "%d %.15g %.15g %.15g\n", i, shear[i], lambda[i], area0[i]);
}
