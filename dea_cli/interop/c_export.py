"""The controller of a case as dependency-free C99 for a real-time target: the observer of
Proposition 3 (with its velocity estimator), the EERLSMC of eqs. (5)-(13) or one of its model-error variants
(spring terms on the reference, DOB, integral surface, adaptive p and c, hysteresis feedforward, the coupling of
the other axes fed forward), and the clamp of
U^2 to [0, U_max^2], with the model's parameters and the gains as constants. ``init / reset / step``, no
allocation, no library beyond <math.h>.

Each law's C is generated from its one definition, the numba kernel the Python controller and the compiled loop
run (``dea_cli.model.kernels``, ``dea_cli.control.kernels``; ``kernel_c`` translates them, same formulas in the
same order); the step below only composes them, and holds the one C copy of what has no kernel (the DOB's
extended-state observer and adaptation). So a recorded closed-loop run's inputs replayed through it give the
Python commands to rounding (tested to 1e-9 relative). Nothing here touches files: ``controller_sources`` returns
the file texts.
"""

from __future__ import annotations

import ast
import importlib.util
import math
from functools import cache
from pathlib import Path

from ..config.case import CaseConfig
from ..control.controllers import Controller, EnhancedExponentialReachingLaw, SlidingModeController
from ..control.controllers.compensated import CompensatedSMC
from ..control.controllers.coupled import CouplingFeedforwardSMC
from ..control.observer import AlphaBetaVelocity, RheologicalObserver
from ..names import EXPORTABLE
from ..workflows.controllers import make_controller, make_observers

__all__ = ["EXPORTABLE", "controller_sources", "kernel_c"]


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
    double hyst[2];               /* hysteresis feedforward: the Bouc-Wen state along x_r, and the last x_r */
    int started;
    long saturated;               /* samples with U^2 clamped to [0, U_max^2] */
}} dea_ctl_state;

/* Axis names, in the order of the `axis` argument: {names}. Returns 0, or -1 for an axis outside 0..DEA_AXES-1:
   the state then commands 0 kV at every step (never another axis's limit). */
int dea_ctl_init(dea_ctl_state *s, int axis);
/* Before a run: x0 the first displacement measurement, m. */
void dea_ctl_reset(dea_ctl_state *s, double x0);
/* Every sample: the measured displacement (m) and the reference with its two derivatives (m, m/s, m/s^2);
   returns the voltage to apply until the next sample, kV, within [0, U_max]. */
double dea_ctl_step(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r);
/* The same with what a coupled law (eerlsmc_coupl) sees of every axis: x_axes[DEA_AXES] every axis's measured
   displacement at this sample (m), u_axes[DEA_AXES] every axis's voltage of the last sample (kV; zeros at the
   first). The other laws ignore them; dea_ctl_step is this without them (no coupling fed forward). */
double dea_ctl_step_axes(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r,
                         const double *x_axes, const double *u_axes);

#endif
"""

SOURCE = """/* {banner} */
#include <math.h>
#include "dea_controller.h"

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "dea_controller.c needs IEEE arithmetic: its clamp of U^2 tests for NaN and infinity, which -ffast-math, \
-Ofast and -ffinite-math-only assume away (a NaN would reach the amplifier); build this file without them"
#endif

typedef struct {{
    double {fields};
    int n_units, alpha_beta, dob, spring_ref;
    double k[DEA_MAX_UNITS], decay[DEA_MAX_UNITS], gain[DEA_MAX_UNITS];
    int coupled;  /* the coupling of the other axes fed forward (eerlsmc_coupl) */
    double cq_fraction[DEA_AXES], cq_stiffness[DEA_AXES], cq_a[DEA_AXES], cq_b[DEA_AXES], cq_c[DEA_AXES];
}} dea_axis_params;

static const dea_axis_params P[DEA_AXES] = {{
{params}
}};

