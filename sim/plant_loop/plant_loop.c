/*
 * plant_loop.c: closed-loop ticks of the MuJoCo plant around a controller step function.
 *
 * The C twin of the loop in sim/runner.py (the reference it is tested against, tick for tick):
 * per 1 ms tick k, read the sensors (sim/sensors.py), call the controller's step function, log
 * the command and the ground truth, pass the command through the latency FIFO and run the
 * plant's physics substeps, the disturbance forces (sim/disturbances.py) set before each one.
 * Expressions follow the Python's operation order (build with -ffp-contract=off) so the two
 * loops agree to the last bit. The noise is drawn in Python and handed over as arrays; the
 * discrete events (weld release, load placement, the operator's requests) call back into
 * Python, which does them.
 * The controller is reached only through the function pointer and the structs it is given.
 */
#include <math.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

#define PL_PI 3.141592653589793 /* math.pi */
#define PL_NJ 14
#define PL_MAX_PUSHES 4096 /* a soak's random schedule: about 35 a minute */
#define PL_MAX_LOADS 8

typedef int (*PlStepFn)(void* state, const void* params, void* in, void* out);
/* kind 0: release the support weld; kind 1: place load placement `index`; kind 2: set the
   operator's request inputs of request tick `index` (before that tick's controller step) */
typedef void (*PlEventFn)(int kind, int index);

typedef struct {
  double start, ramp, hold, end;  /* Pulse [s] (end = start + 2 ramp + hold, from Python) */
  double wrench[6];               /* peak wrench, world axes */
  double point[3];                /* body frame; used when has_point */
  int body, has_point, is_arm;
} PlPush;

typedef struct {
  int body;          /* the load's body */
  double at, ramp;   /* placement time and weight fade [s] */
  int load;          /* index of the load (placements of one load happen once) */
} PlLoad;

typedef struct {
  /* controller: step(state, params, in, out); byte offsets of the fields in in/out */
  PlStepFn step;
  void *state, *params, *in, *out;
  int in_t, in_q, in_dq, in_tau, in_wrench;
  int out_q_cmd, out_tau_l_hat, out_ift, out_if, out_status, out_qp_status;
  int nqp, qp_solved, qp_skipped; /* the controller's QPs (int statuses at out_qp_status) and the two fine codes */
  /* plant */
  int nsub;
  double control_dt;
  int actuators[PL_NJ];
  int latency;
  double ctrl0[PL_NJ];        /* the servos' command before the first one arrives */
  /* sensors */
  int q_adr[PL_NJ], dq_adr[PL_NJ], tau_adr[PL_NJ];
  int ft_site[2], ft_adr[2][6];
  double ft_mass_com[2][4];   /* mass, com (sensor axes) */
  double gravity[3];
  double q_resolution;        /* 0: none */
  int q_bias_on, tau_bias_on, w_bias_on;
  double bias_q[PL_NJ], bias_tau[PL_NJ], bias_w[12];
  const double *noise_q, *noise_tau, *noise_force, *noise_torque;  /* (n,14),(n,14),(n,6),(n,6) or NULL */
  /* disturbances */
  int box, support_released;  /* support_released: state, updated */
  double g, release, handover_ramp;
  int npush, nload;
  PlPush push[PL_MAX_PUSHES];
  PlLoad load[PL_MAX_LOADS];
  int placed[PL_MAX_LOADS];   /* per load index: state, updated */
  int any_arm_push;
  int arm_dofs[PL_NJ];
  /* the grip: plate[g1 * ngeom + g2] = 0 (left), 1 (right) or -1 */
  const signed char* plate;
  int sites[3], load_bodies[2];
  /* the log, one row per tick */
  double *q, *q_meas, *dq_meas, *tau_meas, *wrench, *q_cmd, *ift, *ifc, *tau_l_hat, *tau_l_true;
  double *step_time, *site_pos, *load_pos, *actuator_force, *grip_force, *q_servo;
  int *status, *qp_failures, *grip_contacts;
  PlEventFn event;
  double* qfrc;               /* (nv) scratch for mj_applyFT */
  /* the operator: request ticks (ascending), the next one due (state, updated) */
  int nreq, next_req;
  const int* req_tick;
  int out_mode, out_mode_status;  /* byte offsets of the int fields in out */
  int *mode, *mode_status;
  int out_mu, out_mu_conf;    /* byte offsets of mu_estimate, mu_confidence in out (-1: none) */
  double *mu_estimate, *mu_confidence;
} PlLoop;

