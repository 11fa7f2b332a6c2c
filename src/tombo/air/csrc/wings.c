// tombo.wings: the wing-beat oscillators and their servos, as a MuJoCo passive-force engine
// plugin, so that a stroke of 40 Hz is followed at every physics step with no Python.
//
// Each wing W has two hinges, W_flap and W_twist, and three command actuators read as inputs
// only (gain 0, their ctrlrange is the command range): W_frequency f [Hz], W_amplitude A [rad],
// W_twist tau [rad]. Per wing the plugin keeps a phase phi and filtered copies of A and tau
// (critically damped second-order filters of time constant `smoothing`, so that a command step
// gives targets with continuous velocity, which the feed-forward below follows exactly):
//
//   phi  <- phi + 2 pi f dt                        (a frequency change never jumps the stroke)
//   flap target   q* = A sin(phi)                  (positive flap = wing up)
//   twist target  q* = tau h(phi),  h = (1 + tanh(kappa cos phi) / tanh(kappa)) / 2
//
// h is 1 on the upstroke (cos phi > 0: the flap angle rises) and 0 on the downstroke, a smooth
// step of sharpness kappa: tau is the feathering angle of the upstroke, so tau = 0 beats flat
// both ways (no net drag force) and tau ~ 1.4 rows (flat down, feathered up).
//
// twist = held (config key `twist`; default `rowing`, the law above): twist target q* = tau,
// the command itself held as the wing's angle about its span axis (the seed's own words for its
// output, "the rotation angle of the wing about the X axis", read literally); the controller
// then times any feathering itself. Seed commands only.
//
// Servo torque per hinge: kp (q*_k - q) + c v* + feed-forward, where c is the joint's own
// damping, which MuJoCo's Euler and implicit integrators apply implicitly as -c qdot: a PD servo
// with velocity and acceleration feed-forward ("computed torque"). The targets are taken at the
// phases of the previous, this and the next step (with the filtered A and tau of those steps;
// the previous phase with this step's frequency, so a frequency change is a velocity step that
// the feedback catches up with at the bandwidth omega): v* = (q*_{k+1} - q*_k) / dt and
// a* = (q*_{k+1} - 2 q*_k + q*_{k-1}) / dt^2, so that the semi-implicit step v' = v + dt a,
// q' = q + dt v' lands on the next target exactly when it starts on the stroke (an analytic
// qdot*(t_k) instead lags by c qddot* dt / 2 / kp: ~0.15 rad of twist at 40 Hz, dt 1 ms).
//
// The feed-forward torques on the hinges W are S (a* - u). S = ((M^-1)_WW)^-1 is the inertia
// the hinges feel with the body free (the Schur complement of the body's block in the current
// mass matrix: the body's recoil, and the wings' coupling through it; for a flap hinge it is 7x
// smaller than its inertia with the body held). u = (M^-1 f)_W are the hinge accelerations that
// the other forces f would cause alone: gravity and the velocity-product forces (the wings'
// centrifugal pull on the light body), the applied forces and the passive forces computed
// before this plugin (the air, declared first). With them the stroke is followed to round-off
// in flight (README.md, tracking table); contacts, which come later in the step, are left to
// the feedback. kp = omega^2 / invweight0 gives every hinge the bandwidth omega about its
// effective inertia (all else free, at qpos0); the model builder sets c = 2 zeta omega /
// invweight0.
//
// The torques are computed as the equivalent hybrid-dynamics problem (the accelerations of W
// given, the other dofs B driven by f alone): with M in blocks over (B, W),
//   M_BB qacc_B = f_B - M_BW a*,    tau = M_WW a* + M_WB qacc_B - f_W  (= S (a* - u) exactly),
// one solve with the small block M_BB (the inertia with the hinges locked: for the dragonfly
// the 6 x 6 of the free joint) instead of M^-1 applied to f and to the 2 n unit vectors of W.
// M_BB is sparse like the kinematic tree with the hinges removed, and is factorised as MuJoCo
// factorises M (L^T D L, leaves first, no fill-in).
//
// Config keys (optional): wings ("fore_left fore_right hind_left hind_right"), omega (1500 rad/s),
// sharpness (3), smoothing (0.01 s: time constant of the A and tau filters; 0 passes the
// commands through), phase (initial phases, one per wing, default 0 for all), commands (`seed`,
// the three above, or `dragonfly`, below), twist (`rowing` or `held`, above), torque_limit
// [N m], power_limit [W] and muscle_reserve [beats] (the muscle budget, below; limits 0 or
// absent: none).
//
// commands = dragonfly: six command actuators per wing, W_frequency f [Hz], W_amplitude A
// [rad], W_offset q0 [rad], W_attack_down, W_attack_up [rad] and W_phase delta [rad], all but f
// filtered as A and tau are. With theta = phi + delta (delta: the wing's phase lead, so the
// fore/hind phase is the difference of two wings' deltas):
//
//   flap target   q*   = q0 + A sin(theta)
//   twist target  psi* = a_d + (pi - a_u - a_d) h(theta)
//
// The twist psi is the chord's pitch from the stroke plane (the plane the flap hinge sweeps):
// psi = 0 lays the chord in it with the leading edge along the downstroke, psi > 0 raises the
// leading edge to the dorsal side. On the downstroke (h = 0) the wing meets the air of its
// own stroke at the angle of attack a_d; on the upstroke (h = 1) psi = pi - a_u: the wing has
// turned over (supination) and its leading edge leads the upstroke at the angle of attack a_u.
// Between, the same smooth step rotates it. The model's geometry decides what psi means:
// models/anax/ builds its wings so (the chord in the stroke plane at psi = 0).
//
// Muscle budget: a cap on the beat means, as the sources measure them. torque_limit T caps the
// mean |torque| of each hinge's servo (feedback, feed-forward and the implicit joint damping
// together) over a beat; power_limit P caps the mean positive power of each flap hinge
// (torque x velocity at the step's start) over a beat. The figures behind them are beat means:
// the maximum force of a flight motor (Marden & Allen 2002, 57 N/kg) is its maximum net
// (load-lifting) force, and Schilder & Marden 2004 (J. Exp. Biol. 207:767) derive it from the
// "mean force output by the basalar muscle under dynamic conditions (workloops)" through the
// lever d1/d2, d2 "where the mean aerodynamic force acts"; the 156 W/kg of Wakeling &
// Ellington 1997 is a wingbeat-mean power from a mean-lift-coefficient analysis. Each cap is a
// budget in the state (a token bucket): it fills at the limit's rate (T or P) up to a reserve
// of half a beat (config key muscle_reserve R, default 0.5 beats of 1/f at the wing's commanded
// frequency f: the time one muscle group, the depressors or the elevators, works in a beat;
// R = 0 caps the instantaneous torque and power instead, a stricter reading), and each step spends
// |tau| dt (power: max(tau qdot, 0) dt); a step's torque is clipped to T + budget / dt (its
// power scaled to P + budget / dt). So from rest, over any interval [s, t],
//   integral |tau| dt <= T (t - s) + T R / f,
// a flap repeated beat after beat has mean |tau| <= T exactly, and within a beat the torque
// may peak above T as a muscle's tension does in a workloop. A held wing (f = 0) has no
// reserve: its torque is capped at T. The budgets start empty. The pitch hinge (light, and in
// real wings partly turned by the wing's own inertia and the air) has the torque cap only.
// Negative power (the air or the wing's inertia doing work on the drive) is absorbed, not
// limited. Without the keys the servo is exactly as above.
//
// Every step also accumulates, in the state, the work of the wing drives (the servo torques
// including the implicit damping, times the step's mean hinge velocity and dt) and a touch latch: set to 1 by any step whose
// collision stage found a contact (d->ncon > 0); the caller reads and clears it.
//
// The RK4 integrator is refused (mju_error): its stages do not advance the plugin's state, so
// the oscillators would stand still; use Euler, implicit or implicitfast.
//
// State: per wing [phi, the K filtered commands] ((1 + K) n numbers; K = 2 (A, tau) for seed
// commands, 5 (A, q0, a_d, a_u, delta) for dragonfly), then per wing the K filter rates (K n),
// with a muscle budget per wing its three budgets [flap torque (N m s), pitch torque (N m s),
// flap power (J)] (3 n), then [positive work, net work, touch latch] (3): the positive work sums, per hinge and
// step, the work the drive does (negative work lost, as for a muscle without elastic
// storage); the net work lets the negative work count (perfect elastic storage).

