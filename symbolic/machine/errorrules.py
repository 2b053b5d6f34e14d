"""The error rules of IEEE arithmetic, value by value: the running error analysis of one program over a grid.

For a program (:mod:`lmict.symbolic.machine.program`) evaluated in a precision and each sub-box of a grid,
:func:`_analyse` bounds, per value v,

* an enclosure V of the exact value (the program in real arithmetic with the double constants and the
  true sin and cos), rounded outward (:mod:`lmict.symbolic.intervals.ops`), and
* E >= |v_computed - v_exact|, by the rules of IEEE arithmetic (every + - * / of the precision returns the
  exact result times (1 + d), |d| <= u = 2^-24 or 2^-53, plus at most eta for underflow):

  ====================  ==========================================================================
  constant              |c_float - c| (0 in double)
  a +- b                Ea + Eb + u (|V| + Ea + Eb) + eta
  a * b                 |a| Eb + |b| Ea + Ea Eb + u (|V| + ...) + eta
  a / b                 (Ea + |a/b| Eb) / (min|b| - Eb) + u (...) + eta    (needs min|b| > Eb)
  -a, |a|, clamp01(a)   Ea  (exact, 1-Lipschitz)
  select(m, a, b)       Ea or Eb: the grid splits the state at every comparison of an input with a
                        constant (outward-rounded in single precision, so both laws decide alike);
                        other comparisons must be decided on the sub-box with their errors
  sin a, cos a          Ea + the bound of :func:`trig_error` (the lmict routine vs the true function)
  ====================  ==========================================================================

The rules cover rounding completely (no first-order approximation).  The grid, the sides of undecided switches
and the bounds over the box are :mod:`lmict.symbolic.machine.rounding`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import localcontext
from fractions import Fraction

import numpy as np

from ..intervals.elementary import i_cos, i_sin
from ..intervals.ops import LIBM_ULPS, EvalContext, i_add, i_div, i_fabs, i_mul, i_neg, i_sq, i_sub
from .libtrig import CONSTANTS, N_TABLE, PI_60, _sin_cos_decimal
from .program import Program

#: "libm" is the double law with the C library's sin and cos instead of lmict's (the Python law: CasADi)
UNIT = {"double": 2.0**-53, "single": 2.0**-24, "libm": 2.0**-53}
#: the largest absolute error of one rounding below the normal range (half the smallest subnormal)
ETA = {"double": 2.0**-1075, "single": 2.0**-150, "libm": 2.0**-1075}
#: |libm sin(x) - sin(x)| and cos: LIBM_ULPS ulps of a result of magnitude <= 1 (ulp <= 2^-52), the accuracy the
#: interval enclosures of lmict.symbolic.intervals.ops assume of libm as well
LIBM_TRIG_ERROR = LIBM_ULPS * 2.0**-52


def _up(x):
    return np.nextafter(np.asarray(x, float), np.inf)


def _mag(v):
    return np.maximum(np.abs(v[0]), np.abs(v[1]))


def trig_error(precision: str, x_mag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Upper bounds of |lmict sin(x) - sin(x)| and |lmict cos(x) - cos(x)| for |x| <= x_mag, by the same
    error rules on the routine of :mod:`lmict.symbolic.machine.libtrig`: the reduction (k = nearest(x 16/pi)), the
    Taylor polynomials with their Lagrange remainders, the rounded table entries and the addition
    theorems.  Where k is certainly 0 (|x| 16/pi < 1/2) the table entries are exactly 0 and 1 and r = x
    exactly, so the bound of sin is relative to |x|.

    Parameters
    ----------
    precision : str
        ``"double"`` or ``"single"``: the constants and the unit roundoff of the routine.
    x_mag : ndarray
        Bounds of ``|x|``, any shape.

    Returns
    -------
    tuple of ndarray
        ``(sin bound, cos bound)`` of ``x_mag``'s shape: upper bounds, rounded up, of the absolute error of the
        routine over ``|x| <= x_mag``.
    """
    k = CONSTANTS[precision]
    u, eta = UNIT[precision], ETA[precision]
    x_mag = np.asarray(x_mag, float)
    kmax = np.ceil(x_mag * 16 / math.pi * (1 + 4 * u) + 0.5)
    small = x_mag * 16 / math.pi * (1 + 4 * u) < 0.5
    with localcontext() as ctx:
        ctx.prec = 80
        step = PI_60 / (N_TABLE // 2)
        resid = abs(float(Fraction(step) - Fraction(k.p1) - Fraction(k.p2) - Fraction(k.p3)))
        tab_err = 0.0
        for j in range(N_TABLE):
            s, c = _sin_cos_decimal(step * j)
            tab_err = max(tab_err, abs(float(Fraction(k.sin_table[j]) - Fraction(s))),
                          abs(float(Fraction(k.cos_table[j]) - Fraction(c))))
    tab_err = float(_up(tab_err + 1e-60))
    rmax = np.where(small, x_mag, 1.001 * math.pi / N_TABLE)
    # r = ((x - k P1) - k P2) - k P3: x - k P1 and k P2 exact; two roundings, k P3 rounded, the split residual
    kk = np.where(small, 0.0, kmax)
    kp3 = kk * abs(k.p3)
    r1 = rmax + kp3 + kk * resid
    Er = np.where(small, 0.0, _up(u * (r1 + kp3 + rmax) * (1 + 4 * u) + kk * _up(resid) + 3 * eta))

    def mul(a, Ea, b, Eb):  # magnitudes and errors of a product
        e = a * Eb + b * Ea + Ea * Eb
        return a * b, _up(e + u * (a * b + e) + eta)

    def add(a, Ea, b, Eb):
        e = Ea + Eb
        return a + b, _up(e + u * (a + b + e) + eta)

    r = rmax
    r2, Er2 = mul(r, Er, r, Er)

    def horner(coeffs, start):  # P(r2) by Horner with the rounded coefficients
        p, Ep = abs(coeffs[-1]), _coef_err(coeffs[-1], len(coeffs) - 1, start)
        for i in range(len(coeffs) - 2, -1, -1):
            t, Et = mul(r2, Er2, p, Ep)
            p, Ep = add(abs(coeffs[i]), _coef_err(coeffs[i], i, start), t, Et)
        return p, Ep

    ps, Eps = horner(k.sin_coeffs, 1)
    r3, Er3 = mul(r, Er, r2, Er2)
    t, Et = mul(r3, Er3, ps, Eps)
    sr, Esr = add(r, Er, t, Et)
    Esr = _up(Esr + k.truncation[0] * r)  # Lagrange remainder of sin r
    pc, Epc = horner(k.cos_coeffs, 0)
    cm, Ecm = mul(r2, Er2, pc, Epc)
    Ecm = _up(Ecm + k.truncation[1])
    # s = sa + (sa cm + ca sr), c = ca + (ca cm - sa sr), |sa|, |ca| <= 1 (exactly 0 and 1 when k = 0)
    a, Ea = mul(1.0, tab_err, cm, Ecm)
    b, Eb = mul(1.0, tab_err, sr, Esr)
    m, Em = add(a, Ea, b, Eb)
    _, E = add(1.0, tab_err, m, Em)
    _, Ec0 = add(1.0, 0.0, cm, Ecm)  # k = 0: c = 1 + cm
    return np.where(small, Esr, E), np.where(small, Ec0, E)


def _coef_err(c: float, i: int, start: int) -> float:
    """|c - (-1)^(i+1) / (2(i+1) + start)!|: the rounding of a Taylor coefficient."""
    n = 2 * (i + 1) + start
    exact = Fraction((-1) ** (i + 1), math.factorial(n))
    return float(_up(abs(float(Fraction(c) - exact)) + 1e-300))


def _difference_column(prog: Program, i: int, diff: dict[int, int]) -> int | None:
    """The column j when value i is ``y[k] - y[j]`` for a declared difference (j -> k), else None."""
    v = prog.values[i]
    if v.op != "sub":
        return None
    a, b = (prog.values[t] for t in v.args)
    if a.op == "input" and b.op == "input" and diff.get(int(b.const)) == int(a.const):
        return int(b.const)
    return None


@dataclass(frozen=True)
class _Rules:
    """What the error rules of one analysis read besides the operands: the precision and the grid of sub-boxes.

    ``u, eta`` are the unit roundoff and the underflow bound of ``precision``; ``L, H`` the ``(K, n)`` corners of
    the sub-boxes; ``diff``, ``unbounded``, ``force``, ``inexact`` as in :func:`_analyse`; ``directed`` the
    program's directed comparison constants (index -> constant).
    """

    precision: str
    L: np.ndarray
    H: np.ndarray
    ctx: EvalContext
    directed: dict[int, float]
    diff: dict[int, int]
    unbounded: frozenset[int]
    force: dict[int, bool] | None
    inexact: dict[float, float] | None

    @property
    def u(self) -> float:
        """The unit roundoff of the precision."""
        return UNIT[self.precision]

    @property
    def eta(self) -> float:
        """The largest absolute error of one rounding below the normal range."""
        return ETA[self.precision]

    @property
    def K(self) -> int:
        """The number of sub-boxes."""
        return self.L.shape[0]


def _difference_value(r: _Rules, col: int) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """A declared difference y[k] - y[j]: the grid's column, exact in real arithmetic, rounded once in the law."""
    val = (r.L[:, col].copy(), r.H[:, col].copy())
    return val, _up(r.u * _mag(val) + r.eta)


def _constant(r: _Rules, i: int, c_law: float, c_exact: float) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """Constant i: the exact value (widened by its ``inexact`` bound) and |law's constant - exact|."""
    K = r.K
    c = r.directed.get(i, c_exact)
    d = (r.inexact or {}).get(c_exact, 0.0) if i not in r.directed else 0.0
    if d:
        val = (np.full(K, np.nextafter(c - d, -np.inf)), np.full(K, np.nextafter(c + d, np.inf)))
    else:
        val = (np.full(K, c), np.full(K, c))
    err = 0.0 if i in r.directed else abs(float(Fraction(c_law) - Fraction(c_exact)))
    err = float(_up(err + d)) if d else err
    return val, np.full(K, float(_up(err)) if err else 0.0)


def _input_value(r: _Rules, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Input y[j] over the sub-boxes: its column, y[k] - d for a declared difference, or unbounded."""
    K = r.K
    if j in r.unbounded:
        return np.full(K, -np.inf), np.full(K, np.inf)  # read only by the difference
    if j in r.diff:
        return i_sub(r.ctx, (r.L[:, r.diff[j]], r.H[:, r.diff[j]]), (r.L[:, j], r.H[:, j]))
    return r.L[:, j].copy(), r.H[:, j].copy()


def _mask(r: _Rules, i: int, op: str, a: list, ea: list) -> tuple[np.ndarray, np.ndarray]:
    """(certainly all ones, certainly zero) over each sub-box, for the computed law."""
    K = r.K
    if r.force and i in r.force:
        t = np.full(K, bool(r.force[i]))
        return t, ~t
    if op == "lt":
        x, y = a
        ex, ey = ea
        return x[1] + ex < y[0] - ey, x[0] - ex >= y[1] + ey
    if op == "not":
        return a[0][1], a[0][0]
    if op == "and":
        return a[0][0] & a[1][0], a[0][1] | a[1][1]
    if op == "or":
        return a[0][0] | a[1][0], a[0][1] & a[1][1]
    return np.zeros(K, bool), np.zeros(K, bool)  # ne, tomask: undecided


#: the operations of the law that round their result (the others are exact or analysed separately)
_ROUNDED = frozenset({"add", "sub", "mul", "sq", "div", "inv"})


def _rounded_operation(r: _Rules, op: str, a: list, ea: list) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """+ - * sq / inv: the enclosure and the propagated error e plus one rounding, u (|V| + e) + eta."""
    ctx, K = r.ctx, r.K
    if op in ("add", "sub"):
        val = (i_add if op == "add" else i_sub)(ctx, a[0], a[1])
        e = ea[0] + ea[1]
    elif op == "mul":
        val = i_mul(ctx, a[0], a[1])
        e = _mag(a[0]) * ea[1] + _mag(a[1]) * ea[0] + ea[0] * ea[1]
    elif op == "sq":
        val = i_sq(ctx, a[0])
        e = 2 * _mag(a[0]) * ea[0] + ea[0] ** 2
    else:  # div, inv: needs min|b| > Eb
        num = a[0] if op == "div" else (np.ones(K), np.ones(K))
        en = ea[0] if op == "div" else np.zeros(K)
        den, ed = a[-1], ea[-1]
        ok = (den[0] > 0) | (den[1] < 0)
        val = i_div(ctx, num, (np.where(ok, den[0], 1.0), np.where(ok, den[1], 1.0)))
        mind = np.where(ok, np.minimum(np.abs(den[0]), np.abs(den[1])), 0.0)
        d = mind - ed
        e = np.where(ok & (d > 0), (en + _mag(val) * ed) / np.where(d > 0, d, 1.0), np.inf)
        err = e + r.u * (_mag(val) + e) + r.eta
        return (np.where(ok, val[0], -np.inf), np.where(ok, val[1], np.inf)), err
    return val, e + r.u * (_mag(val) + e) + r.eta


def _exact_operation(r: _Rules, op: str, a: list, ea: list) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """The operations that add no rounding of their own (2x, -, |.|, clamp01, select, toreal) and sin, cos with
    the error of their routine; +-inf for those not analysed (libm functions, sqrt)."""
    ctx, K = r.ctx, r.K
    if op == "twice":
        return i_add(ctx, a[0], a[0]), 2 * ea[0]
    if op in ("neg", "copy"):
        return (i_neg(ctx, a[0]) if op == "neg" else a[0]), ea[0]
    if op == "abs":
        return i_fabs(ctx, a[0]), ea[0]
    if op == "clamp01":
        return (np.clip(a[0][0], 0.0, 1.0), np.clip(a[0][1], 0.0, 1.0)), ea[0]
    if op == "select":
        m, x, y = a
        t, f = m  # certainly x (the exact and the computed law both), certainly y
        val = (np.where(t, x[0], np.where(f, y[0], np.minimum(x[0], y[0]))),
               np.where(t, x[1], np.where(f, y[1], np.maximum(x[1], y[1]))))
        # undecided: the computed law takes a branch, the exact law perhaps the other one; the
        # difference is at most that branch's error plus the width of the two branches' hull
        und = _up(np.maximum(ea[1], ea[2]) + (np.maximum(x[1], y[1]) - np.minimum(x[0], y[0])))
        return val, np.where(t, ea[1], np.where(f, ea[2], und))
    if op == "toreal":
        val = (np.where(a[0][0], 1.0, 0.0), np.where(a[0][1], 0.0, 1.0))
        return val, np.where(a[0][0] | a[0][1], 0.0, 1.0)  # undecided: 0 or 1 against the other
    if op in ("sin", "cos"):
        val = (i_sin if op == "sin" else i_cos)(ctx, a[0])
        if r.precision == "libm":
            return val, ea[0] + LIBM_TRIG_ERROR
        es, ec = trig_error(r.precision, _up(_mag(a[0]) + ea[0]))
        return val, ea[0] + (es if op == "sin" else ec)
    return (np.full(K, -np.inf), np.full(K, np.inf)), np.full(K, np.inf)  # libm functions, sqrt: not analysed


def _analyse(prog: Program, precision: str, L: np.ndarray, H: np.ndarray, exact: Program,
             differences: dict[int, int] | None = None, exclusive: frozenset = frozenset(),
             force: dict[int, bool] | None = None, inexact: dict[float, float] | None = None):
    """Per value: the exact enclosure (from ``exact``, the double program) and the error bound of ``prog``
    evaluated in ``precision``; returns (V, E) lists of arrays over the K sub-boxes.  With ``differences``
    (j -> k), column j of the grid holds d = y[k] - y[j]: the input y[j] is y[k] - d exactly (no rounding:
    it is a number the law is given) and the law's y[k] - y[j] is d rounded once; for j in ``exclusive``
    the inputs y[j], y[k] reach the law only through that difference (column k unused).  ``force`` fixes
    comparisons (index -> outcome) in the computed law and in its exact reference alike: one side of a
    switch the sub-box cannot decide.  ``inexact`` maps a constant of ``exact`` to a bound d on |real - constant|
    (q* = pi of an equilibrium, which no double is): its exact value is then enclosed in [c - d, c + d], and the
    computed law's error there starts at d.  Each value follows the rule of its operation in the table of the
    module's docstring."""
    diff = differences or {}
    rules = _Rules(precision, L, H, EvalContext(L.shape[0], strict=False), dict(prog.directed), diff,
                   frozenset(set(exclusive) | {diff[j] for j in exclusive}), force, inexact)
    zero = np.zeros(rules.K)
    V: list = []
    E: list = []
    for i, (v, ve) in enumerate(zip(prog.values, exact.values, strict=True)):
        a = [V[j] for j in v.args]
        ea = [E[j] for j in v.args]
        col = _difference_column(prog, i, diff)
        if col is not None:  # y[k] - y[j] = d exactly in real arithmetic, one rounding in the law
            val, err = _difference_value(rules, col)
        elif v.op == "const":
            val, err = _constant(rules, i, v.const, ve.const)
        elif v.op == "input":
            val, err = _input_value(rules, int(v.const)), zero
        elif v.kind == "mask":
            val, err = _mask(rules, i, v.op, a, ea), zero
        else:
            val, err = (_rounded_operation if v.op in _ROUNDED else _exact_operation)(rules, v.op, a, ea)
            err = np.where(np.isfinite(err), _up(err), np.inf)
        V.append(val)
        E.append(err)
    return V, E
