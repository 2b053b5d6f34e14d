"""Rewrites of a kernel program that change its roundings, not its real value: for the tracking law.

The stabilizing law's program keeps CasADi's operation order (its C, ``generated/`` and its embedded
counts are fixed by it).  The tracking law's step is latency-bound (a single call on the host), so two
rewrites shorten its longest dependency chain:

* :func:`fold_constants`: :math:`c\\,(d\\,z) \\to (c d)\\,z`, the product of the constants rounded once;
* :func:`rebalance`: a chain of ``+`` (or of ``*``) over values used once is regrouped so that the
  operands that are ready last are combined last (the two earliest first, as in Huffman's algorithm),
  which a compiler may not do itself: IEEE arithmetic is not associative.

Both change the computed law by a few roundings (a relative :math:`2^{-52}` per operation, far inside
the implementation budget of :mod:`lmict.symbolic.sector.errorbudget`); the C and its numpy replay stay equal
bit for bit (the replay runs the rewritten program), the Python law is matched to 1e-12 (tests), and the
precision analysis of :mod:`lmict.symbolic.machine.rounding` runs on the rewritten program.
"""

from __future__ import annotations

import heapq
from dataclasses import replace

from .program import Program, Value, _Builder, _dce

#: a folded constant must be a normal number in both precisions, far from their limits
FOLD_RANGE = (1e-30, 1e30)
#: rough latencies, in units of one add or multiply, for the depth that :func:`rebalance` minimizes
LATENCY = {"const": 0, "input": 0, "div": 4, "inv": 4, "sin": 12, "cos": 12, "sqrt": 5}


def _outputs(prog: Program, new: dict[int, int]) -> dict[str, tuple[int, ...]]:
    return {nm: tuple(new[i] for i in idx) for nm, idx in prog.outputs.items()}


def fold_constants(prog: Program) -> Program:
    """``c * (d * z) -> (c d) * z`` wherever c d is a normal number of both precisions (one product
    fewer on the path to z's use).

    Parameters
    ----------
    prog : Program
        A (double-precision) kernel program.

    Returns
    -------
    Program
        The program with each such pair of products folded into one (the constant ``c d`` rounded once to
        double), dead values removed; equal to ``prog`` in real arithmetic, not in its roundings.
    """
    V = prog.values
    b = _Builder()
    new: dict[int, int] = {}

    def const_times(i):  # (c, z) when value i is c * z or z * c with c a constant
        v = V[i]
        if v.op != "mul":
            return None
        x, y = v.args
        if V[x].op == "const":
            return V[x].const, y
        if V[y].op == "const":
            return V[y].const, x
        return None

    for i, v in enumerate(V):
        outer = const_times(i)
        inner = const_times(outer[1]) if outer else None
        if inner is not None:
            c = outer[0] * inner[0]
            if FOLD_RANGE[0] <= abs(c) <= FOLD_RANGE[1]:
                new[i] = b.add(Value("mul", (b.add(Value("const", (), c)), new[inner[1]])))
                continue
        new[i] = b.add(replace(v, args=tuple(new[a] for a in v.args)))
    return _dce(Program(tuple(b.values), _outputs(prog, new), prog.n_in))


def rebalance(prog: Program, keep: tuple[str, ...] = ("V",)) -> Program:
    """Regroup every chain of ``add`` (or ``mul``) whose inner values are used once (and are not outputs)
    so that the chain's result is ready as early as the operands allow; a chain is kept as it is unless
    the regrouping makes it strictly earlier.  The values the outputs ``keep`` depend on are left in their
    order (V: the ellipsoid bit of a state on the ellipsoid's surface is then the one a hand-written law
    computing V in that order gets).

    Parameters
    ----------
    prog : Program
        A kernel program.
    keep : tuple of str
        Outputs whose values keep their order of operations.

    Returns
    -------
    Program
        The regrouped program (the same real value; sums and products associated differently), dead values
        removed.
    """
    V = prog.values
    uses = prog.uses()
    is_out = {i for idx in prog.outputs.values() for i in idx}
    kept: set[int] = set()
    stack = [i for nm in keep for i in prog.outputs.get(nm, ())]
    while stack:
        i = stack.pop()
        if i not in kept:
            kept.add(i)
            stack.extend(V[i].args)

    def leaves(root, op):  # the operands of the chain rooted at ``root``, left to right (no recursion)
        out, stack = [], list(reversed(V[root].args))
        while stack:
            i = stack.pop()
            if V[i].op == op and len(uses[i]) == 1 and i not in is_out:
                stack.extend(reversed(V[i].args))
            else:
                out.append(i)
        return out

    b = _Builder()
    new: dict[int, int] = {}
    new_depth: dict[int, int] = {}
    absorbed = set()  # inner values of a rewritten chain (their single use is the chain's root)
    roots = {}
    for i in range(len(V) - 1, -1, -1):  # outermost chains first: an inner node belongs to its root's chain
        v = V[i]
        if v.op in ("add", "mul") and i not in absorbed and i not in kept:
            lv = leaves(i, v.op)
            if len(lv) > 2:
                roots[i] = lv
                stack = list(v.args)
                while stack:
                    a = stack.pop()
                    if V[a].op == v.op and len(uses[a]) == 1 and a not in is_out:
                        absorbed.add(a)
                        stack.extend(V[a].args)
    for i, v in enumerate(V):
        if i in roots:
            heap = [(new_depth[a], n, new[a]) for n, a in enumerate(roots[i])]
            heapq.heapify(heap)
            tie = len(heap)
            while len(heap) > 1:
                d1, _, x = heapq.heappop(heap)
                d2, _, y = heapq.heappop(heap)
                heapq.heappush(heap, (max(d1, d2) + 1, tie, b.add(Value(v.op, (x, y)))))
                tie += 1
            d, _, top = heap[0]
            if d < 1 + max(new_depth[a] for a in v.args):  # earlier than the chain as it was
                new[i], new_depth[i] = top, d
                continue
        new[i] = b.add(replace(v, args=tuple(new[a] for a in v.args)))
        new_depth[i] = LATENCY.get(v.op, 1) + max((new_depth[a] for a in v.args), default=0)
    return _dce(Program(tuple(b.values), _outputs(prog, new), prog.n_in))
