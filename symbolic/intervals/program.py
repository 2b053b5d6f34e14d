"""The interval program: an SX Function's instruction list, evaluated on boxes, floats or arb balls.

* :meth:`IntervalProgram.evaluate` - vectorized interval evaluation of a batch of ``K``
  boxes at once (one numpy array per work register), rounded outward;
* :meth:`IntervalProgram.evaluate_float` - plain double evaluation (for sampling);
* :meth:`IntervalProgram.evaluate_arb` - rigorous high-precision point evaluation with
  python-flint ``arb`` balls (a reference for testing).

The rounding model is described in :mod:`symbolic.intervals.ops` (constants
:data:`BASIC_ULPS` and :data:`LIBM_ULPS`).  The public entry points are re-exported by
:mod:`symbolic.intervals.enclosure`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..errors import BoxError, IntervalDomainError
from .arb import arb_binary, arb_unary
from .elementary import i_constpow
from .kernels import FLOAT_BINARY, FLOAT_UNARY, INTERVAL_BINARY, INTERVAL_UNARY
from .ops import SMOOTH_OPS, EvalContext, FloatArray, Interval, i_mul_const, op_name

logger = logging.getLogger(__name__)

_OP_INPUT = int(ca.OP_INPUT)
_OP_OUTPUT = int(ca.OP_OUTPUT)
_OP_CONST = int(ca.OP_CONST)
_OP_CONSTPOW = int(ca.OP_CONSTPOW)
_OP_POW = int(ca.OP_POW)
_OP_MUL = int(ca.OP_MUL)


@dataclass(frozen=True)
class _Instr:
    op: int
    out: tuple[int, ...]
    inp: tuple[int, ...]
    const: float


@dataclass(frozen=True)
class IntervalProgram:
    """The instruction list of an SX Function, ready for batched evaluation.

    Inputs and outputs are flattened: input column ``j`` is the ``j``-th structural nonzero
    of the concatenated inputs, output column ``i`` the ``i``-th nonzero of the outputs.

    Attributes
    ----------
    instructions
        The decoded instruction list.
    n_work
        Number of work registers.
    n_in, n_out
        Total number of input / output nonzeros.
    in_offsets, out_offsets
        Column offset of each Function input / output.
    """

    instructions: tuple[_Instr, ...]
    n_work: int
    n_in: int
    n_out: int
    in_offsets: tuple[int, ...]
    out_offsets: tuple[int, ...]

    @classmethod
    def from_function(cls, f: ca.Function) -> IntervalProgram:
        """Decode the instruction list of the SX Function ``f``.

        Parameters
        ----------
        f : casadi.Function
            An SX Function (any number of inputs and outputs, dense or sparse).

        Returns
        -------
        IntervalProgram
            Its instructions with the input and output offsets of the flattened columns.

        Raises
        ------
        IntervalDomainError
            If ``f`` is not an SX Function or uses an unsupported op.
        """
        if not f.is_a("SXFunction"):
            raise IntervalDomainError(
                f"interval evaluation needs an SX Function, got {f.class_name()} {f.name()!r}"
            )
        in_off = tuple(int(x) for x in np.cumsum([0] + [f.nnz_in(i) for i in range(f.n_in())]))
        out_off = tuple(int(x) for x in np.cumsum([0] + [f.nnz_out(i) for i in range(f.n_out())]))
        instrs = []
        for k in range(f.n_instructions()):
            op = int(f.instruction_id(k))
            if (op not in (_OP_INPUT, _OP_OUTPUT, _OP_CONST, _OP_CONSTPOW)
                    and op not in INTERVAL_UNARY and op not in INTERVAL_BINARY):
                raise IntervalDomainError(
                    f"{op_name(op)}: unsupported operation in interval evaluation of "
                    f"Function {f.name()!r} (instruction {k})"
                )
            instrs.append(_Instr(op, tuple(int(v) for v in f.instruction_output(k)),
                                 tuple(int(v) for v in f.instruction_input(k)),
                                 float(f.instruction_constant(k))))
        return cls(tuple(instrs), int(f.sz_w()), in_off[-1], out_off[-1], in_off, out_off)

    # ---------------------------------------------------------------------- queries
    def ops(self) -> frozenset[int]:
        """The set of op codes used.

        Returns
        -------
        frozenset of int
            The CasADi op codes of the instructions, including ``OP_INPUT``, ``OP_OUTPUT`` and ``OP_CONST``.
        """
        return frozenset(i.op for i in self.instructions)

    def is_smooth(self) -> bool:
        """Whether every op is smooth, so that the mean-value form applies.

        Returns
        -------
        bool
            True when :meth:`ops` is within :data:`~lmict.symbolic.intervals.ops.SMOOTH_OPS`.
        """
        return self.ops() <= SMOOTH_OPS

    def used_inputs(self) -> frozenset[int]:
        """Flattened input columns actually read by the instruction list.

        Returns
        -------
        frozenset of int
            The columns of the flattened input that some instruction reads (the others may be unbounded).
        """
        return frozenset(self.in_offsets[i.inp[0]] + i.inp[1] for i in self.instructions
                         if i.op == _OP_INPUT)

    # ------------------------------------------------------------------- evaluation
    def evaluate(
        self, lo: np.ndarray, hi: np.ndarray, *, strict: bool = True
    ) -> tuple[FloatArray, FloatArray, np.ndarray]:
        """Interval evaluation of a batch of boxes.

        Parameters
        ----------
        lo, hi
            Arrays of shape ``(K, n_in)`` with ``lo <= hi``.
        strict
            Raise :class:`IntervalDomainError` on a domain failure in any row (default);
            otherwise flag the row as invalid and return ``[-inf, inf]`` for it.

        Returns
        -------
        out_lo, out_hi : ndarray, shape (K, n_out)
            Rigorous, outward-rounded bounds of every output over every box.
        invalid : ndarray of bool, shape (K,)
            Rows on which a domain failure occurred (always all False when strict).

        Raises
        ------
        BoxError
            If ``lo, hi`` are not of shape ``(K, n_in)`` or some ``lo <= hi`` fails (NaN included).
        IntervalDomainError
            When strict, on the first domain failure (from the kernel's ``ctx.fail``).
        """
        lo = np.atleast_2d(np.asarray(lo, dtype=float))
        hi = np.atleast_2d(np.asarray(hi, dtype=float))
        if lo.shape != hi.shape or lo.shape[1] != self.n_in:
            raise BoxError(f"expected lo, hi of shape (K, {self.n_in}), got {lo.shape}, {hi.shape}")
        if np.any(~(lo <= hi)):
            raise BoxError("interval evaluation needs lo <= hi (and no NaN) in every box")
        k_rows = lo.shape[0]
        ctx = EvalContext(k_rows, strict)
        w: list[Interval | None] = [None] * self.n_work
        consts: dict[int, float] = {}
        out_lo = np.empty((k_rows, self.n_out))
        out_hi = np.empty((k_rows, self.n_out))
        with np.errstate(all="ignore"):
            for ins in self.instructions:
                op = ins.op
                if op == _OP_OUTPUT:
                    col = self.out_offsets[ins.out[0]] + ins.out[1]
                    r = w[ins.inp[0]]
                    out_lo[:, col], out_hi[:, col] = r  # type: ignore[misc]
                    continue
                dst = ins.out[0]
                if op == _OP_INPUT:
                    col = self.in_offsets[ins.inp[0]] + ins.inp[1]
                    val: Interval = (lo[:, col].copy(), hi[:, col].copy())
                    consts.pop(dst, None)
                elif op == _OP_CONST:
                    c = np.full(k_rows, ins.const)
                    val = (c, c)
                    consts[dst] = ins.const
                else:
                    x = w[ins.inp[0]]
                    if op == _OP_CONSTPOW or (op == _OP_POW and ins.inp[1] in consts):
                        val = i_constpow(ctx, x, consts[ins.inp[1]])  # type: ignore[arg-type]
                    elif op == _OP_MUL and ins.inp[1] in consts:
                        val = i_mul_const(x, consts[ins.inp[1]])  # type: ignore[arg-type]
                    elif op == _OP_MUL and ins.inp[0] in consts:
                        val = i_mul_const(w[ins.inp[1]], consts[ins.inp[0]])  # type: ignore[arg-type]
                    elif op in INTERVAL_UNARY:
                        val = INTERVAL_UNARY[op](ctx, x)  # type: ignore[arg-type]
                    else:
                        val = INTERVAL_BINARY[op](ctx, x, w[ins.inp[1]])  # type: ignore[arg-type]
                    consts.pop(dst, None)
                w[dst] = val
        if np.any(ctx.invalid):
            out_lo[ctx.invalid] = -np.inf
            out_hi[ctx.invalid] = np.inf
        return out_lo, out_hi, ctx.invalid

    def evaluate_float(self, x: np.ndarray) -> FloatArray:
        """Plain double evaluation at a batch of points ``x`` of shape ``(K, n_in)``.

        Domain failures give NaN (or inf), as in CasADi.

        Parameters
        ----------
        x : ndarray, shape (K, n_in)
            The points, one per row.

        Returns
        -------
        ndarray, shape (K, n_out)
            The outputs in IEEE double with numpy's kernels (sin, exp ... of libm), not an enclosure.
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        k_rows = x.shape[0]
        w: list[Any] = [None] * self.n_work
        out = np.empty((k_rows, self.n_out))
        with np.errstate(all="ignore"):
            for ins in self.instructions:
                op = ins.op
                if op == _OP_OUTPUT:
                    out[:, self.out_offsets[ins.out[0]] + ins.out[1]] = w[ins.inp[0]]
                elif op == _OP_INPUT:
                    w[ins.out[0]] = x[:, self.in_offsets[ins.inp[0]] + ins.inp[1]]
                elif op == _OP_CONST:
                    w[ins.out[0]] = np.full(k_rows, ins.const)
                elif op in FLOAT_UNARY:
                    w[ins.out[0]] = FLOAT_UNARY[op](w[ins.inp[0]])
                else:
                    w[ins.out[0]] = FLOAT_BINARY[op](w[ins.inp[0]], w[ins.inp[1]])
        return out

    def evaluate_arb(self, x: Sequence[Any], prec: int = 256) -> list[Any]:
        """Rigorous point evaluation with python-flint ``arb`` balls.

        Parameters
        ----------
        x
            ``n_in`` input values (floats are converted exactly; arb balls are used as is).
        prec
            Working precision in bits.

        Returns
        -------
        list of flint.arb
            One ball per output nonzero, guaranteed to contain the exact real value.

        Raises
        ------
        BoxError
            If ``x`` does not hold ``n_in`` values.
        IntervalDomainError
            If a comparison or a truth value cannot be decided at this precision, or an op has no arb kernel
            (:func:`~lmict.symbolic.intervals.arb.arb_unary`, :func:`~lmict.symbolic.intervals.arb.arb_binary`).
        """
        import flint

        if len(x) != self.n_in:
            raise BoxError(f"expected {self.n_in} input values, got {len(x)}")
        old = flint.ctx.prec
        flint.ctx.prec = prec
        try:
            w: list[Any] = [None] * self.n_work
            out: list[Any] = [None] * self.n_out
            for ins in self.instructions:
                op = ins.op
                if op == _OP_OUTPUT:
                    out[self.out_offsets[ins.out[0]] + ins.out[1]] = w[ins.inp[0]]
                elif op == _OP_INPUT:
                    w[ins.out[0]] = flint.arb(x[self.in_offsets[ins.inp[0]] + ins.inp[1]])
                elif op == _OP_CONST:
                    w[ins.out[0]] = flint.arb(ins.const)
                elif op in INTERVAL_UNARY:
                    w[ins.out[0]] = arb_unary(op, w[ins.inp[0]])
                else:
                    w[ins.out[0]] = arb_binary(op, w[ins.inp[0]], w[ins.inp[1]])
            return out
        finally:
            flint.ctx.prec = old


def interval_eval(f: ca.Function, lo: np.ndarray, hi: np.ndarray) -> tuple[FloatArray, FloatArray]:
    """Rigorous interval evaluation of the SX Function ``f`` over a batch of boxes.

    Parameters
    ----------
    f
        SX Function; its input nonzeros are concatenated into the columns of ``lo, hi``.
    lo, hi
        Arrays of shape ``(K, n_in)``.

    Returns
    -------
    out_lo, out_hi : ndarray, shape (K, n_out)

    Raises
    ------
    IntervalDomainError
        On a domain failure in any box or an unsupported op.
    """
    out_lo, out_hi, _ = IntervalProgram.from_function(f).evaluate(lo, hi)
    return out_lo, out_hi


def point_eval_arb(f: ca.Function, x: Sequence[Any], prec: int = 256) -> list[Any]:
    """High-precision rigorous point value of ``f`` at ``x`` (list of ``flint.arb``).

    Parameters
    ----------
    f : casadi.Function
        An SX Function; its input nonzeros are concatenated.
    x : sequence
        One value per input nonzero (anything ``flint.arb`` takes: a float is exact).
    prec : int
        The working precision in bits.

    Returns
    -------
    list of flint.arb
        One ball per output nonzero, containing the exact real value of ``f`` at ``x``.

    Raises
    ------
    IntervalDomainError
        From :meth:`IntervalProgram.from_function` or an arb kernel that cannot decide.
    BoxError
        If ``x`` does not have one value per input nonzero.
    """
    return IntervalProgram.from_function(f).evaluate_arb(x, prec)
