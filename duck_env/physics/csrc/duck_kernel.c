/* Compiled substep loop of duck_env: mj_step1 -> water loads -> mj_factorM -> mj_step2.

   The same physics as duck_env.physics.hydro.hydrodynamic_loads (the NumPy reference), written
   out per simulation so that N vehicles step without returning to Python between
   substeps, on a few POSIX threads. duck_env/physics/kernel.py builds this file against the
   installed MuJoCo's headers and loads it with ctypes; the layouts of the structs below
   are mirrored there. Arrays are row-major float64; spatial vectors are [angular, linear]
   as in MuJoCo. Units: SI throughout.

   Each simulation is computed independently and in a fixed order, so results do not
   depend on the batch size or the thread count. */

#include <math.h>
#include <setjmp.h>
#include <stddef.h>
#include <stdio.h>
#include <unistd.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

/* Static description of the hydrodynamic elements (duck_env.physics.hydro.HydroTables). */
typedef struct {
  int nbody, npoint, nbuoy, nv;
  const int* body_id;        /* (B,) MuJoCo body ids */
  const int* root_id;        /* (B,) tree root of each body: cdof reference point */
  const double* dof_mask;    /* (B, nv) 1 where the DoF moves the body */
  const int* point_body;     /* (P,) row in body_id */
  const double* point_pos;   /* (P, 3) body frame (m) */
  const double* point_k;     /* (P, 3) ½ρC_D·A per body axis (kg/m) */
  const double* point_lift;  /* (P,) ½ρ·a·A of the circulatory normal force (kg/m) */
  const int* buoy_body;      /* (Q,) */
  const double* buoy_pos;    /* (Q, 3) */
  const double* buoy_force;  /* (Q,) ρgV (N) along world +z */
  const double* added_mass;  /* (B, 6, 6) body frame, about the body origin */
  const int* m_address;      /* (nv, nv) index in d->M of entry (r, c ≤ r), or -1 */
  int npower;                /* shaft power: actuator_force[a] * qvel[dof] summed over substeps */
  const int* power_actuator;
  const int* power_dof;
  const int* tendon_slot;    /* (ntendon,) slot of a stop tendon in the stop output, or -1 */
  int nslot;
  int nthrust;               /* fin bodies whose thrust is reported, */
  const int* thrust_row;     /* (nthrust,) their rows in body_id */
  const int* thrust_side;    /* (nthrust,) and the mechanism (0 left, 1 right) each is on */
  int hull_row, hull_body;   /* the hull's row in body_id and MuJoCo id */
  double max_speed;          /* |qvel| at or above this (or NaN) means divergence */
  /* fins as hinged plates (duck_env.physics.hydro, plate model); nplate = 0 turns it off */
  int nplate, nstrip;
  const int* plate_row;      /* (F,) row in body_id of each plate */
  const int* plate_qpos;     /* (F,) qpos address of its hinge angle θ */
  const int* plate_dof;      /* (F,) DoF address of its hinge */
  const int* point_plate;    /* (P,) plate of each drag point, or -1 */
  const double* plate_strip_pos;   /* (S, 3) mid-chord points of a plate's strips */
  const double* plate_strip_mass;  /* (S,) isolated normal added mass per strip (kg) */
  double plate_chord;        /* c (m): hinge at body x = 0, free edge at x = c */
  int plate_rotational;      /* 1: circulation from the normal velocity at the 3/4 chord */
  int plate_wagner;          /* 1: the circulation lags through Wagner's function (wake) */
  int plate_kc;              /* 1: drag and added mass set by the stroke's KC (wake) */
  int plate_post_stall;      /* 1: past α_s, Viterna & Corrigan's law, not the cap */
  double plate_stall_sin, plate_stall_cos;  /* sin α_s, cos α_s */
  double plate_mass_folded, plate_mass_open, plate_force_folded;  /* pair factors */
  const int* joint_slot;     /* (njnt,) slot of a limited joint (shaft end stop) in stop, or -1 */
  /* the servo drive's soft travel limit (duck_env.physics.servo.travel_limited_command) */
  const int* power_qpos;     /* (npower,) qpos address of each powered shaft's angle */
  double travel_deceleration;  /* a (rad/s²); 0: off */
  double travel_time;        /* T (s): the limit ends linearly, as d/T */
  double travel_gain;        /* K (N·m per rad/s) */
  double travel_torque_limit;  /* τ_s (N·m) */
  double travel_back_emf;    /* τ_s/ω0 (N·m per rad/s) */
  double travel_low, travel_high;  /* end stops (rad) */
  /* the per-simulation parameter channel (duck_env.vehicle.parameters): row i of params is
     simulation i's, nparam columns in DUCK_PARAMETERS order */
  int nparam;
  const double* params;
  /* hinge angles (shafts, fins) whose |value| > MAX_ANGLE means a stop gave way */
  int nangle;
  const int* angle_qpos;
  /* the fins' own rigid bodies, for a per-vehicle fin mass (P_fin_mass_scale) */
  int nmass;
  const int* mass_row;       /* (M,) row in body_id */
  const double* mass_inertia;  /* (M, 6, 6) spatial inertia about the body origin, body axes */
  const double* mass_kg;     /* (M,) kg */
  const double* mass_com;    /* (M, 3) centre of mass, body frame (m) */
  const double* gravity;     /* (3,) world (m/s²), as the NumPy tables hold it */
} duck_tables;

/* Columns of a parameter row, in duck_env.vehicle.parameters.NAMES order (checked at load). */
#define DUCK_PARAMETERS(X) \
  X(current_x) X(current_y) X(current_z) X(density_ratio) X(drag_scale) \
  X(added_mass_scale) X(supply_voltage) X(fin_mass_scale)
#define DUCK_PARAM_ENUM(name) P_##name,
enum { DUCK_PARAMETERS(DUCK_PARAM_ENUM) NPARAM };

/* Per-simulation outputs, each an array with one row per simulation of the batch. */
typedef struct {
  double* jacobian;        /* (N, B, nv, 6) body Jacobians of the last substep */
  double* drag;            /* (N, B, 6) drag wrenches of the last substep */
  double* buoyancy;        /* (N, B, 6) */
  double* added_mass_bias; /* (N, B, 6) velocity-product part of the added-mass wrench */
  double* added_mass_scale; /* (N, B) factor on each body's added mass (fin pairs) */
  double* power_sum;       /* (N, npower) Σ actuator_force·qvel over the completed substeps (W) */
  double* command_torque_sum; /* (N, npower) Σ applied command × actuator_force (N·m) */
  int* completed;          /* (N,) substeps completed by the last call */
  unsigned char* status;   /* (N,) 0, or DIVERGED (a substep left the state insane) or MUJOCO_ERROR */
  /* snapshot after the call, for observations and info */
  double* time;            /* (N,) */
  double* qpos;            /* (N, nq) */
  double* qvel;            /* (N, nv) */
  double* qacc;            /* (N, nv) */
  double* xpos;            /* (N, nbody, 3) */
  double* xmat;            /* (N, nbody, 9) */
  double* stop;            /* (N, nslot) |constraint force| of the stops: fin-pair tendons,
                              then the shafts' end stops (N·m) */
  double* actuator_force;  /* (N, nu) actuator output torques after the last substep (N·m) */
  double* command;         /* (N, npower) command the drive applied in the last substep */
  double* fin_force;       /* (N, 2) drag + added-mass force on each fin pair along the hull
                              axis in the last substep (N); 0 if the call completed none */
  double* hull_drag;       /* (N,) drag on the hull along its axis in the last substep (N) */
  double* wake;            /* (N, npoint, WAKE_STATES) each point's unsteady states: Wagner's
                              two lags, the KC displacement, its extreme, the last excursion */
  double* sensordata;      /* (N, nsensordata) MuJoCo's sensordata (of the state the last
                              substep started from) */
  char* error;             /* (N, ERROR_SIZE) MuJoCo's error message, if one stopped a sim */
} duck_outputs;

#define ERROR_SIZE 256
#define DIVERGED 1
#define MAX_ANGLE 3.141592653589793  /* rad; duck_env.physics.records.MAX_ANGLE */
#define MUJOCO_ERROR 2

/* MuJoCo reports fatal errors (e.g. an arena overflow) through mju_user_error, whose
   default prints and exits the process; the Python bindings catch them only around their
   own calls. Inside the kernel the handler jumps back to the simulation that raised,
   which is then flagged MUJOCO_ERROR with the message; elsewhere it defers to the
   previous handler, or does what MuJoCo's default does. */
static _Thread_local jmp_buf* error_jump = NULL;
static _Thread_local char* error_text = NULL;
static void (*previous_error)(const char*) = NULL;

