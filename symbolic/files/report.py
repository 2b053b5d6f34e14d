"""A design report: one self-contained HTML page an engineer can send to a colleague.

:func:`gather` does the work (the run, its figures, the Monte-Carlo check, the stabilized region, the
LQR comparison); :func:`render_html` turns the result into the page (pure: a string, written by the
caller through :class:`~lmict.symbolic.base.output.OutputDir`).  The page has no scripts and no external
resources: figures are embedded as ``data:`` URIs, styles inline.

Every claim on the page is one lmict checked.  The verdict is :attr:`Certificate.certified`; the
guarantee is stated only when it holds, and only for the items the certificate covers (the actuator
limit only if it was asked for and proved, the output bounds of the spec, x(0) if given).  The
Monte-Carlo sample and the region grid are reported as measurements: a sample finds counterexamples, it
never proves.  The C latency table comes from the caller (``bench``), or says n/a and why.
"""

from __future__ import annotations

import base64
import logging
import math
import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from ..design.certificate import tau_bound_for
from ..design.controller import Controller
from ..errors import BaselineError
from ..evaluate.figures import render_figures
from ..evaluate.montecarlo import MCReport, monte_carlo, tau_unit
from ..evaluate.plotting import Rendered, close, rendered
from ..evaluate.region import Region, region_figure, stabilized_region
from ..evaluate.simulation import Scenario, Trajectory, run_scenario
from ..problem.definition import DesignProblem
from ..text.matrices import format_matrix
from ..text.names import html_symbol

log = logging.getLogger(__name__)

REPORT_FORMATS = ("svg", "png")


@dataclass(frozen=True, eq=False)
class ReportData:
    """Everything the page shows, computed by :func:`gather` (and the caller's benchmark)."""

    ctrl: Controller
    problem: DesignProblem
    plant_ref: str
    design_source: str
    scenario: Scenario
    start: str
    start_warning: str | None
    trajectory: Trajectory
    figures: tuple[Rendered, ...]
    mc: MCReport | None
    region: Region | None
    region_figure: Rendered | None
    comparison: dict | None
    comparison_error: str | None
    bench: dict | None = None
    bench_note: str = "n/a: not run"
    version: str = ""
    timings: dict = field(default_factory=dict)
    #: the sampled-data certificate (:class:`~lmict.symbolic.sampled.emulation.SampledCertificate`: h*, and gamma at the
    #: design's period or the run's), None with ``sampled_note`` saying why
    sampled: Any = None
    sampled_note: str = ""
    #: the true basins beside the certified slice (:class:`~lmict.codegen.basin.Basin`) and their figures
    basins: tuple = ()
    basin_figures: tuple = ()


