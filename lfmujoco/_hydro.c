/*
 * Hydrodynamics and hydrostatics of lfmujoco's bodies, as a MuJoCo passive-force
 * callback (mjcb_passive) in C, so that no Python runs inside the physics step and
 * mujoco.batch can step many simulations on its threads.
 *
 * Per body, in the body frame (Fossen 2011, Handbook of Marine Craft Hydrodynamics
 * and Motion Control, eq. (6.91) with the relative velocity nu_r = nu - nu_c of
 * Sec. 10.3; the source paper's eq. (5) with nu_r of its Sec. 7.2):
 *
 *   tau = -(D_L + D_Q |nu_r|) nu_r           damping, paper eq. (9)-(10)
 *         - dA nu_dot                        added mass not folded into the body
 *         - C_A(nu_r) nu_r  (minus what the folded mass already gives), "full" only
 *         + g(eta)                           buoyancy at the COB, folded weight cancelled
 *
 * The added mass that is equal on the three translational axes (a0) and the
 * rotational added mass are folded into the body's MuJoCo mass and inertia: exact
 * and unconditionally stable, and MuJoCo's own rigid-body Coriolis terms of the
 * folded mass then carry that part of C_A. What is left:
 *
 *   dA = diag(A_u - a0, A_v - a0, A_w - a0), applied from the previous step's
 *        acceleration (qacc_warmstart, which is part of the integration state, so a
 *        batch of simulations sharing one mjData stays exact);
 *   "full": -(omega x (dA v_r)) - dA (omega x c) on the force and the Munk moment
 *        -(v_r x (A v_r)) on the moment, A = diag(A_u, A_v, A_w), c the current in
 *        the body frame. Their sum with MuJoCo's m_folded (omega x v) is Fossen's
 *        C_RB(nu) nu + C_A(nu_r) nu_r + M_A (nu_dot_r - nu_dot) for a constant,
 *        irrotational current.
 *
 * The parameters live in each body's user data (model->body_user), written by
 * lfmujoco.scene, so they travel with every copy of the model (mujoco.batch copies
 * it) and another model in the process is never touched: a body is handled only if
 * its first user value is LFM_HYDRO_MAGIC. Layout: see the LFM_* indices below,
 * mirrored in lfmujoco/hydro.py.
 *
 * Waves (lfmujoco.waves: linear Airy theory, as in DNV-RP-C205 Sec. 3.2, the section not checked
 * here against the text): where d->userdata holds a
 * wave block (below), the water's velocity u_w and local acceleration a_w = du_w/dt at each
 * hydrodynamic body's centre of mass (d->xipos, at d->time) join the current, so that
 *
 *   nu_c = R' (current_b + u_w)              the damping, C_A and Munk terms see the waves
 *   f   += (rho V + A_i) (R' a_w)_i          Froude-Krylov plus added mass: the inertia term
 *                                            of Morison et al. (1950), on the three axes
 *
 * with rho V = buoyancy / g, A_i the whole translational added mass (the folded part is
 * inertia MuJoCo gives the body's own acceleration, not the water's: Fossen 2011 Sec. 10.3,
 * M_A nu_dot_r with nu_dot_c = R' a_w - omega x nu_c). The field is taken as uniform over the
 * body: no moment from the waves at first order, and no second-order drift.
 *
 * Each hydrodynamic body must share the frame of the free joint at its tree root
 * (the body itself, or its parent with zero offset): lfmujoco.hydro checks this
 * before installing the callback. Then the free joint's qvel holds the world linear
 * velocity of the body origin and the body-frame angular velocity, and its qfrc takes
 * the world force and the body-frame moment.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <mujoco/mujoco.h>

#define LFM_HYDRO_MAGIC 7151.0
/* d->userdata = [LFM_CURRENT_MAGIC, then body b's world current at 1 + 3 b], when the model
   has room for it (lfmujoco.scene.current_userdata_size) and its first value is the magic:
   a current per body (a depth profile, lfmujoco.sea); otherwise every body sees opt.wind. */