#include <math.h>
#include <stdio.h>

#include "common.h"

#define WINGS_NAME "tombo.wings"
#define MAX_WINGS 8
#define NAME_LEN 64
#define MAX_CMD 5

typedef struct {
  int nwing;
  int flap_dof[MAX_WINGS], twist_dof[MAX_WINGS];
  int flap_qpos[MAX_WINGS], twist_qpos[MAX_WINGS];
  int act_f[MAX_WINGS];
  int ncmd;                       // filtered commands per wing: 2 (seed) or 5 (dragonfly)
  int twist_held;                 // seed commands: 1: q* = tau (twist = held), 0: tau h(phi)
  int act[MAX_WINGS][MAX_CMD];    // their actuators
  mjtNum torque_limit, power_limit, muscle_reserve;
  mjtNum spend[3 * MAX_WINGS];    // this step's |flap torque|, |pitch torque|, flap power > 0
  mjtNum drive[2 * MAX_WINGS];    // this step's explicit servo torques (for the work)
  mjtNum qdot0[2 * MAX_WINGS];    // the hinge velocities at this step's start
  mjtNum kp_flap[MAX_WINGS], kp_twist[MAX_WINGS];
  // the blocks of M (d->M, CSR rows of the lower triangle: ancestors, then the diagonal):
  // B = the dofs that are not hinges, in increasing order; M_BB as CSR over B (its entries'
  // addresses in d->M, columns as B indices); the entries of M coupling two hinges (WW) and a
  // hinge with a B dof (WB)
  int nB;
  int* B;          // nB: B index -> dof
  int* bB_rowadr;  // nB
  int* bB_rownnz;  // nB
  int* bB_col;     // M_BB entries: column (B index)
  int* bB_src;     // M_BB entries: address in d->M
  int nww, nwb;
  int* ww;         // nww x 3: address, row dof, column dof
  int* wb_adr;     // nwb: address
  int* wb_w;       // nwb: hinge dof
  int* wb_b;       // nwb: B index
  // scratch (per mjData): bias, then the forces f other than the servos'; M_BB and its L^T D L
  // factor; the right side, then qacc_B; a* at the hinges' dofs; M_WW a* and the torques there
  mjtNum* load;    // nv
  mjtNum* LD;      // M_BB entries
  mjtNum* invD;    // nB
  mjtNum* xB;      // nB
  mjtNum* astar;   // nv
  mjtNum* tq;      // nv
  mjtNum acc[2 * MAX_WINGS], torque[2 * MAX_WINGS];
  mjtNum phase0[MAX_WINGS];
  mjtNum omega, kappa, smoothing, tanh_kappa;
  int feedforward;  // 0: the servos without the feed-forward (a degenerate hinge list)
} wings_data;