static void kernel_error(const char* message) {
  if (error_jump) {
    strncpy(error_text, message, ERROR_SIZE - 1);
    error_text[ERROR_SIZE - 1] = 0;
    longjmp(*error_jump, 1);
  }
  if (previous_error) previous_error(message);
  fprintf(stderr, "ERROR: %s\n\nPress Enter to exit ...", message);
  exit(EXIT_FAILURE);
}

static pthread_once_t error_once = PTHREAD_ONCE_INIT;
static void install_error_handler(void) {
  previous_error = mju_user_error;
  mju_user_error = kernel_error;
}

/* v = Rᵀ a, i.e. world -> body axes with R = xmat (row-major, columns are body axes). */
static void to_body(const double* R, const double* a, double* v) {
  for (int i = 0; i < 3; i++) v[i] = R[i] * a[0] + R[3 + i] * a[1] + R[6 + i] * a[2];
}

static void cross(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* World motion vector [ω, v_ref] at ref -> body twist [Rᵀω, Rᵀ(v_ref + ω × arm)]. */
static void motion_to_body(const double* R, const double* arm, const double* m, double* out) {
  double w_arm[3], v[3];
  cross(m, arm, w_arm);
  for (int i = 0; i < 3; i++) v[i] = m[3 + i] + w_arm[i];
  to_body(R, m, out);
  to_body(R, v, out + 3);
}

/* y = M x for a row-major 6×6 M */
static void mat6_vec(const double* M, const double* x, double* y) {
  for (int i = 0; i < 6; i++) {
    double s = 0.0;
    for (int j = 0; j < 6; j++) s += M[6 * i + j] * x[j];
    y[i] = s;
  }
}

/* Add s·g gᵀ to the upper triangle of a 6×6 matrix D, for g = [p × e_k, e_k] (the row of
   the point-velocity map G_p for body axis k): p × e_k has two non-zeros, at i1 and i2. */
static void add_axis_damping(double* D, const double* p, int k, double s) {
  static const int other[3][2] = {{1, 2}, {0, 2}, {0, 1}};
  const int i1 = other[k][0], i2 = other[k][1];
  double e[3] = {0, 0, 0}, c[3];
  e[k] = 1.0;
  cross(p, e, c);
  const double c1 = s * c[i1], c2 = s * c[i2];
  D[6 * i1 + i1] += c1 * c[i1];
  D[6 * i1 + i2] += c1 * c[i2];
  D[6 * i2 + i2] += c2 * c[i2];
  D[6 * i1 + 3 + k] += c1;
  D[6 * i2 + 3 + k] += c2;
  D[6 * (3 + k) + 3 + k] += s;
}

/* The pieces of a body-fixed spatial inertia S's velocity-product wrench
   -(S α + ξ ×* S ξ), ξ ×* Sξ = [ω × τ + v × f, ω × f] with Sξ = [τ, f]: S α, S ξ and the
   three cross products (added mass and the extra fin mass alike). */
static void inertia_products(const double* S, const double* xi, const double* accel,
                             double* inertial, double* momentum, double* c1, double* c2,
                             double* c3) {
  mat6_vec(S, accel, inertial);
  mat6_vec(S, xi, momentum);
  cross(xi, momentum, c1);          /* ω × τ */
  cross(xi + 3, momentum + 3, c2);  /* v × f */
  cross(xi, momentum + 3, c3);      /* ω × f */
}

static double sign(double x) { return (x > 0.0) - (x < 0.0); }

/* R. T. Jones's two-term approximation of Wagner's function (duck_env.physics.hydro) */
#define WAGNER_A1 0.165
#define WAGNER_B1 0.0455
#define WAGNER_A2 0.335
#define WAGNER_B2 0.3
/* each drag point's unsteady states (duck_env.physics.hydro.WAKE_STATES, checked at load):
   Wagner's two lags, then the Keulegan–Carpenter three: the signed normal displacement
   since the half-stroke under way began and its extreme (m), the last half-stroke's
   excursion E (m; 0: none yet) */
#define WAKE_STATES 5
#define KC_DISPLACEMENT 2
#define KC_EXTREME 3
#define KC_EXCURSION 4
/* Luhar & Nepf (2016): the KC range of their fit and its steady drag floor */
#define KC_MIN 1.7
#define KC_MAX 118.0
#define KC_STEADY_DRAG 1.95
#define KC_PI 3.14159265358979323846

static double kc_clamp(double kc) { return kc < KC_MIN ? KC_MIN : (kc > KC_MAX ? KC_MAX : kc); }

/* C_D(KC) = max(10 KC^(-1/3), 1.95) over its floor (duck_env.physics.hydro.kc_drag_factor) */
static double kc_drag_factor(double kc) {
  const double cd = 10.0 * pow(kc_clamp(kc), -1.0 / 3.0);
  return (cd > KC_STEADY_DRAG ? cd : KC_STEADY_DRAG) / KC_STEADY_DRAG;
}

/* C_M(KC) of a plate (duck_env.physics.hydro.kc_inertia_factor) */
static double kc_inertia_factor(double kc) {
  kc = kc_clamp(kc);
  const double power = pow(kc, 2.0 / 3.0);
  const double a = 1.0 + (kc < 20.0 ? 0.35 : 0.15) * power;
  const double b = 1.0 + (kc - 18.0) * (kc - 18.0) / 49.0;
  return a < b ? a : b;
}

/* each plate's KC inertia factor, the mean of its points' (and each point's drag factor,
   if drag is not NULL) from the wake states (duck_env.physics.hydro.kc_factors) */
static void kc_factors(const duck_tables* t, const double* wake, double* drag, double* mass) {
  int count[t->nplate];
  for (int f = 0; f < t->nplate; f++) {
    mass[f] = 0.0;
    count[f] = 0;
  }
  for (int p = 0; p < t->npoint; p++) {
    const int f = t->point_plate[p];
    if (drag) drag[p] = 1.0;
    if (f < 0) continue;
    const double* z = wake + WAKE_STATES * p;
    double inertia = 1.0;
    if (z[KC_EXCURSION] > 0.0) {
      const double extreme = fabs(z[KC_EXTREME]);
      const double excursion = z[KC_EXCURSION] > extreme ? z[KC_EXCURSION] : extreme;
      const double kc = KC_PI / (2.0 * t->plate_chord) * excursion;
      if (drag) drag[p] = kc_drag_factor(kc);
      inertia = kc_inertia_factor(kc);
    }
    mass[f] += inertia;
    count[f]++;
  }
  for (int f = 0; f < t->nplate; f++) mass[f] /= count[f];
}

/* advance a plate point's KC states over a substep h at normal velocity vn
   (duck_env.physics.hydro.advance_excursions) */
static void kc_advance(const duck_tables* t, double* z, double vn, double h) {
  const double band = KC_MIN * 2.0 * t->plate_chord / KC_PI;  /* kc_hysteresis */
  double displacement = z[KC_DISPLACEMENT] + vn * h, extreme = z[KC_EXTREME];
  if (fabs(displacement) > fabs(extreme)) extreme = displacement;
  if ((extreme - displacement) * sign(extreme) > band) {  /* it turned at the extreme */
    if (fabs(extreme) > band) z[KC_EXCURSION] = fabs(extreme);
    displacement -= extreme;
    extreme = displacement;
  }
  z[KC_DISPLACEMENT] = displacement;
  z[KC_EXTREME] = extreme;
}

/* Water loads of one simulation after mj_step1: writes qfrc_applied, adds the added mass
   and h·D to d->M. jac (B,nv,6), drag/buoy/bias (B,6) and scale (B) receive the per-body
   state. The plate model's pieces follow duck_env.physics.hydro (plate_factors, plate_munk_couple,
   drag_point_forces) term by term. */
static void water_loads(const duck_tables* t, const mjModel* m, mjData* d, const double* prm,
                        double* jac, double* drag, double* buoy, double* bias, double* scale,
                        double* wake) {
  const int nv = t->nv, nb = t->nbody;
  const double h = m->opt.timestep;
  /* this simulation's water: density, coefficient scales and current (world, m/s) */
  const double density = prm[P_density_ratio];
  const double added = density * prm[P_added_mass_scale];  /* factor on every S */
  const double drag_factor = density * prm[P_drag_scale];
  const double* current = prm + P_current_x;
  const int moving_water = current[0] != 0.0 || current[1] != 0.0 || current[2] != 0.0;
  double twist[nb][6], bias_accel[nb][6], inertia[nb][36], ya[nb][nv][6], rate[nb];
  /* a fin mass of this vehicle's own: k − 1 times each fin's rigid inertia (exactly 0:
     none of the arithmetic below runs, so k = 1 leaves the physics bit for bit) */
  const double fin_mass_delta = prm[P_fin_mass_scale] - 1.0;
  const int extra_mass = fin_mass_delta != 0.0 && t->nmass > 0;
  double abs_twist[nb][6], abs_accel[nb][6], rigid[nb][6];
  double fin_force_scale[t->nplate > 0 ? t->nplate : 1], fin_slope[t->nplate > 0 ? t->nplate : 1];
  int chain[nb][nv], nchain[nb];

  for (int b = 0; b < nb; b++) {
    scale[b] = added;
    rate[b] = 0.0;
  }
  for (int b = 0; b < nb; b++) {
    const double* R = d->xmat + 9 * t->body_id[b];
    const double* origin = d->xpos + 3 * t->body_id[b];
    const double* ref = d->subtree_com + 3 * t->root_id[b];
    double arm[3] = {origin[0] - ref[0], origin[1] - ref[1], origin[2] - ref[2]};
    double bias_world[6] = {0, 0, 0, 0, 0, 0}, xi[6] = {0, 0, 0, 0, 0, 0};
    nchain[b] = 0;
    for (int n = 0; n < nv; n++) {
      double* Y = jac + (b * nv + n) * 6;
      if (t->dof_mask[b * nv + n] == 0.0) {
        memset(Y, 0, 6 * sizeof(double));
        continue;
      }
      chain[b][nchain[b]++] = n;
      double y[6];
      motion_to_body(R, arm, d->cdof + 6 * n, y);
      const double qv = d->qvel[n];
      const double* cdof_dot = d->cdof_dot + 6 * n;
      for (int k = 0; k < 6; k++) {
        Y[k] = y[k];
        xi[k] += qv * y[k];
        bias_world[k] += cdof_dot[k] * qv;
      }
    }
    double accel[6];
    motion_to_body(R, arm, bias_world, accel);
    if (extra_mass) {  /* a rigid body's inertia sees the absolute motion, not the water's */
      memcpy(abs_twist[b], xi, sizeof xi);
      memcpy(abs_accel[b], accel, sizeof accel);
      memset(rigid[b], 0, sizeof rigid[b]);
    }
    if (moving_water) {  /* motion relative to the water: ξ − (0, U_b), α + (0, ω × U_b) */
      double current_body[3], turn[3];
      to_body(R, current, current_body);
      for (int k = 0; k < 3; k++) xi[3 + k] -= current_body[k];
      cross(xi, current_body, turn);
      for (int k = 0; k < 3; k++) accel[3 + k] += turn[k];
    }
    memcpy(twist[b], xi, sizeof xi);
    memcpy(bias_accel[b], accel, sizeof accel);
  }

  /* the stroke's Keulegan–Carpenter factors (duck_env.physics.hydro.kc_factors): on each
     plate point's normal drag, and their mean on its plate's added mass, of the states
     advanced over this substep; the plate factor's change over it, Δg, enters in
     momentum form (-f Δg/h · Sξ, the rate term) */
  const int nkc = t->plate_kc ? t->npoint : 0;
  double kc_drag[nkc > 0 ? nkc : 1], kc_mass[t->nplate > 0 ? t->nplate : 1];
  double kc_before[t->nplate > 0 ? t->nplate : 1];
  for (int f = 0; f < t->nplate; f++) kc_mass[f] = kc_before[f] = 1.0;
  if (t->plate_kc) {
    kc_factors(t, wake, NULL, kc_before);
    for (int p = 0; p < t->npoint; p++) {
      if (t->point_plate[p] < 0) continue;
      const int b = t->point_body[p];
      double w_p[3];
      cross(twist[b], t->point_pos + 3 * p, w_p);
      kc_advance(t, wake + WAKE_STATES * p, twist[b][4] + w_p[1], h);
    }
    kc_factors(t, wake, kc_drag, kc_mass);
  }
  const double rise = t->plate_mass_open - t->plate_mass_folded;
  for (int f = 0; f < t->nplate; f++) {
    const double angle = d->qpos[t->plate_qpos[f]], sn = sin(angle), sin2 = sn * sn;
    const int row = t->plate_row[f];
    const double pair = t->plate_mass_folded + rise * sin2;
    scale[row] = pair * kc_mass[f] * added;
    fin_slope[f] = (rise * sin(2.0 * angle)) * kc_mass[f] * added;
    rate[row] = fin_slope[f] * d->qvel[t->plate_dof[f]];
    if (t->plate_kc) rate[row] += pair * (kc_mass[f] - kc_before[f]) / h * added;
    fin_force_scale[f] = t->plate_force_folded + (1.0 - t->plate_force_folded) * sin2;
  }

  for (int b = 0; b < nb; b++) {
    /* added-mass velocity-product wrench -(S α_bias + ξ ×* S ξ) */
    double inertial[6], momentum[6], c1[3], c2[3], c3[3];
    const double* S = t->added_mass + 36 * b;
    inertia_products(S, twist[b], bias_accel[b], inertial, momentum, c1, c2, c3);
    if (t->nplate == 0) {
      for (int i = 0; i < 3; i++) {
        bias[6 * b + i] = -(scale[b] * (inertial[i] + c1[i] + c2[i]));
        bias[6 * b + 3 + i] = -(scale[b] * (inertial[3 + i] + c3[i]));
      }
    } else {  /* -(f (S α + ξ ×* Sξ) + ḟ Sξ) */
      for (int i = 0; i < 3; i++) {
        bias[6 * b + i] = -(scale[b] * (inertial[i] + (c1[i] + c2[i])) + rate[b] * momentum[i]);
        bias[6 * b + 3 + i] = -(scale[b] * (inertial[3 + i] + c3[i])
                                + rate[b] * momentum[3 + i]);
      }
    }
    memset(drag + 6 * b, 0, 6 * sizeof(double));
    memset(buoy + 6 * b, 0, 6 * sizeof(double));
    memset(inertia[b], 0, sizeof inertia[b]);
  }

  /* plates: add back the steady chordwise Munk couple Σ_s m_s v_n v_t (about span z) */
  for (int f = 0; f < t->nplate; f++) {
    const int row = t->plate_row[f];
    double couple = 0.0;
    for (int k = 0; k < t->nstrip; k++) {
      double w_p[3];
      cross(twist[row], t->plate_strip_pos + 3 * k, w_p);
      couple += t->plate_strip_mass[k] * (twist[row][4] + w_p[1]) * (twist[row][3] + w_p[0]);
    }
    bias[6 * row + 2] += scale[row] * couple;
  }

  /* Morison drag F_i = -k_i v_i |v_i| (+ circulatory normal force) at each point, and its
     damping Σ slope_k g_k g_kᵀ (upper triangle here), integrated implicitly as h·D. */
  for (int p = 0; p < t->npoint; p++) {
    const int b = t->point_body[p];
    const double* pos = t->point_pos + 3 * p;
    const double k[3] = {t->point_k[3 * p] * drag_factor, t->point_k[3 * p + 1] * drag_factor,
                         t->point_k[3 * p + 2] * drag_factor};
    const double lift = t->point_lift[p] * density;
    double w_p[3], vel[3], speed[3], force[3], slope[3], torque[3];
    cross(twist[b], pos, w_p);
    for (int i = 0; i < 3; i++) {
      vel[i] = twist[b][3 + i] + w_p[i];
      speed[i] = fabs(vel[i]);
      force[i] = -k[i] * vel[i] * speed[i];
      slope[i] = 2.0 * k[i] * speed[i];
    }
    double couple = 0.0;
    const int plate = t->nplate ? t->point_plate[p] : -1;
    if (plate >= 0) {
      /* drag + circulation, bounded by a broadside plate's force (stall; past α_s the
         post-stall law instead, if plate_post_stall); the circulatory
         part at the quarter chord from the leading edge */
      const double g = fin_force_scale[plate], vt = vel[0], vn = vel[1];
      const double kk = t->plate_kc ? k[1] * kc_drag[p] : k[1];
      const double kappa = lift;
      const double broadside = kk * (vt * vt + vn * vn);
      int stalled;
      double normal;
      if (t->plate_rotational || t->plate_wagner) {
        /* the circulation's normal velocity: at the 3/4 chord from the leading edge (the
           point's plus the pitch rate about the hinge, span z, times the lever), and/or
           lagged through Wagner's function (Jones: 1 - A1 e^-b1 s - A2 e^-b2 s) */
        double vc = vn;
        if (t->plate_rotational)
          vc += twist[b][2] * (0.5 * t->plate_chord - 0.25 * t->plate_chord * sign(vt) - pos[0]);
        if (t->plate_wagner) {
          double* z = wake + WAKE_STATES * p;
          const double rate = 2.0 * sqrt(vt * vt + vn * vn) / t->plate_chord;  /* ds/dt */
          const double lagged = (1.0 - WAGNER_A1 - WAGNER_A2) * vc + z[0] + z[1];
          const double e1 = 1.0 - exp(-WAGNER_B1 * rate * h), e2 = 1.0 - exp(-WAGNER_B2 * rate * h);
          z[0] += e1 * (WAGNER_A1 * vc - z[0]);
          z[1] += e2 * (WAGNER_A2 * vc - z[1]);
          vc = lagged;
        }
        const double total = kk * vn * fabs(vn) + kappa * fabs(vt) * vc;
        stalled = fabs(total) > broadside;
        normal = -g * (stalled ? sign(total) * broadside : total);
      } else {
        const double attached = fabs(vn) * (kk * fabs(vn) + kappa * fabs(vt));
        stalled = attached > broadside;
        normal = -g * sign(vn) * (stalled ? broadside : attached);
      }
      /* past α_s: Viterna & Corrigan (duck_env.physics.hydro.post_stall_force) */
      int past = 0;
      double speed_p = 0.0;
      if (t->plate_post_stall) {
        const double sin_s = t->plate_stall_sin, cos_s = t->plate_stall_cos;
        if (fabs(vn) * cos_s > fabs(vt) * sin_s) {
          /* k·r_s (the law in force just below α_s: attached or the cap) and k·K */
          const double attached_s = kk * sin_s * sin_s + kappa * sin_s * cos_s;
          const double at_stall = attached_s < kk ? attached_s : kk;
          const double coefficient = sin_s * (at_stall - kk * sin_s) / cos_s;
          speed_p = sqrt(vt * vt + vn * vn);
          const double post =
              speed_p * (kk * fabs(vn) + coefficient * fabs(vt) * speed_p / fabs(vn));
          normal = -g * sign(vn) * post;
          past = 1;
        }
      }
      const double circulation = normal + g * kk * vn * fabs(vn);
      force[1] = normal;
      /* (with the lag only the instantaneous part, 1 - A1 - A2, answers vn this substep) */
      const double instant = t->plate_wagner ? 1.0 - WAGNER_A1 - WAGNER_A2 : 1.0;
      slope[1] = past ? g * (kk * (speed_p + vn * vn / speed_p))
                      : g * (2.0 * kk * fabs(vn) + (stalled ? 0.0 : instant * kappa * fabs(vt)));
      const double quarter = 0.5 * t->plate_chord + 0.25 * t->plate_chord * sign(vt);
      couple = (quarter - pos[0]) * circulation;
    } else if (lift != 0.0) {
      const double circulation = lift * speed[0];
      force[1] -= circulation * vel[1];
      slope[1] += circulation;
    }
    cross(pos, force, torque);
    if (plate >= 0) torque[2] += couple;
    for (int i = 0; i < 3; i++) {
      drag[6 * b + i] += torque[i];
      drag[6 * b + 3 + i] += force[i];
    }
    for (int axis = 0; axis < 3; axis++)
      if (slope[axis] != 0.0) add_axis_damping(inertia[b], pos, axis, h * slope[axis]);
  }
  /* A_b = f_b S_b + h·D_b, symmetric */
  for (int b = 0; b < nb; b++) {
    const double* S = t->added_mass + 36 * b;
    for (int i = 0; i < 6; i++)
      for (int j = i; j < 6; j++) {
        const double a = scale[b] * S[6 * i + j] + inertia[b][6 * i + j];
        inertia[b][6 * i + j] = a;
        inertia[b][6 * j + i] = a;
      }
  }

  /* the extra fin mass (duck_env.physics.hydro.extra_fin_mass_loads): Δ R_m in the inertia, and
     the wrench Δ(−(R α + ξ ×* R ξ) + [c × f_g, f_g]), f_g = m Rᵀ g, on the absolute motion */
  if (extra_mass) {
    const double* g = t->gravity;
    for (int q = 0; q < t->nmass; q++) {
      const int b = t->mass_row[q];
      const double* Rm = t->mass_inertia + 36 * q;
      const double* R = d->xmat + 9 * t->body_id[b];
      double inertial[6], momentum[6], c1[3], c2[3], c3[3], weight[3], torque[3];
      inertia_products(Rm, abs_twist[b], abs_accel[b], inertial, momentum, c1, c2, c3);
      for (int i = 0; i < 3; i++)  /* Rᵀ g: the i-th column of R dotted with g */
        weight[i] = t->mass_kg[q] * (g[0] * R[i] + g[1] * R[3 + i] + g[2] * R[6 + i]);
      cross(t->mass_com + 3 * q, weight, torque);
      for (int i = 0; i < 3; i++) {
        rigid[b][i] = fin_mass_delta * (-(inertial[i] + (c1[i] + c2[i])) + torque[i]);
        rigid[b][3 + i] = fin_mass_delta * (-(inertial[3 + i] + c3[i]) + weight[i]);
      }
      for (int k = 0; k < 36; k++) inertia[b][k] += fin_mass_delta * Rm[k];
    }
  }

  /* buoyancy ρgV along world +z, i.e. the third row of R in body axes */
  for (int q = 0; q < t->nbuoy; q++) {
    const int b = t->buoy_body[q];
    const double* R = d->xmat + 9 * t->body_id[b];
    const double weight = t->buoy_force[q] * density;
    const double f[3] = {weight * R[6], weight * R[7], weight * R[8]};
    double torque[3];
    cross(t->buoy_pos + 3 * q, f, torque);
    for (int i = 0; i < 3; i++) {
      buoy[6 * b + i] += torque[i];
      buoy[6 * b + 3 + i] += f[i];
    }
  }

  /* generalized force Σ_b Y_bᵀ w_b, and Y_b A_b for the inertia below */
  for (int n = 0; n < nv; n++) d->qfrc_applied[n] = 0.0;
  for (int b = 0; b < nb; b++) {
    double w[6];
    for (int k = 0; k < 6; k++) w[k] = drag[6 * b + k] + buoy[6 * b + k] + bias[6 * b + k];
    if (extra_mass)
      for (int k = 0; k < 6; k++) w[k] += rigid[b][k];
    for (int c = 0; c < nchain[b]; c++) {
      const int n = chain[b][c];
      const double* Y = jac + (b * nv + n) * 6;
      double s = 0.0;
      for (int k = 0; k < 6; k++) s += Y[k] * w[k];
      d->qfrc_applied[n] += s;
      for (int k = 0; k < 6; k++) {
        double a = 0.0;
        for (int j = 0; j < 6; j++) a += Y[j] * inertia[b][6 * j + k];
        ya[b][n][k] = a;
      }
    }
  }
  /* Lagrange's ∂T/∂θ of each pair's kinetic energy ½ f(θ) ξᵀSξ, on its hinge */
  for (int f = 0; f < t->nplate; f++) {
    const int row = t->plate_row[f];
    double momentum[6], energy = 0.0;
    mat6_vec(t->added_mass + 36 * row, twist[row], momentum);
    for (int k = 0; k < 6; k++) energy += twist[row][k] * momentum[k];
    d->qfrc_applied[t->plate_dof[f]] += 0.5 * fin_slope[f] * energy;
  }
  /* inertia Σ_b Y_b A_b Y_bᵀ on M's sparse lower triangle: the DoFs moving a body are
     ancestors of one another, so every pair of them is a stored entry */
  for (int b = 0; b < nb; b++)
    for (int i = 0; i < nchain[b]; i++) {
      const int r = chain[b][i];
      for (int j = 0; j <= i; j++) {
        const int c = chain[b][j];
        const double* Y = jac + (b * nv + c) * 6;
        double s = 0.0;
        for (int k = 0; k < 6; k++) s += ya[b][r][k] * Y[k];
        d->M[t->m_address[r * nv + c]] += s;
      }
    }
}

static int state_is_sane(const duck_tables* t, const mjModel* m, const mjData* d) {
  for (int n = 0; n < m->nv; n++)
    if (!(fabs(d->qvel[n]) < t->max_speed)) return 0;  /* NaN fails too */
  for (int k = 0; k < t->nangle; k++)  /* a hinge past ±π: its stop gave way */
    if (!(fabs(d->qpos[t->angle_qpos[k]]) <= MAX_ANGLE)) return 0;
  return 1;
}

/* Thrust of each fin pair and the hull's axial drag, as duck_env.physics.forces.fin_thrust
   and hull_axial_drag compute them: the fin's drag plus its added-mass reaction
   bias - f·S·Y·q̈ (with this substep's q̈; f the fin pairs' factor), in world axes, along the hull's x axis. */
static void read_forces(const duck_tables* t, const mjData* d, const double* jac,
                        const double* drag, const double* bias, const double* scale,
                        double* fin_force, double* hull_drag) {
  const int nv = t->nv;
  const double* hull_R = d->xmat + 9 * t->hull_body;
  const double hull_x[3] = {hull_R[0], hull_R[3], hull_R[6]};
  fin_force[0] = fin_force[1] = 0.0;
  for (int f = 0; f < t->nthrust; f++) {
    const int b = t->thrust_row[f];
    double accel[6] = {0, 0, 0, 0, 0, 0}, wrench[6], reaction[6];
    for (int n = 0; n < nv; n++) {
      const double* Y = jac + (b * nv + n) * 6;
      for (int k = 0; k < 6; k++) accel[k] += d->qacc[n] * Y[k];
    }
    mat6_vec(t->added_mass + 36 * b, accel, reaction);
    for (int k = 0; k < 6; k++) reaction[k] = scale[b] * reaction[k];
    for (int k = 0; k < 6; k++) wrench[k] = drag[6 * b + k] + (bias[6 * b + k] - reaction[k]);
    const double* R = d->xmat + 9 * t->body_id[b];
    double thrust = 0.0;
    for (int i = 0; i < 3; i++) {
      const double world = R[3 * i] * wrench[3] + R[3 * i + 1] * wrench[4] +
                           R[3 * i + 2] * wrench[5];
      thrust += world * hull_x[i];
    }
    fin_force[t->thrust_side[f]] += thrust;
  }
  *hull_drag = drag[6 * t->hull_row + 3];
}

/* Copy the fields the envs read into row i of the outputs. `fresh`: the call completed a
   substep with water loads and the state is sane; `moved`: it completed a substep. After
   mj_step2 the body poses are those the last substep started from, so a sim that moved
   gets mj_kinematics first (after the forces are read off in the poses they belong to):
   observations and info then describe the state reached. */
static void snapshot(const duck_tables* t, const mjModel* m, mjData* d,
                     const duck_outputs* out, int i, int fresh, int moved) {
  out->time[i] = d->time;
  memcpy(out->qpos + (size_t)i * m->nq, d->qpos, m->nq * sizeof(double));
  memcpy(out->qvel + (size_t)i * m->nv, d->qvel, m->nv * sizeof(double));
  memcpy(out->qacc + (size_t)i * m->nv, d->qacc, m->nv * sizeof(double));
  double* stop = out->stop + (size_t)i * t->nslot;
  for (int s = 0; s < t->nslot; s++) stop[s] = 0.0;
  for (int e = 0; e < d->nefc; e++) {
    int slot = -1;
    if (d->efc_type[e] == mjCNSTR_LIMIT_TENDON) slot = t->tendon_slot[d->efc_id[e]];
    else if (d->efc_type[e] == mjCNSTR_LIMIT_JOINT) slot = t->joint_slot[d->efc_id[e]];
    if (slot >= 0) stop[slot] += fabs(d->efc_force[e]);
  }
  memcpy(out->actuator_force + (size_t)i * m->nu, d->actuator_force, m->nu * sizeof(double));
  memcpy(out->sensordata + (size_t)i * m->nsensordata, d->sensordata,
         m->nsensordata * sizeof(double));
  const size_t per_body = (size_t)t->nbody * 6;
  if (fresh) {
    read_forces(t, d, out->jacobian + (size_t)i * t->nbody * t->nv * 6,
                out->drag + i * per_body, out->added_mass_bias + i * per_body,
                out->added_mass_scale + (size_t)i * t->nbody, out->fin_force + 2 * (size_t)i,
                out->hull_drag + i);
  } else {
    out->fin_force[2 * (size_t)i] = out->fin_force[2 * (size_t)i + 1] = 0.0;
    out->hull_drag[i] = 0.0;
  }
  if (moved) mj_kinematics(m, d);
  memcpy(out->xpos + (size_t)i * 3 * m->nbody, d->xpos, 3 * m->nbody * sizeof(double));
  memcpy(out->xmat + (size_t)i * 9 * m->nbody, d->xmat, 9 * m->nbody * sizeof(double));
}

/* The drive's command for substep: the caller's `command`, capped near the end stops
   (duck_env.physics.servo.travel_limited_command, same operations in the same order). */
static void limit_travel(const duck_tables* t, mjData* d, const double* command,
                         const double* prm) {
  const double supply = prm[P_supply_voltage];  /* the applied command is a voltage ratio */
  for (int s = 0; s < t->npower; s++) {
    const int actuator = t->power_actuator[s];
    double u = command[actuator] * supply;
    if (t->travel_deceleration > 0.0) {
      const double angle = d->qpos[t->power_qpos[s]], speed = d->qvel[t->power_dof[s]];
      const double back = t->travel_back_emf * speed;
      const double a = t->travel_deceleration, at = t->travel_deceleration * t->travel_time;
      const double towards_high = sqrt(2.0 * a * fmax(t->travel_high - angle, 0.0) + at * at) - at;
      const double towards_low = at - sqrt(2.0 * a * fmax(angle - t->travel_low, 0.0) + at * at);
      const double high = (back + t->travel_gain * (towards_high - speed)) / t->travel_torque_limit;
      const double low = (back + t->travel_gain * (towards_low - speed)) / t->travel_torque_limit;
      /* comparisons, not fmin/fmax: a NaN command stays NaN, as np.minimum keeps it */
      if (u > high) u = high;
      if (u < low) u = low;
      if (u > supply) u = supply;  /* the supply's range (MuJoCo's ctrlrange is the rated) */
      if (u < -supply) u = -supply;
    }
    d->ctrl[actuator] = u;
  }
}

/* Test-only fault injection: the substep (counted over the process) at which the kernel
   calls mju_error as a MuJoCo failure would; -1 (the default): never. Lets the test suite
   check the error path on MuJoCo versions where no arena size overflows. */
static _Atomic long fault_countdown = -1;
void duck_inject_fault(long substeps) { atomic_store(&fault_countdown, substeps); }

static void advance_one(const duck_tables* t, const mjModel* m, mjData* d, int i, int nsub,
                        int hydrodynamics, const double* ctrl, const duck_outputs* out) {
  const size_t per_body = (size_t)t->nbody * 6;
  double* jac = out->jacobian + (size_t)i * t->nbody * t->nv * 6;
  double* power_sum = out->power_sum + (size_t)i * t->npower;
  double* command_torque_sum = out->command_torque_sum + (size_t)i * t->npower;
  double* applied = out->command + (size_t)i * t->npower;
  const double* prm = t->params + (size_t)i * t->nparam;
  out->completed[i] = 0;
  for (int s = 0; s < t->npower; s++) power_sum[s] = command_torque_sum[s] = 0.0;
  if (ctrl) memcpy(d->ctrl, ctrl + (size_t)i * m->nu, m->nu * sizeof(double));
  /* the caller's command; d->ctrl holds the drive's during a substep and gets it back */
  double command[m->nu];
  memcpy(command, d->ctrl, m->nu * sizeof(double));
  for (int s = 0; s < t->npower; s++) applied[s] = command[t->power_actuator[s]];
  jmp_buf jump;
  jmp_buf* const outer_jump = error_jump;
  char* const outer_text = error_text;
  if (setjmp(jump)) {  /* MuJoCo raised: d is mid-step; the caller must reset it */
    error_jump = outer_jump;
    error_text = outer_text;
    out->status[i] = MUJOCO_ERROR;
    memcpy(d->ctrl, command, m->nu * sizeof(double));
    return;
  }
  error_jump = &jump;
  error_text = out->error + (size_t)i * ERROR_SIZE;
  if (!out->status[i]) {
    double sane_qpos[m->nq], sane_qvel[m->nv], sane_time;
    /* Sensors on (an onboard env): only the last substep's readings are recorded, so the
       others run on a by-value copy of the model with sensors off (the copy shares every
       array: MuJoCo only reads a model); the accelerometer's mj_rnePostConstraint was
       ~5 % of a substep. A model-wide flag cannot be toggled: threads share it. */
    mjModel quiet;
    const int sensing = !(m->opt.disableflags & mjDSBL_SENSOR) && nsub > 1;
    if (sensing) {
      quiet = *m;
      quiet.opt.disableflags |= mjDSBL_SENSOR;
    }
    for (int step = 0; step < nsub; step++) {
      const mjModel* const ms = sensing && step < nsub - 1 ? &quiet : m;
      memcpy(sane_qpos, d->qpos, m->nq * sizeof(double));
      memcpy(sane_qvel, d->qvel, m->nv * sizeof(double));
      sane_time = d->time;
      limit_travel(t, d, command, prm);
      if (atomic_load(&fault_countdown) >= 0 && atomic_fetch_sub(&fault_countdown, 1) == 0)
        mju_error("duck_env injected fault (duck_inject_fault, tests only)");
      mj_step1(ms, d);
      if (hydrodynamics) {
        water_loads(t, ms, d, prm, jac, out->drag + i * per_body, out->buoyancy + i * per_body,
                    out->added_mass_bias + i * per_body,
                    out->added_mass_scale + (size_t)i * t->nbody,
                    out->wake + (size_t)i * t->npoint * WAKE_STATES);
        mj_factorM(ms, d);
      }
      mj_step2(ms, d);
      if (!state_is_sane(t, m, d)) {
        out->status[i] = DIVERGED;
        /* freeze the simulation in the state the failing substep started from, so its
           records (observation, info) stay finite; mj_forward without water loads */
        memcpy(d->qpos, sane_qpos, m->nq * sizeof(double));
        memcpy(d->qvel, sane_qvel, m->nv * sizeof(double));
        d->time = sane_time;
        memset(d->qfrc_applied, 0, m->nv * sizeof(double));
        mj_forward(m, d);
        break;
      }
      out->completed[i]++;
      for (int s = 0; s < t->npower; s++) {
        const int a = t->power_actuator[s];
        power_sum[s] += d->actuator_force[a] * d->qvel[t->power_dof[s]];
        command_torque_sum[s] += d->ctrl[a] * d->actuator_force[a];
        applied[s] = d->ctrl[a];
      }
    }
  }
  const int moved = out->completed[i] > 0 && !out->status[i];
  snapshot(t, m, d, out, i, hydrodynamics && moved, moved);
  memcpy(d->ctrl, command, m->nu * sizeof(double));
  error_jump = outer_jump;
  error_text = outer_text;
}

typedef struct {
  const duck_tables* const* tables;  /* per simulation (a batch may mix vehicles of one */
  const mjModel* const* models;      /* structure: duck_env.simulation.batch) */
  mjData* const* datas;
  const int* ids;
  int begin, end, nsub, hydrodynamics;
  const double* ctrl;
  const duck_outputs* out;
} duck_chunk;

static void run_chunk(const duck_chunk* c) {
  for (int k = c->begin; k < c->end; k++) {
    const int i = c->ids[k];
    advance_one(c->tables[i], c->models[i], c->datas[i], i, c->nsub, c->hydrodynamics,
                c->ctrl, c->out);
  }
}

/* MuJoCo's profiling timers: mjcb_time, which MuJoCo's Python bindings always set, costs a
   few clock reads per stage of every mj_step (about 10 % of a substep here). While
   duck_advance runs they are paused for the whole process (counted, for calls from
   several threads), unless duck_keep_mujoco_timers(1) (DUCK_ENV_MUJOCO_TIMERS=1). MuJoCo
   loads mjcb_time once per use, so another thread stepping meanwhile only misses (or
   misreads) its own timer figures; the physics never reads them. */
static pthread_mutex_t timer_lock = PTHREAD_MUTEX_INITIALIZER;
static int timer_users = 0;
static mjfTime paused_timer = NULL;
static _Atomic int keep_timers = 0;
void duck_keep_mujoco_timers(int keep) { atomic_store(&keep_timers, keep != 0); }

static int pause_timers(void) {
  if (atomic_load(&keep_timers)) return 0;
  pthread_mutex_lock(&timer_lock);
  if (timer_users++ == 0) {
    paused_timer = mjcb_time;
    mjcb_time = NULL;
  }
  pthread_mutex_unlock(&timer_lock);
  return 1;
}

static void resume_timers(int paused) {
  if (!paused) return;
  pthread_mutex_lock(&timer_lock);
  if (--timer_users == 0) mjcb_time = paused_timer;
  pthread_mutex_unlock(&timer_lock);
}

/* A persistent pool of worker threads: starting threads, or waking sleeping ones, costs
   ~50 µs a call on a VM, so workers spin briefly for the next call before sleeping, and
   the caller spins for their results. One call uses the pool at a time (others run on
   their own thread); a forked child starts with an empty pool (fork copies no threads). */
#define MAX_WORKERS 64
#define WORKER_SPINS 8000  /* ~200 µs of pause instructions */

static inline void cpu_relax(void) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  __asm__ __volatile__("yield");
#endif
}

