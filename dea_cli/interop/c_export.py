"""The controller of a case as dependency-free C99 for a real-time target: the observer of
Proposition 3 (with its velocity estimator), the EERLSMC of eqs. (5)-(13) or one of its model-error variants
(spring terms on the reference, DOB, integral surface, adaptive p and c, hysteresis feedforward), and the clamp of
U^2 to [0, U_max^2], with the model's parameters and the gains as constants. ``init / reset / step``, no
allocation, no library beyond <math.h>.

The C follows the Python controller operation by operation (same formulas, same order), so a recorded closed-loop
run's inputs replayed through it give the Python commands to rounding (tested to 1e-9 relative). Nothing here
touches files: ``controller_sources`` returns the file texts.
"""

from __future__ import annotations

from ..config.case import CaseConfig
from ..control.controllers import Controller, EnhancedExponentialReachingLaw, SlidingModeController
from ..control.controllers.compensated import CompensatedSMC
from ..control.observer import AlphaBetaVelocity, RheologicalObserver
from ..names import EXPORTABLE
from ..workflows.controllers import make_controller, make_observers

__all__ = ["EXPORTABLE", "controller_sources"]


FIELDS = (
    *("Ts", "m", "eta0", "p", "q", "a", "b", "c", "xi", "lam", "K1", "K2", "alpha", "beta", "gamma", "omega"),
    *("w_scale", "u_max", "ab_alpha", "ab_beta", "l1", "l2", "l3", "lam_i", "adapt_rate", "adapt_lo", "adapt_hi"),
    *("adapt_n0", "adapt_leak", "hyst_k", "hyst_y"),
)
"""The scalar constants of an axis, in the order of the C struct."""

HEADER = """/* {banner} */
#ifndef DEA_CONTROLLER_H
#define DEA_CONTROLLER_H

#define DEA_AXES {axes}
#define DEA_MAX_UNITS {units}

/* One axis's controller state; the caller owns it (static or on the stack): nothing is allocated. */
typedef struct {{
    int axis;
    double x_hat, v_hat;          /* velocity estimator (alpha-beta filter or last sample) */
    double z[DEA_MAX_UNITS];      /* rheological states of Proposition 3, m */
    double eso_x, eso_v, eso_d;   /* extended-state observer: x, x', lumped force error (N) */
    double u2_prev, integral, theta_p, theta_c;
    double h_ff, xr_prev;         /* hysteresis feedforward: the Bouc-Wen state along x_r, and the last x_r */
    int started;
    long saturated;               /* samples with U^2 clamped to [0, U_max^2] */
}} dea_ctl_state;

/* Axis names, in the order of the `axis` argument: {names} */
void dea_ctl_init(dea_ctl_state *s, int axis);
/* Before a run: x0 the first displacement measurement, m. */
void dea_ctl_reset(dea_ctl_state *s, double x0);
/* Every sample: the measured displacement (m) and the reference with its two derivatives (m, m/s, m/s^2);
   returns the voltage to apply until the next sample, kV, within [0, U_max]. */
double dea_ctl_step(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r);

#endif
"""