static const char* kDefaultWings = "fore_left fore_right hind_left hind_right";

// Split a space-separated list into at most `max` names; returns the count or -1.
static int split_names(const char* text, char names[][NAME_LEN], int max) {
  int count = 0;
  const char* p = text;
  while (*p) {
    while (*p == ' ') p++;
    if (!*p) break;
    const char* start = p;
    while (*p && *p != ' ') p++;
    if (count == max || p - start >= NAME_LEN) return -1;
    memcpy(names[count], start, p - start);
    names[count][p - start] = 0;
    count++;
  }
  return count;
}

static int wings_count(const mjModel* m, int instance) {
  char names[MAX_WINGS][NAME_LEN];
  int n = split_names(tombo_config(m, instance, "wings", kDefaultWings), names, MAX_WINGS);
  return n < 0 ? 0 : n;
}

// 1 for commands = dragonfly, 0 for seed, -1 for anything else
static int wings_dragonfly(const mjModel* m, int instance) {
  const char* mode = tombo_config(m, instance, "commands", "seed");
  return !strcmp(mode, "dragonfly") ? 1 : (!strcmp(mode, "seed") ? 0 : -1);
}

static int wings_ncmd(const mjModel* m, int instance) {
  return wings_dragonfly(m, instance) == 1 ? 5 : 2;
}

#define EXTRA_STATE 3  // positive work, net work, touch latch

// 3 muscle budgets per wing with a torque or power limit, else none
static int wings_nbudget(const mjModel* m, int instance) {
  int limited = tombo_config_real(m, instance, WINGS_NAME, "torque_limit", "0") > 0 ||
                tombo_config_real(m, instance, WINGS_NAME, "power_limit", "0") > 0;
  return limited ? 3 * wings_count(m, instance) : 0;
}

// per wing [phi, the K filtered commands], then per wing the K filter rates, then the muscle
// budgets, then the extras
static int wings_nstate(const mjModel* m, int instance) {
  return (1 + 2 * wings_ncmd(m, instance)) * wings_count(m, instance) +
         wings_nbudget(m, instance) + EXTRA_STATE;
}

static void wings_reset(const mjModel* m, mjtNum* state, void* data, int instance) {
  const wings_data* w = (const wings_data*)data;
  int n = wings_count(m, instance), k = wings_ncmd(m, instance);
  for (int i = 0; i < n; i++) {
    state[(1 + k) * i] = w ? w->phase0[i] : 0;
    for (int c = 0; c < k; c++) {
      state[(1 + k) * i + 1 + c] = 0;
      state[(1 + k) * n + k * i + c] = 0;
    }
  }
  for (int e = 0, ne = wings_nbudget(m, instance) + EXTRA_STATE; e < ne; e++) {
    state[(1 + 2 * k) * n + e] = 0;
  }
}

static int lookup(const mjModel* m, int type, const char* wing, const char* suffix) {
  char name[2 * NAME_LEN];
  snprintf(name, sizeof(name), "%s_%s", wing, suffix);
  int id = mj_name2id(m, type, name);
  if (id < 0) {
    mju_error(WINGS_NAME ": the model has no %s named '%s' (wing '%s' needs joints _flap, "
              "_twist and actuators _frequency, _amplitude and, for commands seed, _twist; for "
              "commands dragonfly, _offset, _attack_down, _attack_up, _phase)",
              type == mjOBJ_JOINT ? "joint" : "actuator", name, wing);
  }
  return id;
}

static void wings_free(wings_data* w) {
  if (!w) return;
  free(w->B);
  free(w->bB_rowadr);
  free(w->bB_rownnz);
  free(w->bB_col);
  free(w->bB_src);
  free(w->ww);
  free(w->wb_adr);
  free(w->wb_w);
  free(w->wb_b);
  free(w->load);
  free(w->LD);
  free(w->invD);
  free(w->xB);
  free(w->astar);
  free(w->tq);
  free(w);
}

