"""Numbers for the refusal of an infeasible design: what to relax, and by how much, found on the certificate.

:func:`lmict.symbolic.design.synthesis.diagnose` names the constraint groups to blame; the searches here turn that
into options that certify, each by a bisection of a scale factor :math:`s \\in (0, 1)` in which every
step is one design as :func:`~lmict.symbolic.design.synthesis.synthesize` solves it (the margin loop and the exact
re-check of the LMIs), at most :data:`STEPS` designs and none started after :data:`SECONDS`:

* :func:`joint_relaxation` (no single group is to blame): alpha times s, tau_max (or a given mu) and the
  output bounds divided by s, x0 times s, together;
* :func:`smaller_box` (even the stability LMIs (12) alone are infeasible): the half-widths of the
  coordinates the widest nonlinearity depends on times s, the sector model, its bounds and the polytope
  rebuilt on that box.

The values offered are rounded (3 significant digits, in the relaxing direction) before they are tried,
so that what is printed is what was certified.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca

from ..errors import LmictError
from ..problem.box import Box
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .lmis import ConstraintGroup

log = logging.getLogger(__name__)

#: at most this many designs per search, and no new one started after this many seconds
STEPS = 8
SECONDS = 30.0
#: candidate torque boxes per design of a search whose box leaves the offset of (9) uncovered
TORQUE_STEPS = 5
#: significant digits of an offered value
DIGITS = 3


def _round(x: float, up: bool) -> float:
    """|x| rounded to :data:`DIGITS` significant digits away from 0 (``up``) or towards 0, sign kept."""
    if x == 0 or not math.isfinite(x):
        return x
    k = DIGITS - 1 - math.floor(math.log10(abs(x)))
    f = math.ceil if up else math.floor
    return math.copysign(f(abs(x) * 10.0 ** k) / 10.0 ** k, x)


@dataclass(frozen=True)
class Search:
    """A bisection on s: the largest certified s found (None: none) with what it certifies, the smallest
    failing s with what failed, the number of designs and the time."""

    s: float | None
    found: Any
    failed_s: float
    failed: Any
    solves: int
    seconds: float

    def how(self) -> str:
        return (f"bisection on the certificate, {self.solves} design{'s' if self.solves != 1 else ''}, "
                f"{self.seconds:.1f} s")


def bisect(candidate: Callable[[float], Any], certifies: Callable[[Any], bool], *, steps: int = STEPS,
           seconds: float = SECONDS) -> Search:
    """The largest s in (0, 1) whose ``candidate(s)`` ``certifies``, by bisection (s = 1 is known to fail)."""
    t0 = time.perf_counter()
    lo, hi, best, hi_c, n = 0.0, 1.0, None, None, 0
    while n < steps and time.perf_counter() - t0 < seconds:
        mid = 0.5 * (lo + hi)
        c = candidate(mid)
        n += 1
        try:
            ok = certifies(c)
        except LmictError as err:           # e.g. a box over which the model cannot be bounded
            log.info("remedy candidate %s refused: %s", c, err)
            ok = False
        if ok:
            lo, best = mid, (mid, c)
        else:
            hi, hi_c = mid, c
    return Search(None if best is None else best[0], None if best is None else best[1], hi, hi_c, n,
                  time.perf_counter() - t0)


def _verified(poly: Polytope, spec: DesignSpec) -> bool:
    """One design of ``spec`` on ``poly`` as synthesize solves it passes the exact re-check of its LMIs (where
    tau_max does not cover the offset of (9) over the box, as synthesize does: a torque box,
    :func:`lmict.symbolic.design.torquebox.search`, with :data:`TORQUE_STEPS` candidates)."""
    from ..errors import InfeasibleDesignError
    from . import torquebox
    from .certificate import formulation_of, half_widths_for
    from .synthesis import _solve_verified, input_bound

    f = formulation_of(poly, spec)
    try:
        mu, _ = input_bound(poly, spec)
    except InfeasibleDesignError:
        if not torquebox.applies(poly, spec):
            raise
        return torquebox.search(poly, spec, f, steps=TORQUE_STEPS, seconds=SECONDS / 4).s is not None
    return _solve_verified(poly, spec, mu, half_widths_for(poly, spec), f).verified


# ------------------------------------------------------------------ several groups together
def _relaxed(spec: DesignSpec, s: float, groups: Sequence[ConstraintGroup]) -> DesignSpec:
    G = ConstraintGroup
    ch: dict[str, Any] = {}
    if G.DECAY in groups:
        ch["alpha"] = _round(spec.alpha * s, up=False)
    if G.INPUT in groups:
        if spec.tau_max is not None:
            ch["tau_max"] = tuple(_round(t / s, up=True) for t in spec.tau_max)
        if spec.mu is not None:
            ch["mu"] = _round(spec.mu / s, up=True)
    if G.INITIAL in groups and spec.x0 is not None:
        ch["x0"] = tuple(_round(v * s, up=False) for v in spec.x0)
    if G.OUTPUT in groups and spec.outputs:
        ch["outputs"] = tuple(replace(o, bound=_round(o.bound / s, up=True)) for o in spec.outputs)
    return replace(spec, **ch)


def _vector(v: Sequence[float]) -> str:
    return ",".join(f"{x:g}" for x in v)


def _tuple(v: Sequence[float]) -> str:
    return ", ".join(f"{x:g}" for x in v) + ("," if len(v) == 1 else "")


def _spell(spec: DesignSpec, new: DesignSpec, names: Sequence[str]) -> tuple[str, str]:
    """The CLI options and the DesignSpec fields that take ``spec`` to ``new``."""
    cli, api = [], []
    if new.alpha != spec.alpha:
        cli.append(f"--alpha {new.alpha:g}")
        api.append(f"alpha={new.alpha:g}")
    if new.tau_max != spec.tau_max:
        cli.append(f"--tau-max {' '.join(f'{t:g}' for t in new.tau_max)}")
        api.append(f"tau_max=({_tuple(new.tau_max)})")
    if new.mu != spec.mu:
        cli.append(f"--mu {new.mu:g}")
        api.append(f"mu={new.mu:g}")
    if new.x0 != spec.x0:
        cli.append(f"--x0 {_vector(new.x0)}")
        api.append(f"x0=({_tuple(new.x0)})")
    if new.outputs != spec.outputs:
        for o in new.outputs:
            row = o.C[0] if len(o.C) == 1 else ()
            unit = [k for k, c in enumerate(row) if c != 0]
            if len(unit) == 1 and row[unit[0]] == 1.0 and unit[0] < len(names):
                cli.append(f"--output {names[unit[0]]}:{o.bound:g}")
        specs = [f"OutputSpec(({''.join(f'({_tuple(r)}), ' for r in o.C).rstrip(' ')}), {o.bound:g})"
                 for o in new.outputs]
        api.append(f"outputs=({', '.join(specs)},)")
    return " ".join(cli), ", ".join(api)


def joint_relaxation(poly: Polytope, spec: DesignSpec, groups: Sequence[ConstraintGroup]) -> str:
    """The remedy when only dropping several groups together makes the LMIs feasible: the least joint
    relaxation of the scalable ones (alpha, tau_max or mu, x0, output bounds) by the same factor that
    certifies, as options; the ellipsoid-in-box group is kept (its relaxation is a larger box)."""
    G = ConstraintGroup
    scalable = [g for g in groups if g in (G.DECAY, G.INPUT, G.INITIAL, G.OUTPUT)]
    if not scalable:
        return ""
    names = poly.sector.inversion.state_names
    found = bisect(lambda s: _relaxed(spec, s, scalable), lambda sp: _verified(poly, sp))
    what = ", ".join(map(str, scalable))
    if found.s is None:
        cli, _ = _spell(spec, found.failed, names) if found.failed is not None else ("", "")
        return (f" Relaxing {what} together by the same factor was not certified down to {cli} ({found.how()}): "
                "the ellipsoid-in-box constraint is to blame as well; a larger box or a smaller x0 may help.")
    cli, api = _spell(spec, found.found, names)
    failed = "the asked values" if found.failed is None else _spell(spec, found.failed, names)[0]
    return (f" Relaxing {what} together certifies: design with {cli}, the other options as they are "
            f"(DesignSpec({api})); found by {found.how()}; {failed} failed.")


# ------------------------------------------------------------------ a smaller box
def widest(poly: Polytope) -> tuple[int, list[int]] | None:
    """The z_j whose enclosure is widest relative to its size, and the bounded state coordinates it depends on."""
    zs = poly.bounds.z
    if not zs:
        return None
    sector = poly.sector
    e, box = sector.inversion.variables, sector.box

    def width(b) -> float:
        return (b.upper - b.lower) / max(abs(b.lower), abs(b.upper), 1e-300)

    j = max(range(len(zs)), key=lambda k: width(zs[k]))
    deps = [k for k in range(len(box.names)) if ca.depends_on(sector.z[j].expr, e[k])]
    return j, deps


def _scaled_box(box: Box, coords: Sequence[int], s: float) -> Box:
    lo, hi = list(box.lower), list(box.upper)
    for k in coords:
        lo[k], hi[k] = _round(lo[k] * s, up=False), _round(hi[k] * s, up=False)
    return Box(box.names, tuple(lo), tuple(hi), box.n_state)


def _box_polytope(poly: Polytope, box: Box) -> Polytope:
    """The polytope the pipeline builds on ``box``: the factorization (the same user one, else automatic)
    over it, its rigorous bounds, the vertices."""
    from ..sector.bounds import bound_sector
    from ..sector.factorization import UserFactorization, factorize
    from ..sector.polytope import build_polytope

    sm = poly.sector
    user = None if sm.mode == "auto" else UserFactorization(sm.z, sm.zsym, sm.A_of_z, sm.B_of_z, sm.mode)
    sm2 = factorize(sm.inversion, box, user)
    return build_polytope(sm2, bound_sector(sm2))


def box_options(box: Box, coords: Sequence[int]) -> str:
    """``--box NAME:HALF`` (or ``NAME:LO:HI`` for an asymmetric range) for the given coordinates."""
    out = []
    for k in coords:
        lo, hi = box.lower[k], box.upper[k]
        out.append(f"--box {box.names[k]}:{hi:g}" if lo == -hi else f"--box {box.names[k]}:{lo:g}:{hi:g}")
    return " ".join(out)


def smaller_box(poly: Polytope, spec: DesignSpec, coords: Sequence[int]) -> str:
    """The remedy when even (12) alone is infeasible: the largest scaling of the half-widths of ``coords``
    (the coordinates the widest nonlinearity depends on) that certifies, as ``--box`` options."""
    box = poly.sector.box
    coords = [k for k in coords if math.isfinite(box.lower[k]) and k < (box.n_state or len(box.names))]
    if not coords or poly.sector.inversion.tracking:
        return ""
    found = bisect(lambda s: _scaled_box(box, coords, s), lambda b: _verified(_box_polytope(poly, b), spec))
    failed = box_options(found.failed or box, coords)
    if found.s is None:
        return (f" No smaller box certified down to {failed} ({found.how()}): shrink the other coordinates too, "
                "or lower alpha.")
    b = found.found
    fields = ", ".join(f"{b.names[k]!r}: {b.upper[k]:g}" if b.lower[k] == -b.upper[k]
                       else f"{b.names[k]!r}: ({b.lower[k]:g}, {b.upper[k]:g})" for k in coords)
    return (f" A smaller box certifies: design with {box_options(b, coords)}, the other options as they are "
            f"(DesignProblem(box={{{fields}, ...}})); found by {found.how()}; {failed} failed.")


__all__ = ["SECONDS", "STEPS", "Search", "bisect", "box_options", "joint_relaxation", "smaller_box", "widest"]
