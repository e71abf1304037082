/* densecontact LAMMPS plug-in: registration with ``plugin load``, and the version guard.

   Built by ``python -m dem_contact.lammps build`` against the headers of the installed LAMMPS
   (the PyPI wheel ships them, but not lammpsplugin.h: the ABI struct is then declared in
   lammpsplugin_abi.h, from LAMMPS's doc/src/Developer_plugins.rst). The build passes the numeric
   version of that LAMMPS as DC_LAMMPS_VERSION (YYYYMMDD). A plug-in compiled for another version
   refuses to register and stops the input with an error instead of running on a mismatched ABI. */

#if defined(__has_include)
#if __has_include("lammpsplugin.h")
#include "lammpsplugin.h"
#else
#include "lammpsplugin_abi.h"
#endif
#else
#include "lammpsplugin_abi.h"
#endif

#include "error.h"
#include "lammps.h"
#include "fix_densecontact_damping.h"
#include "pair_densecontact.h"

#ifndef DC_LAMMPS_VERSION
#error "compile with -DDC_LAMMPS_VERSION=YYYYMMDD (python -m dem_contact.lammps build does)"
#endif
#ifndef DC_PLUGIN_VERSION
#define DC_PLUGIN_VERSION "unknown"
#endif

#define DC_STRING2(x) #x
#define DC_STRING(x) DC_STRING2(x)

using namespace LAMMPS_NS;

extern "C" int lammps_version(void *handle);    // library.h: the host's numeric version

template <int LAW> static Pair *create(LAMMPS *lmp)
{
  return new PairDenseContact(lmp, LAW);
}

static Fix *create_damping(LAMMPS *lmp, int narg, char **arg)
{
  return new FixDenseContactDamping(lmp, narg, arg);
}

extern "C" void lammpsplugin_init(void *handle, void *dso, void *regfunc)
{
  auto lmp = static_cast<LAMMPS *>(handle);
  const int host = lammps_version(handle);
  if (host != DC_LAMMPS_VERSION)
    lmp->error->all(FLERR, "the densecontact plug-in was built for LAMMPS version {} but is loaded "
                    "into LAMMPS version {}; rebuild it for this LAMMPS with "
                    "'python -m dem_contact.lammps build'", DC_LAMMPS_VERSION, host);

  struct Style {
    const char *name, *info;
    Pair *(*creator)(LAMMPS *);
  };
  static const Style pair_styles[] = {
      {"dc/hertz", "dem_contact Hertz law", &create<DenseContact::HERTZ>},
      {"dc/frenning", "dem_contact Frenning law, hydrostatic variant (exact)",
       &create<DenseContact::FRENNING_HYDROSTATIC>},
      {"dc/frenning/table", "dem_contact Frenning law, hydrostatic variant (dem_contact.tabulate table)",
       &create<DenseContact::FRENNING_TABULATED>},
      {"dc/frenning/particle",
       "dem_contact Frenning law, per-particle equivalent radius (fix property/atom d_req)",
       &create<DenseContact::FRENNING_PARTICLE>},
  };

  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = lmp->version;
  plugin.author = "densecontact (dem_contact " DC_PLUGIN_VERSION ", built for LAMMPS "
                  DC_STRING(DC_LAMMPS_VERSION) ")";
  plugin.handle = dso;
  plugin.style = "pair";
  for (const auto &style : pair_styles) {
    plugin.name = style.name;
    plugin.info = style.info;
    plugin.creator.v1 = (lammpsplugin_factory1 *) style.creator;
    (*register_plugin)(&plugin, handle);
  }
  plugin.style = "fix";
  plugin.name = "dc/damping";
  plugin.info = "dem_mini's Cundall local damping (velocity predicted at the full step)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_damping;
  (*register_plugin)(&plugin, handle);
}
