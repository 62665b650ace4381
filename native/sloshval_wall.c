// The sloshing-impact wall force as a MuJoCo engine plugin with the passive capability.
//
// It restates, in C, the law that sloshval/model/wall.py writes once (paper eqs. 2-3), and the
// excitation field of sloshval/engines/mujoco/passive.py; tests hold the two to the last bit,
// force by force and trajectory by trajectory.
//
// The wall law and the wall angle come from the model's own <custom> section, as for the
// Python callback: numeric `sloshval_wall` = (b, n, theta0, d, p) and text `sloshval_theta`
// = "joint:coef ..." (theta = sum coef * q_joint). Per joint the plugin adds
//     qfrc_passive[dof] -= coef * (b x^(2n-1) + d x^(2p) dtheta),   x = theta / theta0.
// The excitation, a force per unit mass on every body, is
//     qfrc_passive += M_total * J_subtreecom(world)^T * (F_x, 0, F_y)    (x lateral, z up),
// with F_x = fx_scale f_x(t_bar), F_y = fy_scale f_y(t_bar), t_bar = tscale * d->time (each RK4
// stage's time). The scales are the plugin's config; (f_x, f_y) is the program in the custom
// numeric `sloshval_excitation` (written by sloshval.engines.mujoco.passive.native_config):
//     [is_sum, nterm, then per term: kind, axis, npar, par_1 .. par_npar]
// kind 0 none, 1 harmonic (amp, omega, phase), 2 sawtooth (amp, a), 3 chirp (amp, omega_start,
// omega_end, duration, t_start, phase), 4 pulse (amp, duration, t_start, lane_change, gap),
// 5 random (amp per cosine, count, omegas[count], phases[count]), 6 table (count, t[count],
// fx[count], fy[count]); axis 0 x, 1 y (a table carries both). Each formula is the one of the
// excitation's scalar `force` in sloshval/inputs/excitation/, operation for operation (the build
// turns floating-point contraction off), and a sum adds its terms from 0.0 in order, as `Sum`.
//
// Numbers in text (the wall-angle weights, the config) are read by one strict grammar, that of
// sloshval.engines.mujoco.model.parse_number:
//     [+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?, finite.
// n and p must be integers within [1, 2^30] and [0, 2^30]: 2n - 1 and 2p are then exact
// in mjtNum and in a 32-bit int. Anything else is refused with a warning (the model does not load).
//
// Built by setup.py as the extension module sloshval.engines.mujoco._native; importing it
// (after mujoco) runs the registration below.

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define SV_MAXJ 8
#define SV_NMAX 1073741824.0  // 2^30
#define SV_PMAX 1073741824.0

enum { EXC_NONE = 0, EXC_HARMONIC = 1, EXC_SAWTOOTH = 2, EXC_CHIRP = 3, EXC_PULSE = 4, EXC_RANDOM = 5,
       EXC_TABLE = 6 };
static const int sv_npar_fixed[] = {0, 3, 2, 6, 5, -1, -1};

typedef struct {
  int kind;
  int axis_y;
  const mjtNum* par;  // into the model's numeric data
  int npar;
  int count;          // random: cosines; table: rows
} SvTerm;

typedef struct {
  const mjModel* model;  // the model this was parsed from: an mjData may be stepped with
                         // another model of the same size (mujoco.rollout does), so re-parse
  int njoint;
  int qadr[SV_MAXJ];
  int dadr[SV_MAXJ];
  mjtNum coef[SV_MAXJ];
  mjtNum b, theta0, d;
  mjtNum nexp;   // 2n - 1
  mjtNum pexp;   // 2p
  mjtNum tscale, fx_scale, fy_scale;
  int is_sum;
  int nterm;
  SvTerm* term;  // owned
  int maxterm;
} SvWall;

static const char* sv_attributes[] = {"tscale", "fx_scale", "fy_scale"};

