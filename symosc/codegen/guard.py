"""The non-finite guard of every generated function, and the ``status`` bit field.

Every generated function has a ``status`` output, a small non-negative integer stored as
a double whose bits say what happened in the call (:data:`STATUS_BITS`, also written to
meta.json and ``<prefix>.h``):

- bit 0 (1): a task inertia was damped near a singularity (a pivot of Λ⁻¹ fell below
  its threshold, ``symosc.linalg.spd_ldl``);
- bit 1 (2): an input holds NaN or ±inf; nothing is computed, every other output is 0;
- bit 2 (4): an output came out NaN or ±inf from finite inputs (e.g. overflow from
  absurd gains); every other output is set to 0;
- bit 3 (8): a rotation input is not a rotation: max |R_dᵀR_d − I| > 1e-6 or
  det R_d < 0 (:func:`symosc.symbolic.rotation.not_rotation`); the outputs are computed
  from R_d as given;
- bit 4 (16): an Euler-angle task's representation is singular, |cos β| (xyz) or
  |sin β| (zyz) below :data:`symosc.symbolic.euler.SINGULARITY_TOLERANCE`; its Euler
  outputs use a bounded T⁻¹ and stay finite.

Bits 0, 3 and 4 are computed by the symbolic function itself; bits 1 and 2 by the C guard
that wraps it (:data:`GUARD_C`): the exported ``<name>(arg, res, iw, w, mem)`` calls
``symosc_guarded`` around CasADi's ``casadi_fK`` body. The test is on the bits of each
double (exponent all ones), not on floating-point comparisons, so it holds under any
optimisation flags, ``-ffast-math`` included. The batch kernels apply the same rule lane
by lane (:func:`batch_guard_lines`), so batches still equal single calls bit for bit.
The safe value is zero: a zero torque, a zero next state of an integrator.
"""

from __future__ import annotations

import re

from symosc.controllers.spec import ControllerSpec
from symosc.symbolic.euler import EULER_SINGULAR_BIT

#: The status bits: name → (value, meaning). Bits 0, 3 and 4 come from the symbolic law.
STATUS_BITS = {
    "CLAMPED": (1, "a task inertia was damped near a singularity (Λ bounded; the task is tracked less stiffly)"),
    "NONFINITE_INPUT": (2, "an input holds NaN or ±inf: nothing computed, every other output is 0"),
    "NONFINITE_OUTPUT": (4, "an output came out NaN or ±inf from finite inputs: every other output is set to 0"),
    "NOT_ROTATION": (8, "a rotation input is not orthonormal (max |RᵀR − I| > 1e-6) or has det < 0; used as given"),
    "EULER_SINGULAR": (EULER_SINGULAR_BIT, "Euler-angle representation singular (|cos β| or |sin β| below "
                       "tolerance); Euler outputs use a bounded T⁻¹"),
}

#: The guard, emitted once per C file before the function wrappers.
GUARD_C = r"""#ifndef SYMOSC_GUARD_DEFINED
#define SYMOSC_GUARD_DEFINED
#include <string.h>
#define SYMOSC_EXPONENT 0x7ff0000000000000ULL
#define SYMOSC_EXPONENT_ONE 0x0010000000000000ULL
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("O3")))  /* vectorised even in -Os builds */
#endif
/* 1 if the n doubles at x are all finite. (u & exponent) + 2^52 carries into the sign
   bit exactly when the exponent field is all ones (inf, NaN): shifts, ands, adds and ors
   only, which vectorise and need no floating-point comparison. */
static int symosc_finite(const casadi_real* x, casadi_int n) {
  unsigned long long a0 = 0, a1 = 0, u0, u1;
  casadi_int i = 0;
  for (; i + 2 <= n; i += 2) {
    memcpy(&u0, x + i, sizeof u0);
    memcpy(&u1, x + i + 1, sizeof u1);
    a0 |= (u0 & SYMOSC_EXPONENT) + SYMOSC_EXPONENT_ONE;
    a1 |= (u1 & SYMOSC_EXPONENT) + SYMOSC_EXPONENT_ONE;
  }
  if (i < n) { memcpy(&u0, x + i, sizeof u0); a0 |= (u0 & SYMOSC_EXPONENT) + SYMOSC_EXPONENT_ONE; }
  return !((a0 | a1) >> 63);
}
typedef int (*symosc_body)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef struct { int n_in, n_out, status; const casadi_int* nnz_in; const casadi_int* nnz_out; } symosc_ports;
/* Call f unless an input is non-finite; zero every output but status on a non-finite
   input (status 2) or output (status 4). NULL arguments read as zeros, NULL results are
   not asked for. */
static int symosc_guarded(symosc_body f, const symosc_ports* p, const casadi_real** arg, casadi_real** res,
                          casadi_int* iw, casadi_real* w, int mem) {
  int i, bits = 0, code = 0;
  casadi_int k;
  for (i = 0; i < p->n_in; ++i) if (arg[i] && !symosc_finite(arg[i], p->nnz_in[i])) bits = 2;
  if (!bits) {
    code = f(arg, res, iw, w, mem);
    for (i = 0; i < p->n_out; ++i) if (res[i] && !symosc_finite(res[i], p->nnz_out[i])) bits = 4;
  }
  if (bits) {
    for (i = 0; i < p->n_out; ++i) if (res[i]) for (k = 0; k < p->nnz_out[i]; ++k) res[i][k] = 0.;
    if (res[p->status]) res[p->status][0] = bits;
  }
  return code;
}
#endif
"""