/* The laws, generated from their numba kernels (dea_cli.model.kernels, dea_cli.control.kernels). */
{laws}

int dea_ctl_init(dea_ctl_state *s, int axis) {{
    s->axis = (axis >= 0 && axis < DEA_AXES) ? axis : -1;
    dea_ctl_reset(s, 0.0);
    return s->axis < 0 ? -1 : 0;
}}

void dea_ctl_reset(dea_ctl_state *s, double x0) {{
    int j;
    s->x_hat = x0;
    s->v_hat = 0.0;
    for (j = 0; j < DEA_MAX_UNITS; j++) s->z[j] = 0.0;
    s->eso_x = s->eso_v = s->eso_d = 0.0;
    s->u2_prev = s->integral = 0.0;
    s->theta_p = s->theta_c = 1.0;
    s->hyst[0] = s->hyst[1] = 0.0;  /* from rest */
    s->started = 0;
    s->saturated = 0;
}}

static double clamp(double v, double lo, double hi) {{ return v < lo ? lo : (v > hi ? hi : v); }}

double dea_ctl_step(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r) {{
    return dea_ctl_step_axes(s, x_meas, x_r, v_r, a_r, 0, 0);
}}

double dea_ctl_step_axes(dea_ctl_state *s, double x_meas, double x_r, double v_r, double a_r,
                         const double *x_axes, const double *u_axes) {{
    const dea_axis_params *p;
    double x, v, visco, g0, delta, f_hat, u2, u, clamped;
    if (s->axis < 0 || s->axis >= DEA_AXES) return 0.0;  /* not initialized for an axis of this export */
    p = &P[s->axis];
    if (p->alpha_beta) {{  /* Kalata's alpha-beta filter */
        alpha_beta(s->x_hat, s->v_hat, x_meas, p->Ts, p->ab_alpha, p->ab_beta, &x, &v);
    }} else {{
        x = x_meas;
        v = backward_difference(x_meas, s->x_hat, p->Ts);
    }}
    s->x_hat = x;
    s->v_hat = v;
    g0 = actuation_gain(p->a, p->b, p->c, x);  /* eq. (3) per U^2 */
    unit_update(s->z, p->decay, p->gain, v, p->n_units);  /* Proposition 3 */
    visco = viscoelastic_force(p->k, s->z, p->n_units);
    if (p->hyst_k > 0.0)  /* the identified hysteresis force along the reference (eerlsmc_hyst) */
        visco = visco + hysteresis_feedforward(s->hyst, x_r, p->hyst_k, p->hyst_y);
    if (p->coupled && x_axes && u_axes)  /* the model's coupling force of the other axes (eerlsmc_coupl) */
        visco = visco - coupling_feedforward(p->cq_fraction, p->cq_stiffness, p->cq_a, p->cq_b, p->cq_c, x_axes,
                                             u_axes, DEA_AXES);
    if (!p->dob) {{  /* eqs. (5), (9), (12); the spring terms on x, or on x_r (eerlsmc_xr) */
        delta = sliding_surface(p->xi, p->lam, x, v, x_r, v_r);
        f_hat = equivalent_force(p->m, p->eta0, p->p, p->q, p->xi, p->lam, p->spring_ref ? x_r : x, v, visco, v_r, a_r);
    }} else {{  /* the EERLSMC with the extended-state observer's force error (and p, c estimates) */
        double e, vis2;
        if (!s->started) {{
            s->eso_x = x; s->eso_v = 0.0; s->eso_d = 0.0;
            s->started = 1;
        }} else {{
            double passive = passive_force(p->eta0, s->theta_p * p->p, p->q, 0.0, x, s->eso_v, visco);
            double model_force = s->u2_prev * (s->theta_c * g0) - passive;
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
            }}
        }}
        e = x - x_r;
        s->integral += e * p->Ts;
        vis2 = visco + (s->theta_p - 1.0) * p->p * x;
        delta = sliding_surface(p->xi, p->lam, x, s->eso_v, x_r, v_r) + p->lam_i * s->integral;
        f_hat = equivalent_force(p->m, p->eta0, p->p, p->q, p->xi, p->lam, x, s->eso_v, vis2, v_r, a_r);
        f_hat = f_hat - s->eso_d - p->m * p->lam_i / p->xi * e;
        g0 = s->theta_c * g0;
    }}
    u2 = commanded_u_squared(
        f_hat, p->w_scale, eerl_reaching_law(delta, p->K1, p->K2, p->alpha, p->beta, p->gamma, p->omega), g0);
    clamped_voltage(u2, p->u_max, &u, &clamped);  /* never a negative voltage, never above the limit */
    s->saturated += (long)clamped;
    s->u2_prev = u * u;
    return u;
}}
"""

STEP_KERNELS = (
    "alpha_beta",
    "backward_difference",
    "unit_update",
    "viscoelastic_force",
    "hysteresis_feedforward",
    "coupling_feedforward",
    "sliding_surface",
    "equivalent_force",
    "passive_force",
    "actuation_gain",
    "eerl_reaching_law",
    "commanded_u_squared",
    "clamped_voltage",
)
"""The kernels the step calls (with what they call, ``kernel_c`` emits each once)."""

GUIDE = """# The exported controller ({banner})

