// The sloshing-impact wall force as a MuJoCo engine plugin with the passive capability.
//
// It restates, in C, the law that sloshval/wall.py writes once (paper eqs. 2-3), and the
// excitation field of sloshval/mujoco_passive.py; a test holds the two to machine precision.
//
// The wall law and the wall angle come from the model's own <custom> section, as for the
// Python callback: numeric `sloshval_wall` = (b, n, theta0, d, p) and text `sloshval_theta`
// = "joint:coef ..." (theta = sum coef * q_joint). Per joint the plugin adds
//     qfrc_passive[dof] -= coef * (b x^(2n-1) + d x^(2p) dtheta),   x = theta / theta0.
// The plugin's config carries the excitation, a force per unit mass on every body,
//     qfrc_passive += M_total * J_subtreecom(world)^T * (F_x, 0, F_y)    (x lateral, z up),
// with F_x = fx_scale f_x(t_bar), F_y = fy_scale f_y(t_bar), t_bar = tscale * d->time (each RK4
// stage's time) and f of kind `none`, `harmonic` (amp cos|sin(omega t_bar + phase)) or
// `sawtooth` (amp tau(t_bar / a), the paper's saw-tooth sine) on axis `x` or `y`.
//
// Built by setup.py as the extension module sloshval._native; importing it (after mujoco)
// runs the registration below.

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define SV_MAXJ 8

enum { EXC_NONE = 0, EXC_HARMONIC = 1, EXC_SAWTOOTH = 2 };

typedef struct {
  const mjModel* model;  // the model this was parsed from: an mjData may be stepped with
                         // another model of the same size (mujoco.rollout does), so re-parse
  int njoint;
  int qadr[SV_MAXJ];
  int dadr[SV_MAXJ];
  double coef[SV_MAXJ];
  double b, theta0, d;
  double nexp;   // 2n - 1
  double pexp;   // 2p
  int kind;
  int axis_y;    // 0: f_x, 1: f_y
  int wave_sin;  // harmonic: 0 cos, 1 sin
  double amp, omega, phase, a;
  double tscale, fx_scale, fy_scale;
} SvWall;

static const char* sv_attributes[] = {
  "tscale", "fx_scale", "fy_scale", "exc_kind", "exc_axis", "exc_wave",
  "exc_amp", "exc_omega", "exc_phase", "exc_a",
};

static double sv_num(const mjModel* m, int instance, const char* key, double dflt, int* ok) {
  const char* s = mj_getPluginConfig(m, instance, key);
  if (!s || !s[0]) return dflt;
  char* end = NULL;
  double v = strtod(s, &end);
  if (end == s) {
    mju_warning("sloshval.wall: config `%s` is not a number: '%s'", key, s);
    *ok = 0;
  }
  return v;
}

static const char* sv_str(const mjModel* m, int instance, const char* key, const char* dflt) {
  const char* s = mj_getPluginConfig(m, instance, key);
  return (s && s[0]) ? s : dflt;
}

static int sv_parse(const mjModel* m, int instance, SvWall* w) {
  memset(w, 0, sizeof(*w));
  w->model = m;
  int num = mj_name2id(m, mjOBJ_NUMERIC, "sloshval_wall");
  if (num < 0 || m->numeric_size[num] != 5) {
    mju_warning("sloshval.wall: the model must declare custom numeric `sloshval_wall` = (b, n, theta0, d, p)");
    return -1;
  }
  const mjtNum* law = m->numeric_data + m->numeric_adr[num];
  w->b = law[0];
  w->nexp = (double)(2 * (int)lround(law[1]) - 1);
  w->theta0 = law[2];
  w->d = law[3];
  w->pexp = (double)(2 * (int)lround(law[4]));

  int txt = mj_name2id(m, mjOBJ_TEXT, "sloshval_theta");
  if (txt < 0) {
    mju_warning("sloshval.wall: the model must declare custom text `sloshval_theta`");
    return -1;
  }
  char buf[512];
  snprintf(buf, sizeof(buf), "%s", m->text_data + m->text_adr[txt]);
  char* save = NULL;
  for (char* tok = strtok_r(buf, " \t\n", &save); tok; tok = strtok_r(NULL, " \t\n", &save)) {
    char* colon = strchr(tok, ':');
    if (!colon || w->njoint >= SV_MAXJ) {
      mju_warning("sloshval.wall: bad `sloshval_theta` entry '%s'", tok);
      return -1;
    }
    *colon = '\0';
    int j = mj_name2id(m, mjOBJ_JOINT, tok);
    if (j < 0) {
      mju_warning("sloshval.wall: `sloshval_theta` names joint '%s', which the model does not have", tok);
      return -1;
    }
    w->qadr[w->njoint] = m->jnt_qposadr[j];
    w->dadr[w->njoint] = m->jnt_dofadr[j];
    w->coef[w->njoint] = strtod(colon + 1, NULL);
    w->njoint++;
  }

  int ok = 1;
  w->tscale = sv_num(m, instance, "tscale", 1.0, &ok);
  w->fx_scale = sv_num(m, instance, "fx_scale", 0.0, &ok);
  w->fy_scale = sv_num(m, instance, "fy_scale", 0.0, &ok);
  const char* kind = sv_str(m, instance, "exc_kind", "none");
  if (!strcmp(kind, "none")) {
    w->kind = EXC_NONE;
  } else if (!strcmp(kind, "harmonic")) {
    w->kind = EXC_HARMONIC;
  } else if (!strcmp(kind, "sawtooth")) {
    w->kind = EXC_SAWTOOTH;
  } else {
    mju_warning("sloshval.wall: exc_kind must be none, harmonic or sawtooth, got '%s'", kind);
    return -1;
  }
  const char* axis = sv_str(m, instance, "exc_axis", "x");
  if (strcmp(axis, "x") && strcmp(axis, "y")) {
    mju_warning("sloshval.wall: exc_axis must be x or y, got '%s'", axis);
    return -1;
  }
  w->axis_y = !strcmp(axis, "y");
  w->wave_sin = !strcmp(sv_str(m, instance, "exc_wave", "cos"), "sin");
  w->amp = sv_num(m, instance, "exc_amp", 0.0, &ok);
  w->omega = sv_num(m, instance, "exc_omega", 0.0, &ok);
  w->phase = sv_num(m, instance, "exc_phase", 0.0, &ok);
  w->a = sv_num(m, instance, "exc_a", 1.0, &ok);
  return ok ? 0 : -1;
}