#define LFM_CURRENT_MAGIC 7152.0
/* The wave block: at d->userdata + 1 + 3 nbody (after the per-body currents' room, used or not),
   [LFM_WAVE_MAGIC, n, water_depth h (m, still surface to seabed), surface_z (m, world z of the
   still surface)], then n rows (a m, omega rad/s, k rad/m, cos b, sin b, phase rad): component j
   has theta_j = k_j (x cos b_j + y sin b_j) - omega_j t + phase_j and, with zeta = z - surface_z,
     u = sum omega a F_c cos(theta) (cos b, sin b),   w = sum omega a F_s sin(theta),
     F_c = cosh(k (zeta + h)) / sinh(k h),           F_s = sinh(k (zeta + h)) / sinh(k h)
   (lfmujoco.waves; linear theory as in DNV-RP-C205 Sec. 3.2, not checked here against the text). Room:
   lfmujoco.scene.wave_userdata_size; writer: lfmujoco.sim.Simulation.set_waves. A block whose n
   does not fit the room poisons the forces with NaN (the step's bad-acceleration warning then
   stops the run) rather than reading past it or running without its waves. */
#define LFM_WAVE_MAGIC 7153.0
enum { LFM_WAVE_HEADER = 4, LFM_WAVE_COLUMNS = 6 };
enum { LFM_WA = 0, LFM_WOMEGA = 1, LFM_WK = 2, LFM_WCOS = 3, LFM_WSIN = 4, LFM_WPHASE = 5 };
enum {
  LFM_MAGIC = 0,        /* LFM_HYDRO_MAGIC */
  LFM_DRY_MASS = 1,     /* kg, the mass gravity acts on */
  LFM_BUOYANCY = 2,     /* N, rho g V */
  LFM_COB = 3,          /* 3, m, centre of buoyancy, body frame */
  LFM_DL = 6,           /* 6, N s/m and N m s/rad */
  LFM_DQ = 12,          /* 6, N s^2/m^2 and N m s^2/rad^2 */
  LFM_MA = 18,          /* 3, kg: translational added mass A_u, A_v, A_w */
  LFM_A0 = 21,          /* kg: the part of it folded into the body mass */
  LFM_CORIOLIS = 22,    /* 0: paper (no C_A), 1: full */
  LFM_NUSER = 23        /* nuser_body needed */
};