#define AT(base, off) ((double*)((char*)(base) + (off)))

static double pulse(const PlPush* p, double t) {
  double x = t - p->start;
  if (x <= 0.0 || t >= p->end) return 0.0;
  if (x < p->ramp) return 0.5 - 0.5 * cos(PL_PI * x / p->ramp);
  if (x <= p->ramp + p->hold) return 1.0;
  double y = p->end - t;
  return 0.5 - 0.5 * cos(PL_PI * y / p->ramp);
}

static double fade_out(double t, double start, double ramp) {
  double x = t - start;
  if (x < 0.0 || x >= ramp) return 0.0;
  return 0.5 + 0.5 * cos(PL_PI * x / ramp);
}

/* Disturbances.push_wrench: the push's wrench at t reduced to its body's COM. */
static void push_wrench(const PlPush* p, const mjData* d, double t, double w[6]) {
  double s = pulse(p, t);
  if (s == 0.0) {
    memset(w, 0, 6 * sizeof(double));
    return;
  }
  for (int i = 0; i < 6; i++) w[i] = s * p->wrench[i];
  if (p->has_point) {
    const double* R = d->xmat + 9 * p->body;
    const double* x = d->xpos + 3 * p->body;
    const double* c = d->xipos + 3 * p->body;
    double r[3];
    for (int i = 0; i < 3; i++) {
      /* numpy's R @ point may sum in another order (BLAS): bitwise equal for point = 0 */
      double rp = R[3 * i] * p->point[0] + R[3 * i + 1] * p->point[1] + R[3 * i + 2] * p->point[2];
      r[i] = x[i] + rp - c[i];
    }
    double c0 = r[1] * w[2] - r[2] * w[1], c1 = r[2] * w[0] - r[0] * w[2], c2 = r[0] * w[1] - r[1] * w[0];
    w[3] += c0;
    w[4] += c1;
    w[5] += c2;
  }
}

/* Disturbances.apply */
static void apply(PlLoop* L, const mjModel* m, mjData* d, double t) {
  double* xfrc = d->xfrc_applied;
  memset(xfrc, 0, 6 * (size_t)m->nbody * sizeof(double));
  if (!L->support_released && t >= L->release) {
    L->event(0, 0);
    L->support_released = 1;
  }
  double s = fade_out(t, L->release, L->handover_ramp);
  if (s != 0.0) xfrc[6 * L->box + 2] += m->body_subtreemass[L->box] * L->g * s;
  for (int i = 0; i < L->nload; i++) {
    const PlLoad* lp = &L->load[i];
    if (!L->placed[lp->load] && t >= lp->at) {
      L->event(1, i);
      L->placed[lp->load] = 1;
    }
    s = fade_out(t, lp->at, lp->ramp);
    if (s != 0.0) xfrc[6 * lp->body + 2] += m->body_mass[lp->body] * L->g * s;
  }
  for (int k = 0; k < L->npush; k++) {
    const PlPush* p = &L->push[k];
    if (p->start < t && t < p->end) {
      double w[6];
      push_wrench(p, d, t, w);
      for (int i = 0; i < 6; i++) xfrc[6 * p->body + i] += w[i];
    }
  }
}