def gather(ctrl: Controller, problem: DesignProblem, scenario: Scenario, *, plant_ref: str, design_source: str,
           start: str, start_warning: str | None, fmt: str = "svg", captions=None, mc_n: int = 200,
           mc_t_final: float = 3.0, seed: int = 0, grid: int = 15, lqr_n: int = 100, sim_options: dict | None = None,
           version: str = "") -> ReportData:
    """Run what the report shows: the scenario and its figures, the Monte-Carlo check (``mc_n`` > 0), the
    region grid (``grid`` > 0), the LQR comparison (``lqr_n`` >= 0; its box sample has ``lqr_n`` states).

    Parameters
    ----------
    ctrl : Controller
        The design's controller.
    problem : DesignProblem
        The problem it solved (shown on the page).
    scenario : Scenario
        The run simulated and drawn.
    plant_ref : str
        How the plant was named (``PLANT`` on the command line).
    design_source : str
        Where the design came from, as the page says it ("loaded from FILE and re-certified", "made now ...").
    start : str
        The scenario's start in words.
    start_warning : str or None
        A warning about the start (e.g. outside the certified ellipsoid), shown as is; None: none.
    fmt : str
        Figure format, ``"svg"`` or ``"png"``.
    captions : mapping or None
        The paper's figure numbering and wording (:func:`~lmict.symbolic.evaluate.figures.build_figures`).
    mc_n : int
        Monte-Carlo starts (0 skips it).
    mc_t_final : float
        Monte-Carlo horizon [s].
    seed : int
        Monte-Carlo seed.
    grid : int
        Points per axis of the stabilized-region grid over twice the box (0 skips it).
    lqr_n : int
        States of the LQR comparison's box sample (0: the scenario only).
    sim_options : dict or None
        Options of :func:`~lmict.symbolic.evaluate.simulation.simulate` for the scenario and the comparison
        (e.g. ``sample_rate``, ``actuator``).
    version : str
        The lmict version printed on the page.

    Returns
    -------
    ReportData
        The run, its rendered figures, the Monte Carlo, the region and its figure, the comparison (or why it
        could not be formed), the sampled-data certificate, and the seconds each part took.
    """
    opts = dict(sim_options or {})
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    log.info("report: simulating %s", scenario.label or "the run")
    traj = run_scenario(ctrl, scenario, **opts)
    figs = tuple(render_figures(traj, ctrl, fmt=fmt, captions=captions))
    times["simulation and figures"] = time.perf_counter() - t0
    mc = None
    if mc_n > 0:
        t0 = time.perf_counter()
        mc = monte_carlo(ctrl, n=mc_n, t_final=mc_t_final, seed=seed)
        times["Monte Carlo"] = time.perf_counter() - t0
    region = region_fig = None
    if grid > 0:
        t0 = time.perf_counter()
        region = stabilized_region(ctrl, grid=grid, extent=2.0)
        built = region_figure(region, ctrl)
        try:
            region_fig = rendered(built, fmt)
        finally:
            close(built)
        times["stabilized region"] = time.perf_counter() - t0
    cmp = cmp_err = None
    t0 = time.perf_counter()
    try:
        from ..evaluate.baseline import compare

        cmp = compare(ctrl, scenario, n_region=lqr_n, pdc=traj, **opts)
    except BaselineError as err:
        cmp_err = f"n/a: the LQR baseline could not be formed ({err})"
    times["LQR comparison"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sampled, sampled_note = sampled_data(ctrl, opts.get("sample_rate"))
    times["sampled-data certificate"] = time.perf_counter() - t0
    log.info("report: %s", ", ".join(f"{k} {v:.1f} s" for k, v in times.items()))
    return ReportData(ctrl=ctrl, problem=problem, plant_ref=plant_ref, design_source=design_source,
                      scenario=scenario, start=start, start_warning=start_warning, trajectory=traj, figures=figs,
                      mc=mc, region=region, region_figure=region_fig, comparison=cmp, comparison_error=cmp_err,
                      version=version, timings=times, sampled=sampled, sampled_note=sampled_note)


def sampled_data(ctrl: Controller, sample_rate: float | None = None) -> tuple[Any, str]:
    """The sampled-data certificate the page shows: the design's own when it carries one, else h* and, when
    the run is sampled (``sample_rate`` [Hz]), the claim at its period; ``(None, why)`` when there is none.

    Parameters
    ----------
    ctrl : Controller
        The controller of the report.
    sample_rate : float or None
        The simulated run's zero-order-hold rate [Hz], if any.

    Returns
    -------
    certificate : SampledCertificate or LKCertificate or None
        The design's own claim when it is at the period asked, else the emulation certificate
        (:func:`~lmict.symbolic.sampled.emulation.sampled_or_reason`).
    reason : str
        Why there is none (empty otherwise).
    """
    from ..sampled.emulation import sampled_or_reason

    d = ctrl.design
    h = d.sampled.h if d.sampled is not None and d.sampled.h is not None else (
        1.0 / sample_rate if sample_rate else None)
    if d.sampled is not None and d.sampled.h == h:
        return d.sampled, ""
    return sampled_or_reason(ctrl, h)


def sampled_rows(data: ReportData) -> list[tuple[str, str]]:
    """The rows of the sampled-data table (empty without a certificate).

    Parameters
    ----------
    data : ReportData
        The report's data (its ``sampled`` certificate).

    Returns
    -------
    list of (str, str)
        (label, value) rows: h* (with a warning below :data:`~lmict.symbolic.files.verdict.PRACTICAL_PERIOD`),
        the enclosures and the claim at h; a design made for its period gives its own rows.
    """
    from .verdict import PRACTICAL_PERIOD

    s = data.sampled
    if s is None:
        return []
    if hasattr(s, "report_rows"):           # gains designed for the period (lmict.symbolic.sampled.synthesis)
        return s.report_rows()
    b = s.bounds
    rows = [("largest certified sample period h*", f"{s.h_star:.4e} s ({s.h_star * 1e3:.4g} ms)"
             + (f": below a practical period ({PRACTICAL_PERIOD * 1e6:g} µs)" if s.h_star < PRACTICAL_PERIOD else "")),
            ("enclosures in the metric of P", f"|KTA| ≤ {b.nu:.4g}, |KT| ≤ {b.beta:.4g}, |A| ≤ {b.a:.4g}, "
                                               f"|A − KT| ≤ {b.kappa:.4g}")]
    if s.h is not None:
        g = "unbounded" if s.gamma is None or not math.isfinite(s.gamma) else f"{s.gamma:.6g}"
        rows.append((f"at h = {s.h * 1e3:.4g} ms", ("CERTIFIED" if s.certified else "NOT certified")
                     + f": γ(h) ≤ {g}" + (f", decay {s.alpha_h:.4g} 1/s per unit time" if s.alpha_h else "")))
    return rows


# ------------------------------------------------------------------------------------------ page content
def _num(v: float, d: int = 4) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}g}"


