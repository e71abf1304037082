/* densecontact LAMMPS plug-in: dem_mini's Cundall local damping.

     fix ID group dc/damping GAMMA

   Cundall's (1987) local non-viscous damping, per force component, exactly as dem_mini applies it:
   F_k <- F_k (1 - GAMMA sign(F_k v_k)) with v_k the velocity predicted at the full step,
   v + dt/2 F/m (YADE's cundallDamp2nd), and no change where F_k v_k = 0. (LAMMPS's own
   fix damping/cundall uses the half-step velocity and damps where F_k v_k = 0.) Define it after
   every fix that adds forces. */

#ifndef LMP_FIX_DENSECONTACT_DAMPING_H
#define LMP_FIX_DENSECONTACT_DAMPING_H

#include "fix.h"

namespace LAMMPS_NS {

class FixDenseContactDamping : public Fix {
 public:
  FixDenseContactDamping(class LAMMPS *, int, char **);
  int setmask() override;
  void setup(int) override;
  void post_force(int) override;

 protected:
  double gamma;
  void damp(double half_step);
};

}    // namespace LAMMPS_NS

#endif
