/* densecontact LAMMPS plug-in: the pair styles (see pair_densecontact.h). */

#include "pair_densecontact.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"

#include <mpi.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

using namespace LAMMPS_NS;
using namespace DenseContact;

static const char *style_name(int law_id)
{
  switch (law_id) {
    case HERTZ: return "dc/hertz";
    case FRENNING_HYDROSTATIC: return "dc/frenning";
    case FRENNING_PARTICLE: return "dc/frenning/particle";
    case FRENNING_TABULATED: return "dc/frenning/table";
  }
  return "dc/?";
}

/* ---------------------------------------------------------------------- */

PairDenseContact::PairDenseContact(LAMMPS *lmp, int law) :
    Pair(lmp), law_id(law), max_radius(0.0), range_floor(0.0), req_index(-1),
    contact_virial(nullptr), contact_virial_slope(nullptr), nmax(0), updated_step(-1)
{
  single_enable = 1;
  one_coeff = 1;
  finitecutflag = 1;
  restartinfo = 0;
  comm_forward = law == FRENNING_PARTICLE ? 1 : 0;
  comm_reverse = law == FRENNING_PARTICLE ? 2 : 0;
}

PairDenseContact::~PairDenseContact()
{
  memory->destroy(contact_virial);
  memory->destroy(contact_virial_slope);
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairDenseContact::allocate()
{
  allocated = 1;
  const int n = atom->ntypes;
  memory->create(setflag, n + 1, n + 1, "pair:setflag");
  for (int i = 1; i <= n; i++)
    for (int j = i; j <= n; j++) setflag[i][j] = 0;
  memory->create(cutsq, n + 1, n + 1, "pair:cutsq");
}

/* ---------------------------------------------------------------------- */

void PairDenseContact::settings(int narg, char ** /*arg*/)
{
  if (narg != 0)
    error->all(FLERR, "pair_style {} takes no arguments; the law comes from pair_coeff * * LAWFILE",
               style_name(law_id));
}

void PairDenseContact::coeff(int narg, char **arg)
{
  if (narg != 3)
    error->all(FLERR, "pair_coeff for {} must be: pair_coeff * * LAWFILE (one law for all types)",
               style_name(law_id));
  if (!allocated) allocate();
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  read_law_file(arg[2]);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) setflag[i][j] = 1;
}

/* The law file of dem_contact.lammps.write_law_file: whitespace-separated tokens, '#' comments,
   numbers as C99 hexadecimal floats (exact). Read on rank 0, broadcast. */
void PairDenseContact::read_law_file(const char *path)
{
  int sizes[4] = {0, 0, 0, 0};    // ok, file law id, n constants + 16*n params, n table
  std::vector<double> constant_values, param_values, table_values;
  std::string problem;
  if (comm->me == 0) {
    std::ifstream file(path);
    if (!file) {
      problem = fmt::format("cannot open law file {}", path);
    } else {
      std::stringstream tokens;
      std::string line;
      while (std::getline(file, line)) tokens << line.substr(0, line.find('#')) << '\n';
      std::string word;
      int format = 0, file_law = -1;
      auto numbers = [&](std::vector<double> &out) {
        int n = 0;
        tokens >> n;
        for (int k = 0; k < n && tokens >> word; k++) out.push_back(std::strtod(word.c_str(), nullptr));
        return static_cast<int>(out.size()) == n;
      };
      bool good = true;
      while (good && tokens >> word) {
        if (word == "densecontact_law") tokens >> format;
        else if (word == "law_id") tokens >> file_law;
        else if (word == "name") tokens >> word;
        else if (word == "constants") good = numbers(constant_values);
        else if (word == "params") good = numbers(param_values);
        else if (word == "table") good = numbers(table_values);
        else if (word == "end") break;
        else good = false;
      }
      if (!good || format != 1 || constant_values.size() != 5)
        problem = fmt::format("{} is not a densecontact law file of format 1 (write it with "
                              "dem_contact.lammps.write_law_file)", path);
      else if (file_law != law_id)
        problem = fmt::format("law file {} holds the dem_contact law id {}, but pair_style {} needs "
                              "law id {}", path, file_law, style_name(law_id), law_id);
      else if (law_id != HERTZ && param_values.size() != N_FRENNING_PARAMS)
        problem = fmt::format("law file {} has {} Frenning parameters, expected {}", path,
                              param_values.size(), static_cast<int>(N_FRENNING_PARAMS));
      else if (law_id == HERTZ && param_values.size() != 1)
        problem = fmt::format("law file {} has {} Hertz parameters, expected 1", path, param_values.size());
      else if (law_id == FRENNING_TABULATED && table_values.size() < TABLE_HEADER)
        problem = fmt::format("law file {} has no table for pair_style {}", path, style_name(law_id));
      sizes[0] = problem.empty();
      sizes[1] = static_cast<int>(constant_values.size());
      sizes[2] = static_cast<int>(param_values.size());
      sizes[3] = static_cast<int>(table_values.size());
    }
  }
  MPI_Bcast(sizes, 4, MPI_INT, 0, world);
  if (!sizes[0]) {
    if (comm->me == 0) error->one(FLERR, "pair_coeff {}: {}", style_name(law_id), problem);
    MPI_Barrier(world);
  }
  constant_values.resize(sizes[1]);
  param_values.resize(sizes[2]);
  table_values.resize(sizes[3]);
  MPI_Bcast(constant_values.data(), sizes[1], MPI_DOUBLE, 0, world);
  MPI_Bcast(param_values.data(), sizes[2], MPI_DOUBLE, 0, world);
  if (sizes[3]) MPI_Bcast(table_values.data(), sizes[3], MPI_DOUBLE, 0, world);
  constants = {constant_values[0], constant_values[1], constant_values[2], constant_values[3],
               constant_values[4]};
  params = param_values;
  table = table_values;
  range_floor = law_id == HERTZ ? 0.0 : params[FLOOR_DISTANCE];
}