static struct {
  pthread_mutex_t call;             /* held by the call using the pool */
  pthread_mutex_t lock;             /* with `start`, lets idle workers sleep */
  pthread_cond_t start;
  int nworkers;
  /* One word per call, (call number << 8) | threads of the call, published after
     `chunks`: a worker reads both from a single load, so it can never pair one call's
     number with another's thread count. */
  _Atomic unsigned long long ticket;
  _Atomic int pending;              /* workers still busy with this call */
  const duck_chunk* chunks;         /* chunk w + 1 is worker w's; stable until pending = 0 */
} pool = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER,
          0, 0, 0, NULL};
static unsigned long long worker_seen[MAX_WORKERS];  /* call word at each worker's start */

static void pool_after_fork(void) {
  /* a fork from a thread other than the one stepping: the child has no kernel call, so
     no paused timer either (restore it) and no lock holder */
  pthread_mutex_init(&timer_lock, NULL);
  if (timer_users > 0) mjcb_time = paused_timer;
  timer_users = 0;
  pthread_mutex_init(&pool.call, NULL);
  pthread_mutex_init(&pool.lock, NULL);
  pthread_cond_init(&pool.start, NULL);
  pool.nworkers = 0;
}

static void* pool_worker(void* arg) {
  const int w = (int)(long)arg;
  unsigned long long seen = worker_seen[w];
  int spin = 0;  /* after a job, spin a little for the next call before sleeping */
  for (;;) {
    while (spin < WORKER_SPINS && atomic_load(&pool.ticket) == seen) {
      cpu_relax();
      spin++;
    }
    if (atomic_load(&pool.ticket) == seen) {
      pthread_mutex_lock(&pool.lock);
      while (atomic_load(&pool.ticket) == seen) pthread_cond_wait(&pool.start, &pool.lock);
      pthread_mutex_unlock(&pool.lock);
    }
    seen = atomic_load(&pool.ticket);
#ifdef DUCK_TEST_WORKER_DELAY_US  /* tests only: widen the window after the load */
    if (w >= 2) usleep(DUCK_TEST_WORKER_DELAY_US);
#endif
    if (w + 1 >= (int)(seen & 0xff)) {  /* not needed by this call: back to sleep */
      spin = WORKER_SPINS;
      continue;
    }
    /* needed: the call cannot finish, nor `chunks` change, before the decrement below */
    run_chunk(&pool.chunks[w + 1]);
    atomic_fetch_sub(&pool.pending, 1);
    spin = 0;
  }
  return NULL;
}