def _with_unit(v: float, unit: str, d: int = 4) -> str:
    return f"{_num(v, d)} {unit}".strip()


def _coordinates(ctrl: Controller) -> list[dict]:
    """One row per coordinate: name, symbol, unit, velocity unit, actuated (force unit)."""
    p = ctrl.plant
    u = p.units
    rows = []
    for i, nm in enumerate(p.names):
        rows.append({"name": nm, "symbol": html_symbol(nm, p.names), "unit": u.of(nm) or "-",
                     "velocity": f"d{nm}", "velocity_symbol": html_symbol(f"d{nm}", p.names),
                     "velocity_unit": u.of(f"d{nm}") or "-",
                     "actuated": f"yes ({u.force(nm) or 'no unit'})" if i in p.actuated else "no",
                     "commanded": "yes" if i in ctrl.inversion.cols_c else "no"})
    return rows


def _error_state(ctrl: Controller) -> list[dict]:
    """One row per error coordinate: name, symbol, unit, the plant coordinate it is minus, box."""
    inv = ctrl.inversion
    p = ctrl.plant
    box = ctrl.sector.box
    rows = []
    for k, nm in enumerate(inv.state_names):
        lo, hi = box.lower[k], box.upper[k]
        rows.append({"index": k, "name": nm, "symbol": html_symbol(nm, p.names), "unit": p.units.of(nm) or "-",
                     "plant": p.state_names[inv.perm[k]],
                     "box": f"[{lo:g}, {hi:g}]" if math.isfinite(lo) or math.isfinite(hi) else "unbounded"})
    return rows


def _nonlinearities(ctrl: Controller) -> list[dict]:
    """One row per scheduling nonlinearity: name, expression, its rigorous enclosure and the range attained."""
    b = ctrl.polytope.bounds
    return [{"name": z.name, "expression": t, "enclosure": f"[{z.lower:.10g}, {z.upper:.10g}]",
             "attained": f"[{z.inner_lower:.10g}, {z.inner_upper:.10g}]"}
            for z, t in zip(b.z, ctrl.polytope.sector.z_texts, strict=True)]


