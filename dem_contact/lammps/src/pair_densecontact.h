/* densecontact LAMMPS plug-in: pair styles that run dem_contact's contact laws.

     pair_style dc/hertz               Hertz (dem_contact.HertzLaw)
     pair_style dc/frenning            Frenning, hydrostatic variant, exact (root solve per side)
     pair_style dc/frenning/table      Frenning, hydrostatic variant, dem_contact.tabulate table
     pair_style dc/frenning/particle   Frenning, per-particle equivalent radius R_eq

     pair_coeff * * LAWFILE            written by dem_contact.lammps.write_law_file

   Frictionless normal forces between spheres of atom_style sphere; the radius of an atom is its
   initial radius R_p0. dc/frenning/particle keeps each particle's R_eq in the per-atom vector
   d_req of a ``fix property/atom d_req ghost yes`` (so it migrates with the atom between MPI
   ranks and is written to restart files), updates it after every force pass from the particle's
   contact virial, exactly as dem_mini does, and forward-communicates it to ghost atoms. */

#ifndef LMP_PAIR_DENSECONTACT_H
#define LMP_PAIR_DENSECONTACT_H

#include "densecontact_law.h"
#include "pair.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class PairDenseContact : public Pair {
 public:
  PairDenseContact(class LAMMPS *, int law_id);
  ~PairDenseContact() override;

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;

  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  double memory_usage() override;

 protected:
  const int law_id;    // the dem_contact.engine id this style runs
  std::vector<double> params, table;
  DenseContact::Constants constants;
  double max_radius;     // largest atom radius (cut-off = twice it)
  double range_floor;    // smallest contact-plane distance / radius of the law (Frenning)

  int req_index;    // index of d_req in atom->dvector (dc/frenning/particle)
  double *contact_virial;          // per atom: sum_c F_c r_c (M-35)
  double *contact_virial_slope;    // per atom: sum_c dF_c/dR_eq r_c
  int nmax;
  bigint updated_step;    // step of the last R_eq update (one update per force pass)

  template <int LAW, int NEWTON_PAIR, int EVFLAG> void eval();
  template <int LAW> double force_of(int i, int j, double r) const;
  void check_range(int i, int j, double r) const;
  void update_equivalent_radii();
  void read_law_file(const char *path);
  void check_equivalent_radii();
  void allocate();
};

}    // namespace LAMMPS_NS

#endif