/* Grow the pool to n workers; returns how many there are. Caller holds pool.call. */
static int pool_reserve(int n) {
  if (n > MAX_WORKERS) n = MAX_WORKERS;
  while (pool.nworkers < n) {
    pthread_t thread;
    worker_seen[pool.nworkers] = atomic_load(&pool.ticket);
    if (pthread_create(&thread, NULL, pool_worker, (void*)(long)pool.nworkers) != 0) break;
    pthread_detach(thread);
    pool.nworkers++;
  }
  return pool.nworkers;
}

static pthread_once_t fork_once = PTHREAD_ONCE_INIT;
static void register_fork_handler(void) { pthread_atfork(NULL, NULL, pool_after_fork); }

/* Advance simulations ids[0..nids) by nsub substeps on up to nthread threads (the
   caller's included) and snapshot them. nsub = 0 only snapshots. datas[i] is the MjData
   of simulation i, models[i] its model and tables[i] its tables (one vehicle for all, or
   vehicles of one structure: the same sizes, so the outputs' rows line up); outputs are
   written at row i; ctrl (N, nu), if not NULL, is copied to
   each simulation's d->ctrl first. A diverged simulation is not stepped. Returns the
   number of threads used (fewer than asked if the pool is busy or cannot grow). */
static int advance_batch(const duck_tables* const* t, const mjModel* const* m,
                         mjData* const* datas, const int* ids, int nids, int nsub, int nthread,
                         int hydrodynamics, const double* ctrl, const duck_outputs* out);