// The strict number grammar (see the header); returns 0 and sets *out, or -1.
static int sv_parse_number(const char* s, mjtNum* out) {
  const char* p = s;
  if (*p == '+' || *p == '-') p++;
  int digits = 0;
  while (*p >= '0' && *p <= '9') { p++; digits++; }
  if (*p == '.') {
    p++;
    while (*p >= '0' && *p <= '9') { p++; digits++; }
  }
  if (!digits) return -1;
  if (*p == 'e' || *p == 'E') {
    p++;
    if (*p == '+' || *p == '-') p++;
    int edigits = 0;
    while (*p >= '0' && *p <= '9') { p++; edigits++; }
    if (!edigits) return -1;
  }
  if (*p != '\0') return -1;
  char* end = NULL;
  double v = strtod(s, &end);
  if (end != p || !isfinite(v)) return -1;
  *out = (mjtNum)v;
  return 0;
}

static int sv_num(const mjModel* m, int instance, const char* key, mjtNum dflt, mjtNum* out) {
  const char* s = mj_getPluginConfig(m, instance, key);
  if (!s || !s[0]) {
    *out = dflt;
    return 0;
  }
  if (sv_parse_number(s, out) != 0) {
    size_t len = strlen(s);
    mju_warning("sloshval.wall: config `%s` must be a finite decimal number, got '%.40s'%s", key, s,
                len > 40 ? "..." : "");
    return -1;
  }
  return 0;
}

static int sv_whole(mjtNum v, mjtNum lo, mjtNum hi) {
  return isfinite(v) && v == floor(v) && v >= lo && v <= hi;
}

static int sv_parse_excitation(const mjModel* m, SvWall* w) {
  w->is_sum = 0;
  w->nterm = 0;
  int num = mj_name2id(m, mjOBJ_NUMERIC, "sloshval_excitation");
  if (num < 0) return 0;  // no excitation
  const mjtNum* prog = m->numeric_data + m->numeric_adr[num];
  int size = m->numeric_size[num];
  if (size < 2 || !sv_whole(prog[0], 0, 1) || !sv_whole(prog[1], 0, 1e6)) {
    mju_warning("sloshval.wall: custom numeric `sloshval_excitation` must start with (is_sum, nterm)");
    return -1;
  }
  int nterm = (int)prog[1];
  if (nterm > w->maxterm) {
    SvTerm* t = (SvTerm*)realloc(w->term, sizeof(SvTerm) * nterm);
    if (!t) {
      mju_warning("sloshval.wall: out of memory for %d excitation terms", nterm);
      return -1;
    }
    w->term = t;
    w->maxterm = nterm;
  }
  int pos = 2;
  for (int i = 0; i < nterm; i++) {
    if (pos + 3 > size || !sv_whole(prog[pos], 0, EXC_TABLE) || !sv_whole(prog[pos + 1], 0, 1) ||
        !sv_whole(prog[pos + 2], 0, (mjtNum)(size - pos - 3))) {
      mju_warning("sloshval.wall: `sloshval_excitation` term %d has a bad header", i);
      return -1;
    }
    SvTerm* t = &w->term[i];
    t->kind = (int)prog[pos];
    t->axis_y = (int)prog[pos + 1];
    t->npar = (int)prog[pos + 2];
    t->par = prog + pos + 3;
    t->count = 0;
    int want = sv_npar_fixed[t->kind];
    if (t->kind == EXC_RANDOM || t->kind == EXC_TABLE) {
      int per = t->kind == EXC_RANDOM ? 2 : 3;
      int head = t->kind == EXC_RANDOM ? 2 : 1;
      mjtNum cnt = t->npar > head - 1 ? t->par[head - 1] : -1;
      if (!sv_whole(cnt, t->kind == EXC_TABLE ? 2 : 1, 1e9)) {
        mju_warning("sloshval.wall: `sloshval_excitation` term %d has a bad count", i);
        return -1;
      }
      t->count = (int)cnt;
      want = head + per * t->count;
    }
    if (t->npar != want) {
      mju_warning("sloshval.wall: `sloshval_excitation` term %d (kind %d) needs %d numbers, got %d", i, t->kind,
                  want, t->npar);
      return -1;
    }
    pos += 3 + t->npar;
  }
  if (pos != size) {
    mju_warning("sloshval.wall: `sloshval_excitation` has %d numbers after its last term", size - pos);
    return -1;
  }
  w->is_sum = (int)prog[0];
  w->nterm = nterm;
  return 0;
}