`dea_controller.c` / `.h`: C99, no allocation, only <math.h> (link with -lm). Per axis one `dea_ctl_state`:

```c
dea_ctl_state ctl;
if (dea_ctl_init(&ctl, 0) != 0)   /* axis 0 ({names}); -1: no such axis (then every step is 0 kV) */
    fail();
dea_ctl_reset(&ctl, x_first);     /* the first displacement measurement, m */
/* every Ts = {Ts} s, hardware-timed: */
u_kv = dea_ctl_step(&ctl, x_meas, x_r, v_r, a_r);   /* m, m, m/s, m/s^2 -> kV in [0, U_max] */
```

The reference and its two derivatives come from the caller (as `dea` computes them: the reference's samples and
their central differences). The amplifier gets `u_kv`; `ctl.saturated` counts the samples clamped to [0, U_max].
Build it with IEEE arithmetic: the file refuses to compile under `-ffast-math`, `-Ofast` or `-ffinite-math-only`,
which would let a NaN through the clamp.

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


# The translation of a kernel to C: a strict subset of Python (scalar float arithmetic, comparisons, if, for over
# range(array.shape[0]), calls of other kernels and of math's exp, sqrt, copysign, isfinite, abs); anything else
# raises. Every value is a double (a for loop's index an int); an array argument is a pointer (const when only
# read), its length the trailing ``int n``; a tuple returned comes out through trailing ``double *out<i>``.
# A name C would read otherwise (a keyword, a <math.h> function, ``n``, a loop index also used as a value) raises;
# a loop index divided is converted to double first (Python's / is a true division); an && within || is
# parenthesized (-Wparentheses).

KERNEL_MODULES = ("dea_cli.model.kernels", "dea_cli.control.kernels")
"""The modules whose ``numba.njit`` functions ``kernel_c`` translates."""

_MATH = {"abs": "fabs", "exp": "exp", "sqrt": "sqrt", "copysign": "copysign", "isfinite": "isfinite"}
_BINARY = {ast.Add: ("+", 12), ast.Sub: ("-", 12), ast.Mult: ("*", 13), ast.Div: ("/", 13)}
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_ATOM = 100
_C_WORDS = frozenset(
    (
        *("auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum", "extern"),
        *("float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return", "short", "signed"),
        *("sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile", "while"),
        *("fabs", "exp", "sqrt", "copysign", "isfinite", "pow"),
    )
)
"""C's keywords and the <math.h> names the translation emits: no parameter or local may take one."""