int duck_advance(const duck_tables* const* t, const mjModel* const* m, mjData* const* datas,
                 const int* ids, int nids, int nsub, int nthread, int hydrodynamics,
                 const double* ctrl, const duck_outputs* out) {
  const int paused = nsub > 0 ? pause_timers() : 0;
  const int used = advance_batch(t, m, datas, ids, nids, nsub, nthread, hydrodynamics, ctrl,
                                 out);
  resume_timers(paused);
  return used;
}

static int advance_batch(const duck_tables* const* t, const mjModel* const* m,
                         mjData* const* datas, const int* ids, int nids, int nsub, int nthread,
                         int hydrodynamics, const double* ctrl, const duck_outputs* out) {
  if (nthread > nids) nthread = nids;
  if (nthread > MAX_WORKERS + 1) nthread = MAX_WORKERS + 1;
  pthread_once(&error_once, install_error_handler);
  if (nthread > 1) {
    pthread_once(&fork_once, register_fork_handler);
    if (pthread_mutex_trylock(&pool.call) != 0) nthread = 1;  /* another call has it */
  }
  if (nthread <= 1) {
    duck_chunk c = {t, m, datas, ids, 0, nids, nsub, hydrodynamics, ctrl, out};
    run_chunk(&c);
    return 1;
  }
  const int workers = pool_reserve(nthread - 1);
  if (nthread > 1 + workers) nthread = 1 + workers;  /* the pool could not grow */
  duck_chunk chunks[nthread];
  for (int w = 0; w < nthread; w++)
    chunks[w] = (duck_chunk){t, m, datas, ids, (int)((long)nids * w / nthread),
                             (int)((long)nids * (w + 1) / nthread), nsub, hydrodynamics, ctrl,
                             out};
  pool.chunks = chunks;
  atomic_store(&pool.pending, nthread - 1);  /* the workers with a chunk */
  pthread_mutex_lock(&pool.lock);  /* a worker going to sleep cannot miss the new call */
  const unsigned long long number = (atomic_load(&pool.ticket) >> 8) + 1;
  atomic_store(&pool.ticket, (number << 8) | (unsigned long long)nthread);
  pthread_cond_broadcast(&pool.start);
  pthread_mutex_unlock(&pool.lock);
  run_chunk(&chunks[0]);
  for (long spin = 0; atomic_load(&pool.pending) > 0; spin++) {
    if (spin > 100000) sched_yield();  /* a worker was descheduled: let it run */
    cpu_relax();
  }
  pthread_mutex_unlock(&pool.call);
  return nthread;
}

