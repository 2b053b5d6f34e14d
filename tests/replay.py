"""An evaluation of a law's instruction list in 60-digit arithmetic (mpmath), sharing nothing with the C, the
numpy replay or lmict's rounding analysis: the exact law that the proved rounding bounds are stated against."""

from __future__ import annotations

from lmict.symbolic.machine.program import Program


def mp_replay(prog: Program, x: list[float]) -> dict[str, list]:
    """The program in 60-digit arithmetic with the true sin and cos (mpmath): the exact law that the double
    bound is stated against, evaluated by nothing the C or lmict's analysis shares."""
    import mpmath as mp

    mp.mp.dps = 60
    vals: list = []
    for v in prog.values:
        a = [vals[j] for j in v.args]
        op = v.op
        if op == "const":
            r = mp.mpf(v.const)
        elif op == "input":
            r = mp.mpf(x[int(v.const)])
        elif op in ("add", "sub", "mul", "div"):
            r = {"add": lambda p, q: p + q, "sub": lambda p, q: p - q, "mul": lambda p, q: p * q,
                 "div": lambda p, q: p / q}[op](a[0], a[1])
        elif op in ("neg", "abs", "sq", "twice", "inv", "copy", "sin", "cos", "sqrt", "clamp01"):
            r = {"neg": lambda p: -p, "abs": abs, "sq": lambda p: p * p, "twice": lambda p: p + p,
                 "inv": lambda p: 1 / p, "copy": lambda p: p, "sin": mp.sin, "cos": mp.cos, "sqrt": mp.sqrt,
                 "clamp01": lambda p: min(max(p, mp.mpf(0)), mp.mpf(1))}[op](a[0])
        elif op == "lt":
            r = bool(a[0] < a[1])
        elif op == "ne":
            r = bool(a[0] != a[1])
        elif op == "not":
            r = not a[0]
        elif op in ("and", "or"):
            r = (a[0] and a[1]) if op == "and" else (a[0] or a[1])
        elif op == "select":
            r = a[1] if a[0] else a[2]
        elif op == "tomask":
            r = bool(a[0] != 0)
        elif op == "toreal":
            r = mp.mpf(1) if a[0] else mp.mpf(0)
        else:
            raise AssertionError(f"no replay of {op}")
        vals.append(r)
    return {nm: [vals[j] for j in idx] for nm, idx in prog.outputs.items()}