@cache
def _kernel_defs() -> dict[str, ast.FunctionDef]:
    """Every ``numba.njit`` function of ``KERNEL_MODULES``, by name, parsed from its source (nothing imported)."""
    defs: dict[str, ast.FunctionDef] = {}
    for module in KERNEL_MODULES:
        spec = importlib.util.find_spec(module)
        assert spec is not None and spec.origin is not None
        for node in ast.parse(Path(spec.origin).read_text()).body:
            if isinstance(node, ast.FunctionDef) and any("njit" in ast.unparse(d) for d in node.decorator_list):
                defs[node.name] = node
    return defs


class _Kernel:
    """One kernel's C: ``signature`` and ``body`` lines, and ``calls`` (the kernels it calls)."""

    def __init__(self, fn: ast.FunctionDef) -> None:
        self.fn = fn
        nodes = list(ast.walk(fn))
        self.params = [a.arg for a in fn.args.args]
        subs = [n for n in nodes if isinstance(n, ast.Subscript) and isinstance(n.value, ast.Name)]
        self.sized = any(isinstance(n, ast.Attribute) and n.attr == "shape" for n in nodes)
        self.arrays = {n.value.id for n in subs if isinstance(n.value, ast.Name)} | {
            n.value.id
            for n in nodes
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.attr == "shape"
        }
        self.written = {n.value.id for n in subs if isinstance(n.ctx, ast.Store) and isinstance(n.value, ast.Name)}
        values = [n.value for n in nodes if isinstance(n, ast.Return) and n.value is not None]
        self.outs = len(values[0].elts) if values and isinstance(values[0], ast.Tuple) else 0
        self.returns = bool(values) and not self.outs
        self.ints = {n.target.id for n in nodes if isinstance(n, ast.For) and isinstance(n.target, ast.Name)}
        stores = {n.id for n in nodes if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
        self.locals = sorted(stores - set(self.params) - self.ints)
        targets = {id(n.target) for n in nodes if isinstance(n, ast.For)}
        assigned = {
            n.id for n in nodes if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store) and id(n) not in targets
        }
        both = sorted(self.ints & (assigned | set(self.params)))
        if both:
            raise ValueError(f"kernel {fn.name}: {both[0]} is a loop index (an int in C) and a value; rename one")
        names = {*self.params, *self.locals, *self.ints}
        clash = sorted(names & (_C_WORDS | ({"n"} if self.sized else set())))
        if clash:
            raise ValueError(f"kernel {fn.name}: {', '.join(clash)} would mean something else in C; rename it")
        self.calls: list[str] = []
        self.body = [line for stmt in fn.body for line in self._stmt(stmt, 1)]

    @property
    def signature(self) -> str:
        args = [
            (f"{'' if a in self.written else 'const '}double *{a}" if a in self.arrays else f"double {a}")
            for a in self.params
        ]
        args += ["int n"] * self.sized + [f"double *out{i}" for i in range(self.outs)]
        return f"static {'double' if self.returns else 'void'} {self.fn.name}({', '.join(args)})"

    def text(self) -> str:
        doc = (ast.get_docstring(self.fn) or "").split("\n\n")[0].replace("\n", " ").replace("*/", "* /")
        decl = [f"    double {', '.join(self.locals)};"] * bool(self.locals)
        decl += [f"    int {', '.join(sorted(self.ints))};"] * bool(self.ints)
        return "\n".join([f"/* {doc} */", self.signature + " {", *decl, *self.body, "}"])

    def _fail(self, node: ast.AST) -> ValueError:
        return ValueError(f"kernel {self.fn.name}: no C for `{ast.unparse(node)}`")

    def _stmt(self, st: ast.stmt, depth: int) -> list[str]:
        pad = "    " * depth
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            return []  # the docstring
        if isinstance(st, ast.Return):
            if st.value is None:
                return [pad + "return;"]
            if isinstance(st.value, ast.Tuple):
                outs = [f"{pad}*out{i} = {self._expr(e)[0]};" for i, e in enumerate(st.value.elts)]
                return [*outs, pad + "return;"]
            return [f"{pad}return {self._expr(st.value)[0]};"]
        if isinstance(st, ast.Assign) and len(st.targets) == 1:
            target, value = st.targets[0], st.value
            if isinstance(target, ast.Tuple) and isinstance(value, ast.Tuple) and len(target.elts) == len(value.elts):
                names = {n.id for e in value.elts for n in ast.walk(e) if isinstance(n, ast.Name)}
                if any(isinstance(t, ast.Name) and t.id in names for t in target.elts):
                    raise self._fail(st)  # the values would need temporaries
                return [f"{pad}{self._expr(t)[0]} = {self._expr(v)[0]};" for t, v in zip(target.elts, value.elts)]
            return [f"{pad}{self._expr(target)[0]} = {self._expr(value)[0]};"]
        if isinstance(st, ast.AugAssign) and type(st.op) in _BINARY:
            return [f"{pad}{self._expr(st.target)[0]} {_BINARY[type(st.op)][0]}= {self._expr(st.value)[0]};"]
        if isinstance(st, ast.If):
            out = [f"{pad}if ({self._expr(st.test)[0]}) {{"]
            out += [line for s in st.body for line in self._stmt(s, depth + 1)]
            if st.orelse:
                out.append(pad + "} else {")
                out += [line for s in st.orelse for line in self._stmt(s, depth + 1)]
            return [*out, pad + "}"]
        if (
            isinstance(st, ast.For)
            and isinstance(st.target, ast.Name)
            and isinstance(st.iter, ast.Call)
            and ast.unparse(st.iter.func) == "range"
            and len(st.iter.args) == 1
            and not st.orelse
        ):
            j, end = st.target.id, self._expr(st.iter.args[0])[0]
            body = [line for s in st.body for line in self._stmt(s, depth + 1)]
            return [f"{pad}for ({j} = 0; {j} < {end}; {j}++) {{", *body, pad + "}"]
        raise self._fail(st)

    def _expr(self, e: ast.expr) -> tuple[str, int]:
        """C for ``e`` and its precedence (an operand is parenthesized where C would otherwise regroup it)."""
        if isinstance(e, ast.Constant) and isinstance(e.value, bool):
            return str(int(e.value)), _ATOM
        if isinstance(e, ast.Constant) and isinstance(e.value, (int, float)) and math.isfinite(e.value):
            return _num(e.value), _ATOM
        if isinstance(e, ast.Name):
            return e.id, _ATOM
        if isinstance(e, ast.Subscript) and isinstance(e.value, ast.Attribute) and e.value.attr == "shape":
            return "n", _ATOM  # every array argument has the length n
        if isinstance(e, ast.Subscript) and isinstance(e.value, ast.Name):
            i = e.slice
            index = str(i.value) if isinstance(i, ast.Constant) and isinstance(i.value, int) else self._expr(i)[0]
            return f"{e.value.id}[{index}]", _ATOM
        if isinstance(e, ast.BinOp) and isinstance(e.op, ast.Pow):
            return f"pow({self._expr(e.left)[0]}, {self._expr(e.right)[0]})", _ATOM
        if isinstance(e, ast.BinOp) and type(e.op) in _BINARY:
            op, prec = _BINARY[type(e.op)]
            left = self._operand(e.left, prec)
            if isinstance(e.op, ast.Div) and isinstance(e.left, ast.Name) and e.left.id in self.ints:
                left = f"(double){left}"  # Python's / of two loop indices is a true division, C's is not
            return f"{left} {op} {self._operand(e.right, prec + 1)}", prec
        if isinstance(e, ast.UnaryOp) and isinstance(e.op, (ast.USub, ast.Not)):
            text = self._operand(e.operand, _ATOM)
            return ("-" if isinstance(e.op, ast.USub) else "!") + (f"({text})" if text[0] in "-!" else text), 14
        if isinstance(e, ast.Compare):
            if any(type(op) not in _COMPARE for op in e.ops):
                raise self._fail(e)
            sides = [e.left, *e.comparators]
            parts = [
                f"{self._operand(a, 11)} {_COMPARE[type(op)]} {self._operand(b, 11)}"
                for a, op, b in zip(sides, e.ops, sides[1:])
            ]
            return (parts[0], 9) if len(parts) == 1 else ("(" + " && ".join(f"({p})" for p in parts) + ")", _ATOM)
        if isinstance(e, ast.BoolOp):  # an && within || parenthesized, as C compilers ask (-Wparentheses)
            op, prec = ("&&", 5) if isinstance(e.op, ast.And) else ("||", 4)
            return f" {op} ".join(
                self._operand(v, _ATOM if isinstance(v, ast.BoolOp) else prec + 1) for v in e.values
            ), prec
        if isinstance(e, ast.IfExp):
            test, body, orelse = (self._operand(x, 4) for x in (e.test, e.body, e.orelse))
            return f"{test} ? {body} : {orelse}", 3
        if isinstance(e, ast.Call) and not e.keywords:
            return self._call(e), _ATOM
        raise self._fail(e)

    def _operand(self, e: ast.expr, prec: int) -> str:
        text, own = self._expr(e)
        return text if own >= prec else f"({text})"

    def _call(self, e: ast.Call) -> str:
        name = ast.unparse(e.func)
        args = [self._expr(a)[0] for a in e.args]
        base = name.rpartition(".")[2]
        if name in ("abs", f"math.{base}", f"np.{base}") and base in _MATH:
            return f"{_MATH[base]}({', '.join(args)})"
        callee = _kernel_defs().get(name)
        if callee is None:
            raise self._fail(e)
        kernel = _kernel(name)
        if kernel.outs or (kernel.sized and not self.sized):
            raise self._fail(e)  # a tuple or an array length has no place in an expression here
        self.calls.append(name)
        return f"{name}({', '.join(args + ['n'] * kernel.sized)})"


