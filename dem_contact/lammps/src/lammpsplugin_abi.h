/* The LAMMPS plug-in ABI, declared here because the PyPI wheel does not ship lammpsplugin.h.

   As documented in LAMMPS's doc/src/Developer_plugins.rst (the struct LAMMPS's plugin loader
   fills in from ``lammpsplugin_init``). Used only when the real header is not on the include
   path. */

#ifndef DENSECONTACT_LAMMPSPLUGIN_ABI_H
#define DENSECONTACT_LAMMPSPLUGIN_ABI_H

extern "C" {

typedef void *(lammpsplugin_factory1)(void *);
typedef void *(lammpsplugin_factory2)(void *, int, char **);

typedef struct {
  const char *version;    // LAMMPS version string the plug-in is loaded into
  const char *style;      // "pair", "fix", ...
  const char *name;       // style name, e.g. "dc/hertz"
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;    // pair, bond, ... styles: creator(LAMMPS *)
    lammpsplugin_factory2 *v2;    // fix, compute styles: creator(LAMMPS *, int, char **)
  } creator;
  void *handle;    // the DSO handle passed to lammpsplugin_init
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);

void lammpsplugin_init(void *lmp, void *handle, void *regfunc);
}

#endif