static int sv_parse(const mjModel* m, int instance, SvWall* w) {
  w->model = m;
  w->njoint = 0;
  int num = mj_name2id(m, mjOBJ_NUMERIC, "sloshval_wall");
  if (num < 0 || m->numeric_size[num] != 5) {
    mju_warning("sloshval.wall: the model must declare custom numeric `sloshval_wall` = (b, n, theta0, d, p)");
    return -1;
  }
  const mjtNum* law = m->numeric_data + m->numeric_adr[num];
  if (!sv_whole(law[1], 1, SV_NMAX) || !sv_whole(law[4], 0, SV_PMAX)) {
    mju_warning("sloshval.wall: n must be an integer in [1, 2^30] and p one in [0, 2^30], got n=%.17g, p=%.17g",
                law[1], law[4]);
    return -1;
  }
  if (!isfinite(law[0]) || !isfinite(law[2]) || !(law[2] > 0) || !isfinite(law[3])) {
    mju_warning("sloshval.wall: b, theta0, d must be finite and theta0 > 0, got b=%.17g, theta0=%.17g, d=%.17g",
                law[0], law[2], law[3]);
    return -1;
  }
  w->b = law[0];
  w->nexp = 2 * law[1] - 1;
  w->theta0 = law[2];
  w->d = law[3];
  w->pexp = 2 * law[4];

  int txt = mj_name2id(m, mjOBJ_TEXT, "sloshval_theta");
  if (txt < 0) {
    mju_warning("sloshval.wall: the model must declare custom text `sloshval_theta`");
    return -1;
  }
  const char* src = m->text_data + m->text_adr[txt];
  size_t len = strlen(src);
  char* buf = (char*)malloc(len + 1);  // the whole text: nothing is cut off
  if (!buf) {
    mju_warning("sloshval.wall: out of memory reading `sloshval_theta`");
    return -1;
  }
  memcpy(buf, src, len + 1);
  int status = 0;
  char* save = NULL;
  for (char* tok = strtok_r(buf, " \t\n\r\v\f", &save); tok; tok = strtok_r(NULL, " \t\n\r\v\f", &save)) {
    if (w->njoint >= SV_MAXJ) {
      mju_warning("sloshval.wall: `sloshval_theta` names more than %d joints", SV_MAXJ);
      status = -1;
      break;
    }
    char* colon = strchr(tok, ':');
    if (!colon) {
      mju_warning("sloshval.wall: `sloshval_theta` entry '%.40s' must read joint:weight", tok);
      status = -1;
      break;
    }
    *colon = '\0';
    int j = mj_name2id(m, mjOBJ_JOINT, tok);
    if (j < 0) {
      mju_warning("sloshval.wall: `sloshval_theta` names joint '%.40s', which the model does not have", tok);
      status = -1;
      break;
    }
    mjtNum c;
    if (sv_parse_number(colon + 1, &c) != 0) {
      mju_warning("sloshval.wall: `sloshval_theta` weight of joint '%.40s' must be a finite decimal number, "
                  "got '%.40s'", tok, colon + 1);
      status = -1;
      break;
    }
    w->qadr[w->njoint] = m->jnt_qposadr[j];
    w->dadr[w->njoint] = m->jnt_dofadr[j];
    w->coef[w->njoint] = c;
    w->njoint++;
  }
  free(buf);
  if (status != 0) return -1;
  if (w->njoint == 0) {
    mju_warning("sloshval.wall: `sloshval_theta` names no joint");
    return -1;
  }
  if (sv_num(m, instance, "tscale", 1.0, &w->tscale) != 0 || sv_num(m, instance, "fx_scale", 0.0, &w->fx_scale) != 0
      || sv_num(m, instance, "fy_scale", 0.0, &w->fy_scale) != 0) {
    return -1;
  }
  return sv_parse_excitation(m, w);
}

static int sv_nstate(const mjModel* m, int instance) {
  return 0;
}

static int sv_init(const mjModel* m, mjData* d, int instance) {
  SvWall* w = (SvWall*)calloc(1, sizeof(SvWall));
  if (!w) return -1;
  if (sv_parse(m, instance, w) != 0) {
    free(w->term);
    free(w);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)w;
  return 0;
}

static void sv_destroy(mjData* d, int instance) {
  SvWall* w = (SvWall*)d->plugin_data[instance];
  if (w) free(w->term);
  free(w);
  d->plugin_data[instance] = 0;
}