SOURCE = """/* {banner} */
#include <math.h>
#include "dea_controller.h"

typedef struct {{
    double {fields};
    int n_units, alpha_beta, dob, spring_ref;
    double k[DEA_MAX_UNITS], decay[DEA_MAX_UNITS], gain[DEA_MAX_UNITS];
}} dea_axis_params;

static const dea_axis_params P[DEA_AXES] = {{
{params}
}};

/* Eq. (13) with the saturation of eq. (21): the enhanced exponential reaching law U_R. */
static double reaching_law(const dea_axis_params *p, double delta) {{
    double a = fabs(delta), y = delta / p->omega;
    double sat = (y >= -1.0 && y <= 1.0) ? y : (y < 0.0 ? -1.0 : 1.0);
    return -(p->K1 * delta + p->K2 * pow(a, p->gamma) / (p->alpha + (1 - p->alpha) * exp(-p->beta * a)) * sat);
}}

void dea_ctl_init(dea_ctl_state *s, int axis) {{
    s->axis = (axis >= 0 && axis < DEA_AXES) ? axis : 0;
    dea_ctl_reset(s, 0.0);
}}

void dea_ctl_reset(dea_ctl_state *s, double x0) {{
    int j;
    s->x_hat = x0;
    s->v_hat = 0.0;
    for (j = 0; j < DEA_MAX_UNITS; j++) s->z[j] = 0.0;
    s->eso_x = s->eso_v = s->eso_d = 0.0;
    s->u2_prev = s->integral = 0.0;
    s->theta_p = s->theta_c = 1.0;
    s->h_ff = s->xr_prev = 0.0;  /* from rest */
    s->started = 0;
    s->saturated = 0;
}}

static double clamp(double v, double lo, double hi) {{ return v < lo ? lo : (v > hi ? hi : v); }}

/* The Bouc-Wen state after x moves by dx in one direction, solved exactly (yield y): with u = h sgn(dx),
   du = |dx| while u < 0, then du = (1 - u / y) |dx|. */
static double bouc_wen_advance(double h, double dx, double y) {{
    double sg, u, r;
    if (dx == 0.0) return h;
    sg = dx > 0.0 ? 1.0 : -1.0;
    u = sg * h;
    r = fabs(dx);
    if (u < 0.0) {{
        if (u + r <= 0.0) return sg * (u + r);
        r += u;
        u = 0.0;
    }}
    return sg * (y + (u - y) * exp(-r / y));
}}

double dea_ctl_step(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r) {{
    const dea_axis_params *p = &P[s->axis];
    double x, v, visco = 0.0, u2, hi = p->u_max * p->u_max, u;
    int j;
    if (p->alpha_beta) {{  /* Kalata's alpha-beta filter */
        double xp = s->x_hat + p->Ts * s->v_hat, r = x_meas - xp;
        x = xp + p->ab_alpha * r;
        v = s->v_hat + p->ab_beta / p->Ts * r;
    }} else {{  /* backward difference */
        x = x_meas;
        v = (x_meas - s->x_hat) / p->Ts;
    }}
    s->x_hat = x;
    s->v_hat = v;
    for (j = 0; j < p->n_units; j++) s->z[j] = p->decay[j] * s->z[j] + p->gain[j] * v;  /* Proposition 3 */
    for (j = 0; j < p->n_units; j++) visco += p->k[j] * s->z[j];
    if (p->hyst_k > 0.0) {{  /* the identified hysteresis force along the reference (eerlsmc_hyst) */
        s->h_ff = bouc_wen_advance(s->h_ff, x_r - s->xr_prev, p->hyst_y);
        s->xr_prev = x_r;
        visco = visco + p->hyst_k * s->h_ff;
    }}
    if (!p->dob) {{  /* eqs. (5), (9), (12); the spring terms on x, or on x_r (eerlsmc_xr) */
        double delta = p->xi * (v - v_r) + p->lam * (x - x_r), xs = p->spring_ref ? x_r : x;
        double f_hat = p->eta0 * v + p->p * xs + p->q * xs * xs + visco + p->m * (a_r - p->lam / p->xi * (v - v_r));
        u2 = (f_hat + p->w_scale * reaching_law(p, delta)) / (p->a * x * x + p->b * x + p->c);
    }} else {{  /* the EERLSMC with the extended-state observer's force error (and p, c estimates) */
        double g0 = p->a * x * x + p->b * x + p->c, gain = s->theta_c * g0, e, delta, f_hat, vis2;
        if (!s->started) {{
            s->eso_x = x; s->eso_v = 0.0; s->eso_d = 0.0;
            s->started = 1;
        }} else {{
            double passive = p->eta0 * s->eso_v + s->theta_p * p->p * x + p->q * x * x + visco;
            double model_force = s->u2_prev * gain - passive;
            double err = x - s->eso_x, acc = (model_force + s->eso_d) / p->m;
            s->eso_x += p->Ts * (s->eso_v + p->l1 * err);
            s->eso_v += p->Ts * (acc + p->l2 * err);
            s->eso_d += p->Ts * p->l3 * err;
            if (p->adapt_rate != 0.0) {{
                double phi_c = s->u2_prev * g0, phi_p = p->p * x, n = p->adapt_n0 + phi_c * phi_c + phi_p * phi_p;
                if (n > 0.0) {{
                    double k = p->adapt_rate * p->Ts * s->eso_d / n, r = p->adapt_rate * p->Ts * p->adapt_leak;
                    s->theta_c = clamp(s->theta_c + k * phi_c - r * (s->theta_c - 1.0), p->adapt_lo, p->adapt_hi);
                    s->theta_p = clamp(s->theta_p - k * phi_p - r * (s->theta_p - 1.0), p->adapt_lo, p->adapt_hi);
                }}
                gain = s->theta_c * g0;
            }}
        }}
        e = x - x_r;
        s->integral += e * p->Ts;
        vis2 = visco + (s->theta_p - 1.0) * p->p * x;
        delta = p->xi * (s->eso_v - v_r) + p->lam * e + p->lam_i * s->integral;
        f_hat = p->eta0 * s->eso_v + p->p * x + p->q * x * x + vis2 + p->m * (a_r - p->lam / p->xi * (s->eso_v - v_r));
        f_hat = f_hat - s->eso_d - p->m * p->lam_i / p->xi * e;
        u2 = (f_hat + p->w_scale * reaching_law(p, delta)) / gain;
    }}
    if (!isfinite(u2) || u2 < 0.0 || u2 > hi) {{  /* never a negative voltage, never above the limit */
        s->saturated++;
        u2 = (!isfinite(u2) || u2 < 0.0) ? 0.0 : hi;
    }}
    u = sqrt(u2);
    s->u2_prev = u * u;
    return u;
}}
"""

