/* densecontact: the dem_contact contact laws as scalar C++ functions, for the LAMMPS plug-in.

   A port of the numba kernels of dem_contact (same formulas, same operation order, so that LAMMPS
   and dem_mini compute the same force to round-off; the one exception is the stage-1 root of (M-7),
   which numba evaluates from piecewise polynomials and this port by Newton's method, both exact
   to a few ulp):

     hertz ................ dem_contact/_baseline_kernels.py   hertz          (Eq. B-1)
     porosity, contact area dem_contact/_geometry_kernels.py   (M-10, M-14, M-16, M-20)
     master curve ......... dem_contact/_master_curve_kernels.py (M-23, M-24, M-29, P-1)
     bulk response ........ dem_contact/_bulk_kernels.py       (S-4 and its two alternatives)
     hydrostatic solve,
     per-particle side,
     R_eq update .......... dem_contact/_frenning_kernels.py   (M-31, M-33, M-35, M-36)
     table lookup ......... dem_contact/_table_kernels.py      (cubic Hermite in t = sqrt(1 - rho))
     pair assembly ........ dem_contact/engine.py              (radical plane M-38, mean of sides)

   Units are SI; ``params`` and ``table`` are the arrays of the dem_contact law, read from the law
   file that dem_contact.lammps.write_law_file writes (layouts: dem_contact/_frenning_layout.py and
   dem_contact/_table_kernels.py). Every function is pure. */

#ifndef DENSECONTACT_LAW_H
#define DENSECONTACT_LAW_H

#include <algorithm>
#include <cmath>