/* ---------------------------------------------------------------------- */

void PairDenseContact::init_style()
{
  if (!atom->radius_flag)
    error->all(FLERR, "pair_style {} needs atom radii (atom_style sphere)", style_name(law_id));
  if (params.empty())
    error->all(FLERR, "pair_style {}: no law yet, use pair_coeff * * LAWFILE", style_name(law_id));
  neighbor->add_request(this, NeighConst::REQ_SIZE);

  double local = 0.0;
  for (int i = 0; i < atom->nlocal; i++) local = std::max(local, atom->radius[i]);
  MPI_Allreduce(&local, &max_radius, 1, MPI_DOUBLE, MPI_MAX, world);

  if (law_id == FRENNING_PARTICLE) {
    int flag = -1, cols = -1, ghost = 0;
    req_index = atom->find_custom_ghost("req", flag, cols, ghost);
    if (req_index < 0 || flag != 1 || cols != 0)
      error->all(FLERR, "pair_style dc/frenning/particle needs the per-particle equivalent radius "
                 "R_eq: define it with 'fix ID all property/atom d_req ghost yes' and set it to "
                 "the radius ('variable r atom radius' then 'set group all d_req v_r') before "
                 "the run");
    if (!ghost)
      error->all(FLERR, "pair_style dc/frenning/particle needs d_req on ghost atoms: define it "
                 "with 'fix ID all property/atom d_req ghost yes'");
    check_equivalent_radii();
  }
}

/* Every owned R_eq must lie in [R_p0 J_floor^(1/3), R_p0]: the range the R_eq update keeps. */
void PairDenseContact::check_equivalent_radii()
{
  const double *req = atom->dvector[req_index];
  const double *radius = atom->radius;
  int bad = 0;
  tagint first = 0;
  double value = 0.0, limit = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const double low = constants.cbrt_floor * radius[i] * (1.0 - 1e-12);
    if (!(req[i] >= low && req[i] <= radius[i] * (1.0 + 1e-12))) {
      if (!bad) {
        first = atom->tag[i];
        value = req[i];
        limit = radius[i];
      }
      bad++;
    }
  }
  int total = 0;
  MPI_Allreduce(&bad, &total, 1, MPI_INT, MPI_SUM, world);
  if (total == 0) return;
  if (bad)
    error->one(FLERR, "pair_style dc/frenning/particle: {} atoms have no valid equivalent radius "
               "d_req (atom {} has d_req = {:.6g}, radius {:.6g}; it must lie in [0.794, 1] x "
               "radius): initialise it with 'variable r atom radius' and 'set group all d_req v_r'",
               total, first, value, limit);
  MPI_Barrier(world);
}

double PairDenseContact::init_one(int i, int j)
{
  if (setflag[i][j] == 0) error->all(FLERR, "pair_coeff * * LAWFILE is not set");
  return 2.0 * max_radius;
}

/* ---------------------------------------------------------------------- */

/* Overlaps beyond the law's range stop the run with a clear message: Hertz beyond the smaller
   radius; Frenning once a contact plane is closer than rho_floor R_p0 to a centre (the bulk branch
   would compress the particle below half its volume). */