// The index structure of the blocks of M over B (the dofs other than the hinges) and W (the
// hinges), from the model's sparsity of M: row i of d->M holds M(i, j) for j = i's ancestor
// dofs (increasing) and then i. Returns nonzero when out of memory.
static int wings_blocks(const mjModel* m, wings_data* w) {
  const int nv = m->nv;
  int* bidx = (int*)calloc(nv > 0 ? nv : 1, sizeof(int));  // dof -> B index, -1 for a hinge
  w->B = (int*)calloc(nv > 0 ? nv : 1, sizeof(int));
  w->bB_rowadr = (int*)calloc(nv > 0 ? nv : 1, sizeof(int));
  w->bB_rownnz = (int*)calloc(nv > 0 ? nv : 1, sizeof(int));
  w->bB_col = (int*)calloc(m->nC > 0 ? m->nC : 1, sizeof(int));
  w->bB_src = (int*)calloc(m->nC > 0 ? m->nC : 1, sizeof(int));
  w->ww = (int*)calloc(3 * (m->nC > 0 ? m->nC : 1), sizeof(int));
  w->wb_adr = (int*)calloc(m->nC > 0 ? m->nC : 1, sizeof(int));
  w->wb_w = (int*)calloc(m->nC > 0 ? m->nC : 1, sizeof(int));
  w->wb_b = (int*)calloc(m->nC > 0 ? m->nC : 1, sizeof(int));
  w->load = (mjtNum*)calloc(nv > 0 ? nv : 1, sizeof(mjtNum));
  w->LD = (mjtNum*)calloc(m->nC > 0 ? m->nC : 1, sizeof(mjtNum));
  w->invD = (mjtNum*)calloc(nv > 0 ? nv : 1, sizeof(mjtNum));
  w->xB = (mjtNum*)calloc(nv > 0 ? nv : 1, sizeof(mjtNum));
  w->astar = (mjtNum*)calloc(nv > 0 ? nv : 1, sizeof(mjtNum));
  w->tq = (mjtNum*)calloc(nv > 0 ? nv : 1, sizeof(mjtNum));
  if (!bidx || !w->B || !w->bB_rowadr || !w->bB_rownnz || !w->bB_col || !w->bB_src || !w->ww ||
      !w->wb_adr || !w->wb_w || !w->wb_b || !w->load || !w->LD || !w->invD || !w->xB ||
      !w->astar || !w->tq) {
    free(bidx);
    return 1;
  }
  for (int j = 0; j < nv; j++) bidx[j] = 0;
  w->feedforward = 1;
  for (int i = 0; i < w->nwing; i++) {
    // a hinge named twice makes (M^-1)_WW singular: no feed-forward, as before
    if (bidx[w->flap_dof[i]] < 0 || bidx[w->twist_dof[i]] < 0 ||
        w->flap_dof[i] == w->twist_dof[i]) {
      w->feedforward = 0;
    }
    bidx[w->flap_dof[i]] = -1;
    bidx[w->twist_dof[i]] = -1;
  }
  w->nB = 0;
  for (int j = 0; j < nv; j++) {
    if (bidx[j] < 0) continue;
    bidx[j] = w->nB;
    w->B[w->nB++] = j;
  }
  int nnz = 0;
  w->nww = w->nwb = 0;
  for (int i = 0; i < nv; i++) {
    int adr = m->M_rowadr[i], end = adr + m->M_rownnz[i];
    if (bidx[i] >= 0) {
      w->bB_rowadr[bidx[i]] = nnz;
      w->bB_rownnz[bidx[i]] = 0;
    }
    for (; adr < end; adr++) {
      int j = m->M_colind[adr];
      if (bidx[i] >= 0 && bidx[j] >= 0) {
        w->bB_col[nnz] = bidx[j];
        w->bB_src[nnz++] = adr;
        w->bB_rownnz[bidx[i]]++;
      } else if (bidx[i] < 0 && bidx[j] < 0) {
        int* e = w->ww + 3 * w->nww++;
        e[0] = adr;
        e[1] = i;
        e[2] = j;
      } else {
        w->wb_adr[w->nwb] = adr;
        w->wb_w[w->nwb] = bidx[i] < 0 ? i : j;
        w->wb_b[w->nwb++] = bidx[i] < 0 ? bidx[j] : bidx[i];
      }
    }
  }
  // M_BB's rows are chains of B ancestors (a tree's ancestors, with the hinges skipped): row
  // i's columns are those of any row below it up to i, which the factorisation relies on
  for (int b = 0; b < w->nB; b++) {
    int adr = w->bB_rowadr[b], last = adr + w->bB_rownnz[b] - 1;
    for (int e = adr; e < last; e++) {
      int i = w->bB_col[e];
      if (w->bB_rownnz[i] != e - adr + 1 ||
          memcmp(w->bB_col + w->bB_rowadr[i], w->bB_col + adr, (e - adr + 1) * sizeof(int))) {
        w->feedforward = 0;  // not a tree's sparsity (cannot happen for MuJoCo's M)
      }
    }
    if (w->bB_col[last] != b) w->feedforward = 0;
  }
  free(bidx);
  return 0;
}