/* MuJoCo version the kernel was compiled against (mj_version() at build time). */
int duck_mujoco_version(void) { return mjVERSION_HEADER; }

/* Sizes of the shared structs, so the ctypes mirrors can be checked at load time. */
int duck_sizeof_tables(void) { return (int)sizeof(duck_tables); }
int duck_sizeof_outputs(void) { return (int)sizeof(duck_outputs); }

/* ---- Onboard sensors (duck_env/sensing): one control step's readings ------------------
   The compiled twin of duck_env.sensing.noise (ChannelNoise.update, AhrsNoise.update) and
   of OnboardSensors.record's clean values, shaft rates and push, the same operations in
   the same order (rational arithmetic, sqrt, floor and rint only), so the two agree bit
   for bit (tests/test_onboard.py). Arrays are the Python side's, row-major. */
typedef struct {
  int nvehicle;     /* N */
  int nvalue;       /* K values gathered per vehicle from the records' block */
  int nelem;        /* D channel elements: 14, 17 with a position fix */
  int fix;          /* elements 14-16 are a position fix, values 19-21 */
  int nnormal;      /* standard normals per vehicle and step: 2 D + 4 */
  int block;        /* steps of normals per vehicle block */
  int drifts;       /* any channel drifts */
  int slow;         /* any channel is held between samples */
  int ahrs_noisy;   /* the AHRS has errors (noise scale > 0) */
  int ahrs_held;    /* the AHRS is held between samples */
  int length;       /* slots of the readings' delay line */
  int nframe;       /* values per slot (the readings, then the task's entries) */
  double surface;   /* the surface's height (m) */
  double dt;        /* control step (s) */
  const double* ahrs_white; /* (N,) each vehicle's white σ (rad) */
  const double* ahrs_walk;  /* (N,) each vehicle's heading-walk step σ (rad) */
  double ahrs_resolution, ahrs_rate;
  const double* values;     /* the records' float block */
  const int* positions;     /* (N, K) positions in it */
  const double* time;       /* (N,) the vehicles' clocks (s) */
  const double* white;      /* (N, D) each vehicle's white σ per sample */
  const double* decay;      /* (D,) Gauss-Markov decay per step */
  const double* drift_step; /* (N, D) each vehicle's σ of the drift's step */
  const int* quantized;     /* (D,) 1: round to resolution */
  const double* resolution; /* (D,) */
  const double* low;        /* (D,) */
  const double* high;       /* (D,) */
  const double* rate;       /* (D,) sample rate (Hz) */
  const int* held;          /* (D,) 1: held between samples */
  double* bias;             /* (N, D) */
  double* drift;            /* (N, D) */
  double* reading;          /* (N, D) */
  double* phase;            /* (N, D) */
  double* samples;          /* (N, D) */
  const double* depth_scale; /* (N,) ρ/ρ_fresh */
  const double* per_volt;   /* (N,) 1/supply voltage */
  const double* normals;    /* (N, block, nnormal) */
  int* next;                /* (N,) next step's row of the block */
  const double* tilt;       /* (N, 3) */
  double* heading;          /* (N,) */
  double* ahrs_reading;     /* (N, 4) */
  const double* ahrs_phase; /* (N,) */
  double* ahrs_samples;     /* (N,) */
  double* shaft_rate;       /* (N, 2) */
  double* previous_shaft;   /* (N, 2) */
  double* frames;           /* (N, length, nframe) */
  int* head;                /* (N,) */
} duck_onboard;