static void cross(const mjtNum a[3], const mjtNum b[3], mjtNum out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* out = R' v for a row-major 3x3 R (body -> world) */
static void to_body(const mjtNum* R, const mjtNum v[3], mjtNum out[3]) {
  for (int i = 0; i < 3; i++) out[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
}

/* out = R v */
static void to_world(const mjtNum* R, const mjtNum v[3], mjtNum out[3]) {
  for (int i = 0; i < 3; i++) out[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

/* The linear-wave velocity uw[3 i] and local acceleration aw[3 i] (world, m/s and m/s^2) at the
   points p[3 i], i < np, at time t, from n rows of the wave table. The depth factors are written
   without overflow for any k h (cosh and sinh divided through by e^{k h}):
     F_c = (e^{k zeta} + e^{-k (zeta + 2 h)}) / (1 - e^{-2 k h}),  F_s the same with a minus,
   every exponent <= 0 at and below the surface and above the seabed; 1 - e^{-2 k h} as
   -expm1(-2 k h), exact in shallow water too. */
static void wave_kinematics(const mjtNum* rows, int n, mjtNum h, mjtNum zs, const mjtNum* p, int np, mjtNum t,
                            mjtNum* uw, mjtNum* aw) {
  for (int i = 0; i < 3 * np; i++) uw[i] = aw[i] = 0.0;
  for (int j = 0; j < n; j++) {
    const mjtNum* r = rows + (size_t)j * LFM_WAVE_COLUMNS;
    const mjtNum k = r[LFM_WK], om = r[LFM_WOMEGA], cb = r[LFM_WCOS], sb = r[LFM_WSIN];
    const mjtNum oa = om * r[LFM_WA], oa2 = oa * om;
    const mjtNum den = 1.0 / -expm1(-2.0 * k * h);
    const mjtNum phase = r[LFM_WPHASE], omt = om * t;
    for (int i = 0; i < np; i++) {
      const mjtNum* x = p + 3 * i;
      const mjtNum zeta = x[2] - zs;
      const mjtNum e1 = exp(k * zeta), e2 = exp(-k * (zeta + 2.0 * h));
      const mjtNum fc = (e1 + e2) * den, fs = (e1 - e2) * den;
      const mjtNum theta = k * (x[0] * cb + x[1] * sb) - omt + phase;
      const mjtNum ct = cos(theta), st = sin(theta);
      const mjtNum uh = oa * fc * ct, ah = oa2 * fc * st;
      uw[3 * i] += uh * cb;
      uw[3 * i + 1] += uh * sb;
      uw[3 * i + 2] += oa * fs * st;
      aw[3 * i] += ah * cb;
      aw[3 * i + 1] += ah * sb;
      aw[3 * i + 2] -= oa2 * fs * ct;
    }
  }
}

/* The wave block of d (its rows, n, h, surface z) if its magic is set: 1; none: 0; a block
   whose n does not fit the room: -1. */
static int wave_block(const mjModel* m, const mjData* d, const mjtNum** rows, int* n, mjtNum* h, mjtNum* zs) {
  const int off = 1 + 3 * m->nbody;
  if (m->nuserdata < off + LFM_WAVE_HEADER || d->userdata[off] != LFM_WAVE_MAGIC) return 0;
  const mjtNum nn = d->userdata[off + 1];
  const mjtNum room = (mjtNum)(m->nuserdata - off - LFM_WAVE_HEADER) / LFM_WAVE_COLUMNS;
  if (!(nn >= 0 && nn <= room && nn == floor(nn))) return -1;
  *n = (int)nn;
  *h = d->userdata[off + 2];
  *zs = d->userdata[off + 3];
  *rows = d->userdata + off + LFM_WAVE_HEADER;
  return 1;
}

/* Body b's hydrodynamic and hydrostatic force, added to d->qfrc_passive; uw, aw: the waves'
   velocity and acceleration (world) at its COM, or NULL without waves. */
static void body_force(const mjModel* m, mjData* d, int b, int per_body, mjtNum g, const mjtNum* uw,
                       const mjtNum* aw) {
  const mjtNum* u = m->body_user + (size_t)b * m->nuser_body;
  const int dof = m->jnt_dofadr[m->body_jntadr[m->body_rootid[b]]];
  const mjtNum* R = d->xmat + 9 * b;
  const mjtNum* qvel = d->qvel + dof;
  const mjtNum* qacc = d->qacc_warmstart + dof; /* last step's acceleration */

  mjtNum v[3], w[3], c[3], vr[3], nur[6];
  to_body(R, qvel, v);                 /* v = R' v_world */
  for (int i = 0; i < 3; i++) w[i] = qvel[3 + i];
  const mjtNum* cw = per_body ? d->userdata + 1 + 3 * b : m->opt.wind;  /* current, world */
  mjtNum water[3];
  if (uw != NULL) {                    /* the current plus the waves' orbital velocity */
    for (int i = 0; i < 3; i++) water[i] = cw[i] + uw[i];
    cw = water;
  }
  to_body(R, cw, c);                   /* current, body frame */
  for (int i = 0; i < 3; i++) {
    vr[i] = v[i] - c[i];               /* nu_r = nu - nu_c (paper Sec. 7.2) */
    nur[i] = vr[i];
    nur[3 + i] = w[i];                 /* irrotational current */
  }

  mjtNum f[3], t[3];
  for (int i = 0; i < 3; i++) {        /* -(D_L + D_Q |nu_r|) nu_r, eq. (9)-(10) */
    f[i] = -(u[LFM_DL + i] + u[LFM_DQ + i] * fabs(nur[i])) * nur[i];
    t[i] = -(u[LFM_DL + 3 + i] + u[LFM_DQ + 3 + i] * fabs(nur[3 + i])) * nur[3 + i];
  }

  /* added-mass remainder: -dA nu_dot, nu_dot = R' a - omega x v */
  mjtNum a[3], wxv[3], dA[3];
  to_body(R, qacc, a);
  cross(w, v, wxv);
  for (int i = 0; i < 3; i++) {
    dA[i] = u[LFM_MA + i] - u[LFM_A0];
    f[i] -= dA[i] * (a[i] - wxv[i]);
  }

  if (u[LFM_CORIOLIS] != 0) {
    mjtNum dAvr[3], Avr[3], wxc[3], tmp[3];
    for (int i = 0; i < 3; i++) {
      dAvr[i] = dA[i] * vr[i];
      Avr[i] = u[LFM_MA + i] * vr[i];
    }
    cross(w, dAvr, tmp);               /* omega x (dA v_r) */
    cross(w, c, wxc);                  /* omega x c */
    for (int i = 0; i < 3; i++) f[i] -= tmp[i] + dA[i] * wxc[i];
    cross(vr, Avr, tmp);               /* Munk moment v_r x (A v_r) */
    for (int i = 0; i < 3; i++) t[i] -= tmp[i];
  }

  /* hydrostatics g(eta): buoyancy at the COB; the weight MuJoCo puts on the
     folded added mass pushed back up at the COM */
  mjtNum up[3], fb[3], ff[3], arm[3];
  for (int i = 0; i < 3; i++) up[i] = g > 0 ? -m->opt.gravity[i] / g : 0.0;
  to_body(R, up, fb);
  mjtNum fold = (m->body_mass[b] - u[LFM_DRY_MASS]) * g;
  for (int i = 0; i < 3; i++) {
    ff[i] = fold * fb[i];
    fb[i] *= u[LFM_BUOYANCY];
  }
  cross(u + LFM_COB, fb, arm);
  for (int i = 0; i < 3; i++) t[i] += arm[i];
  cross(m->body_ipos + 3 * b, ff, arm);
  for (int i = 0; i < 3; i++) {
    t[i] += arm[i];
    f[i] += fb[i] + ff[i];
  }

  if (uw != NULL) {                    /* the accelerating water: Froude-Krylov plus added mass */
    mjtNum ab[3];
    to_body(R, aw, ab);
    const mjtNum rho_v = g > 0 ? u[LFM_BUOYANCY] / g : 0.0;
    for (int i = 0; i < 3; i++) f[i] += (rho_v + u[LFM_MA + i]) * ab[i];
  }

  mjtNum fw[3];
  to_world(R, f, fw);                  /* free joint: world force, body moment */
  for (int i = 0; i < 3; i++) {
    d->qfrc_passive[dof + i] += fw[i];
    d->qfrc_passive[dof + 3 + i] += t[i];
  }
}

static int is_hydro(const mjModel* m, int b) {
  return m->body_user[(size_t)b * m->nuser_body + LFM_MAGIC] == LFM_HYDRO_MAGIC;
}

/* hydrodynamic bodies whose waves are evaluated together (stack arrays: no MuJoCo call) */
#define LFM_CHUNK 16

void lfmujoco_passive(const mjModel* m, mjData* d) {
  if (m->nuser_body < LFM_NUSER) return;
  const int per_body = m->nuserdata >= 1 + 3 * m->nbody && d->userdata[0] == LFM_CURRENT_MAGIC;
  mjtNum g = sqrt(m->opt.gravity[0] * m->opt.gravity[0] + m->opt.gravity[1] * m->opt.gravity[1] +
                  m->opt.gravity[2] * m->opt.gravity[2]);
  const mjtNum* rows = NULL;
  int nw = 0;
  mjtNum h = 0, zs = 0;
  const int block = wave_block(m, d, &rows, &nw, &h, &zs);
  if (block == 0) {                      /* no waves: the forces as before them, bit for bit */
    for (int b = 1; b < m->nbody; b++)
      if (is_hydro(m, b)) body_force(m, d, b, per_body, g, NULL, NULL);
    return;
  }
  /* the waves at the hydrodynamic bodies' COMs, a chunk at a time: each component's depth
     denominator once per chunk, not once per body */
  int ids[LFM_CHUNK];
  mjtNum p[3 * LFM_CHUNK], uw[3 * LFM_CHUNK], aw[3 * LFM_CHUNK];
  int b = 1;
  while (b < m->nbody) {
    int n = 0;
    for (; b < m->nbody && n < LFM_CHUNK; b++)
      if (is_hydro(m, b)) {
        ids[n] = b;
        for (int c = 0; c < 3; c++) p[3 * n + c] = d->xipos[3 * b + c];
        n++;
      }
    if (n == 0) break;
    if (block > 0) {
      wave_kinematics(rows, nw, h, zs, p, n, d->time, uw, aw);
    } else {
      for (int i = 0; i < 3 * n; i++) uw[i] = aw[i] = NAN;
    }
    for (int i = 0; i < n; i++) body_force(m, d, ids[i], per_body, g, uw + 3 * i, aw + 3 * i);
  }
}

/* The mjVERSION_HEADER this file was compiled against: the struct layout it reads. */
int lfmujoco_header_version(void) { return mjVERSION_HEADER; }

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_hydro",
    "lfmujoco's passive-force callback in C; loaded through ctypes by lfmujoco.hydro.", -1, NULL,
};

PyMODINIT_FUNC PyInit__hydro(void) { return PyModule_Create(&module); }
