"""The law's own sin and cos: straight-line, branch-free, no libm (one routine computes both).

.. math::

    k = \\mathrm{nearest}(x\\cdot 16/\\pi),\\quad a = k\\pi/16,\\quad r = ((x - kP_1) - kP_2) - kP_3,\\\\
    \\sin x = \\sin a + (\\sin a\\,(\\cos r - 1) + \\cos a \\sin r),\\quad
    \\cos x = \\cos a + (\\cos a\\,(\\cos r - 1) - \\sin a \\sin r),

* the nearest integer is ``(y + 1.5·2^(p-1)) - 1.5·2^(p-1)`` (p = 53 or 24 significand bits), exact in
  round-to-nearest for :math:`|y| < 2^{p-2}`; the low five bits of ``y + 1.5·2^(p-1)`` *are* k mod 32,
  the index into tables of :math:`\\sin(j\\pi/16), \\cos(j\\pi/16)` (correctly rounded), so there is no
  float-to-int conversion (no undefined behaviour for any input) and no quadrant logic;
* :math:`P_1 + P_2 + P_3` is :math:`\\pi/16` split so that :math:`kP_1` and :math:`kP_2` are exact for
  :math:`|k| < 2^{K}` (Cody and Waite): the reduction is accurate for :math:`|x| \\le 2^K\\pi/16`
  (``accurate_range``), beyond that the result is finite but not accurate (or not finite: then the law
  reports status -2);
* :math:`\\sin r, \\cos r - 1` on :math:`|r| \\le \\pi/32` are Taylor polynomials, truncated where the
  Lagrange remainder is below a small fraction of a unit in the last place (``truncation``: a bound,
  not a sample);
* a NaN or infinite x gives NaN (as libm does): k is then infinite or NaN and r = x - k P1 is NaN.

Every operation is IEEE arithmetic, an integer operation on the bits or a table read, so the routine
computes bit-identical results on every IEEE-754 machine that evaluates float in float and double in
double (x86-64 SSE, Cortex-M4F/M7), provided the compiler does not contract a*b+c into a fused
multiply-add (``-ffp-contract=off``; the default of ``-std=c99``) and does not reassociate (no
``-ffast-math``).  :func:`sincos` is the same computation in numpy (it predicts the C bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np

#: table size: a = k pi / (N/2), |r| <= pi / N
N_TABLE = 32
#: pi to 60 digits (the tables and the split of pi/16 are computed from it; tests check it against mpmath)
PI_60 = Decimal("3.14159265358979323846264338327950288419716939937510582097494")


def _round_to(q: Fraction, dtype) -> float:
    """The value of ``dtype`` nearest to the rational q (ties to even), without double rounding."""
    x = dtype(float(q))
    best = None
    bits = np.uint32 if dtype is np.float32 else np.uint64
    for cand in (np.nextafter(x, dtype(-np.inf)), x, np.nextafter(x, dtype(np.inf))):
        d = abs(Fraction(float(cand)) - q)
        if best is None or d < best[0] or (d == best[0] and int(np.array(cand).view(bits)) % 2 == 0):
            best = (d, cand)
    return float(best[1])


def _sin_cos_decimal(z: Decimal) -> tuple[Decimal, Decimal]:
    """sin z and cos z to the context precision by their Taylor series (|z| <= 2 pi)."""
    s, c, term_s, term_c, n = Decimal(0), Decimal(0), z, Decimal(1), 0
    while True:
        s += term_s
        c += term_c
        n += 2
        term_s = -term_s * z * z / (n * (n + 1))
        term_c = -term_c * z * z / ((n - 1) * n)
        if abs(term_s) < Decimal(10) ** -70 and abs(term_c) < Decimal(10) ** -70:
            return s, c


def _split(value: Decimal, bits: int, last_bits: int, dtype) -> tuple[float, float, float]:
    """value = P1 + P2 + P3 + tiny: P1, P2 truncated to ``bits`` significant bits, P3 rounded to ``last_bits``."""
    out = []
    rest = Fraction(value)
    for nbits in (bits, bits, last_bits):
        e = math.floor(math.log2(float(rest)))
        scale = Fraction(2) ** (nbits - 1 - e)
        part = (Fraction(math.floor(rest * scale)) / scale) if nbits == bits else Fraction(
            _round_to(rest, np.float64 if dtype is np.float64 else np.float32))
        out.append(float(part))
        rest -= part
    return tuple(out)


@dataclass(frozen=True)
class TrigConstants:
    """The constants of :func:`sincos` in one precision (all exactly representable in it)."""

    precision: str
    dtype: type
    bits_dtype: type
    width: int
    scale: float  # N/(2 pi), rounded: y = x * scale
    shifter: float  # 1.5 * 2^(p-1)
    p1: float
    p2: float
    p3: float
    k_bits: int  # k P1 and k P2 are exact for |k| < 2^k_bits
    sin_coeffs: tuple[float, ...]  # S1.. of sin r = r + r^3 (S1 + r^2 (S2 + ...)), S_i = (-1)^i / (2i+1)!
    cos_coeffs: tuple[float, ...]  # C1.. of cos r - 1 = r^2 (C1 + r^2 (C2 + ...)), C_i = (-1)^i / (2i)!
    sin_table: tuple[float, ...]  # sin(j pi / 16), j = 0..31, correctly rounded
    cos_table: tuple[float, ...]

    @property
    def accurate_range(self) -> float:
        """|x| up to which the Cody-Waite reduction is exact in its first two steps."""
        return float(2 ** self.k_bits) * math.pi / (N_TABLE / 2)

    @property
    def sin_degree(self) -> int:
        """The degree of the sine polynomial, ``2 len(sin_coeffs) + 1`` (9 in double, 5 in single).
        """
        return 2 * len(self.sin_coeffs) + 1

    @property
    def cos_degree(self) -> int:
        """The degree of the polynomial of ``cos r - 1``, ``2 len(cos_coeffs)`` (10 in double, 4 in single).
        """
        return 2 * len(self.cos_coeffs)

    @property
    def truncation(self) -> tuple[float, float]:
        """Lagrange bounds of the Taylor remainders on |r| <= 1.001 pi/32 (a rounded k): relative to
        sin r (|R| / |r| <= r^(N+1) / (N+2)!) and absolute for cos r - 1 (<= r^(N+2) / (N+2)!)."""
        rmax = 1.001 * math.pi / N_TABLE
        ns, nc = self.sin_degree, self.cos_degree
        return (rmax ** (ns + 1) / math.factorial(ns + 2), rmax ** (nc + 2) / math.factorial(nc + 2))


def _taylor(start: int, count: int, dtype) -> tuple[float, ...]:
    return tuple(_round_to(Fraction((-1) ** i, math.factorial(2 * i + start)), dtype) for i in range(1, count + 1))


def _constants(precision: str, dtype, bits_dtype, width: int, split_bits: int, k_bits: int, ns: int,
               nc: int) -> TrigConstants:
    with localcontext() as ctx:
        ctx.prec = 80
        step = PI_60 / (N_TABLE // 2)
        table = [_sin_cos_decimal(step * j) for j in range(N_TABLE)]
        p1, p2, p3 = _split(step, split_bits, 53 if dtype is np.float64 else 24, dtype)
        scale = _round_to(Fraction(N_TABLE // 2) / Fraction(PI_60), dtype)
    p = 53 if dtype is np.float64 else 24
    return TrigConstants(
        precision=precision, dtype=dtype, bits_dtype=bits_dtype, width=width, scale=scale,
        shifter=1.5 * 2.0 ** (p - 1), p1=p1, p2=p2, p3=p3, k_bits=k_bits,
        sin_coeffs=_taylor(1, ns, dtype), cos_coeffs=_taylor(0, nc, dtype),
        sin_table=tuple(_round_to(Fraction(s), dtype) for s, _ in table),
        cos_table=tuple(_round_to(Fraction(c), dtype) for _, c in table))


#: double: pi/16 = P1 + P2 (33 bits each, k P_i exact for |k| < 2^20) + P3; sin to degree 9, cos - 1 to 10
DOUBLE = _constants("double", np.float64, np.uint64, 64, 33, 20, 4, 5)
#: single: P1, P2 of 12 bits (exact for |k| < 2^12); sin to degree 5, cos - 1 to degree 4
SINGLE = _constants("single", np.float32, np.uint32, 32, 12, 12, 2, 2)
CONSTANTS = {"double": DOUBLE, "single": SINGLE}


def horner_c(coeffs, literal, var: str = "r2") -> str:
    """``(c1 + r2 * (c2 + r2 * c3))`` in C (``literal(c)`` renders a coefficient).

    Parameters
    ----------
    coeffs : sequence of float
        The coefficients, constant term first (at least one).
    literal : callable
        ``literal(c) -> str``: the C literal of a coefficient in the law's precision.
    var : str
        The C variable of the polynomial (``r2``).

    Returns
    -------
    str
        The nested C expression, innermost the last coefficient.
    """
    text = literal(coeffs[-1])
    for c in reversed(coeffs[:-1]):
        text = f"({literal(c)} + {var} * {text})"
    return text


def horner_eval(coeffs, r2, dt):
    """numpy value in the order of :func:`horner_c`.

    Parameters
    ----------
    coeffs : sequence of float
        The coefficients, constant term first.
    r2 : ndarray
        The variable, of dtype ``dt``.
    dt : type
        ``numpy.float64`` or ``numpy.float32``: every coefficient is converted to it and every operation rounds in
        it.

    Returns
    -------
    ndarray
        The polynomial's value, bit-identical to the C of :func:`horner_c`.
    """
    acc = dt(coeffs[-1])
    for c in reversed(coeffs[:-1]):
        acc = dt(c) + r2 * acc
    return acc


def sincos(x: np.ndarray, precision: str = "double") -> tuple[np.ndarray, np.ndarray]:
    """The C routine in numpy, operation by operation (bit-identical to the generated C).

    Parameters
    ----------
    x : ndarray
        The arguments, any shape (converted to the precision's dtype).
    precision : str
        ``"double"`` or ``"single"``: the constants of :data:`CONSTANTS` and the dtype of every operation.

    Returns
    -------
    tuple of ndarray
        ``(sin x, cos x)`` of ``x``'s shape, as the generated C computes them: within the bounds of
        :func:`lmict.symbolic.machine.errorrules.trig_error` of the true values for ``|x|`` up to
        :attr:`TrigConstants.accurate_range`.
    """
    k = CONSTANTS[precision]
    dt, bt = k.dtype, k.bits_dtype
    with np.errstate(all="ignore"):
        x = np.asarray(x, dt)
        y = x * dt(k.scale)
        t = y + dt(k.shifter)
        kk = t - dt(k.shifter)
        i = (t.view(bt) & bt(N_TABLE - 1)).astype(np.intp)
        r = ((x - kk * dt(k.p1)) - kk * dt(k.p2)) - kk * dt(k.p3)
        r2 = r * r
        sr = r + (r * r2) * horner_eval(k.sin_coeffs, r2, dt)
        cm = r2 * horner_eval(k.cos_coeffs, r2, dt)
        sa = np.asarray(k.sin_table, dt)[i]
        ca = np.asarray(k.cos_table, dt)[i]
        s = sa + (sa * cm + ca * sr)
        c = ca + (ca * cm - sa * sr)
    return s, c