#define ONBOARD_LINEAR 14
#define ONBOARD_MAX 32

static double clipped(double value, double low, double high) {
  if (value < low) value = low;  /* comparisons: a NaN stays NaN, as np.clip keeps it */
  if (value > high) value = high;
  return value;
}

static void onboard_vehicle(const duck_onboard* s, int i, const double* electrical) {
  const int d = s->nelem;
  const int* pos = s->positions + (size_t)i * s->nvalue;
  double v[ONBOARD_MAX], clean[ONBOARD_MAX];
  for (int k = 0; k < s->nvalue; k++) v[k] = s->values[pos[k]];
  for (int k = 0; k < 12; k++) clean[k] = v[k];
  clean[9] = (s->surface - v[9]) * s->depth_scale[i];
  for (int c = 0; c < 2; c++)
    clean[12 + c] = electrical ? electrical[2 * (size_t)i + c] * s->per_volt[i] : 0.0;
  if (s->fix)
    for (int c = 0; c < 3; c++) clean[ONBOARD_LINEAR + c] = v[19 + c];
  const double* n = s->normals + ((size_t)i * s->block + s->next[i]) * s->nnormal;
  s->next[i] += 1;
  const double t = s->time[i];
  double* bias = s->bias + (size_t)i * d;
  double* drift = s->drift + (size_t)i * d;
  double* reading = s->reading + (size_t)i * d;
  const double* phase = s->phase + (size_t)i * d;
  double* samples = s->samples + (size_t)i * d;
  const double* white = s->white + (size_t)i * d;
  const double* drift_step = s->drift_step + (size_t)i * d;
  for (int k = 0; k < d; k++) {
    if (s->drifts) drift[k] = drift[k] * s->decay[k] + drift_step[k] * n[d + k];
    double value = clean[k] + bias[k] + drift[k] + white[k] * n[k];
    if (s->quantized[k]) value = nearbyint(value / s->resolution[k]) * s->resolution[k];
    value = clipped(value, s->low[k], s->high[k]);
    if (s->slow) {
      const double count = floor((t + phase[k]) * s->rate[k]);
      if (!s->held[k] || count > samples[k]) reading[k] = value;
      samples[k] = count;
    } else {
      reading[k] = value;
    }
  }
  /* the AHRS: the truth turned by one small error rotation (1, e/2) normalized */
  const double* w = n + 2 * d;
  s->heading[i] = s->heading[i] + s->ahrs_walk[i] * w[3];
  const double* q = v + 12;
  const double* up = v + 16;
  double estimate[4];
  if (!s->ahrs_noisy) {
    for (int c = 0; c < 4; c++) estimate[c] = q[c];
  } else {
    double h[3];
    for (int c = 0; c < 3; c++)
      h[c] = 0.5 * (s->tilt[3 * (size_t)i + c] + s->ahrs_white[i] * w[c] + s->heading[i] * up[c]);
    const double norm = sqrt(1.0 + (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]));
    const double e[4] = {1.0 / norm, h[0] / norm, h[1] / norm, h[2] / norm};
    estimate[0] = q[0] * e[0] - q[1] * e[1] - q[2] * e[2] - q[3] * e[3];
    estimate[1] = q[0] * e[1] + q[1] * e[0] + q[2] * e[3] - q[3] * e[2];
    estimate[2] = q[0] * e[2] - q[1] * e[3] + q[2] * e[0] + q[3] * e[1];
    estimate[3] = q[0] * e[3] + q[1] * e[2] - q[2] * e[1] + q[3] * e[0];
    for (int c = 0; c < 4; c++) {
      if (s->ahrs_resolution > 0)
        estimate[c] = nearbyint(estimate[c] / s->ahrs_resolution) * s->ahrs_resolution;
      estimate[c] = clipped(estimate[c], -1.0, 1.0);
    }
  }
  double* ahrs = s->ahrs_reading + 4 * (size_t)i;
  if (s->ahrs_held) {
    const double count = floor((t + s->ahrs_phase[i]) * s->ahrs_rate);
    if (count > s->ahrs_samples[i])
      for (int c = 0; c < 4; c++) ahrs[c] = estimate[c];
    s->ahrs_samples[i] = count;
  } else {
    for (int c = 0; c < 4; c++) ahrs[c] = estimate[c];
  }
  double* rate = s->shaft_rate + 2 * (size_t)i;
  double* previous = s->previous_shaft + 2 * (size_t)i;
  for (int c = 0; c < 2; c++) {
    rate[c] = (reading[10 + c] - previous[c]) / s->dt;
    previous[c] = reading[10 + c];
  }
  /* push the readings into the delay line (the task's entries follow, from Python) */
  s->head[i] = (s->head[i] + 1) % s->length;
  double* frame = s->frames + ((size_t)i * s->length + s->head[i]) * s->nframe;
  for (int k = 0; k < ONBOARD_LINEAR; k++) frame[k] = reading[k];
  for (int c = 0; c < 4; c++) frame[ONBOARD_LINEAR + c] = ahrs[c];
  for (int c = 0; c < 2; c++) frame[ONBOARD_LINEAR + 4 + c] = rate[c];
}

