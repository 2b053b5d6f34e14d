"""C for the tracking law (:mod:`lmict.symbolic.tracking.design`): ``<plant>_track(x, xd, ddqd, tau)``.

The law is one straight-line kernel of :math:`y = [x;\\ x_d;\\ \\ddot q_{1d}]` emitted by the same
generator as the stabilizing controller (:mod:`lmict.symbolic.machine.program`: masks instead of branches, own
sin/cos, the non-finite contract checked on the instruction list), wrapped by an entry point that
takes the reference sample with the state:

.. code-block:: c

    <plant>_track_status <plant>_track(const double x[NX], const double xd[NX], const double ddqd[NQ],
                                       double tau[NU]);

The status has the stabilizing controller's contract: bits 2k / 2k+1 for :math:`\\bar e_k = (\\Pi(x_d - x))_k`
below / above the box, bit 2·NX for :math:`V > 1`, bit 2·NX + 1 for a reference outside its class, and a
negative value (tau = 0) for a non-finite input (any entry of x, xd or ddqd, used or not) or law.
In double or single precision (every operation in float, with a proved bound on the difference from the
double law over the error box and the reference class: :func:`track_precision_report`).  The spec is a
:class:`~lmict.codegen.sources.CSpec` of kind ``"tracking"``, rendered by the one
:func:`~lmict.codegen.sources.render` (a pure function of the spec); writing is
:func:`~lmict.codegen.sources.write_tree`.
"""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np

from ..symbolic.errors import CodegenError
from ..symbolic.files.savefile import design_hash
from ..symbolic.machine.errorrules import trig_error
from ..symbolic.machine.floating import track_bounds, track_program
from ..symbolic.machine.libtrig import CONSTANTS
from ..symbolic.machine.program import single_program
from ..symbolic.machine.rounding import single_precision_bound
from .ctext import c_real, emit_c
from .handwritten import TRACK_REFERENCE_FILE, render_reference, track_reference_context
from .sources import (
    ENV,
    GENERATOR_VERSION,
    PRECISIONS,
    CSpec,
    StatusBit,
    c_identifier,
    render,
    status_bound,
    status_type_for,
    template_context,
)

#: states per block of the batch function (a C macro <PLANT>_TRACK_LANES, overridable at compile time)
TRACK_LANES = 4


def _track_bits(tctrl, V: str, prefix: str, lane: str = "", precision: str = "double") -> tuple[StatusBit, ...]:
    """Status bits on y in C: ebar_k = y[NX + p] - y[p]; (a - b) + 0 turns a -0 into +0 before the sign test.
    ``lane`` (``"[j]"``) indexes the lanes of the batch's block."""
    inv, nx = tctrl.inversion, tctrl.nx
    box = tctrl.design.polytope.sector.box
    bits_of = f"{prefix}_bits_of"
    shift = 63 if precision == "double" else 31

    def c(v, up):
        return c_real(status_bound(v, up, precision), precision)

    z = c_real(0.0, precision)

    def below(a, v):  # the sign of a - v: a < v exactly (a - v is -0 only for v = 0: then + 0 makes it +0)
        cv = status_bound(v, True, precision)
        d = f"({a} - {c_real(cv, precision)})"
        return f"{bits_of}({d} + {z})" if cv == 0 else f"{bits_of}{d}"

    def above(a, v):  # the sign of v - a: a > v exactly
        cv = status_bound(v, False, precision)
        d = f"({c_real(cv, precision)} - {a})"
        return f"{bits_of}({d} + {z})" if cv == 0 else f"{bits_of}{d}"

    out = []
    for k, p in enumerate(inv.perm):
        e = f"(y[{nx + p}]{lane} - y[{p}]{lane})"
        lo, hi = float(box.lower[k]), float(box.upper[k])
        if math.isfinite(lo):
            out.append(StatusBit(2 * k, f"ebar[{k}] < {lo!r}", f"{below(e, lo)} >> {shift}"))
        if math.isfinite(hi):
            out.append(StatusBit(2 * k + 1, f"ebar[{k}] > {hi!r}", f"{above(e, hi)} >> {shift}"))
    out.append(StatusBit(tctrl.ellipsoid_bit, "ebar' P ebar > 1",
                         f"{bits_of}({c_real(1.0, precision)} - {V}) >> {shift}"))
    terms = []
    for k, (lo, hi) in enumerate(tctrl.ranges):
        if math.isfinite(lo):
            r = f"y[{nx + k}]{lane}"
            terms.append(f"(({below(r, lo)} | {above(r, hi)}) >> {shift})")
    if terms:
        out.append(StatusBit(tctrl.class_bit, "the reference is outside its class", " | ".join(terms)))
    return tuple(out)