static int sv_nstate(const mjModel* m, int instance) {
  return 0;
}

static int sv_init(const mjModel* m, mjData* d, int instance) {
  SvWall* w = (SvWall*)malloc(sizeof(SvWall));
  if (!w) return -1;
  if (sv_parse(m, instance, w) != 0) {
    free(w);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)w;
  return 0;
}

static void sv_destroy(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void sv_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  SvWall* w = (SvWall*)malloc(sizeof(SvWall));
  if (!w) mju_error("sloshval.wall: out of memory");
  memcpy(w, (const void*)src->plugin_data[instance], sizeof(SvWall));
  dest->plugin_data[instance] = (uintptr_t)w;
}

static void sv_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
}

// the paper's saw-tooth sine: period 4, tau(s) = s on [-1, 1] (as sloshval.excitation.Sawtooth)
static double sv_tau(double xi) {
  double r = xi - 4.0 * nearbyint(xi / 4.0);  // round half to even, as Python's round()
  return r > 1.0 ? 2.0 - r : (r < -1.0 ? -2.0 - r : r);
}

static void sv_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  SvWall* w = (SvWall*)d->plugin_data[instance];
  if (!w) return;
  if (w->model != m && sv_parse(m, instance, w) != 0) {
    mju_error("sloshval.wall: the model stepped with this mjData does not declare the wall law");
  }
  double theta = 0.0, dtheta = 0.0;
  for (int j = 0; j < w->njoint; j++) {
    theta += w->coef[j] * d->qpos[w->qadr[j]];
    dtheta += w->coef[j] * d->qvel[w->dadr[j]];
  }
  double x = theta / w->theta0;
  double force = w->b * pow(x, w->nexp);
  double damp = w->d == 0.0 ? 0.0 * theta : w->d * pow(x, w->pexp) * dtheta;
  force = force + damp;
  for (int j = 0; j < w->njoint; j++) {
    d->qfrc_passive[w->dadr[j]] -= w->coef[j] * force;
  }

  if (w->kind == EXC_NONE) return;
  double tb = d->time * w->tscale;
  double f;
  if (w->kind == EXC_HARMONIC) {
    f = w->amp * (w->wave_sin ? sin(w->omega * tb + w->phase) : cos(w->omega * tb + w->phase));
  } else {
    f = w->amp * sv_tau(tb / w->a);
  }
  double fx = w->axis_y ? 0.0 : w->fx_scale * f;
  double fy = w->axis_y ? w->fy_scale * f : 0.0;
  if (fx == 0.0 && fy == 0.0) return;
  int nv = m->nv;
  mj_markStack(d);
  mjtNum* jacp = mj_stackAllocNum(d, 3 * nv);
  mj_jacSubtreeCom(m, d, jacp, 0);
  double mtotal = m->body_subtreemass[0];
  for (int i = 0; i < nv; i++) {
    d->qfrc_passive[i] += mtotal * (jacp[i] * fx + jacp[2 * nv + i] * fy);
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

// ---- a trivial Python extension module: importing sloshval._native loads this library,
// and loading it runs the registration above.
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