static int wings_init(const mjModel* m, mjData* d, int instance) {
  char names[MAX_WINGS][NAME_LEN];
  int n = split_names(tombo_config(m, instance, "wings", kDefaultWings), names, MAX_WINGS);
  if (n <= 0) {
    mju_error(WINGS_NAME ": config key 'wings' must list 1 to %d wing names", MAX_WINGS);
    return -1;
  }
  wings_data* w = (wings_data*)calloc(1, sizeof(wings_data));
  if (!w) return -1;
  w->nwing = n;
  w->omega = tombo_config_real(m, instance, WINGS_NAME, "omega", "1500");
  w->kappa = tombo_config_real(m, instance, WINGS_NAME, "sharpness", "3");
  w->smoothing = tombo_config_real(m, instance, WINGS_NAME, "smoothing", "0.01");
  w->tanh_kappa = tanh(w->kappa);
  if (w->omega <= 0 || w->kappa <= 0 || w->smoothing < 0) {
    free(w);
    mju_error(WINGS_NAME ": omega and sharpness must be > 0 and smoothing >= 0");
    return -1;
  }
  if (m->opt.integrator == mjINT_RK4) {
    free(w);
    mju_error(WINGS_NAME ": the RK4 integrator is not supported (its stages do not advance the "
              "wing oscillators: the wings would stand still); use Euler, implicit or "
              "implicitfast");
    return -1;
  }
  int mode = wings_dragonfly(m, instance);
  if (mode < 0) {
    free(w);
    mju_error(WINGS_NAME ": config key 'commands' must be 'seed' or 'dragonfly', got '%s'",
              tombo_config(m, instance, "commands", ""));
    return -1;
  }
  w->ncmd = mode ? 5 : 2;
  const char* twist_law = tombo_config(m, instance, "twist", "rowing");
  w->twist_held = !strcmp(twist_law, "held");
  if (!w->twist_held && strcmp(twist_law, "rowing")) {
    free(w);
    mju_error(WINGS_NAME ": config key 'twist' must be 'rowing' or 'held', got '%s'", twist_law);
    return -1;
  }
  if (w->twist_held && mode) {
    free(w);
    mju_error(WINGS_NAME ": twist = held needs commands = seed (the dragonfly commands set the "
              "angles of attack themselves)");
    return -1;
  }
  w->torque_limit = tombo_config_real(m, instance, WINGS_NAME, "torque_limit", "0");
  w->power_limit = tombo_config_real(m, instance, WINGS_NAME, "power_limit", "0");
  w->muscle_reserve = tombo_config_real(m, instance, WINGS_NAME, "muscle_reserve", "0.5");
  if (!(w->torque_limit >= 0) || !(w->power_limit >= 0) || !isfinite(w->torque_limit) ||
      !isfinite(w->power_limit)) {
    free(w);
    mju_error(WINGS_NAME ": torque_limit and power_limit must be finite and >= 0 (0: none)");
    return -1;
  }
  if (!(w->muscle_reserve >= 0) || !(w->muscle_reserve <= 100)) {
    free(w);
    mju_error(WINGS_NAME ": muscle_reserve must be 0 to 100 beats (default 0.5; 0: the torque "
              "and power capped at each step)");
    return -1;
  }
  const char* phase = tombo_config(m, instance, "phase", "");
  char* end = (char*)phase;
  for (int i = 0; i < n; i++) {
    const char* start = end;
    w->phase0[i] = *start ? strtod(start, &end) : 0;
    if (*start && end == start) {
      free(w);
      mju_error(WINGS_NAME ": config key 'phase' must hold %d numbers, got '%s'", n, phase);
      return -1;
    }
  }
  for (int i = 0; i < n; i++) {
    int flap = lookup(m, mjOBJ_JOINT, names[i], "flap");
    int twist = lookup(m, mjOBJ_JOINT, names[i], "twist");
    static const char* kSeed[] = {"amplitude", "twist"};
    static const char* kDragonfly[] = {"amplitude", "offset", "attack_down", "attack_up",
                                       "phase"};
    w->act_f[i] = lookup(m, mjOBJ_ACTUATOR, names[i], "frequency");
    int missing = flap < 0 || twist < 0 || w->act_f[i] < 0;
    for (int c = 0; c < w->ncmd; c++) {
      w->act[i][c] = lookup(m, mjOBJ_ACTUATOR, names[i], mode ? kDragonfly[c] : kSeed[c]);
      missing |= w->act[i][c] < 0;
    }
    if (missing) {
      free(w);
      return -1;
    }
    if (m->jnt_type[flap] != mjJNT_HINGE || m->jnt_type[twist] != mjJNT_HINGE) {
      free(w);
      mju_error(WINGS_NAME ": %s_flap and %s_twist must be hinge joints", names[i], names[i]);
      return -1;
    }
    w->flap_dof[i] = m->jnt_dofadr[flap];
    w->twist_dof[i] = m->jnt_dofadr[twist];
    w->flap_qpos[i] = m->jnt_qposadr[flap];
    w->twist_qpos[i] = m->jnt_qposadr[twist];
    // servo stiffness for bandwidth omega about the hinge's effective inertia 1 / invweight0
    w->kp_flap[i] = w->omega * w->omega / m->dof_invweight0[w->flap_dof[i]];
    w->kp_twist[i] = w->omega * w->omega / m->dof_invweight0[w->twist_dof[i]];
  }
  if (wings_blocks(m, w)) {
    wings_free(w);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)w;
  return 0;
}