static void sv_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  const SvWall* from = (const SvWall*)src->plugin_data[instance];
  SvWall* w = (SvWall*)malloc(sizeof(SvWall));
  if (!w) mju_error("sloshval.wall: out of memory");
  memcpy(w, from, sizeof(SvWall));
  w->term = NULL;
  w->maxterm = 0;
  if (from->nterm > 0) {
    w->term = (SvTerm*)malloc(sizeof(SvTerm) * from->nterm);
    if (!w->term) mju_error("sloshval.wall: out of memory");
    memcpy(w->term, from->term, sizeof(SvTerm) * from->nterm);
    w->maxterm = from->nterm;
  }
  dest->plugin_data[instance] = (uintptr_t)w;
}

static void sv_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
}

// the paper's saw-tooth sine: period 4, tau(s) = s on [-1, 1]
// (as sloshval.inputs.excitation.analytic.Sawtooth)
static mjtNum sv_tau(mjtNum xi) {
  mjtNum r = xi - 4.0 * nearbyint(xi / 4.0);  // round half to even, as Python's round()
  return r > 1.0 ? 2.0 - r : (r < -1.0 ? -2.0 - r : r);
}

// numpy's pairwise summation (what np.sum does on a contiguous float64 array)
static mjtNum sv_pairwise_sum(const mjtNum* a, int n) {
  if (n < 8) {
    mjtNum res = 0.0;
    for (int i = 0; i < n; i++) res += a[i];
    return res;
  }
  if (n <= 128) {
    mjtNum r[8];
    for (int j = 0; j < 8; j++) r[j] = a[j];
    int i;
    for (i = 8; i < n - (n % 8); i += 8) {
      for (int j = 0; j < 8; j++) r[j] += a[i + j];
    }
    mjtNum res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; i++) res += a[i];
    return res;
  }
  int n2 = n / 2;
  n2 -= n2 % 8;
  return sv_pairwise_sum(a, n2) + sv_pairwise_sum(a + n2, n - n2);
}

