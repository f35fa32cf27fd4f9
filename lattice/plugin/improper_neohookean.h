/* -*- c++ -*- ----------------------------------------------------------
   improper_style neohookean: the area (volumetric) term of the neo-Hookean
   square lattice of "Mechanics of Tunable Adhesion With Surface Wrinkles",
   written as a LAMMPS improper style and loaded as a plugin.

   Usage (identical to the published input scripts):

     improper_style neohookean
     improper_coeff TYPE G lam A0

   One improper per square element, atoms in the published order
   (bottom-left, top-right, top-left, bottom-right).  See the .cpp file for
   the energy and its conventions.
------------------------------------------------------------------------- */

#ifndef LMP_IMPROPER_NEOHOOKEAN_H
#define LMP_IMPROPER_NEOHOOKEAN_H

#include "improper.h"

namespace LAMMPS_NS {

class ImproperNeoHookean : public Improper {
 public:
  ImproperNeoHookean(class LAMMPS *);
  ~ImproperNeoHookean() override;

  void compute(int, int) override;
  void coeff(int, char **) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;

 protected:
  double *shear;     // G per improper type (shear modulus)
  double *lambda;    // lam per improper type (Lame's first parameter)
  double *area0;     // A0 per improper type (reference element area)

  virtual void allocate();
  void set_type(int type, double G, double lam, double A0);
  [[noreturn]] void inverted_element(int n, double area);
};

}    // namespace LAMMPS_NS

#endif
