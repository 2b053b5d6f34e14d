"""C text of a kernel :class:`~lmict.symbolic.machine.program.Program`: straight-line statements, one SSA local each.

:func:`emit_c` writes ``const`` locals ``t<i>`` (masks ``m<i>``) for one state, or, with ``lanes``, the same
statements over a block of states (each local an array over the lanes, filled by a loop of constant count).
The pieces of C text every template needs are here too: the plant's name as a C identifier prefix
(:func:`c_identifier`), exact double literals (:func:`c_float`) and text safe in a comment (:func:`c_comment`).
"""

from __future__ import annotations

import keyword
import math
import re
import sys
from dataclasses import dataclass

import numpy as np

from ..symbolic.errors import CodegenError
from ..symbolic.machine.program import _LIBM, Program

C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float
for goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary""".split())
#: names a generated ``<name>.py`` may not have: it would shadow a module that it (or numpy) imports
PY_RESERVED = frozenset(sys.stdlib_module_names) | {"numpy", "lmict", "casadi"}


def _c_expr(op: str, a: list[str], precision: str, prefix: str) -> str | None:
    """C expression of a real-valued operation on the operand names ``a`` (None: not arithmetic)."""
    one = c_real(1.0, precision)
    f = "f" if precision == "single" else ""
    table = {
        "add": f"{a[0]} + {a[1]}" if len(a) > 1 else None, "sub": f"{a[0]} - {a[1]}" if len(a) > 1 else None,
        "mul": f"{a[0]} * {a[1]}" if len(a) > 1 else None, "div": f"{a[0]} / {a[1]}" if len(a) > 1 else None,
    }
    if op in table:
        return table[op]
    if op == "select":
        return f"{prefix}_sel({a[0]}, {a[1]}, {a[2]})"
    if op == "toreal":
        return f"{prefix}_real_of({prefix}_bits_of({one}) & {a[0]})"
    return {"neg": f"-{a[0]}", "abs": f"fabs{f}({a[0]})", "sq": f"{a[0]} * {a[0]}", "twice": f"{a[0]} + {a[0]}",
            "inv": f"{one} / {a[0]}", "sqrt": f"sqrt{f}({a[0]})", "copy": a[0],
            "clamp01": f"{prefix}_clamp01({a[0]})"}.get(op)



def _mask_expr(op: str, a: list[str], zero_fix: bool, precision: str, prefix: str) -> tuple[str, tuple[str, ...]]:
    """C expression of a mask operation on the operand names ``a`` (all bits set for true, none for false),
    and the helper it calls; ``zero_fix`` adds +0 to a difference whose sign could be that of -0."""
    if op == "lt":
        d = f"{a[0]} - {a[1]}"
        if zero_fix:
            d = f"({d}) + {c_real(0.0, precision)}"
        return f"{prefix}_signmask({d})", ("signmask",)
    if op == "ne":
        return f"{prefix}_nonzero_mask({a[0]} - {a[1]})", ("nonzero_mask",)
    if op == "tomask":
        return f"{prefix}_nonzero_mask({a[0]})", ("nonzero_mask",)
    logic = {"not": f"~{a[0]}", "and": f"{a[0]} & {a[1]}" if len(a) > 1 else None,
             "or": f"{a[0]} | {a[1]}" if len(a) > 1 else None}.get(op)
    if logic is None:  # pragma: no cover
        raise CodegenError(f"no C form of mask operation {op}")
    return logic, ()


@dataclass(frozen=True)
class CText:
    """The C statements of a program and the helpers they use."""

    statements: tuple[str, ...]
    outputs: dict[str, tuple[str, ...]]
    helpers: frozenset[str]
    libm: tuple[str, ...]


def c_real(v: float, precision: str) -> str:
    """A literal of the floating type that is exactly ``v`` rounded to it (``f`` suffix in single).

    Parameters
    ----------
    v : float
        The value; in single precision it must already be a float32 (round it first, e.g. with
        ``np.float32``), so that the literal is exact.
    precision : {"double", "single"}
        The C floating type of the literal.

    Returns
    -------
    str
        The shortest decimal that reads back as ``v`` (``repr`` in double, numpy's float32 text plus ``f``
        in single), parenthesized when negative; ``HUGE_VAL``/``HUGE_VALF`` for an infinity.

    Raises
    ------
    CodegenError
        In single precision, when ``v`` is not exactly a float32.
    """
    v = float(v)
    if math.isinf(v):
        return ("HUGE_VALF" if precision == "single" else "HUGE_VAL") if v > 0 else (
            "(-HUGE_VALF)" if precision == "single" else "(-HUGE_VAL)")
    if precision == "single":
        f32 = np.float32(v)
        if float(f32) != v:
            raise CodegenError(f"constant {v!r} is not a float; round it before emitting single-precision C")
        r = str(f32).replace("e+", "e")  # numpy prints the shortest decimal that reads back as this float
        if "e" not in r and "." not in r:
            r += ".0"
        return f"({r}f)" if r.startswith("-") else f"{r}f"
    r = repr(v)
    if "e" not in r and "." not in r:
        r += ".0"
    return f"({r})" if r.startswith("-") else r


def emit_c(prog: Program, prefix: str, precision: str, *, input_name: str = "x", lanes: str | None = None) -> CText:
    """C statements (``const`` SSA locals ``t<i>``, masks ``m<i>``) computing the program's outputs.

    With ``lanes`` (the name of a C constant L), the same statements for L states at once: every local is
    an array over the lanes filled by its own loop ``for (j = 0; j < L; ++j)`` (a loop of a constant count,
    no branch on the data), the inputs are ``input_name[k][j]`` and the outputs' names carry ``[j]``.
    Lane j computes exactly what the scalar statements compute for its state (same operations, same
    order), while the compiler may interleave or vectorize the lanes.

    Parameters
    ----------
    prog : Program
        The straight-line kernel (:mod:`lmict.symbolic.machine.program`), in the precision to emit
        (:func:`~lmict.symbolic.machine.program.single_program` for single).
    prefix : str
        The C identifier prefix of the plant (:func:`lmict.codegen.sources.c_identifier`): the helpers are
        ``<prefix>_sincos``, ``<prefix>_sel``, ``<prefix>_signmask``, ... and the mask type ``<prefix>_bits``.
    precision : {"double", "single"}
        The floating type of every local and literal.
    input_name : str, optional
        The C name of the input array (``x``; ``y`` for the tracking kernel).
    lanes : str, optional
        The C constant L of the lane count; None emits the scalar statements for one state.

    Returns
    -------
    CText
        The statements, the C names of each output's entries (``outputs["tau"]``, ``["V"]``, ``["w"]``), the
        helpers the statements call and the libm functions they use.

    Raises
    ------
    CodegenError
        When the program holds an operation that has no C form.
    """
    real = "float" if precision == "single" else "double"
    bits = f"{prefix}_bits"
    V = prog.values
    names: list[str] = [""] * len(V)
    lines: list[str] = []
    helpers: set[str] = set()
    trig: dict[int, str] = {}
    lane = "[j]" if lanes else ""

    def lit(i: int) -> str:
        return c_real(V[i].const, precision)

    def define(ctype: str, nm: str, expr: str) -> None:
        if lanes:
            lines.append(f"{ctype} {nm}[{lanes}];")
            lines.append(f"for (j = 0; j < {lanes}; ++j) {nm}[j] = {expr};")
        else:
            lines.append(f"const {ctype} {nm} = {expr};")

    for i, v in enumerate(V):
        a = [names[j] for j in v.args]
        op = v.op
        if op == "const":
            names[i] = lit(i)
            continue
        if op == "input":
            names[i] = f"{input_name}[{int(v.const)}]{lane}"
            continue
        nm = f"m{i}" if v.kind == "mask" else f"t{i}"
        names[i] = nm + lane
        if op in ("sin", "cos"):
            key = v.args[0]
            if key not in trig:
                trig[key] = f"sc{i}"
                if lanes:
                    lines.append(f"{real} sc{i}_s[{lanes}], sc{i}_c[{lanes}];")
                    lines.append(f"for (j = 0; j < {lanes}; ++j) {prefix}_sincos({a[0]}, &sc{i}_s[j], &sc{i}_c[j]);")
                else:
                    lines.append(f"{real} sc{i}_s, sc{i}_c;")
                    lines.append(f"{prefix}_sincos({a[0]}, &sc{i}_s, &sc{i}_c);")
                helpers.add("sincos")
            names[i] = f"{trig[key]}_{'s' if op == 'sin' else 'c'}{lane}"
            continue
        if v.kind == "mask":
            expr, helper = _mask_expr(op, a, prog._zero_fix(v) if op == "lt" else False, precision, prefix)
            helpers.update(helper)
            define(bits, nm, expr)
            continue
        expr = _c_expr(op, a, precision, prefix)
        if expr is None and op in _LIBM.values():
            fn = op + ("f" if precision == "single" else "")
            define(real, nm, f"{fn}({a[0]})")
            continue
        if expr is None:  # pragma: no cover
            raise CodegenError(f"no C form of {op}")
        if op in ("select", "toreal"):
            helpers.add("sel")
        if op == "clamp01":
            helpers.add("clamp01")
        define(real, nm, expr)
    outs = {nm: tuple(names[i] for i in idx) for nm, idx in prog.outputs.items()}
    if helpers & {"sel", "signmask", "nonzero_mask", "clamp01", "sincos"}:
        helpers.add("bits")
    return CText(tuple(lines), outs, frozenset(helpers), prog.libm)


# ------------------------------------------------------------------------ identifiers, literals, comments
def c_identifier(name: str) -> str:
    """The plant name as a C identifier prefix: ``-``, ``.`` and spaces become ``_``; anything else
    that is not a valid, unreserved C identifier is a :class:`CodegenError`.

    Parameters
    ----------
    name : str
        The plant's name (or the ``--name`` the user gave).

    Returns
    -------
    str
        The prefix of every C name and of the generated files (``<prefix>.c``, ``<prefix>.py``).

    Raises
    ------
    CodegenError
        When the name is empty; is not letters, digits and ``_`` not starting with a digit (after the
        replacements); is a C keyword; starts with ``_``, ``casadi`` or ``lmict``; is longer than 40
        characters; or is a Python keyword or the name of a module the wrapper would shadow.
    """
    if not isinstance(name, str) or not name:
        raise CodegenError(f"plant name {name!r} cannot be a C identifier: it is empty")
    s = re.sub(r"[-. ]", "_", name)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", s):
        hint = re.sub(r"[^A-Za-z0-9_]", "_", s).lstrip("0123456789_") or "plant"
        raise CodegenError(f"plant name {name!r} cannot be a C identifier prefix: use letters, digits and _ "
                           f"only, not starting with a digit (e.g. {hint!r})")
    if s in C_KEYWORDS or s.upper() in C_KEYWORDS:
        raise CodegenError(f"plant name {name!r} is a C keyword; rename the plant")
    if s.startswith("_") or s.lower().startswith("casadi") or s.lower().startswith("lmict"):
        raise CodegenError(f"plant name {name!r}: identifiers starting with '_', 'casadi' or 'lmict' are reserved; "
                           "rename the plant")
    if len(s) > 40:
        raise CodegenError(f"plant name {name!r} is longer than 40 characters; use a shorter name")
    if keyword.iskeyword(s) or s in PY_RESERVED:
        raise CodegenError(f"plant name {name!r}: the generated wrapper {s}.py would shadow the Python module "
                           f"{s!r} (or be a keyword); rename the plant (e.g. {s + '_plant'!r})")
    return s


def c_float(v: float) -> str:
    """A double literal that round-trips exactly (``repr``; ``HUGE_VAL`` for infinities).

    Parameters
    ----------
    v : float
        A constant of the design (an entry of P, F, a bound, a parameter).

    Returns
    -------
    str
        ``repr(v)``, with ``.0`` added to an integral value; ``HUGE_VAL`` / ``(-HUGE_VAL)`` for +-inf.

    Raises
    ------
    CodegenError
        When ``v`` is NaN (a design never holds one: C generation is refused rather than emit ``NAN``).
    """
    v = float(v)
    if math.isnan(v):
        raise CodegenError("NaN constant in the design; refusing to generate C")
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "(-HUGE_VAL)"
    r = repr(v)
    return r + ".0" if "e" not in r and "." not in r else r


def c_comment(text: str) -> str:
    """Text safe inside a C block comment.

    Parameters
    ----------
    text : object
        Anything the templates quote in a comment (a plant name, a note, a source); converted with ``str``.

    Returns
    -------
    str
        The text with ``*/`` and ``/*`` broken apart (``* /``, ``/ *``), so that it cannot close or nest the
        comment.
    """
    return str(text).replace("*/", "* /").replace("/*", "/ *")