def _input_map(ctrl: Controller) -> list[str]:
    """The enclosures of the gain and offset of (9), one entry each: ``G[0,0] in [a, b]``."""
    b = ctrl.polytope.bounds
    out = []
    gl, gu = np.atleast_2d(b.gain_lower), np.atleast_2d(b.gain_upper)
    for (i, j), lo in np.ndenumerate(gl):
        out.append(f"G[{i},{j}] ∈ [{lo:.6g}, {gu[i, j]:.6g}]")
    for i, lo in enumerate(np.ravel(b.offset_lower)):
        out.append(f"o[{i}] ∈ [{lo:.6g}, {np.ravel(b.offset_upper)[i]:.6g}]")
    return out


def certificate_items(ctrl: Controller) -> list[dict]:
    """Each check of the certificate: what, how it was done, its result (as the certificate says), margin.

    Parameters
    ----------
    ctrl : Controller
        The design's controller.

    Returns
    -------
    list of dict
        One item per LMI group, then the ellipsoid in the box, the actuator limit and x(0) when given: keys
        ``what``, ``how``, ``ok`` (True, False, or None when not asked) and ``margin``.
    """
    d = ctrl.design
    c = d.certificate
    poly = d.polytope
    spec = d.spec
    names = poly.sector.box.names
    items = []
    groups: dict[str, list] = {}
    for ch in c.checks:
        groups.setdefault(str(ch.group), []).append(ch)
    for g, chs in groups.items():
        worst = min(chs, key=lambda x: x.min_eig - x.error_bound)
        shifted = any(ch.error_bound > 0 for ch in chs)
        method = chs[0].to_dict()["method"]
        how = (f"{method}: S - δI positive definite, δ covering the rounding of the vertex matrices" if shifted
               else f"{method}: S positive definite")
        sizes = ", ".join(str(s) for s in sorted({x.size for x in chs}))
        items.append({"what": f"LMIs {g}: {len(chs)} of size {sizes}",
                      "how": how, "ok": all(ch.ok for ch in chs),
                      "margin": f"{worst.min_eig - worst.error_bound:.3e} (smallest eigenvalue {worst.min_eig:.3e}"
                                + (f" minus δ = {worst.error_bound:.3e}" if shifted else "") + f", in {worst.name})"})
    X = np.asarray(d.X, float)
    hw = poly.sector.box.half_widths()
    if hw:
        reach = max(((math.sqrt(max(X[k, k], 0.0)) / b, names[k]) for k, b in hw))
        margin = f"reaches {reach[0]:.3g} of the half-width of {reach[1]} ({1 - reach[0]:+.3g} to spare)"
    else:
        margin = "no bounded coordinate"
    items.append({"what": "ellipsoid ēᵀPē ≤ 1 inside the box", "ok": bool(c.ellipsoid_in_box), "margin": margin,
                  "how": "X_kk ≤ b_k² for every bounded coordinate k in exact rational arithmetic (X = P⁻¹ as "
                         "solved), X positive definite"})
    if c.input_limit_asked:
        tau = spec.tau_limits(poly.B[0].shape[1])
        region = "the box" if c.torque_box is None else f"the torque box {c.torque_box.describe()}"
        if d.mu is not None:
            tb = [float(v) for v in tau_bound_for(poly, d.mu, c.torque_box)]
            unit = tau_unit(ctrl)
            margin = "; ".join(f"|τ_{k}| ≤ {b:.5g} against τ_max = {t:g} {unit} ({t - b:+.4g})".replace("  ", " ")
                               for k, (b, t) in enumerate(zip(tb, tau, strict=True)))
        else:
            margin = "no input bound μ in the design"
        items.append({"what": f"|u| ≤ μ implies |τ| ≤ τ_max over {region} (μ = "
                              f"{', '.join(f'{m:.6g}' for m in d.mu) if d.mu else 'none'})"
                              + ("" if c.torque_box is None else ", the ellipsoid inside it"),
                      "ok": bool(c.input_limit_guaranteed), "margin": margin,
                      "how": f"rigorous interval enclosures of the gain and offset of (9) over {region}, "
                             "|τ_k| ≤ Σ_j max|G_kj| μ_j + max|o_k| in exact rational arithmetic"
                             + ("" if c.torque_box is None else "; X_kk ≤ b_k² for the torque box's half-widths "
                                "b_k in exact rational arithmetic")})
    else:
        items.append({"what": "actuator limit", "ok": None, "margin": "-",
                      "how": "none asked for (no τ_max): the certificate does not bound τ"})
    if spec.x0 is not None:
        items.append({"what": f"x(0) in the ellipsoid (ē(0) = {list(spec.x0)})", "ok": c.x0_level <= 1.0,
                      "margin": f"ē(0)ᵀPē(0) = {c.x0_level:.6f} ({1 - c.x0_level:+.4g} to spare)",
                      "how": "ē(0)ᵀPē(0) ≤ 1 in floating point; the LMI [1, ē(0)ᵀ; ē(0), X] ≻ 0 of (13) is among "
                             "the exact LMI checks"})
    return items