@cache
def _kernel(name: str) -> _Kernel:
    return _Kernel(_kernel_defs()[name])


def kernel_c(names: tuple[str, ...]) -> str:
    """The C99 functions of the kernels ``names`` and of every kernel they call, each once, callees first."""
    done: list[str] = []

    def visit(name: str) -> None:
        if name not in done:
            for callee in _kernel(name).calls:
                visit(callee)
            done.append(name)

    for name in names:
        visit(name)
    return "\n\n".join(_kernel(n).text() for n in done)


def _num(v: float) -> str:
    """A double as C reads it back exactly (the shortest repr that round-trips)."""
    r = repr(float(v))
    return r if any(ch in r for ch in ".en") else r + ".0"


def _axis_params(ctl: Controller, obs: RheologicalObserver, n: int, axes: int) -> str:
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
    coupling = ctl.coupling if isinstance(ctl, CouplingFeedforwardSMC) else None
    rows = coupling if coupling is not None else [[0.0] * axes] * 5
    cq = ", ".join("{" + ", ".join(_num(v) for v in r) + "}" for r in rows)
    return f"    {{{scalars},\n     {ints},\n     {arr},\n     {int(coupling is not None)}, {cq}}}"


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
    params = ",\n".join(_axis_params(c, o, units, len(ctls)) for c, o in zip(ctls, observers))
    return {
        "dea_controller.h": HEADER.format(banner=banner, axes=len(ctls), units=units, names=names),
        "dea_controller.c": SOURCE.format(
            banner=banner, fields=", ".join(FIELDS), params=params, laws=kernel_c(STEP_KERNELS)
        ),
        "README.md": GUIDE.format(banner=banner, names=names, Ts=case.rig.Ts),
    }