def make_track_spec(tctrl, name: str | None = None, sha256: str | None = None,
                    precision: str = "double") -> CSpec:
    """The spec of the tracking law's C (prefix ``<plant>_track``) in ``precision`` (double or single; in
    single with the bound of :func:`track_precision_report`, always computed here: the header calls it a
    proof, so no caller supplies it).

    Parameters
    ----------
    tctrl : TrackingController
        The law (its instruction list is :func:`~lmict.symbolic.machine.floating.track_program`'s).
    name : str, optional
        The C prefix's stem (None: the plant's name); ``_track`` is appended and the result made an identifier.
    sha256 : str, optional
        The design hash the files quote (None: :func:`~lmict.symbolic.files.savefile.design_hash`).
    precision : {"double", "single"}
        The precision every operation of the C is computed in.

    Returns
    -------
    CSpec
        Of kind ``"tracking"``: the status bits on y = [x; x_d; ddq_d], the straight-line body and its lanes,
        the reference class and names in ``extra``; rendered by :func:`~lmict.codegen.sources.render`.

    Raises
    ------
    CodegenError
        An unknown precision.
    """
    if precision not in PRECISIONS:
        raise CodegenError(f"precision {precision!r}: use one of {sorted(PRECISIONS)}")
    inv, d, plant = tctrl.inversion, tctrl.design, tctrl.plant
    prefix = c_identifier(f"{name if name is not None else plant.name}_track")
    prog = track_program(tctrl)
    precision_bound = None
    if precision == "single":
        precision_bound = track_precision_report(tctrl, prog)
        prog = single_program(prog)
    body = emit_c(prog, prefix, precision, input_name="y")
    watched = tuple(dict.fromkeys(body.outputs[nm][j] for nm in ("V", "w") for j in range(len(body.outputs[nm]))))
    watched = tuple(w for w in watched if re.fullmatch(r"t\d+|sc\d+_[sc]", w))
    macro = prefix.upper()
    lanes = emit_c(prog, prefix, precision, input_name="y", lanes=f"{macro}_LANES")
    lanes_info = {"body": lanes, "watched": tuple(f"{w}[j]" for w in watched),
                  "status_bits": _track_bits(tctrl, lanes.outputs["V"][0], prefix, "[j]", precision),
                  "width": TRACK_LANES}
    stype, ssize = status_type_for(tctrl.class_bit)
    cert = d.certificate
    box = d.polytope.sector.box
    units = plant.units
    x_names = tuple(plant.state_names)
    tau_names = tuple(plant.names[i] for i in inv.rows_a)
    tk = CONSTANTS[precision]
    return CSpec(
        name=prefix, plant=plant.name, precision=precision, real=PRECISIONS[precision], nq=plant.n, nx=tctrl.nx,
        nu=inv.m,
        r=len(d.F), x_names=x_names, x_units=tuple(units.of(n) for n in x_names), tau_names=tau_names,
        tau_units=tuple(units.force(n) for n in tau_names), ebar_names=tuple(inv.state_names),
        ebar_units=tuple(units.of(n) for n in inv.state_names), perm=tuple(int(p) for p in inv.perm),
        lower=tuple(float(v) for v in box.lower[:tctrl.nx]), upper=tuple(float(v) for v in box.upper[:tctrl.nx]),
        P=tuple(tuple(float(v) for v in row) for row in np.asarray(d.P)),
        F=tuple(tuple(tuple(float(v) for v in row) for row in np.asarray(F)) for F in d.F),
        z=tuple({"name": b.name, "expression": t, "lower": float(b.lower), "upper": float(b.upper)}
                for b, t in zip(d.polytope.bounds.z, d.polytope.sector.z_texts, strict=True)),
        tau_max=None if d.spec.tau_max is None else tuple(float(t) for t in d.spec.tau_limits(inv.m)),
        tau_limit_guaranteed=bool(cert.certified and d.spec.tau_max is not None and cert.input_limit_guaranteed),
        mode=d.spec.mode, certified=bool(cert.certified), notes=tuple(str(n) for n in cert.notes),
        ellipsoid_bit=tctrl.ellipsoid_bit, status_type=stype, status_size=ssize,
        status_bits=_track_bits(tctrl, body.outputs["V"][0], prefix, precision=precision),
        sha256=sha256 or design_hash(d), precision_bound=precision_bound,
        generator=GENERATOR_VERSION, casadi_version=ca.__version__, body=body, watched=watched,
        op_counts=prog.count(),
        trig={"range": tk.accurate_range, "sin_degree": tk.sin_degree, "cos_degree": tk.cos_degree,
              "error": float(max(trig_error(precision, tk.accurate_range)))},
        params=tuple(sorted((k, float(v)) for k, v in plant.params.items())),
        extra={"ref_names": tuple(inv.ref_names), "ranges": tctrl.ranges, "cols_c": tuple(inv.cols_c),
               "classes": tuple((nm, lo, hi) for nm, (lo, hi) in zip(inv.ref_names, tctrl.ranges, strict=True)
                                if math.isfinite(lo)),
               "class_bit": tctrl.class_bit, "alpha": float(d.spec.alpha), "lanes": lanes_info,
               "mu": tuple(float(v) for v in d.mu) if d.mu else ()},
        kind="tracking")