def guarantee(ctrl: Controller) -> str | None:
    """The sentence the certificate proves, with this design's numbers, or None when it is not certified.

    Parameters
    ----------
    ctrl : Controller
        The design's controller.

    Returns
    -------
    str or None
        The decay, the actuator limit when proved, each output bound and x(0), in one paragraph.
    """
    d = ctrl.design
    c = d.certificate
    if not c.certified:
        return None
    p = ctrl.plant
    unit = tau_unit(ctrl)
    parts = [f"V = ēᵀPē decays at least as e^(−2αt) with α = {d.spec.alpha:g} 1/s"]
    if c.input_limit_asked and c.input_limit_guaranteed:
        lims = d.spec.tau_limits(ctrl.nu)
        parts.append("|τ| ≤ τ_max = " + ", ".join(f"{t:g}" for t in lims) + (f" {unit}" if unit else ""))
    for o in d.spec.outputs:
        rows = np.atleast_2d(np.asarray(o.C, float))
        if rows.shape[0] == 1 and np.count_nonzero(rows[0]) == 1:
            k = int(np.flatnonzero(rows[0])[0])
            nm = ctrl.inversion.state_names[k]
            u = p.units.of(nm)
            parts.append(f"|{nm}| ≤ {o.bound / abs(rows[0, k]):g}{' ' + u if u else ''}")
        else:
            parts.append(f"|C ē| ≤ {o.bound:g} (C = {rows.tolist()})")
    sent = ("From every start ē(0) with ē(0)ᵀPē(0) ≤ 1, the true nonlinear plant under this controller (continuous "
            "time, no disturbance, actuator without delay) stays in that ellipsoid, and " + "; ".join(parts) + ".")
    if not (c.input_limit_asked and c.input_limit_guaranteed):
        sent += " No actuator limit was asked for: the certificate does not bound τ."
    if d.spec.x0 is not None:
        sent += f" The given start ē(0) = {list(d.spec.x0)} lies in the ellipsoid."
    return sent


def _matrices(ctrl: Controller) -> dict[str, str]:
    """The printed matrices of the page (format_matrix text)."""
    p = ctrl.plant
    d = ctrl.design
    out = {"M": format_matrix("M(q)", p.M_expr), "N": format_matrix("N(q, dq)", p.N_expr),
           "P": format_matrix("P = X^-1", d.P, 8)}
    out["F"] = "\n".join(format_matrix(f"F_{i}", F, 8) for i, F in enumerate(d.F, start=1))
    return out


def _h_warning(data: ReportData) -> str | None:
    from .verdict import sampled_warning

    w = sampled_warning(data.ctrl.design, data.sampled)
    return None if w is None else w.removeprefix("lmict: warning: ")