void PairDenseContact::check_range(int i, int j, double r) const
{
  const double ri = atom->radius[i], rj = atom->radius[j];
  if (law_id == HERTZ) {
    const double overlap = ri + rj - r;
    if (overlap > std::min(ri, rj))
      error->one(FLERR, "pair_style dc/hertz: atoms {} and {} overlap by {:.6g}, more than the "
                 "smaller radius {:.6g}: beyond the range of Hertz's law (time step or strain "
                 "rate too large?)", atom->tag[i], atom->tag[j], overlap, std::min(ri, rj));
    return;
  }
  const double d = std::max(r, SMALLEST_DISTANCE * (ri + rj));
  const double plane_i = radical_plane_distance(d, ri, rj);
  const double rho = std::min(plane_i / ri, (d - plane_i) / rj);
  if (!(rho >= range_floor))
    error->one(FLERR, "pair_style {}: atoms {} and {} overlap beyond the range of the law: "
               "contact-plane distance / radius = {:.6g} < {:.6g}, which would compress a particle "
               "below half its volume (time step or strain rate too large?)",
               style_name(law_id), atom->tag[i], atom->tag[j], rho, range_floor);
}

template <int LAW> double PairDenseContact::force_of(int i, int j, double r) const
{
  double dreq_i, dreq_j;
  const double *req = LAW == FRENNING_PARTICLE ? atom->dvector[req_index] : atom->radius;
  return pair_force<LAW>(params.data(), table.data(), constants, r, atom->radius[i],
                         atom->radius[j], req[i], req[j], dreq_i, dreq_j);
}

void PairDenseContact::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  const int newton = force->newton_pair;
  if (law_id == FRENNING_PARTICLE && atom->nmax > nmax) {
    memory->destroy(contact_virial);
    memory->destroy(contact_virial_slope);
    nmax = atom->nmax;
    memory->create(contact_virial, nmax, "pair:contact_virial");
    memory->create(contact_virial_slope, nmax, "pair:contact_virial_slope");
  }
#define DC_DISPATCH(LAW)                                  \
  if (evflag) {                                           \
    if (newton) eval<LAW, 1, 1>(); else eval<LAW, 0, 1>(); \
  } else {                                                \
    if (newton) eval<LAW, 1, 0>(); else eval<LAW, 0, 0>(); \
  }
  switch (law_id) {
    case HERTZ: DC_DISPATCH(HERTZ); break;
    case FRENNING_HYDROSTATIC: DC_DISPATCH(FRENNING_HYDROSTATIC); break;
    case FRENNING_PARTICLE: DC_DISPATCH(FRENNING_PARTICLE); break;
    case FRENNING_TABULATED: DC_DISPATCH(FRENNING_TABULATED); break;
  }
#undef DC_DISPATCH
  if (vflag_fdotr) virial_fdotr_compute();
  if (law_id == FRENNING_PARTICLE) update_equivalent_radii();
}