def status_index(function) -> int:
    """Index of the ``status`` output of a :class:`~symosc.controllers.spec.FunctionSpec`.

    Raises:
        ValueError: the function has no ``status`` output (every generated function needs one).
    """
    names = [port.name for port in function.outputs]
    if "status" not in names:
        raise ValueError(f"{function.name}: every generated function needs a 'status' output")
    return names.index("status")


def guard_wrappers(body: str, spec: ControllerSpec) -> str:
    """CasADi's C with each exported ``<name>(...)`` calling its body through the guard.

    Adds :data:`GUARD_C` and one static port table per function before the first wrapper.
    """
    tables = [GUARD_C]
    for function in spec.functions:
        f = function.function
        nnz_in = ", ".join(str(f.nnz_in(i)) for i in range(f.n_in())) or "0"
        nnz_out = ", ".join(str(f.nnz_out(j)) for j in range(f.n_out()))
        tables += [f"static const casadi_int symosc_nnz_in_{function.name}[] = {{{nnz_in}}};",
                   f"static const casadi_int symosc_nnz_out_{function.name}[] = {{{nnz_out}}};",
                   f"static const symosc_ports symosc_ports_{function.name} = {{{f.n_in()}, {f.n_out()}, "
                   f"{status_index(function)}, symosc_nnz_in_{function.name}, symosc_nnz_out_{function.name}}};"]
        pattern = (r"(CASADI_SYMBOL_EXPORT int " + re.escape(function.name)
                   + r"\(const casadi_real\*\* arg[^{]*\{\s*)return (casadi_f\d+)\(arg, res, iw, w, mem\);")
        body, count = re.subn(pattern, lambda m: f"{m.group(1)}return symosc_guarded({m.group(2)}, "
                              f"&symosc_ports_{function.name}, arg, res, iw, w, mem);", body)
        if count != 1:
            raise RuntimeError(f"{function.name}: CasADi's wrapper not found in the generated C")
    first = body.index("CASADI_SYMBOL_EXPORT int " + spec.functions[0].name + "(")
    return body[:first] + "\n".join(tables) + "\n\n" + body[first:]


def batch_guard_lines(in_values: int, status_slot: int, out_values: int) -> list[str]:
    """C lines of a batch block, between computing ``y[]`` and scattering it, that apply
    the guard of :data:`GUARD_C` lane by lane to the gathered inputs ``x[0..in_values)``
    and outputs ``y[0..out_values)`` (``status_slot``: the slot of the status output)."""
    return [
        "  { VI bad_in = (VI){0}, bad_out = (VI){0};",
        "    const VI e = ((VI){0}) + (long)SYMOSC_EXPONENT;",
        f"    for (int k = 0; k < {in_values}; ++k) bad_in |= (((VI)x[k]) & e) == e;",
        f"    for (int k = 0; k < {out_values}; ++k) bad_out |= (((VI)y[k]) & e) == e;",
        "    const VI bad = bad_in | bad_out;",
        "    if (!symosc_vnone(bad)) {",
        "      const V bits = VSEL(bad_in, VSET(2.0), VSET(4.0));",
        f"      for (int k = 0; k < {out_values}; ++k) y[k] = VSEL(bad, VZERO, y[k]);",
        f"      y[{status_slot}] = VSEL(bad, bits, y[{status_slot}]);",
        "    }",
        "  }",
    ]


def header_macros() -> str:
    """``#define SYMOSC_STATUS_<NAME> <bit>`` lines for ``<prefix>.h``."""
    lines = ["/* symosc: bits of every function's status output (see meta.json status_bits). */",
             "#ifndef SYMOSC_STATUS_CLAMPED"]
    lines += [f"#define SYMOSC_STATUS_{name} {value}  /* {meaning} */" for name, (value, meaning) in STATUS_BITS.items()]
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def status_meta() -> dict:
    """meta.json's ``status_bits``: {bit value: meaning}."""
    return {str(value): meaning for value, meaning in STATUS_BITS.values()}