def _data_uri(fig: Rendered) -> str:
    """The figure as a ``data:`` URI (base64), so that the page needs no file beside it."""
    return f"data:{fig.mime};base64,{base64.b64encode(fig.data).decode('ascii')}"


def bench_rows(res: dict) -> list[tuple[str, str]]:
    """The latency table of a :func:`lmict.codegen.bench.run_bench` result.

    Parameters
    ----------
    res : dict
        The benchmark's result (``c_step_ns`` and ``reference_c_step_ns`` statistics, per-state timings,
        ``machine``).

    Returns
    -------
    list of (str, str)
        (what, timing) rows [ns], ``n/a`` for a timing not measured, and the machine last.
    """
    rows = []
    for key, what in (("c_step_ns", "generated C, one step"), ("reference_c_step_ns", "hand-written C, one step")):
        s = res.get(key)
        if s:
            rows.append((what, f"median {s['median']:.1f} ns, p99 {s['p99']:.1f} ns, p99.9 {s['p999']:.1f} ns, "
                               f"max {s['max']:.1f} ns"))
    for key, what in (("c_batch_ns_per_state", "generated C, batch, per state"),
                      ("ctypes_single_ns", "one call through ctypes"),
                      ("ctypes_batch_ns_per_state", "batch through ctypes, per state"),
                      ("casadi_call_ns", "CasADi function, one call"),
                      ("casadi_map_ns_per_state", "CasADi map, per state")):
        v = res.get(key)
        rows.append((what, "n/a" if v is None else f"{v:.1f} ns"))
    m = res.get("machine", {})
    rows.append(("machine", f"{m.get('cpu', '?')}; {m.get('compiler_version', '?')}; {' '.join(m.get('cflags', []))}"))
    return rows


def render_html(data: ReportData) -> str:
    """The report page (UTF-8 HTML, no scripts, no external resources).

    Parameters
    ----------
    data : ReportData
        What :func:`gather` computed (and the caller's benchmark).

    Returns
    -------
    str
        The page, rendered from ``report.html.j2`` with autoescaping; the figures embedded as ``data:`` URIs.
    """
    import jinja2

    ctrl = data.ctrl
    d = ctrl.design
    cmp = data.comparison
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True)
    text = resources.files("lmict.symbolic.files").joinpath("report.html.j2").read_text(encoding="utf-8")
    from ..evaluate.baseline import comparison_notes

    return env.from_string(text).render(
        d=data, ctrl=ctrl, plant=ctrl.plant, design=d, cert=d.certificate, spec=d.spec,
        certified=bool(d.certificate.certified), guarantee=guarantee(ctrl), items=certificate_items(ctrl),
        notes=[*d.certificate.notes, *d.notes], coordinates=_coordinates(ctrl), error_state=_error_state(ctrl),
        nonlinearities=_nonlinearities(ctrl), input_map=_input_map(ctrl), matrices=_matrices(ctrl),
        inversion=str(ctrl.inversion), sector=str(ctrl.sector), bounds=ctrl.polytope.bounds, polytope=ctrl.polytope,
        figures=[(f, _data_uri(f)) for f in data.figures],
        region_uri=_data_uri(data.region_figure) if data.region_figure else None,
        basins=list(zip(data.basins, map(_data_uri, data.basin_figures), data.basin_figures, strict=True)),
        mc_rows=data.mc.rows() if data.mc else [], cmp_rows=cmp["rows"] if cmp else {},
        cmp_notes=comparison_notes(cmp) if cmp else "", tau_unit=tau_unit(ctrl),
        bench=bench_rows(data.bench) if data.bench else None, num=_num, with_unit=_with_unit,
        sampled=data.sampled, sampled_rows=sampled_rows(data), h_warning=_h_warning(data),
        params=", ".join(f"{k} = {v:g}" for k, v in sorted(ctrl.plant.params.items())))


__all__ = ["REPORT_FORMATS", "ReportData", "bench_rows", "certificate_items", "gather", "guarantee", "render_html",
           "sampled_data", "sampled_rows"]