template <int LAW, int NEWTON_PAIR, int EVFLAG> void PairDenseContact::eval()
{
  double **x = atom->x;
  double **f = atom->f;
  const double *radius = atom->radius;
  const double *req = LAW == FRENNING_PARTICLE ? atom->dvector[req_index] : radius;
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  const double *p = params.data();
  const double *tab = table.data();
  if (LAW == FRENNING_PARTICLE)
    for (int i = 0; i < (NEWTON_PAIR ? nall : nlocal); i++)
      contact_virial[i] = contact_virial_slope[i] = 0.0;

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const double xi = x[i][0], yi = x[i][1], zi = x[i][2];
    const double ri = radius[i];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];
    double fxi = 0.0, fyi = 0.0, fzi = 0.0, vir = 0.0, dvir = 0.0;
    for (int jj = 0; jj < jnum; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double delx = xi - x[j][0];
      const double dely = yi - x[j][1];
      const double delz = zi - x[j][2];
      const double rsq = delx * delx + dely * dely + delz * delz;
      const double rj = radius[j];
      const double reach = ri + rj;
      if (rsq >= reach * reach) continue;
      const double r = std::sqrt(rsq);
      double dreq_i, dreq_j;
      const double fn = pair_force<LAW>(p, tab, constants, r, ri, rj, req[i], req[j], dreq_i, dreq_j);
      if (LAW == HERTZ) {
        if (reach - r > std::min(ri, rj)) check_range(i, j, r);
      } else {
        const double plane_i = radical_plane_distance(r, ri, rj);
        if (!(plane_i >= range_floor * ri && r - plane_i >= range_floor * rj)) check_range(i, j, r);
      }
      if (!std::isfinite(fn))
        error->one(FLERR, "pair_style {}: non-finite force {} between atoms {} and {}",
                   style_name(law_id), fn, atom->tag[i], atom->tag[j]);
      const double fpair = fn / r;
      fxi += delx * fpair;
      fyi += dely * fpair;
      fzi += delz * fpair;
      if (NEWTON_PAIR || j < nlocal) {
        f[j][0] -= delx * fpair;
        f[j][1] -= dely * fpair;
        f[j][2] -= delz * fpair;
      }
      if (LAW == FRENNING_PARTICLE) {
        // contact virial of both particles on the radical plane of the radii (M-35, M-38)
        const double arm_i = radical_plane_distance(r, ri, rj);
        vir += fn * arm_i;
        dvir += dreq_i * arm_i;
        if (NEWTON_PAIR || j < nlocal) {
          contact_virial[j] += fn * (r - arm_i);
          contact_virial_slope[j] += dreq_j * (r - arm_i);
        }
      }
      if (EVFLAG) ev_tally(i, j, nlocal, NEWTON_PAIR, 0.0, 0.0, fpair, delx, dely, delz);
    }
    f[i][0] += fxi;
    f[i][1] += fyi;
    f[i][2] += fzi;
    if (LAW == FRENNING_PARTICLE) {
      contact_virial[i] += vir;
      contact_virial_slope[i] += dvir;
    }
  }
}

/* R_eq <- the safeguarded update of dem_contact from the contact virial, once per time step, as
   dem_mini does: at the first force pass (step 0) and after every step. The set-up of a later run,
   or of a run continued from a restart file, recomputes forces at a state whose R_eq is already
   updated: no second update then. */
void PairDenseContact::update_equivalent_radii()
{
  if (force->newton_pair) comm->reverse_comm(this);
  if (update->ntimestep == updated_step || (update->setupflag && update->ntimestep > 0)) return;
  updated_step = update->ntimestep;
  double *req = atom->dvector[req_index];
  const double *radius = atom->radius;
  for (int i = 0; i < atom->nlocal; i++)
    req[i] = equivalent_radius_update(params.data(), constants, radius[i], req[i],
                                      contact_virial[i], contact_virial_slope[i]);
  comm->forward_comm(this);
}

/* ---------------------------------------------------------------------- */

double PairDenseContact::single(int i, int j, int /*itype*/, int /*jtype*/, double rsq,
                                double /*factor_coul*/, double /*factor_lj*/, double &fforce)
{
  const double reach = atom->radius[i] + atom->radius[j];
  fforce = 0.0;
  if (rsq >= reach * reach) return 0.0;
  const double r = std::sqrt(rsq);
  check_range(i, j, r);
  double fn = 0.0;
  switch (law_id) {
    case HERTZ: fn = force_of<HERTZ>(i, j, r); break;
    case FRENNING_HYDROSTATIC: fn = force_of<FRENNING_HYDROSTATIC>(i, j, r); break;
    case FRENNING_PARTICLE: fn = force_of<FRENNING_PARTICLE>(i, j, r); break;
    case FRENNING_TABULATED: fn = force_of<FRENNING_TABULATED>(i, j, r); break;
  }
  fforce = fn / r;
  return 0.0;
}

/* ---------------------------------------------------------------------- */

int PairDenseContact::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  const double *req = atom->dvector[req_index];
  for (int k = 0; k < n; k++) buf[k] = req[list[k]];
  return n;
}

void PairDenseContact::unpack_forward_comm(int n, int first, double *buf)
{
  double *req = atom->dvector[req_index];
  for (int k = 0; k < n; k++) req[first + k] = buf[k];
}

int PairDenseContact::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int k = first; k < first + n; k++) {
    buf[m++] = contact_virial[k];
    buf[m++] = contact_virial_slope[k];
  }
  return m;
}

void PairDenseContact::unpack_reverse_comm(int n, int *list, double *buf)
{
  int m = 0;
  for (int k = 0; k < n; k++) {
    contact_virial[list[k]] += buf[m++];
    contact_virial_slope[list[k]] += buf[m++];
  }
}

double PairDenseContact::memory_usage()
{
  return Pair::memory_usage() + 2.0 * nmax * sizeof(double) +
      (params.size() + table.size()) * sizeof(double);
}
