"""The control law as a straight-line program, emitted as C by lmict itself (no CasADi C generator).

:func:`build_program` reads the instruction list of the SX Function ``x -> (tau, V, w)`` (CasADi's
common-subexpression elimination on) into a :class:`Program` of SSA values, and rewrites it:

* ``(c ? a : 0) + (!c ? b : 0)`` (CasADi's ``if_else``) becomes one select ``c ? a : b``;
* ``fmin(fmax(w, 0), 1)`` (the clamp of a membership) becomes one ``clamp01``;
* several divisions by the same value become one reciprocal and products, and a division by a power of
  two a product by its reciprocal (the same real, so the same double);
* ``sin(a)`` and ``cos(a)`` of the same ``a`` share one :mod:`~lmict.symbolic.machine.libtrig` reduction.

Conditions are *masks* (an unsigned integer of the width of the floating type, all ones or all
zeros) computed from the sign bit of a difference, and selects combine the bits of their operands
with those masks.  So the C has no comparison that a compiler could turn into a conditional branch:
every state executes the same instructions (the tests disassemble the object code to check it).

The same program is evaluated in numpy (:meth:`Program.evaluate`), operation by operation in the
precision of the C: it predicts the compiled C bit for bit, and :mod:`lmict.symbolic.machine.rounding`
bounds its rounding error.

Contract on non-finite values (checked by :meth:`Program.check_nonfinite_contract` for every program
it emits): if a value of the law is NaN or infinite for a finite x, then tau, V or one of the
memberships w is too (the law then returns status -2), except values discarded by a select (the
safe forms of removable singularities).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..errors import CodegenError
from .libtrig import CONSTANTS, sincos

RECIPROCALS = False
OPNAME = {int(getattr(ca, n)): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}

#: real -> real arithmetic
_BINARY = {int(ca.OP_ADD): "add", int(ca.OP_SUB): "sub", int(ca.OP_MUL): "mul", int(ca.OP_DIV): "div"}
_UNARY = {int(ca.OP_NEG): "neg", int(ca.OP_FABS): "abs", int(ca.OP_SQ): "sq", int(ca.OP_TWICE): "twice",
          int(ca.OP_INV): "inv", int(ca.OP_SQRT): "sqrt", int(ca.OP_ASSIGN): "copy"}
#: unary functions taken from libm (the law is then not libm-free and not branch-free inside them)
_LIBM = {int(ca.OP_TAN): "tan", int(ca.OP_EXP): "exp", int(ca.OP_LOG): "log", int(ca.OP_ATAN): "atan",
         int(ca.OP_ASIN): "asin", int(ca.OP_ACOS): "acos", int(ca.OP_TANH): "tanh", int(ca.OP_SINH): "sinh",
         int(ca.OP_COSH): "cosh"}
_COMPARE = {int(ca.OP_LT): "lt", int(ca.OP_LE): "le", int(ca.OP_EQ): "eq", int(ca.OP_NE): "ne"}

#: operand positions through which a NaN or infinity always reaches the result (inf*0 = NaN, ...)
PROPAGATING = {"add": (0, 1), "sub": (0, 1), "mul": (0, 1), "div": (0,), "neg": (0,), "abs": (0,), "sq": (0,),
               "twice": (0,), "sqrt": (0,), "copy": (0,), "sin": (0,), "cos": (0,), "log": (0,),
               "select": (1, 2)}  # a select propagates the operand it selects (the other is discarded)
#: results that cannot be NaN or infinite when every real operand is finite
NON_CREATING = {"neg", "abs", "copy", "select", "clamp01", "tanh", "atan"}


@dataclass(frozen=True)
class Value:
    """One SSA value: ``op`` on the values ``args``; ``kind`` is ``real`` or ``mask``."""

    op: str
    args: tuple[int, ...] = ()
    const: float = 0.0  # the constant of ``const``; the input index of ``input``
    kind: str = "real"


@dataclass(frozen=True)
class Program:
    """A straight-line program: values in evaluation order and the outputs by name."""

    values: tuple[Value, ...]
    outputs: dict[str, tuple[int, ...]] = field(default_factory=dict)
    n_in: int = 0
    #: constants of comparisons rounded to float *outward* (index -> the double they stand for): for a
    #: float operand computed exactly (an input, its |.| or -), a < c  <=>  a < c_up and c < a <=> c_down < a
    directed: tuple[tuple[int, float], ...] = ()

    # ------------------------------------------------------------------------------------ queries
    def uses(self) -> list[list[int]]:
        """For each value, the values that take it as an operand.

        Returns
        -------
        list of list of int
            ``uses[i]``: the indices of the values with ``i`` among their ``args``, in program order (a value using
            ``i`` twice appears twice).
        """
        out: list[list[int]] = [[] for _ in self.values]
        for i, v in enumerate(self.values):
            for a in v.args:
                out[a].append(i)
        return out

    @property
    def libm(self) -> tuple[str, ...]:
        """libm functions the program calls (none for the library plants)."""
        return tuple(sorted({v.op for v in self.values if v.op in _LIBM.values()}))

    def count(self) -> dict[str, int]:
        """Number of values per operation (a summary for the generated comment).

        Returns
        -------
        dict of str to int
            Operation name -> number of values, sorted by name; constants and inputs are not counted.
        """
        out: dict[str, int] = {}
        for v in self.values:
            if v.op not in ("const", "input"):
                out[v.op] = out.get(v.op, 0) + 1
        return dict(sorted(out.items()))

    # -------------------------------------------------------------------------- the contract
    def watched(self) -> tuple[int, ...]:
        """The values whose finiteness the law checks: tau, V and the memberships w.

        Returns
        -------
        tuple of int
            The indices of the ``tau``, ``V`` and ``w`` outputs, each once, in that order.
        """
        return tuple(dict.fromkeys(i for nm in ("tau", "V", "w") for i in self.outputs.get(nm, ())))

    def magnitudes(self) -> list[float]:
        """An upper bound of |value| for every finite x whose sin/cos arguments are within the accurate range
        of :mod:`~lmict.symbolic.machine.libtrig` (there |sin|, |cos| <= 1 + 1e-6); ``inf`` where no bound is known
        (anything that depends on the unbounded state x).  Interval arithmetic on magnitudes, padded by
        1e-6 relative per operation for the rounding.

        Returns
        -------
        list of float
            One bound per value (``inf`` where none is known, and for any bound above 1e300); masks get 0.
        """
        B: list[float] = []
        inf = math.inf
        pad = 1 + 1e-6
        for v in self.values:
            a = [B[j] for j in v.args]
            op = v.op
            if op == "const":
                b = abs(v.const)
            elif op in ("sin", "cos"):
                b = 1 + 1e-6
            elif op in ("clamp01", "toreal"):
                b = 1.0
            elif v.kind == "mask" or op == "input":
                b = 0.0 if v.kind == "mask" else inf
            elif op in ("add", "sub"):
                b = (a[0] + a[1]) * pad
            elif op == "mul":
                b = a[0] * a[1] * pad if a[0] < inf and a[1] < inf else inf
            elif op in ("neg", "abs", "copy"):
                b = a[0]
            elif op == "twice":
                b = 2 * a[0]
            elif op == "sq":
                b = a[0] * a[0] * pad
            elif op == "select":
                b = max(a[1], a[2])
            elif op in ("div", "inv"):
                den = self.values[v.args[-1]]
                num = 1.0 if op == "inv" else a[0]
                b = num / abs(den.const) * pad if den.op == "const" and den.const != 0 else inf
            elif op in ("tanh",):
                b = 1.0
            elif op == "atan":
                b = math.pi / 2 * pad
            else:
                b = inf
            B.append(b if b < 1e300 else inf)
        return B

    def check_nonfinite_contract(self) -> None:
        """Prove, on the program, that a non-finite value (for a finite x) reaches a watched value.

        A value is *detected* when it is watched or is a propagating operand (:data:`PROPAGATING`) of a
        detected value.  A value is *safe* when it is detected, bounded (:meth:`magnitudes`), a constant,
        an input, a mask, or its operation cannot create NaN/inf from finite operands
        (:data:`NON_CREATING`) and all its real operands are safe.  Every value must be safe; otherwise a
        NaN could be dropped by a clamp, a comparison or a denominator without the status saying so, and
        lmict refuses to generate the C.  (sin and cos count as bounded: true within their accurate range.)

        Raises
        ------
        CodegenError
            Naming the first value that is not safe (its operation and its operands').
        """
        detected = [False] * len(self.values)
        for i in self.watched():
            detected[i] = True
        for i in range(len(self.values) - 1, -1, -1):
            v = self.values[i]
            if detected[i]:
                for pos in PROPAGATING.get(v.op, ()):
                    detected[v.args[pos]] = True
        bounded = self.magnitudes()
        safe = [False] * len(self.values)
        for i, v in enumerate(self.values):
            if detected[i] or bounded[i] < math.inf or v.op in ("const", "input") or v.kind == "mask":
                safe[i] = True
            elif v.op in NON_CREATING:
                safe[i] = all(safe[a] for a in v.args if self.values[a].kind == "real")
            if not safe[i]:
                raise CodegenError(
                    f"value {i} ({v.op} of {[self.values[a].op for a in v.args]}) of the control law may be NaN or "
                    "infinite while tau, V and the memberships are finite; lmict cannot generate C that keeps its "
                    "non-finite contract for this law")

    # ------------------------------------------------------------------------------ evaluation
    def evaluate(self, X: np.ndarray, precision: str = "double") -> dict[str, np.ndarray]:
        """The outputs at the states X (k, n_in), computed in numpy exactly as the C computes them.

        Parameters
        ----------
        X : ndarray, shape (k, n_in)
            The law's inputs, one state per row (converted to the precision's dtype first).
        precision : str
            ``"double"`` (float64) or ``"single"`` (float32): the dtype of every operation and the constants of
            :func:`~lmict.symbolic.machine.libtrig.sincos`.

        Returns
        -------
        dict of str to ndarray
            Output name -> ``(k, len(outputs[name]))`` array of that dtype, bit-identical to what the generated C
            computes (masks as their bit patterns, selects by bit operations, lmict's sin and cos).

        Raises
        ------
        CodegenError
            For an operation without a numpy evaluation (:func:`build_program` makes none).
        KeyError
            For a precision other than ``"double"`` or ``"single"``.
        """
        tc = CONSTANTS[precision]
        dt, bt = tc.dtype, tc.bits_dtype
        X = np.asarray(X, dt)
        k = X.shape[0]
        sign = bt(tc.width - 1)
        vals: list[np.ndarray | None] = [None] * len(self.values)
        trig: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        with np.errstate(all="ignore"):
            for i, v in enumerate(self.values):
                a = [vals[j] for j in v.args]
                op = v.op
                if op == "const":
                    r = np.full(k, dt(v.const))
                elif op == "input":
                    r = X[:, int(v.const)].copy()
                elif op in ("sin", "cos"):
                    key = v.args[0]
                    if key not in trig:
                        trig[key] = sincos(a[0], precision)
                    r = trig[key][0 if op == "sin" else 1]
                elif op in _REAL_OPS or op in _LIBM.values():
                    r = _real_value(op, a, dt)
                elif op == "lt":
                    r = _signmask(_lt_operand(a[0], a[1], self._zero_fix(v), dt), bt, sign)
                elif op in _BIT_OPS:
                    r = _bit_value(op, a, k, dt, bt, sign)
                else:  # pragma: no cover - build_program only makes the ops above
                    raise CodegenError(f"no numpy evaluation of {op}")
                vals[i] = r
        return {nm: np.stack([vals[j] for j in idx], axis=1) if idx else np.zeros((k, 0), dt)
                for nm, idx in self.outputs.items()}

    def _zero_fix(self, v: Value) -> bool:
        """Whether ``a < b`` needs ``+ 0`` after ``a - b`` (a = -0, b = +0 would give -0 < 0)."""
        return not any(self.values[j].op == "const" and self.values[j].const != 0 for j in v.args)


#: the real operations :func:`_real_value` evaluates (besides the libm functions)
_REAL_OPS = frozenset({"add", "sub", "mul", "div", "neg", "abs", "sq", "twice", "inv", "sqrt", "copy"})
#: the operations on masks (and between masks and reals) :func:`_bit_value` evaluates
_BIT_OPS = frozenset({"ne", "not", "and", "or", "select", "clamp01", "tomask", "toreal"})


def _signmask(a, bt, sign):
    """All ones where the sign bit of ``a`` is set, else zero (the mask of ``a < 0``, -0 included)."""
    return bt(0) - (a.view(bt) >> sign)


def _real_value(op: str, a: list, dt):
    """One real operation in the precision ``dt``, as the C computes it (libm's functions by numpy's)."""
    if op == "add":
        return a[0] + a[1]
    if op == "sub":
        return a[0] - a[1]
    if op == "mul":
        return a[0] * a[1]
    if op == "div":
        return a[0] / a[1]
    if op == "neg":
        return -a[0]
    if op == "abs":
        return np.abs(a[0])
    if op == "sq":
        return a[0] * a[0]
    if op == "twice":
        return a[0] + a[0]
    if op == "inv":
        return dt(1.0) / a[0]
    if op == "sqrt":
        return np.sqrt(a[0])
    if op == "copy":
        return a[0].copy()
    return getattr(np, {"asin": "arcsin", "acos": "arccos", "atan": "arctan"}.get(op, op))(a[0])


def _bit_value(op: str, a: list, k: int, dt, bt, sign):
    """One operation on masks (all ones or zero, of the bits dtype ``bt``) by bit arithmetic, without a branch."""
    if op == "ne":
        d = (a[0] - a[1]).view(bt) << bt(1)
        return bt(0) - ((d | (bt(0) - d)) >> sign)
    if op == "not":
        return ~a[0]
    if op == "and":
        return a[0] & a[1]
    if op == "or":
        return a[0] | a[1]
    if op == "select":
        return ((a[1].view(bt) & a[0]) | (a[2].view(bt) & ~a[0])).view(dt)
    if op == "clamp01":
        b = a[0].view(bt)
        t = b & ~(bt(0) - (b >> sign))
        one = np.full(k, dt(1.0)).view(bt)
        below = bt(0) - ((t - one) >> sign)
        return ((t & below) | (one & ~below)).view(dt)
    if op == "tomask":  # real 0/1 -> mask (a nonzero real gives all ones)
        d = a[0].view(bt) << bt(1)
        return bt(0) - ((d | (bt(0) - d)) >> sign)
    return (np.full(k, dt(1.0)).view(bt) & a[0]).view(dt)  # toreal


def _lt_operand(a, b, zero_fix: bool, dt):
    d = a - b
    return d + dt(0.0) if zero_fix else d


# ------------------------------------------------------------------------------------ construction
class _Builder:
    def __init__(self) -> None:
        self.values: list[Value] = []
        self.memo: dict[tuple, int] = {}

    def add(self, v: Value) -> int:
        key = (v.op, v.args, v.const if v.op in ("const", "input") else None, v.kind)
        if key in self.memo:
            return self.memo[key]
        self.values.append(v)
        self.memo[key] = len(self.values) - 1
        return len(self.values) - 1

    def kind(self, i: int) -> str:
        return self.values[i].kind

    def real(self, i: int) -> int:
        return self.add(Value("toreal", (i,))) if self.kind(i) == "mask" else i

    def mask(self, i: int) -> int:
        return self.add(Value("tomask", (i,), kind="mask")) if self.kind(i) == "real" else i


def build_program(f: ca.Function, out_names: tuple[str, ...], *, reciprocals: bool = RECIPROCALS) -> Program:
    """Decode ``f`` (one input x, outputs named ``out_names``) into a rewritten :class:`Program`;
    ``reciprocals``: several divisions by one value become one reciprocal and products.

    Parameters
    ----------
    f : casadi.Function
        An SX Function of one input (the law's state or ``y``), CSE on.
    out_names : tuple of str
        The names of ``f``'s outputs, in order (``("tau", "V", "w")``).
    reciprocals : bool
        Replace several divisions by one value with one reciprocal and products (:data:`RECIPROCALS`: off for
        the stabilizing law, whose C is fixed).

    Returns
    -------
    Program
        The SSA program after the rewrites of the module docstring (selects, clamps, shared sin/cos, reciprocals
        of powers of two), dead values removed; ``n_in`` is the input's number of nonzeros.

    Raises
    ------
    CodegenError
        If ``f`` is not an SX Function, holds a NaN constant, or uses an operation without a C form in lmict.
    """
    if not f.is_a("SXFunction"):
        raise CodegenError(f"the control law must be an SX Function, not {f.class_name()}")
    b = _Builder()
    reg: dict[int, int] = {}  # CasADi work register -> value
    outs: dict[str, list[int]] = {nm: [0] * f.nnz_out(i) for i, nm in enumerate(out_names)}
    for k in range(f.n_instructions()):
        op = int(f.instruction_id(k))
        o = [int(v) for v in f.instruction_output(k)]
        a = [int(v) for v in f.instruction_input(k)]
        if op == int(ca.OP_CONST):
            c = float(f.instruction_constant(k))
            if math.isnan(c):
                raise CodegenError("a NaN constant in the control law; refusing to generate C")
            reg[o[0]] = b.add(Value("const", (), c))
        elif op == int(ca.OP_INPUT):
            reg[o[0]] = b.add(Value("input", (), float(a[1])))
        elif op == int(ca.OP_OUTPUT):
            outs[out_names[o[0]]][o[1]] = b.real(reg[a[0]])
        elif op in _BINARY:
            x, y = b.real(reg[a[0]]), b.real(reg[a[1]])
            c = b.values[y].const if b.values[y].op == "const" else None
            if _BINARY[op] == "div" and c is not None and _exact_reciprocal(c):
                # x / 2^k and x * 2^-k are the same real, so the same double: a product, not a division
                reg[o[0]] = b.add(Value("mul", (x, b.add(Value("const", (), 1.0 / c)))))
            else:
                reg[o[0]] = b.add(Value(_BINARY[op], (x, y)))
        elif op in _UNARY:
            reg[o[0]] = b.add(Value(_UNARY[op], (b.real(reg[a[0]]),)))
        elif op in (int(ca.OP_SIN), int(ca.OP_COS)):
            reg[o[0]] = b.add(Value("sin" if op == int(ca.OP_SIN) else "cos", (b.real(reg[a[0]]),)))
        elif op in _LIBM:
            reg[o[0]] = b.add(Value(_LIBM[op], (b.real(reg[a[0]]),)))
        elif op in _COMPARE:
            x, y = b.real(reg[a[0]]), b.real(reg[a[1]])
            name = _COMPARE[op]
            if name == "lt":
                reg[o[0]] = b.add(Value("lt", (x, y), kind="mask"))
            elif name == "le":  # a <= b  <=>  not (b < a)
                reg[o[0]] = b.add(Value("not", (b.add(Value("lt", (y, x), kind="mask")),), kind="mask"))
            elif name == "ne":
                reg[o[0]] = b.add(Value("ne", (x, y), kind="mask"))
            else:
                reg[o[0]] = b.add(Value("not", (b.add(Value("ne", (x, y), kind="mask")),), kind="mask"))
        elif op == int(ca.OP_NOT):
            reg[o[0]] = b.add(Value("not", (b.mask(reg[a[0]]),), kind="mask"))
        elif op in (int(ca.OP_AND), int(ca.OP_OR)):
            reg[o[0]] = b.add(Value("and" if op == int(ca.OP_AND) else "or",
                                    (b.mask(reg[a[0]]), b.mask(reg[a[1]])), kind="mask"))
        elif op == int(ca.OP_IF_ELSE_ZERO):
            zero = b.add(Value("const", (), 0.0))
            reg[o[0]] = b.add(Value("select", (b.mask(reg[a[0]]), b.real(reg[a[1]]), zero)))
        elif op in (int(ca.OP_FMIN), int(ca.OP_FMAX)):
            x, y = b.real(reg[a[0]]), b.real(reg[a[1]])
            # fmax(x, y) = (y < x) ? x : y ; fmin(x, y) = (x < y) ? x : y
            m = b.add(Value("lt", (y, x) if op == int(ca.OP_FMAX) else (x, y), kind="mask"))
            reg[o[0]] = b.add(Value("select", (m, x, y)))
        else:
            raise CodegenError(f"operation {OPNAME.get(op, op)} in the control law has no C form in lmict "
                               "(supported: arithmetic, sqrt, sin, cos, tan, exp, log, atan, asin, acos, tanh, "
                               "sinh, cosh, comparisons, if_else, fmin, fmax, fabs)")
    prog = Program(tuple(b.values), {nm: tuple(v) for nm, v in outs.items()}, int(f.nnz_in(0)))
    for rewrite in (_merge_select_pairs, _clamps, *((_reciprocals,) if reciprocals else ())):
        prog = _dce(rewrite(prog))
    return prog


def _exact_reciprocal(c: float) -> bool:
    """Whether ``c`` is a power of two whose reciprocal is a normal double and a normal float (so that
    ``x / c == x * (1 / c)`` bit for bit in both precisions, for every x: one rounding of the same real)."""
    if not math.isfinite(c) or c == 0.0:
        return False
    m, e = math.frexp(abs(c))
    return m == 0.5 and -120 <= e - 1 <= 120


def _exact_in_float(prog: Program, i: int) -> bool:
    """Whether value i is computed without rounding from the inputs (an input, or - and |.| of one)."""
    v = prog.values[i]
    return v.op == "input" or (v.op in ("neg", "abs", "copy") and _exact_in_float(prog, v.args[0]))


def _float_nearest(c: float) -> float:
    return float(np.float32(c))


def _float_outward(c: float, up: bool) -> float:
    f = np.float32(c)
    if float(f) != c and (float(f) < c) == up and np.isfinite(f):
        f = np.nextafter(f, np.float32(np.inf if up else -np.inf))
    return float(f)


def single_program(prog: Program) -> Program:
    """The program in single precision: constants rounded to the nearest float, except a comparison
    constant against an exactly computed operand, rounded outward so that the comparison of a float
    operand is *the same* as the comparison with the double constant (the status logic and the
    removable-singularity switches then decide exactly as in the double law).

    Parameters
    ----------
    prog : Program
        The double-precision program.

    Returns
    -------
    Program
        The same values with float32 constants.  Each outward-rounded comparison constant is a new value placed
        first (every other index shifted by their number); :attr:`Program.directed` maps it to the double it
        stands for.
    """
    values = list(prog.values)
    directed: dict[int, float] = {}
    extra: list[Value] = []
    for i, v in enumerate(prog.values):
        if v.op != "lt":
            continue
        a, b = v.args
        for pos, (other, c) in enumerate(((a, b), (b, a))):
            cv = prog.values[c]
            if cv.op == "const" and _exact_in_float(prog, other):
                up = pos == 0  # other < c: round c up; c < other: round c down
                extra.append(Value("const", (), _float_outward(cv.const, up)))
                idx = len(values) + len(extra) - 1
                directed[idx] = cv.const
                args = (a, idx) if pos == 0 else (idx, b)
                values[i] = replace(values[i], args=args)
    values = [replace(v, const=_float_nearest(v.const)) if v.op == "const" else v for v in values]
    # the new constants must precede their uses: place them first and shift every index
    n_new = len(extra)
    shift = {j: j + n_new for j in range(len(values))}
    shift.update({len(values) + k: k for k in range(n_new)})
    vals = [*extra, *(replace(v, args=tuple(shift[a] for a in v.args)) for v in values)]
    return Program(tuple(vals), {nm: tuple(shift[i] for i in idx) for nm, idx in prog.outputs.items()}, prog.n_in,
                   tuple(sorted((shift[i], c) for i, c in directed.items())))


def _rebuild(prog: Program, replace_at: dict[int, Value]) -> Program:
    """A copy of the program with some values replaced (operands re-indexed, duplicates merged)."""
    b = _Builder()
    new: dict[int, int] = {}
    for i, v in enumerate(prog.values):
        v = replace_at.get(i, v)
        if v.op == "_alias":
            new[i] = new[v.args[0]] if v.args[0] in new else b.add(prog.values[v.args[0]])
            continue
        new[i] = b.add(replace(v, args=tuple(new[a] for a in v.args)))
    return Program(tuple(b.values), {nm: tuple(new[i] for i in idx) for nm, idx in prog.outputs.items()}, prog.n_in)


def _dce(prog: Program) -> Program:
    """Drop values no output depends on (keeps the order)."""
    live = [False] * len(prog.values)
    for idx in prog.outputs.values():
        for i in idx:
            live[i] = True
    for i in range(len(prog.values) - 1, -1, -1):
        if live[i]:
            for a in prog.values[i].args:
                live[a] = True
    keep = [i for i in range(len(prog.values)) if live[i]]
    pos = {old: new for new, old in enumerate(keep)}
    vals = tuple(replace(prog.values[i], args=tuple(pos[a] for a in prog.values[i].args)) for i in keep)
    return Program(vals, {nm: tuple(pos[i] for i in idx) for nm, idx in prog.outputs.items()}, prog.n_in)


def _is_zero(prog: Program, i: int) -> bool:
    v = prog.values[i]
    return v.op == "const" and v.const == 0.0


def _merge_select_pairs(prog: Program) -> Program:
    """``select(m, a, 0) + select(not m, b, 0)`` -> ``select(m, a, b)`` (equal up to the sign of a zero)."""
    rep: dict[int, Value] = {}
    V = prog.values
    for i, v in enumerate(V):
        if v.op != "add":
            continue
        s, t = (V[j] for j in v.args)
        if not (s.op == t.op == "select" and _is_zero(prog, s.args[2]) and _is_zero(prog, t.args[2])):
            continue
        ms, mt = s.args[0], t.args[0]
        if V[mt].op == "not" and V[mt].args[0] == ms:
            rep[i] = Value("select", (ms, s.args[1], t.args[1]))
        elif V[ms].op == "not" and V[ms].args[0] == mt:
            rep[i] = Value("select", (mt, t.args[1], s.args[1]))
    return _rebuild(prog, rep) if rep else prog


def _clamps(prog: Program) -> Program:
    """``fmin(fmax(x, 0), 1)`` (two selects) -> ``clamp01(x)``."""
    V = prog.values
    rep: dict[int, Value] = {}
    for i, v in enumerate(V):
        if v.op != "select":
            continue
        m, t, one = v.args
        inner = V[t]
        if not (V[one].op == "const" and V[one].const == 1.0 and V[m].op == "lt" and V[m].args == (t, one)
                and inner.op == "select"):
            continue
        m2, x, zero = inner.args
        if _is_zero(prog, zero) and V[m2].op == "lt" and V[m2].args == (zero, x):
            rep[i] = Value("clamp01", (x,))
    return _rebuild(prog, rep) if rep else prog


def _reciprocals(prog: Program) -> Program:
    """Several divisions by one value -> one reciprocal and products (as a careful hand-written law)."""
    V = prog.values
    by_den: dict[int, list[int]] = {}
    for i, v in enumerate(V):
        if v.op == "div" and V[v.args[1]].op != "const":
            by_den.setdefault(v.args[1], []).append(i)
    shared = {d: idx for d, idx in by_den.items() if len(idx) >= 2}
    if not shared:
        return prog
    b = _Builder()
    new: dict[int, int] = {}
    inv: dict[int, int] = {}
    for i, v in enumerate(V):
        args = tuple(new[a] for a in v.args)
        if v.op == "div" and v.args[1] in shared:
            d = v.args[1]
            if d not in inv:
                inv[d] = b.add(Value("inv", (args[1],)))
            num = V[v.args[0]]
            new[i] = inv[d] if num.op == "const" and num.const == 1.0 else b.add(Value("mul", (args[0], inv[d])))
        else:
            new[i] = b.add(replace(v, args=args))
    return Program(tuple(b.values), {nm: tuple(new[i] for i in idx) for nm, idx in prog.outputs.items()}, prog.n_in)