/* One control step of the onboard readings of vehicles `rows` (NULL: all N), which drew
   `electrical` power (N, 2) (W; NULL: none). Returns -1 if a count exceeds the buffers. */
int duck_onboard_step(const duck_onboard* s, const int* rows, int nrows,
                      const double* electrical) {
  if (s->nvalue > ONBOARD_MAX || s->nelem > ONBOARD_MAX) return -1;
  for (int r = 0; r < nrows; r++) {
    const int i = rows ? rows[r] : r;
    if (s->next[i] >= s->block) return -1;  /* the caller refills the block first */
    onboard_vehicle(s, i, electrical);
  }
  return 0;
}
int duck_sizeof_onboard(void) { return (int)sizeof(duck_onboard); }



/* The structs' fields in order, for duck_env/physics/kernel.py to check its ctypes mirrors field
   by field (name and offset), not only by size. A field added to a struct but not here
   changes the size; one added here but not in kernel.py, or reordered, changes a name or
   an offset: either way the kernel is refused instead of reading the wrong memory. */
#define DUCK_TABLES_FIELDS(X) \
  X(nbody) X(npoint) X(nbuoy) X(nv) X(body_id) X(root_id) X(dof_mask) X(point_body) \
  X(point_pos) X(point_k) X(point_lift) X(buoy_body) X(buoy_pos) X(buoy_force) \
  X(added_mass) X(m_address) X(npower) X(power_actuator) X(power_dof) X(tendon_slot) \
  X(nslot) X(nthrust) X(thrust_row) X(thrust_side) X(hull_row) X(hull_body) X(max_speed) \
  X(nplate) X(nstrip) X(plate_row) X(plate_qpos) X(plate_dof) X(point_plate) \
  X(plate_strip_pos) X(plate_strip_mass) X(plate_chord) X(plate_rotational) X(plate_wagner) X(plate_kc) X(plate_post_stall) X(plate_stall_sin) X(plate_stall_cos) X(plate_mass_folded) \
  X(plate_mass_open) X(plate_force_folded) X(joint_slot) X(power_qpos) \
  X(travel_deceleration) X(travel_time) X(travel_gain) X(travel_torque_limit) \
  X(travel_back_emf) X(travel_low) X(travel_high) X(nparam) X(params) X(nangle) X(angle_qpos) \
  X(nmass) X(mass_row) X(mass_inertia) X(mass_kg) X(mass_com) X(gravity)
#define DUCK_OUTPUTS_FIELDS(X) \
  X(jacobian) X(drag) X(buoyancy) X(added_mass_bias) X(added_mass_scale) X(power_sum) \
  X(command_torque_sum) X(completed) X(status) X(time) X(qpos) X(qvel) X(qacc) X(xpos) \
  X(xmat) X(stop) X(actuator_force) X(command) X(fin_force) X(hull_drag) X(wake) X(sensordata) X(error)
#define DUCK_ONBOARD_FIELDS(X) \
  X(nvehicle) X(nvalue) X(nelem) X(fix) X(nnormal) X(block) X(drifts) X(slow) X(ahrs_noisy) \
  X(ahrs_held) X(length) X(nframe) X(surface) X(dt) X(ahrs_white) X(ahrs_walk) \
  X(ahrs_resolution) X(ahrs_rate) X(values) X(positions) X(time) X(white) X(decay) \
  X(drift_step) X(quantized) X(resolution) X(low) X(high) X(rate) X(held) X(bias) X(drift) \
  X(reading) X(phase) X(samples) X(depth_scale) X(per_volt) X(normals) X(next) X(tilt) \
  X(heading) X(ahrs_reading) X(ahrs_phase) X(ahrs_samples) X(shaft_rate) X(previous_shaft) \
  X(frames) X(head)
#define DUCK_NAME(field) #field,
#define DUCK_TABLES_OFFSET(field) offsetof(duck_tables, field),
#define DUCK_OUTPUTS_OFFSET(field) offsetof(duck_outputs, field),
static const char* const tables_names[] = {DUCK_TABLES_FIELDS(DUCK_NAME)};
static const size_t tables_offsets[] = {DUCK_TABLES_FIELDS(DUCK_TABLES_OFFSET)};
static const char* const outputs_names[] = {DUCK_OUTPUTS_FIELDS(DUCK_NAME)};
static const size_t outputs_offsets[] = {DUCK_OUTPUTS_FIELDS(DUCK_OUTPUTS_OFFSET)};
#define DUCK_ONBOARD_OFFSET(field) offsetof(duck_onboard, field),
static const char* const onboard_names[] = {DUCK_ONBOARD_FIELDS(DUCK_NAME)};
static const size_t onboard_offsets[] = {DUCK_ONBOARD_FIELDS(DUCK_ONBOARD_OFFSET)};
static const char* const parameter_names[] = {DUCK_PARAMETERS(DUCK_NAME)};

/* Column i of a parameter row: its name; returns the column count (NPARAM). */
int duck_parameter(int i, const char** name) {
  if (i >= 0 && i < NPARAM) *name = parameter_names[i];
  return NPARAM;
}

/* Field i of struct `which` (0: duck_tables, 1: duck_outputs, 2: duck_onboard): its name
   and offset (bytes); returns the struct's field count (name and offset untouched if i is
   out of range). */
int duck_field(int which, int i, const char** name, long* offset) {
  const char* const* names = which == 0 ? tables_names : which == 1 ? outputs_names
                                                                     : onboard_names;
  const size_t* offsets = which == 0 ? tables_offsets : which == 1 ? outputs_offsets
                                                                   : onboard_offsets;
  const int count = which == 0 ? (int)(sizeof tables_names / sizeof *tables_names)
                    : which == 1 ? (int)(sizeof outputs_names / sizeof *outputs_names)
                                 : (int)(sizeof onboard_names / sizeof *onboard_names);
  if (i >= 0 && i < count) {
    *name = names[i];
    *offset = (long)offsets[i];
  }
  return count;
}
int duck_error_size(void) { return ERROR_SIZE; }
int duck_wake_states(void) { return WAKE_STATES; }
/* StepOutputs.status codes (duck_env.physics.records, checked at load): 0 DIVERGED, 1 MUJOCO_ERROR */
int duck_status(int which) { return which == 0 ? DIVERGED : which == 1 ? MUJOCO_ERROR : -1; }