// the first index k with t < ts[k] (Python's bisect.bisect_right)
static int sv_bisect_right(const mjtNum* ts, int n, mjtNum t) {
  int lo = 0, hi = n;
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (t < ts[mid]) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

static mjtNum sv_bump4(mjtNum s) {
  return pow(sin(M_PI * s), 4.0);
}

// (f_x, f_y) of one term at t_bar, as the excitation's `force`
static void sv_term_force(const SvTerm* t, mjtNum tb, mjtNum* mark, mjtNum* fx, mjtNum* fy) {
  const mjtNum* q = t->par;
  mjtNum v;
  switch (t->kind) {
    case EXC_HARMONIC:
      v = q[0] * cos(q[1] * tb + q[2]);
      break;
    case EXC_SAWTOOTH:
      v = q[0] * sv_tau(tb / q[1]);
      break;
    case EXC_CHIRP: {
      mjtNum s = tb - q[4], w0 = q[1], w1 = q[2], T = q[3], psi;
      if (s <= 0.0) psi = w0 * s;
      else if (s >= T) psi = 0.5 * (w0 + w1) * T + w1 * (s - T);
      else psi = w0 * s + 0.5 * (w1 - w0) / T * s * s;
      v = q[0] * cos(psi + q[5]);
      break;
    }
    case EXC_PULSE: {
      mjtNum s = (tb - q[2]) / q[1];
      mjtNum b = (0.0 < s && s < 1.0) ? sv_bump4(s) : 0.0;
      if (q[3] != 0.0) {
        mjtNum s2 = s - 1.0 - q[4] / q[1];
        if (0.0 < s2 && s2 < 1.0) b -= sv_bump4(s2);
      }
      v = q[0] * b;
      break;
    }
    case EXC_RANDOM: {
      int n = t->count;
      const mjtNum* om = q + 2;
      const mjtNum* ph = q + 2 + n;
      for (int i = 0; i < n; i++) mark[i] = cos(om[i] * tb + ph[i]);
      v = q[0] * sv_pairwise_sum(mark, n);
      break;
    }
    case EXC_TABLE: {
      int n = t->count;
      const mjtNum* ts = q + 1;
      const mjtNum* tx = q + 1 + n;
      const mjtNum* ty = q + 1 + 2 * n;
      int k = sv_bisect_right(ts, n, tb) - 1;
      if (k < 0) k = 0;
      if (k > n - 2) k = n - 2;
      mjtNum s = (tb - ts[k]) / (ts[k + 1] - ts[k]);
      *fx = tx[k] + s * (tx[k + 1] - tx[k]);
      *fy = ty[k] + s * (ty[k + 1] - ty[k]);
      return;
    }
    default:  // none
      *fx = 0.0;
      *fy = 0.0;
      return;
  }
  if (t->axis_y) {
    *fx = 0.0 * v;
    *fy = v;
  } else {
    *fx = v;
    *fy = 0.0 * v;
  }
}

static int sv_scratch(const SvWall* w) {
  int n = 0;
  for (int i = 0; i < w->nterm; i++) {
    if (w->term[i].kind == EXC_RANDOM && w->term[i].count > n) n = w->term[i].count;
  }
  return n;
}

static void sv_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  SvWall* w = (SvWall*)d->plugin_data[instance];
  if (!w) return;
  if (w->model != m && sv_parse(m, instance, w) != 0) {
    mju_error("sloshval.wall: the model stepped with this mjData does not declare the wall law");
  }
  mjtNum theta = 0.0, dtheta = 0.0;
  for (int j = 0; j < w->njoint; j++) {
    theta += w->coef[j] * d->qpos[w->qadr[j]];
    dtheta += w->coef[j] * d->qvel[w->dadr[j]];
  }
  mjtNum x = theta / w->theta0;
  mjtNum force = w->b * pow(x, w->nexp);
  mjtNum damp = w->d == 0.0 ? 0.0 * theta : w->d * pow(x, w->pexp) * dtheta;
  force = force + damp;
  for (int j = 0; j < w->njoint; j++) {
    d->qfrc_passive[w->dadr[j]] -= w->coef[j] * force;
  }

  if (w->nterm == 0) return;
  mjtNum tb = d->time * w->tscale;
  mj_markStack(d);
  int nscratch = sv_scratch(w);
  mjtNum* scratch = nscratch ? mj_stackAllocNum(d, nscratch) : NULL;
  mjtNum fx, fy;
  if (w->is_sum) {
    fx = 0.0;
    fy = 0.0;
    for (int i = 0; i < w->nterm; i++) {
      mjtNum a, b;
      sv_term_force(&w->term[i], tb, scratch, &a, &b);
      fx += a;
      fy += b;
    }
  } else {
    sv_term_force(&w->term[0], tb, scratch, &fx, &fy);
  }
  fx = w->fx_scale * fx;
  fy = w->fy_scale * fy;
  if (fx != 0.0 || fy != 0.0) {
    int nv = m->nv;
    mjtNum* jacp = mj_stackAllocNum(d, 3 * nv);
    mj_jacSubtreeCom(m, d, jacp, 0);
    mjtNum mtotal = m->body_subtreemass[0];
    for (int i = 0; i < nv; i++) {
      d->qfrc_passive[i] += mtotal * (jacp[i] * fx + jacp[2 * nv + i] * fy);
    }
  }
  mj_freeStack(d);
}

mjPLUGIN_LIB_INIT(sloshval_wall) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = "sloshval.wall";
  plugin.capabilityflags |= mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(sv_attributes) / sizeof(sv_attributes[0]);
  plugin.attributes = sv_attributes;
  plugin.nstate = sv_nstate;
  plugin.init = sv_init;
  plugin.destroy = sv_destroy;
  plugin.copy = sv_copy;
  plugin.reset = sv_reset;
  plugin.compute = sv_compute;
  mjp_registerPlugin(&plugin);
}

// ---- a trivial Python extension module: importing sloshval.engines.mujoco._native loads this
// library, and loading it runs the registration above.
#include <Python.h>

static struct PyModuleDef sv_module = {
  PyModuleDef_HEAD_INIT, "_native",
  "The compiled passive plugin `sloshval.wall` (registered with MuJoCo on import).", -1, NULL,
};

PyMODINIT_FUNC PyInit__native(void) {
  PyObject* mod = PyModule_Create(&sv_module);
  if (mod) PyModule_AddStringConstant(mod, "PLUGIN", "sloshval.wall");
  return mod;
}