static void wings_destroy(mjData* d, int instance) {
  wings_free((wings_data*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

// One step of the command filter, critically damped with time constant T: x'' = (u - x - 2 T x')
// / T^2, integrated by backward Euler (no overshoot, stable at any dt); T = 0 passes u through.
static void filter_step(mjtNum x, mjtNum v, mjtNum u, mjtNum T, mjtNum dt, mjtNum* x1,
                        mjtNum* v1) {
  if (T <= 0) {
    *x1 = u;
    *v1 = 0;
    return;
  }
  mjtNum r = dt / T;
  *v1 = (v + dt * (u - x) / (T * T)) / (1 + 2 * r + r * r);
  *x1 = x + dt * *v1;
}

// A command clamped to its actuator's ctrlrange (MuJoCo clamps only the force, not d->ctrl).
static inline mjtNum command(const mjModel* m, const mjData* d, int actuator) {
  mjtNum u = d->ctrl[actuator];
  if (m->actuator_ctrllimited[actuator]) {
    const mjtNum* range = m->actuator_ctrlrange + 2 * actuator;
    u = u < range[0] ? range[0] : (u > range[1] ? range[1] : u);
  }
  return isfinite(u) ? u : 0;
}

// The feed-forward torques S (a* - u) on the hinges W: S = ((M^-1)_WW)^-1 is the inertia the
// hinges feel with the body free, and u = (M^-1 f)_W the hinge accelerations that the other
// forces f alone would give: gravity and the velocity-product forces (-qfrc_bias: the wings'
// centrifugal pull on the body and the body's recoil), the applied forces and the passive forces
// computed so far (springs, and the passive plugins that run before this one: the air, declared
// first). Contact forces are not known yet: the feedback handles them. The mass matrix is made
// by mj_fwdPosition and cvel, cdof_dot by mj_comVel, both before the passive forces; qfrc_bias
// comes after them (mj_fwdVelocity), hence mj_rne here.
//
// Solved as the hybrid-dynamics problem (header): M_BB qacc_B = f_B - M_BW a*, then
// tau = M_WW a* + M_WB qacc_B - f_W, which is S (a* - u) (eliminate qacc_B from the two block
// rows of M [qacc_B; a*] = f + [0; tau]).
static void feedforward(const mjModel* m, mjData* d, wings_data* w) {
  const int n = 2 * w->nwing, nv = m->nv, nB = w->nB;
  const mjtNum* M = d->M;
  int dof[2 * MAX_WINGS];
  for (int i = 0; i < w->nwing; i++) {
    dof[2 * i] = w->flap_dof[i];
    dof[2 * i + 1] = w->twist_dof[i];
  }
  mju_zero(w->torque, n);
  if (!w->feedforward) return;
  mjtNum* restrict f = w->load;
  mjtNum* restrict xB = w->xB;
  mjtNum* restrict a = w->astar;
  mjtNum* restrict tq = w->tq;
  mjtNum* restrict LD = w->LD;
  const int* restrict wb_adr = w->wb_adr;
  const int* restrict wb_w = w->wb_w;
  const int* restrict wb_b = w->wb_b;
  mj_rne(m, d, 0, f);  // bias: gravity, Coriolis, centrifugal
  for (int j = 0; j < nv; j++) {
    f[j] = d->qfrc_passive[j] - d->qfrc_damper[j] + d->qfrc_applied[j] - f[j];
  }
  for (int r = 0; r < n; r++) {
    a[dof[r]] = w->acc[r];
    tq[dof[r]] = 0;
  }
  // M_WW a* (at the hinges) and the right side f_B - M_BW a*
  for (int e = 0; e < w->nww; e++) {
    const int* E = w->ww + 3 * e;
    mjtNum v = M[E[0]];
    tq[E[1]] += v * a[E[2]];
    if (E[1] != E[2]) tq[E[2]] += v * a[E[1]];
  }
  for (int b = 0; b < nB; b++) xB[b] = f[w->B[b]];
  for (int e = 0, ne = w->nwb; e < ne; e++) xB[wb_b[e]] -= M[wb_adr[e]] * a[wb_w[e]];
  // L^T D L factorisation of M_BB, leaves first (as mj_factorM): row k's off-diagonal entry
  // (k, i), i an ancestor, updates row i with row k's entries up to i, then becomes L(k, i)
  const int *rowadr = w->bB_rowadr, *rownnz = w->bB_rownnz, *col = w->bB_col;
  for (int e = 0, nnz = nB ? rowadr[nB - 1] + rownnz[nB - 1] : 0; e < nnz; e++) {
    LD[e] = M[w->bB_src[e]];
  }
  for (int k = nB - 1; k >= 0; k--) {
    int start = rowadr[k], diag = start + rownnz[k] - 1;
    if (!(LD[diag] > mjMINVAL)) return;  // not positive definite: no feed-forward
    mjtNum invD = 1 / LD[diag];
    w->invD[k] = invD;
    for (int adr = diag - 1; adr >= start; adr--) {
      int i = col[adr];
      mjtNum tmp = LD[adr] * invD;
      mjtNum* row = LD + rowadr[i];
      for (int j = 0; j <= adr - start; j++) row[j] -= tmp * LD[start + j];
      LD[adr] = tmp;
    }
  }
  // qacc_B = L^-1 D^-1 L^-T (f_B - M_BW a*)
  for (int k = nB - 1; k >= 0; k--) {
    int start = rowadr[k], diag = start + rownnz[k] - 1;
    for (int adr = start; adr < diag; adr++) xB[col[adr]] -= LD[adr] * xB[k];
  }
  for (int k = 0; k < nB; k++) xB[k] *= w->invD[k];
  for (int k = 0; k < nB; k++) {
    int start = rowadr[k], diag = start + rownnz[k] - 1;
    for (int adr = start; adr < diag; adr++) xB[k] -= LD[adr] * xB[col[adr]];
  }
  // tau = M_WW a* + M_WB qacc_B - f_W
  for (int e = 0, ne = w->nwb; e < ne; e++) tq[wb_w[e]] += M[wb_adr[e]] * xB[wb_b[e]];
  for (int r = 0; r < n; r++) w->torque[r] = tq[dof[r]] - f[dof[r]];
}

// The targets at the previous, this and the next step (j = 0, 1, 2) from the filtered commands
// x[c][j] there and the phases phi - step, phi, phi + step.
static void targets(const wings_data* w, mjtNum phi, mjtNum step, mjtNum x[MAX_CMD][3],
                    mjtNum flap[3], mjtNum twist[3]) {
  const mjtNum tk = w->tanh_kappa;
  if (w->ncmd == 2) {  // seed: A sin(phi), tau h(phi)
    // sin and cos at phi - step, phi, phi + step by the angle-addition formulas
    mjtNum sp = sin(phi), cp = cos(phi), ss = sin(step), cs = cos(step);
    const mjtNum sinp[3] = {sp * cs - cp * ss, sp, sp * cs + cp * ss};
    const mjtNum cosp[3] = {cp * cs + sp * ss, cp, cp * cs - sp * ss};
    for (int j = 0; j < 3; j++) {
      flap[j] = x[0][j] * sinp[j];
      twist[j] = w->twist_held ? x[1][j] : x[1][j] * 0.5 * (1 + tanh(w->kappa * cosp[j]) / tk);
    }
    return;
  }
  // dragonfly: theta = phi + delta; q0 + A sin(theta), a_d + (pi - a_u - a_d) h(theta)
  for (int j = 0; j < 3; j++) {
    mjtNum theta = phi + (j - 1) * step + x[4][j];
    mjtNum h = 0.5 * (1 + tanh(w->kappa * cos(theta)) / tk);
    flap[j] = x[1][j] + x[0][j] * sin(theta);
    twist[j] = x[2][j] + (mjPI - x[3][j] - x[2][j]) * h;
  }
}

// A muscle budget's reserve [limit x s]: muscle_reserve beats at the commanded frequency f.
static inline mjtNum reserve(const wings_data* w, mjtNum limit, mjtNum f) {
  return f > 0 ? limit * w->muscle_reserve / f : 0;
}

// The muscle budget on one wing's two servo torques tau (the damping c qdot included), with
// its budgets b [flap torque, pitch torque, flap power] and the commanded frequency f: each
// torque clipped to T + b / dt, then the flap torque scaled so that its power at qdot is at
// most P + b / dt; what the step spends goes to spend (wings_advance books it).
static void muscle(const wings_data* w, mjtNum tau[2], const mjtNum qdot[2], const mjtNum* b,
                   mjtNum f, mjtNum dt, mjtNum spend[3]) {
  const mjtNum T = w->torque_limit, P = w->power_limit;
  if (T > 0) {
    for (int h = 0; h < 2; h++) {
      mjtNum cap = b[h] < reserve(w, T, f) ? b[h] : reserve(w, T, f);
      cap = T + (cap > 0 ? cap : 0) / dt;
      tau[h] = tau[h] > cap ? cap : (tau[h] < -cap ? -cap : tau[h]);
    }
  }
  if (P > 0) {
    // the stroke's power (the flap hinge's; the pitch hinge has the torque limit only)
    mjtNum cap = b[2] < reserve(w, P, f) ? b[2] : reserve(w, P, f);
    cap = P + (cap > 0 ? cap : 0) / dt;
    mjtNum power = tau[0] * qdot[0];
    if (power > cap) tau[0] *= cap / power;
  }
  spend[0] = fabs(tau[0]);
  spend[1] = fabs(tau[1]);
  spend[2] = tau[0] * qdot[0] > 0 ? tau[0] * qdot[0] : 0;
}

static void wings_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  wings_data* w = (wings_data*)d->plugin_data[instance];
  if (!w) return;
  if (m->opt.integrator == mjINT_RK4) {
    mju_error(WINGS_NAME ": the RK4 integrator is not supported (its stages do not advance the "
              "wing oscillators); use Euler, implicit or implicitfast");
    return;
  }
  const mjtNum* state = d->plugin_state + m->plugin_stateadr[instance];
  const mjtNum dt = m->opt.timestep;
  mjtNum feedback[2 * MAX_WINGS];
  const int n = w->nwing, k = w->ncmd;
  for (int i = 0; i < n; i++) {
    mjtNum phi = state[(1 + k) * i], step = 2 * mjPI * command(m, d, w->act_f[i]) * dt;
    // the filtered commands at the previous, this and the next step (as advance() will make
    // them), and the targets there; the previous phase with this step's frequency, so that a
    // frequency change is a velocity step the feedback catches up with (bandwidth omega)
    mjtNum x[MAX_CMD][3], dummy;
    for (int c = 0; c < k; c++) {
      mjtNum v = state[(1 + k) * n + k * i + c];
      x[c][1] = state[(1 + k) * i + 1 + c];
      x[c][0] = x[c][1] - dt * v;
      filter_step(x[c][1], v, command(m, d, w->act[i][c]), w->smoothing, dt, &x[c][2], &dummy);
    }
    mjtNum flap[3], twist[3];
    targets(w, phi, step, x, flap, twist);
    const mjtNum* target[2] = {flap, twist};
    const int dofs[2] = {w->flap_dof[i], w->twist_dof[i]};
    const int qpos[2] = {w->flap_qpos[i], w->twist_qpos[i]};
    const mjtNum kp[2] = {w->kp_flap[i], w->kp_twist[i]};
    for (int h = 0; h < 2; h++) {
      const mjtNum* q = target[h];
      mjtNum vel = (q[2] - q[1]) / dt;
      w->acc[2 * i + h] = (q[2] - 2 * q[1] + q[0]) / (dt * dt);
      feedback[2 * i + h] = kp[h] * (q[1] - d->qpos[qpos[h]]) + m->dof_damping[dofs[h]] * vel;
    }
  }
  feedforward(m, d, w);
  const int limited = w->torque_limit > 0 || w->power_limit > 0;
  for (int i = 0; i < w->nwing; i++) {
    const int dofs[2] = {w->flap_dof[i], w->twist_dof[i]};
    mjtNum drive[2];
    for (int h = 0; h < 2; h++) drive[h] = feedback[2 * i + h] + w->torque[2 * i + h];
    if (limited) {
      // the whole servo torque, with the damping MuJoCo applies (implicitly, at the step's
      // end velocity; here taken at its start), limited, then the damping given back
      mjtNum tau[2], qdot[2];
      for (int h = 0; h < 2; h++) {
        qdot[h] = d->qvel[dofs[h]];
        tau[h] = drive[h] - m->dof_damping[dofs[h]] * qdot[h];
      }
      const mjtNum* budget = state + (1 + 2 * k) * n + 3 * i;
      muscle(w, tau, qdot, budget, command(m, d, w->act_f[i]), dt, w->spend + 3 * i);
      for (int h = 0; h < 2; h++) drive[h] = tau[h] + m->dof_damping[dofs[h]] * qdot[h];
    }
    for (int h = 0; h < 2; h++) {
      d->qfrc_passive[dofs[h]] += drive[h];
      w->drive[2 * i + h] = drive[h];
      w->qdot0[2 * i + h] = d->qvel[dofs[h]];
    }
  }
}

static void wings_advance(const mjModel* m, mjData* d, int instance) {
  wings_data* w = (wings_data*)d->plugin_data[instance];
  if (!w) return;
  mjtNum* state = d->plugin_state + m->plugin_stateadr[instance];
  const mjtNum dt = m->opt.timestep;
  const int n = w->nwing, k = w->ncmd;
  const int limited = w->torque_limit > 0 || w->power_limit > 0;
  mjtNum* budget = state + (1 + 2 * k) * n;
  mjtNum* extra = budget + (limited ? 3 * n : 0);
  // the muscle budgets: each fills at its limit's rate up to its reserve, less what the step
  // spent (never below 0: the step spent at most the limit's rate plus the budget)
  for (int i = 0; limited && i < n; i++) {
    const mjtNum f = command(m, d, w->act_f[i]);
    const mjtNum limit[3] = {w->torque_limit, w->torque_limit, w->power_limit};
    for (int j = 0; j < 3; j++) {
      mjtNum* b = budget + 3 * i + j;
      mjtNum top = reserve(w, limit[j], f);
      mjtNum next = (*b < top ? *b : top) + (limit[j] - w->spend[3 * i + j]) * dt;
      *b = limit[j] > 0 ? (next < 0 ? 0 : (next > top ? top : next)) : 0;
    }
  }
  // the work of this step: the servo torque (the explicit part less the joint damping MuJoCo
  // applied at the step's end velocity, qvel now) times the mean of the step's start and end
  // velocities: over a periodic motion the net work of a torque I qacc is then exactly zero
  // (the end velocity alone, with which qpos moved, would add 1/2 I (dv)^2 every step)
  for (int i = 0; i < n; i++) {
    const int dofs[2] = {w->flap_dof[i], w->twist_dof[i]};
    for (int h = 0; h < 2; h++) {
      mjtNum v = d->qvel[dofs[h]], mean = 0.5 * (v + w->qdot0[2 * i + h]);
      mjtNum work = (w->drive[2 * i + h] - m->dof_damping[dofs[h]] * v) * mean * dt;
      extra[0] += work > 0 ? work : 0;
      extra[1] += work;
    }
  }
  if (d->ncon > 0) extra[2] = 1;
  for (int i = 0; i < n; i++) {
    mjtNum phi = state[(1 + k) * i] + 2 * mjPI * command(m, d, w->act_f[i]) * dt;
    state[(1 + k) * i] = fmod(phi, 2 * mjPI);
    mjtNum* rate = state + (1 + k) * n + k * i;
    for (int c = 0; c < k; c++) {
      filter_step(state[(1 + k) * i + 1 + c], rate[c], command(m, d, w->act[i][c]),
                  w->smoothing, dt, &state[(1 + k) * i + 1 + c], &rate[c]);
    }
  }
}

void tombo_register_wings(void) {
  static const char* attributes[] = {"wings",    "omega",        "sharpness",  "smoothing",
                                     "phase",    "commands",     "torque_limit",
                                     "power_limit", "muscle_reserve", "twist"};
  mjpPlugin p;
  mjp_defaultPlugin(&p);
  p.name = WINGS_NAME;
  p.capabilityflags = mjPLUGIN_PASSIVE;
  p.nattribute = sizeof(attributes) / sizeof(attributes[0]);
  p.attributes = attributes;
  p.nstate = wings_nstate;
  p.init = wings_init;
  p.destroy = wings_destroy;
  p.reset = wings_reset;
  p.compute = wings_compute;
  p.advance = wings_advance;
  mjp_registerPlugin(&p);
}
