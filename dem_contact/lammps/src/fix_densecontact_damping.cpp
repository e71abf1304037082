/* densecontact LAMMPS plug-in: dem_mini's Cundall local damping (see fix_densecontact_damping.h). */

#include "fix_densecontact_damping.h"

#include "atom.h"
#include "error.h"
#include "force.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;

FixDenseContactDamping::FixDenseContactDamping(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), gamma(0.0)
{
  if (narg != 4) error->all(FLERR, "fix dc/damping takes one argument: fix ID group dc/damping GAMMA");
  gamma = utils::numeric(FLERR, arg[3], false, lmp);
  if (!(gamma >= 0.0 && gamma < 1.0))
    error->all(FLERR, "fix dc/damping: GAMMA must be in [0, 1), got {}", gamma);
  if (!atom->rmass_flag) error->all(FLERR, "fix dc/damping needs per-atom masses (atom_style sphere)");
}

int FixDenseContactDamping::setmask()
{
  return POST_FORCE;
}

/* At set-up dem_mini damps the initial forces with the current velocity (its first kick has
   dt = 0); during the run with the velocity predicted at the full step. */
void FixDenseContactDamping::setup(int /*vflag*/)
{
  damp(0.0);
}

void FixDenseContactDamping::post_force(int /*vflag*/)
{
  damp(0.5 * update->dt * force->ftm2v);
}

void FixDenseContactDamping::damp(double half_step)
{
  double **v = atom->v;
  double **f = atom->f;
  const double *rmass = atom->rmass;
  const int *mask = atom->mask;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double inverse_mass = 1.0 / rmass[i];
    for (int k = 0; k < 3; k++) {
      const double predicted = v[i][k] + half_step * f[i][k] * inverse_mass;
      const double work = f[i][k] * predicted;
      if (work > 0.0)
        f[i][k] *= 1.0 - gamma;
      else if (work < 0.0)
        f[i][k] *= 1.0 + gamma;
    }
  }
}