namespace DenseContact {

// law ids of dem_contact.engine
constexpr int HERTZ = 0;
constexpr int FRENNING_HYDROSTATIC = 4;
constexpr int FRENNING_PARTICLE = 5;
constexpr int FRENNING_TABULATED = 6;

// slots of the Frenning params array (dem_contact/_frenning_layout.py)
enum {
  YIELD_STRESS = 0, BULK_RATIO, ALPHA, BETA, VOLUMETRIC, PRESSURE_MODEL, MODULUS_RATIO,
  HARDENING_OFFSET, SWITCH_POROSITY, SWITCH_RADIUS, SWITCH_FORCE, SWITCH_DISTANCE,
  FLOOR_DISTANCE, FLOOR_FORCE, FLOOR_SLOPE, SWITCH_SLOPE, HARDNESS, SOFTENING, EXPONENT,
  ONSET_POROSITY, LOG_REFERENCE, N_FRENNING_PARAMS
};
constexpr int CAVITY = 1, STATE = 2;
constexpr int QUADRATIC = 0, SIMO_HUGHES = 1;

// table header (dem_contact/_table_kernels.py)
constexpr int TABLE_HEADER = 7, TABLE_YIELD_STRESS = 6, TABLE_SEGMENT = 5;
constexpr int T_START = 0, T_END = 1, INVERSE_STEP = 2, N_INTERVALS = 3, NODE_OFFSET = 4;

constexpr double PI = 3.14159265358979323846;
constexpr double FLOOR_VOLUME_RATIO = 0.5;
constexpr double FIRST_YIELD_PRESSURE = 1.1;
constexpr double SMALLEST_DISTANCE = 1e-12;

/* Constants that dem_contact computes at import (Python floats); the law file carries them so
   that both codes use the same bits. */
struct Constants {
  double r_bar_impingement;    // (7.5 - 4 sqrt 2)^(-1/3), (M-9)
  double r_bar_full_density;   // (pi/6)^(1/3), (M-15)
  double corner_coefficient;   // c of (M-12)
  double cbrt_floor;           // J_floor^(1/3)
  double log_porosity_at_contact;    // ln(1 - pi/6)
};

/* Hertz force and stiffness: F = 4/3 E* sqrt(R*) delta^(3/2), k = 2 E* sqrt(R* delta) (B-1). */
inline void hertz(double modulus, double effective_radius, double overlap, double &force,
                  double &stiffness)
{
  if (overlap <= 0.0) {
    force = stiffness = 0.0;
    return;
  }
  const double root = std::sqrt(effective_radius * overlap);
  force = (4.0 / 3.0) * modulus * root * overlap;
  stiffness = 2.0 * modulus * root;
}

/* ---------------------------------------------------------------- hydrostatic cell geometry */

/* phi = 1 - pi/(6 r_bar^3), written without cancellation near full density (M-20). */
inline double porosity(const Constants &k, double r_bar)
{
  const double rd = k.r_bar_full_density;
  return (r_bar - rd) * (r_bar * r_bar + r_bar * rd + rd * rd) / (r_bar * r_bar * r_bar);
}

inline double radius_from_porosity(const Constants &k, double phi)
{
  return k.r_bar_full_density / std::cbrt(1.0 - phi);
}

/* y = R_bar - 1 of the truncated sphere at r_bar = 1 - strain, by Newton's method on (M-7). */
inline double truncated_radius_excess(double strain)
{
  const double e = strain;
  const double b2 = 0.75 + 2.25 * e;
  const double b1 = 4.5 * e - 1.5;
  const double b0 = e * e * (2.25 - 0.75 * e);
  double y = e * e * (1.5 + e * (4.0 + 13.125 * e));
  for (int it = 0; it < 8; ++it) {
    const double step = (((y + b2) * y + b1) * y + b0) / ((3.0 * y + 2.0 * b2) * y + b1);
    y -= step;
    if (std::fabs(step) <= 1e-15 * y) break;
  }
  return y;
}

/* Scaled contact area of one face and its slope: (M-10) before impingement, (M-16) after. */
inline void contact_area(const Constants &k, double r_bar, double phi, double &area, double &slope)
{
  if (r_bar >= k.r_bar_impingement) {
    const double strain = 1.0 - r_bar;
    const double y = truncated_radius_excess(strain);
    const double big = 1.0 + y;
    const double chord = (y + strain) * (2.0 + y - strain);
    const double radius_slope = 0.75 * chord / (big * (big - 1.5 * r_bar));
    area = PI * chord;
    slope = 2.0 * PI * (big * radius_slope - r_bar);
    return;
  }
  const double corner = std::cbrt(r_bar * r_bar * r_bar * phi / k.corner_coefficient);
  area = 4.0 * r_bar * r_bar - (4.0 - PI) * corner * corner;
  slope = 8.0 * r_bar - 2.0 * (4.0 - PI) * r_bar * r_bar / (k.corner_coefficient * corner);
}

/* -------------------------------------------------------------------------- master curve */

/* Elastic-plastic mean pressure p/sigma_y and d(p/sigma_y)/dx (Johnson's cavity model). */
inline void cavity_pressure(double alpha, double x, double &pressure, double &slope)
{
  const double hertz_pressure = 4.0 * x / (3.0 * PI);
  if (hertz_pressure <= FIRST_YIELD_PRESSURE) {
    pressure = hertz_pressure;
    slope = 4.0 / (3.0 * PI);
    return;
  }
  const double cavity = (2.0 / 3.0) * (1.0 + std::log(x / 3.0));
  if (cavity <= FIRST_YIELD_PRESSURE) {
    pressure = FIRST_YIELD_PRESSURE;
    slope = 0.0;
  } else if (cavity >= alpha) {
    pressure = alpha;
    slope = 0.0;
  } else {
    pressure = cavity;
    slope = 2.0 / (3.0 * x);
  }
}

/* Softened hardness p_s = h [1 - exp(-k a^-m)] and dp_s/da of a contact of scaled radius a (P-1). */
inline void softened_hardness(double hardness, double softening, double exponent, double a,
                              double &pressure, double &slope)
{
  if (a <= 0.0) {
    pressure = hardness;
    slope = 0.0;
    return;
  }
  const double power = std::pow(a, -exponent);
  const double decay = std::exp(-softening * power);
  pressure = hardness * -std::expm1(-softening * power);
  slope = -hardness * softening * exponent * power * decay / a;
}

/* Mean contact pressure p/sigma_y of the pressure branch and d(p/sigma_y)/dr_bar: alpha,
   the cavity model capped at alpha, or min(uncapped cavity model, softened hardness) (P-1). */
inline void branch_pressure(const double *p, double area, double area_slope, double &pressure,
                            double &dp_dr)
{
  const double model = p[PRESSURE_MODEL];
  if (model != CAVITY && model != STATE) {
    pressure = p[ALPHA];
    dp_dr = 0.0;
    return;
  }
  const double root = std::sqrt(area / PI);
  const double ratio = p[MODULUS_RATIO];
  double dp_dx;
  if (model == CAVITY) {
    cavity_pressure(p[ALPHA], ratio * root, pressure, dp_dx);
    dp_dr = dp_dx * ratio * area_slope / (2.0 * PI * root);
    return;
  }
  cavity_pressure(INFINITY, ratio * root, pressure, dp_dx);
  double softened, dp_da;
  softened_hardness(p[HARDNESS], p[SOFTENING], p[EXPONENT], root, softened, dp_da);
  if (softened < pressure) {
    pressure = softened;
    dp_dr = dp_da * area_slope / (2.0 * PI * root);
  } else {
    dp_dr = dp_dx * ratio * area_slope / (2.0 * PI * root);
  }
}

/* f = F_bar / sigma_y and df/dr_bar of the rigid-plastic master curve (M-24, M-29, P-1):
   max(p A_bar, beta (8/3) r_bar^2 ln(phi_ref / phi) - offset) where phi < phi_on. */
inline void master_curve(const double *p, const Constants &k, double r_bar, double phi,
                         double &force, double &slope)
{
  double area, area_slope;
  contact_area(k, r_bar, phi, area, area_slope);
  double pressure, dp_dr;
  branch_pressure(p, area, area_slope, pressure, dp_dr);
  force = pressure * area;
  slope = dp_dr * area + pressure * area_slope;
  const double beta = p[BETA];
  if (beta > 0.0 && phi < p[ONSET_POROSITY]) {
    const double log_term = p[LOG_REFERENCE] - std::log(phi);
    const double hardening = beta * (8.0 / 3.0) * r_bar * r_bar * log_term - p[HARDENING_OFFSET];
    if (hardening > force) {
      slope = beta * ((16.0 / 3.0) * r_bar * log_term - (4.0 * PI / 3.0) / (r_bar * r_bar * phi));
      force = hardening;
    }
  }
}

/* ------------------------------------------------------------------------- bulk response */

inline double cauchy_pressure(int kind, double kappa, double J)
{
  if (kind == QUADRATIC) return kappa * (1.0 - J);
  if (kind == SIMO_HUGHES) return 0.5 * kappa * (1.0 / J - J);
  return -kappa * std::log(J) / J;
}

inline double cauchy_pressure_slope(int kind, double kappa, double J)
{
  if (kind == QUADRATIC) return -kappa;
  if (kind == SIMO_HUGHES) return -0.5 * kappa * (1.0 / (J * J) + 1.0);
  return -kappa * (1.0 - std::log(J)) / (J * J);
}

inline double kirchhoff_pressure(int kind, double kappa, double J)
{
  if (kind == QUADRATIC) return kappa * J * (1.0 - J);
  if (kind == SIMO_HUGHES) return 0.5 * kappa * (1.0 - J * J);
  return -kappa * std::log(J);
}

inline double kirchhoff_pressure_slope(int kind, double kappa, double J)
{
  if (kind == QUADRATIC) return kappa * (1.0 - 2.0 * J);
  if (kind == SIMO_HUGHES) return -kappa * J;
  return -kappa / J;
}

/* Fully dense branch Phi(rho), dPhi/drho (M-33), continued linearly below rho_floor. */
inline void bulk_scaled_force(const double *p, double rho, double &scaled, double &slope)
{
  const double floor = p[FLOOR_DISTANCE];
  if (rho < floor) {
    scaled = p[FLOOR_FORCE] + p[FLOOR_SLOPE] * (rho - floor);
    slope = p[FLOOR_SLOPE];
    return;
  }
  const double r_sw = p[SWITCH_RADIUS];
  const int kind = static_cast<int>(p[VOLUMETRIC]);
  const double ratio = p[BULK_RATIO];
  const double cube = r_sw * r_sw * r_sw;
  const double J = rho * rho * rho / cube;
  const double pressure = cauchy_pressure(kind, ratio, J);
  const double pressure_slope = 2.0 * pressure + 3.0 * J * cauchy_pressure_slope(kind, ratio, J);
  const double factor = (2.0 * PI / 3.0) * rho / cube;
  scaled = factor * rho * pressure;
  slope = factor * pressure_slope;
}

/* ---------------------------------------------------------------- Frenning, hydrostatic */

/* Self-consistent hydrostatic solution at rho = r / R_p0 (M-31): R_eq/R_p0, Phi, dPhi/drho.
   Newton's method in u = ln(phi), safeguarded by bisection on a bracket that always holds. */
inline void hydrostatic_state(const double *p, const Constants &k, double rho, double &ratio,
                              double &scaled, double &scaled_slope)
{
  if (rho >= 1.0) {
    ratio = 1.0;
    scaled = scaled_slope = 0.0;
    return;
  }
  if (rho <= p[SWITCH_DISTANCE]) {
    bulk_scaled_force(p, rho, scaled, scaled_slope);
    ratio = std::max(k.cbrt_floor, rho / p[SWITCH_RADIUS]);
    return;
  }
  const double three_over_two_pi = 1.5 / PI;
  const int kind = static_cast<int>(p[VOLUMETRIC]);
  const double bulk = p[BULK_RATIO];
  double low = std::log(p[SWITCH_POROSITY]);
  if (rho > p[SWITCH_RADIUS]) low = std::max(low, std::log(porosity(k, rho)));
  double high = k.log_porosity_at_contact;
  double u = low;
  bool converged = false;
  double r_bar = 1.0, force = 0.0, slope = 0.0, dp_dJ = 0.0, dh_dr = 1.0;
  for (int it = 0; it < 100; ++it) {
    // the residual h(u) of (M-31) and its slope
    const double phi = std::exp(u);
    r_bar = radius_from_porosity(k, phi);
    master_curve(p, k, r_bar, phi, force, slope);
    const double x = rho / r_bar;
    const double J = x * x * x;
    dp_dJ = cauchy_pressure_slope(kind, bulk, J);
    const double h = cauchy_pressure(kind, bulk, J) - three_over_two_pi * r_bar * force;
    dh_dr = -3.0 * J * dp_dJ / r_bar - three_over_two_pi * (force + r_bar * slope);
    const double dr_du = r_bar * phi / (3.0 * (1.0 - phi));
    const double dh = dh_dr * dr_du;
    if (converged) break;
    if (h < 0.0)
      low = u;
    else
      high = u;
    if (h == 0.0 || high - low <= 4e-16 * std::fabs(u)) break;
    double trial = u - h / dh;
    if (low < trial && trial < high)
      converged = std::fabs(trial - u) <= 1e-10 * std::fabs(u);
    else
      trial = 0.5 * (low + high);
    u = trial;
  }
  ratio = rho / r_bar;
  const double ratio3 = ratio * ratio * ratio;
  const double dr_drho = -(3.0 * ratio3 * dp_dJ / rho) / dh_dr;
  scaled_slope =
      2.0 * ratio * force / r_bar + ratio * ratio * (slope - 2.0 * force / r_bar) * dr_drho;
  scaled = ratio * ratio * force;
}

/* ------------------------------------------------------------------ Frenning, per particle */

/* One contact side: F = max(R_eq^2 sigma_y f(r/R_eq), sigma_y R_p0^2 Phi_bulk(r/R_p0)),
   dF/dr and dF/dR_eq (dem_contact._frenning_kernels.particle_side). */
inline void particle_side(const double *p, const Constants &k, double plane_distance,
                          double radius, double req, double &force, double &force_slope,
                          double &req_slope)
{
  const double sigma = p[YIELD_STRESS];
  const double r_bar = plane_distance / req;
  force = force_slope = req_slope = 0.0;
  if (r_bar < 1.0) {
    double f, df;
    if (r_bar > p[SWITCH_RADIUS]) {
      master_curve(p, k, r_bar, porosity(k, r_bar), f, df);
    } else {
      df = p[SWITCH_SLOPE];
      f = p[SWITCH_FORCE] + df * (r_bar - p[SWITCH_RADIUS]);
    }
    force = sigma * req * req * f;
    force_slope = sigma * req * df;
    req_slope = sigma * (2.0 * req * f - plane_distance * df);
  }
  const double rho = plane_distance / radius;
  if (rho < p[SWITCH_RADIUS]) {
    double bulk, bulk_slope;
    bulk_scaled_force(p, rho, bulk, bulk_slope);
    if (sigma * radius * radius * bulk > force) {
      force = sigma * radius * radius * bulk;
      force_slope = sigma * radius * bulk_slope;
      req_slope = 0.0;
    }
  }
}

/* New R_eq from the contact virial S and S' = dS/dR_eq: the root x of
   4 pi R_p0^3 J p(J) = S + S' (x - R_eq), J = (x/R_p0)^3, in [R_p0 J_floor^(1/3), R_p0]. */
inline double equivalent_radius_update(const double *p, const Constants &k, double radius,
                                       double req, double virial, double dvirial_dreq)
{
  const int kind = static_cast<int>(p[VOLUMETRIC]);
  const double ratio = p[BULK_RATIO];
  const double scale = 4.0 * PI * (radius * radius * radius) * p[YIELD_STRESS];
  const double s = virial / scale;
  const double s_slope = std::max(dvirial_dreq, 0.0) * radius / scale;
  const double w_old = req / radius;
  double low = k.cbrt_floor, high = 1.0;
  if (kirchhoff_pressure(kind, ratio, 1.0) - s - s_slope * (1.0 - w_old) >= 0.0) return radius;
  if (kirchhoff_pressure(kind, ratio, FLOOR_VOLUME_RATIO) - s - s_slope * (low - w_old) <= 0.0)
    return low * radius;
  double w = std::min(std::max(w_old, low), high);
  for (int it = 0; it < 100; ++it) {
    const double J = w * w * w;
    const double g = kirchhoff_pressure(kind, ratio, J) - s - s_slope * (w - w_old);
    if (g > 0.0)
      low = w;
    else
      high = w;
    if (g == 0.0 || high - low <= 4e-16) break;
    double trial = w - g / (3.0 * w * w * kirchhoff_pressure_slope(kind, ratio, J) - s_slope);
    if (!(low < trial && trial < high)) trial = 0.5 * (low + high);
    if (std::fabs(trial - w) <= 2e-16) break;
    w = trial;
  }
  return w * radius;
}

/* -------------------------------------------------------------------------- tabulated law */

/* Phi(rho) and dPhi/drho from a dem_contact.tabulate table (cubic Hermite in t). */
inline void tabulated_scaled_force(const double *table, double rho, double &value, double &slope)
{
  if (rho >= 1.0) {
    value = slope = 0.0;
    return;
  }
  if (rho <= table[1]) {
    value = table[2] + table[3] * (rho - table[1]);
    slope = table[3];
    return;
  }
  const double t = std::sqrt(1.0 - rho);
  const int n_cells = static_cast<int>(table[4]);
  const int first = TABLE_HEADER + n_cells;
  const int last = first + TABLE_SEGMENT * (static_cast<int>(table[0]) - 1);
  const int cell = std::min(static_cast<int>(t * table[5]), n_cells - 1);
  int segment = first + TABLE_SEGMENT * static_cast<int>(table[TABLE_HEADER + cell]);
  while (segment < last && t > table[segment + T_END]) segment += TABLE_SEGMENT;
  const double inverse_step = table[segment + INVERSE_STEP];
  double s = (t - table[segment + T_START]) * inverse_step;
  const int index =
      std::min(std::max(static_cast<int>(s), 0), static_cast<int>(table[segment + N_INTERVALS]) - 1);
  s -= index;
  const int node = static_cast<int>(table[segment + NODE_OFFSET]) + 2 * index;
  const double value0 = table[node], slope0 = table[node + 1];
  const double value1 = table[node + 2], slope1 = table[node + 3];
  const double difference = value1 - value0;
  const double quadratic = 3.0 * difference - 2.0 * slope0 - slope1;
  const double cubic = slope0 + slope1 - 2.0 * difference;
  value = value0 + s * (slope0 + s * (quadratic + s * cubic));
  const double dvalue_ds = slope0 + s * (2.0 * quadratic + 3.0 * s * cubic);
  slope = -dvalue_ds * inverse_step / (2.0 * t);
}

/* ------------------------------------------------------------------------------- one pair */

inline double radical_plane_distance(double distance, double radius_i, double radius_j)
{
  if (radius_i == radius_j) return 0.5 * distance;  // the mid-plane, as dem_contact.engine
  return (distance * distance + radius_i * radius_i - radius_j * radius_j) / (2.0 * distance);
}

/* One side of a Frenning contact: (F, dF/dr, dF/dR_eq) for the laws with ids 4, 5, 6. */
template <int LAW>
inline void frenning_side(const double *p, const double *table, const Constants &k,
                          double plane_distance, double radius, double req, double &force,
                          double &slope, double &dreq)
{
  if (LAW == FRENNING_PARTICLE) {
    particle_side(p, k, plane_distance, radius, req, force, slope, dreq);
    return;
  }
  double scaled, scaled_slope, sigma;
  if (LAW == FRENNING_TABULATED) {
    tabulated_scaled_force(table, plane_distance / radius, scaled, scaled_slope);
    sigma = table[TABLE_YIELD_STRESS];
  } else {
    double ratio;
    hydrostatic_state(p, k, plane_distance / radius, ratio, scaled, scaled_slope);
    sigma = p[YIELD_STRESS];
  }
  force = sigma * radius * radius * scaled;
  slope = sigma * radius * scaled_slope;
  dreq = 0.0;
}

/* Pair force of the law LAW at centre distance ``distance`` (dem_contact.engine.pair_force):
   the repulsive normal force [N]; for the per-particle law also dF/dR_eq of both sides. */
template <int LAW>
inline double pair_force(const double *p, const double *table, const Constants &k,
                         double distance, double radius_i, double radius_j, double req_i,
                         double req_j, double &dreq_i, double &dreq_j)
{
  dreq_i = dreq_j = 0.0;
  const double overlap = radius_i + radius_j - distance;
  if (overlap <= 0.0) return 0.0;
  if (LAW == HERTZ) {
    const double effective_radius = radius_i * radius_j / (radius_i + radius_j);
    double force, stiffness;
    hertz(0.5 * p[0], effective_radius, overlap, force, stiffness);
    return force;
  }
  const double d = std::max(distance, SMALLEST_DISTANCE * (radius_i + radius_j));
  double force_i, slope_i, dr_i;
  if (radius_i == radius_j && (LAW != FRENNING_PARTICLE || req_i == req_j)) {
    frenning_side<LAW>(p, table, k, 0.5 * d, radius_i, req_i, force_i, slope_i, dr_i);
    dreq_i = dreq_j = 0.5 * dr_i;
    return force_i;
  }
  const double r_i = radical_plane_distance(d, radius_i, radius_j);
  const double r_j = d - r_i;
  double force_j, slope_j, dr_j;
  frenning_side<LAW>(p, table, k, r_i, radius_i, req_i, force_i, slope_i, dr_i);
  frenning_side<LAW>(p, table, k, r_j, radius_j, req_j, force_j, slope_j, dr_j);
  dreq_i = 0.5 * dr_i;
  dreq_j = 0.5 * dr_j;
  return 0.5 * (force_i + force_j);
}

}    // namespace DenseContact

#endif