GUIDE = """# The exported controller ({banner})

`dea_controller.c` / `.h`: C99, no allocation, only <math.h> (link with -lm). Per axis one `dea_ctl_state`:

```c
dea_ctl_state ctl;
dea_ctl_init(&ctl, 0);            /* axis 0 ({names}) */
dea_ctl_reset(&ctl, x_first);     /* the first displacement measurement, m */
/* every Ts = {Ts} s, hardware-timed: */
u_kv = dea_ctl_step(&ctl, x_meas, x_r, v_r, a_r);   /* m, m, m/s, m/s^2 -> kV in [0, U_max] */
```

The reference and its two derivatives come from the caller (as `dea` computes them: the reference's samples and
their central differences). The amplifier gets `u_kv`; `ctl.saturated` counts the samples clamped to [0, U_max].

## In a Simulink S-function

Write a Level-2 C MEX S-function (or use the S-Function Builder) with 4 inputs (x_meas, x_r, v_r, a_r), 1 output
(U in kV), a discrete sample time of Ts and one `dea_ctl_state` in a DWork vector (`ssSetNumDWork`, type
SS_POINTER or a byte array of `sizeof(dea_ctl_state)`): call `dea_ctl_init` and `dea_ctl_reset` in
`mdlInitializeConditions` (or `mdlStart`), `dea_ctl_step` in `mdlOutputs`, and add `dea_controller.c` to the
`mex` command (`mex dea_sfun.c dea_controller.c`). On a dSPACE or Speedgoat target the same files build with
the model (Simulink Coder: add them under Custom Code).

## In a microcontroller loop

Call `dea_ctl_step` from the timer interrupt (or the ADC's end-of-conversion interrupt) that samples the laser
sensor every Ts, and write its result to the DAC in the same interrupt: the loop's timing is the timer's. Use a
double-precision FPU (Cortex-M7, -mfpu=fpv5-d16) or expect single-precision rounding; keep the state static.
"""


def _num(v: float) -> str:
    """A double as C reads it back exactly (the shortest repr that round-trips)."""
    r = repr(float(v))
    return r if any(ch in r for ch in ".en") else r + ".0"