/* FTCalibration.wrench: the weight-compensated wrenches (2, 6), noise free */
static void ft_wrench(const PlLoop* L, const mjData* d, double out[12]) {
  double g0 = L->gravity[0], g1 = L->gravity[1], g2 = L->gravity[2];
  for (int s = 0; s < 2; s++) {
    const double* R = d->site_xmat + 9 * L->ft_site[s];
    double mass = L->ft_mass_com[s][0], c0 = L->ft_mass_com[s][1], c1 = L->ft_mass_com[s][2],
           c2 = L->ft_mass_com[s][3];
    double w0 = mass * (R[0] * g0 + R[3] * g1 + R[6] * g2);
    double w1 = mass * (R[1] * g0 + R[4] * g1 + R[7] * g2);
    double w2 = mass * (R[2] * g0 + R[5] * g1 + R[8] * g2);
    const int* a = L->ft_adr[s];
    double fx = d->sensordata[a[0]], fy = d->sensordata[a[1]], fz = d->sensordata[a[2]];
    double mx = d->sensordata[a[3]], my = d->sensordata[a[4]], mz = d->sensordata[a[5]];
    double m0 = c1 * w2 - c2 * w1, m1 = c2 * w0 - c0 * w2, m2 = c0 * w1 - c1 * w0;
    double* o = out + 6 * s;
    o[0] = -fx - w0;
    o[1] = -fy - w1;
    o[2] = -fz - w2;
    o[3] = -mx - m0;
    o[4] = -my - m1;
    o[5] = -mz - m2;
  }
}

