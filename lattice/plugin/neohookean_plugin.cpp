/* ----------------------------------------------------------------------
   Plugin registration for improper_style neohookean.

   The LAMMPS wheel from the package index does not ship lammpsplugin.h, so
   the registration interface documented in the LAMMPS manual ("Writing
   plugins") is declared here.  LAMMPS calls lammpsplugin_init(lmp, handle,
   regfunc) after dlopen(); we fill one registration record and hand it to
   regfunc.

   NEOHOOKEAN_LAMMPS_VERSION must be the version string of the library the
   plugin is loaded into (e.g. "22 Jul 2025"); lattice/plugin_build.py
   derives it from the installed wheel and passes it with -D.
------------------------------------------------------------------------- */

#include "improper_neohookean.h"

#ifndef NEOHOOKEAN_LAMMPS_VERSION
#error "compile with -DNEOHOOKEAN_LAMMPS_VERSION=\"<LAMMPS version string>\" (see plugin_build.py)"
#endif

extern "C" {

// factory for force styles (pair, bond, angle, dihedral, improper): LAMMPS * -> style *
typedef void *(neohookean_factory1_t)(void *);
// factory for compute/fix/region styles: (LAMMPS *, argc, argv) -> style *
typedef void *(neohookean_factory2_t)(void *, int, char **);

// registration record, laid out as LAMMPS' lammpsplugin_t
struct neohookean_plugin_record_t {
  const char *version;    // LAMMPS version string the plugin was compiled for
  const char *style;      // style category ("improper")
  const char *name;       // style name
  const char *info;       // one-line description
  const char *author;     // author string
  union {
    neohookean_factory1_t *v1;
    neohookean_factory2_t *v2;
  } creator;
  void *handle;    // DSO handle, for reference counting on unload
};

typedef void (*neohookean_regfunc_t)(neohookean_plugin_record_t *, void *);

void lammpsplugin_init(void *lmp, void *handle, void *regfunc);
}

using namespace LAMMPS_NS;

static Improper *neohookean_creator(LAMMPS *lmp)
{
  return new ImproperNeoHookean(lmp);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  neohookean_plugin_record_t record;
  record.version = NEOHOOKEAN_LAMMPS_VERSION;
  record.style = "improper";
  record.name = "neohookean";
  record.info = "neo-Hookean lattice area term improper style (fem_vs_lattice)";
  record.author = "fem_vs_lattice project";
  record.creator.v1 = (neohookean_factory1_t *) &neohookean_creator;
  record.handle = handle;

  auto register_plugin = (neohookean_regfunc_t) regfunc;
  (*register_plugin)(&record, lmp);
}