def track_precision_report(tctrl, prog=None, n: int = 100_000, seed: int = 0) -> dict:
    """The proved bound of |law_single - law_double| for every error in the box and every reference in the
    class (:func:`lmict.symbolic.machine.rounding.single_precision_bound` over (d = xd - x, xd, ddq1d); a coordinate
    that reaches the law only through its error, such as the cart's position, may be anywhere).  The box of
    d is widened by a relative 2^-20 on every face: the single law's status compares d rounded once with
    the faces, so a state it calls inside may lie that much outside.  Beside it, the largest difference
    measured at ``n`` float inputs (fixed seed): two thirds drawn uniformly from that set, one third with
    each compared difference just past its switch (|d| in [t, 3t]), where the float quotient cancels most.

    Parameters
    ----------
    tctrl : TrackingController
        The law.
    prog : Program, optional
        Its double instruction list (None: :func:`~lmict.symbolic.machine.floating.track_program`).
    n : int
        Float inputs of the measured difference.
    seed : int
        Their random seed.

    Returns
    -------
    dict
        The proved bound (``tau``: one per torque, ``method``...) of
        :func:`~lmict.symbolic.machine.rounding.single_precision_bound` with the measured differences
        (``measured_tau``...) merged in.
    """
    from ..symbolic.machine.rounding import THICK, measured_difference, thresholds

    prog = track_program(tctrl) if prog is None else prog
    nx = tctrl.nx
    lo, hi = track_bounds(tctrl, prog.n_in)
    lo[:nx] -= np.abs(lo[:nx]) * THICK
    hi[:nx] += np.abs(hi[:nx]) * THICK
    diff = {p: nx + p for p in range(nx)}
    out = single_precision_bound(prog, lo=lo, hi=hi, differences=diff,
                                 region="the error box and the reference class")
    rng = np.random.default_rng(seed)
    flo, fhi = np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0)
    W = rng.uniform(flo, fhi, (n, lo.size))
    near = slice(0, n // 3)
    for j, ts in enumerate(thresholds(single_program(prog), flo, fhi, diff)):
        if ts and j < nx:
            t = rng.choice(sorted(ts), n // 3)
            W[near, j] = np.clip(t * rng.uniform(1.0, 3.0, n // 3), flo[j], fhi[j])
    return out | measured_difference(prog, np.hstack([W[:, nx:2 * nx] - W[:, :nx], W[:, nx:]]))


def tracking_states(tctrl, n: int = 1000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """States y = [x; xd; ddqd] for the embedded timing: n in the certified set (errors in the ellipsoid,
    references in the class) and n / 4 outside it; with the mask of those whose Python status is 0.

    Parameters
    ----------
    tctrl : TrackingController
        The law (its P, class and inversion).
    n : int
        States in the certified set (n // 4 more, scaled by 1.5, mostly outside it).
    seed : int
        The random seed.

    Returns
    -------
    Y : (n + n // 4, 2 x 2n + n) ndarray
        Inputs ``[x; x_d; ddq_d]`` (ddq_d zero on the non-commanded coordinates).
    in_set : (n + n // 4,) bool ndarray
        Where the Python law's status is 0.
    """
    from ..symbolic.tracking.simulation import ellipsoid_starts

    inv = tctrl.inversion
    rng = np.random.default_rng(seed)
    lo = np.array([r[0] for r in tctrl.ranges])
    hi = np.array([r[1] for r in tctrl.ranges])
    lo, hi = np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0)
    k = n + n // 4
    rho = rng.uniform(lo, hi, (k, lo.size))
    E = ellipsoid_starts(tctrl.design.P, k, rng)
    rho[n:] *= 1.5
    E[n:] *= 1.5
    X = rho[:, :tctrl.nx] - E @ inv.Pi
    ddq = np.zeros((k, inv.n))
    ddq[:, list(inv.cols_c)] = rho[:, tctrl.nx:]
    Y = np.hstack([X, rho[:, :tctrl.nx], ddq])
    return Y, tctrl.evaluate(X, rho)["status"] == 0


def run_track_embedded(tctrl, targets=("cortex-m7", "cortex-m4f"), n: int = 1000, seed: int = 0,
                       cc: str | None = None, reference: bool = True, precisions: dict | None = None) -> dict:
    """Instructions per call of the C tracking law on QEMU's Cortex-M boards, in each target's precision
    (:data:`lmict.codegen.embedded.DEFAULT_PRECISION`: double on the M7's FPU, single on the M4F's, or
    ``precisions``), bit-identical to the host build; with ``reference`` (and a plant that has one: the
    cart-pole) the hand-written law of the same precision beside it, with the same statuses.

    Parameters
    ----------
    tctrl : TrackingController
        The law.
    targets : sequence of str
        Names in :data:`lmict.codegen.embedded.TARGETS`.
    n : int
        States in the certified set (:func:`tracking_states`).
    seed : int
        Their random seed.
    cc : str, optional
        The host C compiler of the bit-identity check (None: the default).
    reference : bool
        Also count the hand-written law (when the plant has one).
    precisions : dict of str to str, optional
        Target -> precision, over the defaults.

    Returns
    -------
    dict
        ``plant``, ``states`` (n, certified_set) and per target its instruction counts (``box``...), with the
        hand-written law's and their ratio when counted, and the single precision's bound.

    Raises
    ------
    CodegenError
        An unknown target, or a law whose target build differs from its host build (statuses or torques).
    """
    import tempfile
    from pathlib import Path

    from .embedded import DEFAULT_PRECISION, TARGETS, build_plugin, require_tools, run_tracking_law

    require_tools()
    unknown = sorted(set(targets) - set(TARGETS))
    if unknown:
        raise CodegenError(f"unknown target(s) {unknown}; use {sorted(TARGETS)}")
    precisions = {t: (precisions or {}).get(t, DEFAULT_PRECISION[t]) for t in targets}
    specs = {p: make_track_spec(tctrl, precision=p) for p in sorted(set(precisions.values()))}
    reference = reference and _has_reference(next(iter(specs.values())))
    files = {p: render(sp) | (render_reference(sp) if reference else {}) for p, sp in specs.items()}
    Y, in_box = tracking_states(tctrl, n, seed)
    out = {"plant": tctrl.plant.name, "states": {"n": int(len(Y)), "certified_set": int(in_box.sum())},
           "targets": []}
    with tempfile.TemporaryDirectory(prefix="lmict-track-embedded-") as tmp:
        plugin = build_plugin(Path(tmp) / "plugin", cc)
        for t in targets:
            p = precisions[t]
            work = Path(tmp) / p
            res = run_tracking_law(specs[p], files[p], TARGETS[t], Y, in_box, work, plugin, cc)
            statuses = res.pop("statuses")
            entry = {"target": t, "precision": p, **res}
            if p == "single":
                entry["precision_bound"] = specs[p].precision_bound
            if reference:
                ref = run_tracking_law(specs[p], files[p], TARGETS[t], Y, in_box, work, plugin, cc,
                                       reference=TRACK_REFERENCE_FILE)
                if ref.pop("statuses") != statuses:
                    raise CodegenError(f"{t}: the hand-written tracking law's statuses differ from the generated one's")
                entry["hand_written"] = ref
                entry["over_hand_written_max"] = res["box"]["max"] / ref["box"]["max"]
            out["targets"].append(entry)
    return out


def _has_reference(spec: CSpec) -> bool:
    """Whether the hand-written tracking law exists for this spec (the paper's cart-pole only)."""
    try:
        track_reference_context(spec, template_context(spec))
    except CodegenError:
        return False
    return True


#: the host timing harness of the tracking law (generated, hand-written, hand-written constant-time)
TRACK_BENCH_FILE = "lmict-track-bench.c"


def run_track_bench(tctrl, n_calls: int = 1_000_000, n_states: int = 1024, seed: int = 0,
                    cc: str | None = None) -> dict:
    """Per-call latency of the C tracking law against the same law written by hand, in one C harness
    (``track-bench.c.j2``: groups of 16 calls timed together, the three laws alternating in blocks) on
    states of the certified set; the cart-pole only (the plant with a hand-written law).

    Parameters
    ----------
    tctrl : TrackingController
        The cart-pole's tracking law.
    n_calls : int
        Calls timed per law, in [1000, 1e9].
    n_states : int
        States drawn (:func:`tracking_states`; those of the certified set are used), in [16, 100000].
    seed : int
        Their random seed.
    cc : str, optional
        The C compiler (None: the default).

    Returns
    -------
    dict
        The harness's JSON (min / median / p90 / p99 / p999 / max per law, in ns per call) with the ratios of
        the medians (``ratios``) and the number of states.

    Raises
    ------
    CodegenError
        Arguments out of range, a plant without a hand-written law, or a harness that failed.
    """
    import json
    import subprocess
    import tempfile
    from pathlib import Path

    from .build import build_executable
    from .sources import c_float, write_tree

    if not (isinstance(n_calls, int) and 1000 <= n_calls <= 10**9):
        raise CodegenError(f"the benchmark needs 1000 <= calls <= 1e9, got {n_calls!r}")
    if not (isinstance(n_states, int) and 16 <= n_states <= 100_000):
        raise CodegenError(f"the benchmark needs 16 <= states <= 100000, got {n_states!r}")
    spec = make_track_spec(tctrl)
    if not _has_reference(spec):
        raise CodegenError(f"the tracking benchmark compares with the hand-written law, which exists for the "
                           f"paper's cart-pole only, not {spec.plant!r}")
    Y, in_set = tracking_states(tctrl, n_states, seed)
    states = [[c_float(float(v)) for v in row] for row in Y[in_set]]
    files = render(spec) | render_reference(spec)
    files[TRACK_BENCH_FILE] = ENV.get_template("track-bench.c.j2").render(
        template_context(spec) | {"states": states})
    with tempfile.TemporaryDirectory(prefix="lmict-track-bench-") as tmp:
        src = Path(tmp) / "src"
        write_tree(files, src)
        exe = build_executable([src / TRACK_BENCH_FILE, src / f"{spec.name}.c", src / TRACK_REFERENCE_FILE],
                               Path(tmp) / "bench", cc)
        proc = subprocess.run([str(exe), str(n_calls)], check=False, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise CodegenError(f"the tracking benchmark harness failed ({proc.returncode}): {proc.stderr.strip()}")
    res = json.loads(proc.stdout)
    med = res["generated"]["median"]
    res["ratios"] = {"over_hand_written": med / res["hand_written"]["median"],
                     "over_hand_written_both_branches": med / res["hand_written_both_branches"]["median"],
                     "p999_over_median": res["generated"]["p999"] / med}
    res["states"] = len(states)
    return res