def _axis_params(ctl: Controller, obs: RheologicalObserver, n: int) -> str:
    """One axis's constants: ``ctl`` is one of the ``EXPORTABLE`` (the EERLSMC or a model-error variant of it)."""
    if not isinstance(ctl, SlidingModeController) or not isinstance(ctl.law, EnhancedExponentialReachingLaw):
        raise ValueError(f"controller {ctl.name!r} has no C twin: the C is of the EERLSMC and its variants")
    mp, law, vel = ctl.model, ctl.law, obs.velocity
    ab = isinstance(vel, AlphaBetaVelocity)
    ab_alpha, ab_beta = (vel.alpha, vel.beta) if isinstance(vel, AlphaBetaVelocity) else (0.0, 0.0)
    dob = isinstance(ctl, CompensatedSMC)
    if isinstance(ctl, CompensatedSMC):  # its ESO, integral surface and adaptation
        extended = {
            "l1": ctl.eso.l1, "l2": ctl.eso.l2, "l3": ctl.eso.l3, "lam_i": ctl.lam_i, "adapt_rate": ctl.adapt_rate,
            "adapt_lo": ctl.adapt_bounds[0], "adapt_hi": ctl.adapt_bounds[1], "adapt_n0": ctl.adapt_n0,
            "adapt_leak": ctl.adapt_leak,
        }  # fmt: skip
    else:  # none: no observer gains, no integral, no adaptation (its bounds at the model's own value)
        extended = {
            "l1": 0.0, "l2": 0.0, "l3": 0.0, "lam_i": 0.0, "adapt_rate": 0.0, "adapt_lo": 1.0, "adapt_hi": 1.0,
            "adapt_n0": 0.0, "adapt_leak": 0.0,
        }  # fmt: skip
    values = {
        "Ts": ctl.Ts, "m": mp.m, "eta0": mp.eta0, "p": mp.p, "q": mp.q, "a": mp.a, "b": mp.b, "c": mp.c,
        "xi": ctl.xi, "lam": ctl.lam, "K1": law.K1, "K2": law.K2, "alpha": law.alpha, "beta": law.beta,
        "gamma": law.gamma, "omega": law.omega, "w_scale": ctl.w_scale, "u_max": ctl.u_max,
        "ab_alpha": ab_alpha, "ab_beta": ab_beta, **extended,
        "hyst_k": ctl.hysteresis[0], "hyst_y": ctl.hysteresis[1],
    }  # fmt: skip
    pad = n - len(obs.k)
    arrays = [list(obs.k) + [0.0] * pad, list(obs.decay) + [0.0] * pad, list(obs.gain) + [0.0] * pad]
    scalars = ", ".join(_num(values[f]) for f in FIELDS)
    ints = f"{len(obs.k)}, {int(ab)}, {int(dob)}, {int(ctl.spring_at == 'x_r')}"
    arr = ", ".join("{" + ", ".join(_num(v) for v in a) + "}" for a in arrays)
    return f"    {{{scalars},\n     {ints},\n     {arr}}}"


def controller_sources(case: CaseConfig, controller: str = "eerlsmc") -> dict[str, str]:
    """``dea_controller.h``, ``dea_controller.c`` and a short guide (``README.md``) for every axis of ``case``: its
    model, its observer's velocity estimator, the gains ``controller`` takes from the config.

    Raises
    ------
    ValueError
        For a controller without a C twin (see ``EXPORTABLE``).
    """
    base = controller.partition(":")[0]
    if base not in EXPORTABLE:
        raise ValueError(f"controller {controller!r} has no C twin; allowed: {', '.join(EXPORTABLE)}")
    ctls = [make_controller(case, i, controller) for i in range(len(case.axes))]
    observers = make_observers(case)
    units = max(len(o.k) for o in observers)
    names = ", ".join(f"{i} = {a.name}" for i, a in enumerate(case.axes))
    banner = f"generated by `dea export-controller`: case {case.name}, controller {controller}; do not edit"
    params = ",\n".join(_axis_params(c, o, units) for c, o in zip(ctls, observers))
    return {
        "dea_controller.h": HEADER.format(banner=banner, axes=len(ctls), units=units, names=names),
        "dea_controller.c": SOURCE.format(banner=banner, fields=", ".join(FIELDS), params=params),
        "README.md": GUIDE.format(banner=banner, names=names, Ts=case.rig.Ts),
    }