/* Sensors.read for tick k (read k of the run: the first reports the exact velocities) */
static void read_sensors(const PlLoop* L, const mjData* d, int k) {
  double* q = L->q_meas + PL_NJ * k;
  double* dq = L->dq_meas + PL_NJ * k;
  double* tau = L->tau_meas + PL_NJ * k;
  double* w = L->wrench + 12 * k;
  for (int i = 0; i < PL_NJ; i++) {
    double v = d->sensordata[L->q_adr[i]];
    if (L->q_bias_on) v += L->bias_q[i];
    if (L->noise_q) v += L->noise_q[PL_NJ * k + i];
    if (L->q_resolution > 0) v = nearbyint(v / L->q_resolution) * L->q_resolution; /* half even */
    q[i] = v;
  }
  for (int i = 0; i < PL_NJ; i++)
    dq[i] = k == 0 ? d->sensordata[L->dq_adr[i]] : (q[i] - q[i - PL_NJ]) / L->control_dt;
  for (int i = 0; i < PL_NJ; i++) {
    double v = d->sensordata[L->tau_adr[i]];
    if (L->tau_bias_on) v += L->bias_tau[i];
    if (L->noise_tau) v += L->noise_tau[PL_NJ * k + i];
    tau[i] = v;
  }
  ft_wrench(L, d, w);
  if (L->w_bias_on)
    for (int i = 0; i < 12; i++) w[i] += L->bias_w[i];
  for (int s = 0; s < 2; s++)
    for (int i = 0; i < 3; i++) {
      if (L->noise_force) w[6 * s + i] += L->noise_force[6 * k + 3 * s + i];
      if (L->noise_torque) w[6 * s + 3 + i] += L->noise_torque[6 * k + 3 * s + i];
    }
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Ticks k0 <= k < k1 of the run. Returns 0, or k + 1 when tick k's servo command is not finite
   (the plant refuses it, as Plant.tick does; nothing of that tick's physics has run). */
int pl_run(PlLoop* L, const mjModel* m, mjData* d, int k0, int k1) {
  for (int k = k0; k < k1; k++) {
    double t = (double)k * L->control_dt;
    read_sensors(L, d, k);
    /* the controller (CController.compute) */
    *AT(L->in, L->in_t) = t;
    memcpy(AT(L->in, L->in_q), L->q_meas + PL_NJ * k, PL_NJ * sizeof(double));
    memcpy(AT(L->in, L->in_dq), L->dq_meas + PL_NJ * k, PL_NJ * sizeof(double));
    memcpy(AT(L->in, L->in_tau), L->tau_meas + PL_NJ * k, PL_NJ * sizeof(double));
    memcpy(AT(L->in, L->in_wrench), L->wrench + 12 * k, 12 * sizeof(double));
    while (L->next_req < L->nreq && L->req_tick[L->next_req] <= k) L->event(2, L->next_req++);
    double t0 = now();
    int status = L->step(L->state, L->params, L->in, L->out);
    L->step_time[k] = now() - t0;
    memcpy(L->q_cmd + PL_NJ * k, AT(L->out, L->out_q_cmd), PL_NJ * sizeof(double));
    memcpy(L->tau_l_hat + PL_NJ * k, AT(L->out, L->out_tau_l_hat), PL_NJ * sizeof(double));
    L->ift[k] = *AT(L->out, L->out_ift);
    L->ifc[k] = *AT(L->out, L->out_if);
    L->status[k] = status;
    L->mode[k] = *(const int*)((char*)L->out + L->out_mode);
    L->mode_status[k] = *(const int*)((char*)L->out + L->out_mode_status);
    L->mu_estimate[k] = L->out_mu >= 0 ? *AT(L->out, L->out_mu) : NAN;
    L->mu_confidence[k] = L->out_mu_conf >= 0 ? *AT(L->out, L->out_mu_conf) : NAN;
    const int* qs = (const int*)((char*)L->out + L->out_qp_status);
    int fails = 0;
    for (int i = 0; i < L->nqp; i++) fails += qs[i] != L->qp_solved && qs[i] != L->qp_skipped;
    L->qp_failures[k] = fails;
    /* the ground truth of the same instant */
    if (L->tau_l_true) {
      double* tl = L->tau_l_true + PL_NJ * k;
      int acting = 0;
      for (int j = 0; j < L->npush; j++) {
        const PlPush* p = &L->push[j];
        if (!p->is_arm || !(p->start < t && t < p->end)) continue;
        if (!acting) memset(L->qfrc, 0, (size_t)m->nv * sizeof(double));
        acting = 1;
        double w[6];
        push_wrench(p, d, t, w);
        mj_applyFT(m, d, w, w + 3, d->xipos + 3 * p->body, p->body, L->qfrc);
      }
      for (int i = 0; i < PL_NJ; i++) tl[i] = acting ? L->qfrc[L->arm_dofs[i]] : 0.0;
    }
    for (int i = 0; i < PL_NJ; i++) L->q[PL_NJ * k + i] = d->sensordata[L->q_adr[i]];
    for (int s = 0; s < 3; s++)
      for (int i = 0; i < 3; i++) L->site_pos[9 * k + 3 * s + i] = d->site_xpos[3 * L->sites[s] + i];
    for (int b = 0; b < 2; b++)
      for (int i = 0; i < 3; i++) L->load_pos[6 * k + 3 * b + i] = d->xpos[3 * L->load_bodies[b] + i];
    for (int i = 0; i < PL_NJ; i++) L->actuator_force[PL_NJ * k + i] = d->actuator_force[L->actuators[i]];
    double force[2] = {0.0, 0.0};
    int count[2] = {0, 0};
    for (int c = 0; c < d->ncon; c++) {
      const mjContact* con = d->contact + c;
      int side = L->plate[con->geom[0] * m->ngeom + con->geom[1]];
      if (side >= 0) {
        count[side]++;
        if (con->efc_address >= 0) force[side] += d->efc_force[con->efc_address];
      }
    }
    for (int s = 0; s < 2; s++) {
      L->grip_force[2 * k + s] = force[s];
      L->grip_contacts[2 * k + s] = count[s];
    }
    /* the latency FIFO: the servos get the command of latency ticks ago */
    double* qs_k = L->q_servo + PL_NJ * k;
    if (k >= L->latency)
      memcpy(qs_k, L->q_cmd + PL_NJ * (k - L->latency), PL_NJ * sizeof(double));
    else
      memcpy(qs_k, L->ctrl0, PL_NJ * sizeof(double));
    for (int i = 0; i < PL_NJ; i++)
      if (!isfinite(qs_k[i])) return k + 1;
    /* Plant.tick */
    for (int i = 0; i < PL_NJ; i++) d->ctrl[L->actuators[i]] = qs_k[i];
    double h = m->opt.timestep;
    for (int j = 0; j < L->nsub; j++) {
      apply(L, m, d, t + (double)j * h);
      mj_step(m, d);
    }
  }
  return 0;
}
