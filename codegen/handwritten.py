"""The cart-pole law written by hand: the baseline the benchmarks time the generated C against.

``templates/reference.c.j2`` is the paper's cart-pole law (Table 1's plant) as an expert would write it for
a real-time loop: one sine, one cosine, one reciprocal, the two nonlinearities
:math:`z_1 = \\tan\\theta/\\theta` and :math:`z_2 = 1/\\cos\\theta`, the four blending weights and the
torque of equation (9), :math:`\\tau = (M_{12}M_{21}/M_{22} - M_{11})u + N_1 - M_{12}M_{22}^{-1}N_2`.  It is
plant knowledge, not code generation: only the design's numbers (F, P, the box, the nonlinearity bounds
and the seven physical parameters) are filled in from the spec, and a plant of another shape is refused.
The host harness (:mod:`lmict.codegen.bench`) and the embedded benchmark (:mod:`lmict.codegen.embedded`)
check that it computes the generated law's torques before they compare the times, so a plant it does not
describe is caught even when its shape matches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..symbolic.errors import CodegenError
from .ctext import c_real
from .sources import ENV, CSpec, c_float, status_bound, template_context, track_template_context

#: the hand-written law's file; like the harness files it carries a '-', which no plant prefix contains
REFERENCE_FILE = "lmict-reference.c"
#: parameters of the hand-written reference: the paper's cart-pole (Table 1)
REFERENCE_PARAMS = ("I", "b", "d", "g", "l", "m_c", "m_p")


def reference_context(spec: CSpec) -> dict[str, Any]:
    """The template context of the hand-written cart-pole law (refused for another shape of plant).

    Parameters
    ----------
    spec : CSpec
        The generated law's spec (:func:`lmict.codegen.sources.make_spec`); the reference reads the
        same header (``<name>.h``), so its name, precision and numbers are the spec's.

    Returns
    -------
    dict
        :func:`lmict.codegen.sources.template_context` of the spec plus ``p`` (the seven parameters of
        :data:`REFERENCE_PARAMS` as C literals of the spec's type, read by key so that no other parameter
        name reaches the C), ``lit`` (a float -> C literal function, rounded to float in single precision)
        and ``fn_suffix`` (``"f"`` for libm's single-precision ``sinf``/``cosf``/``fabsf``, else ``""``).

    Raises
    ------
    CodegenError
        When the spec is not the cart-pole's shape: not 4 states, 1 input, 4 vertices (2 nonlinearities),
        the identity permutation and all seven parameters of :data:`REFERENCE_PARAMS`.
    """
    params = dict(spec.params)
    missing = [p for p in REFERENCE_PARAMS if p not in params]
    if spec.nx != 4 or spec.nu != 1 or spec.r != 4 or len(spec.z) != 2 or missing or spec.perm != (0, 1, 2, 3):
        raise CodegenError("the hand-written reference law is the paper's cart-pole law (4 states, 1 input, 2 "
                           f"nonlinearities, parameters {', '.join(REFERENCE_PARAMS)}); {spec.plant!r} does not "
                           "have that shape")
    lit = (lambda v: c_real(float(np.float32(v)), "single")) if spec.precision == "single" else c_float
    ctx = template_context(spec)
    ctx.update(p={k: lit(params[k]) for k in REFERENCE_PARAMS}, lit=lit,
               fn_suffix="f" if spec.precision == "single" else "")
    return ctx



#: the hand-written tracking law of the paper's cart-pole (the tracking benchmarks' baseline)
TRACK_REFERENCE_FILE = "lmict-track-reference.c"
#: its reference class, in the order the hand-written file tests it
_TRACK_REFERENCE_CLASS = ("qd_theta", "dqd_theta", "dqd_x", "ddqd_theta")


def track_reference_context(spec: CSpec, ctx: dict) -> dict:
    """The template context of the cart-pole's hand-written tracking law (refused for another shape of plant).

    Parameters
    ----------
    spec : CSpec
        A tracking spec (its ``extra["classes"]`` holds the reference class).
    ctx : dict
        The spec's template context (:func:`template_context`).

    Returns
    -------
    dict
        ``ctx`` with the law's constants as C literals of the precision (parameters, gains, P, box and class
        bounds rounded to the side that keeps the status tests exact, the z bounds and scales).

    Raises
    ------
    CodegenError
        The spec is not the paper's cart-pole tracking law (4 states, 1 input, 2 nonlinearities, its class).
    """
    params = dict(spec.params)
    ranges = {nm: (lo, hi) for nm, lo, hi in spec.extra["classes"]}
    if (spec.nx != 4 or spec.nu != 1 or spec.r != 4 or len(spec.z) != 2 or spec.perm != (0, 1, 2, 3)
            or any(p not in params for p in REFERENCE_PARAMS) or set(ranges) != set(_TRACK_REFERENCE_CLASS)):
        raise CodegenError("the hand-written tracking law is the paper's cart-pole law (4 states, 1 input, 2 "
                           f"nonlinearities, class {', '.join(_TRACK_REFERENCE_CLASS)}); {spec.plant!r} does not "
                           "have that shape")
    prec = spec.precision

    def lit(v):  # a constant of the precision (the nearest float in single)
        return c_float(v) if prec == "double" else c_real(float(np.float32(v)), "single")

    def bound(v, up):  # a status bound: in single the float on the side that keeps the test exact
        return c_float(v) if prec == "double" else c_real(status_bound(v, up, prec), "single")

    zs = spec.z
    class_lo = [ranges[k][0] for k in _TRACK_REFERENCE_CLASS]
    class_hi = [ranges[k][1] for k in _TRACK_REFERENCE_CLASS]
    return {**ctx, "p": {k: lit(params[k]) for k in REFERENCE_PARAMS},
            "F_lit": [[lit(v) for v in Fi[0]] for Fi in spec.F], "P_lit": [[lit(v) for v in row] for row in spec.P],
            "lower_lit": [bound(v, True) for v in spec.lower], "upper_lit": [bound(v, False) for v in spec.upper],
            "class_lo_lit": [bound(v, True) for v in class_lo], "class_hi_lit": [bound(v, False) for v in class_hi],
            "z_upper": [lit(z["upper"]) for z in zs], "z_scale": [lit(1.0 / (z["upper"] - z["lower"])) for z in zs]}


def render_reference(spec: CSpec) -> dict[str, str]:
    """The hand-written law of the spec's kind as one C file (a pure function of the spec).

    Parameters
    ----------
    spec : CSpec
        The generated law's spec. For a regulation spec the file, :data:`REFERENCE_FILE`, defines
        ``<name>_reference_control`` with the signature and the status contract of ``<name>_control`` and
        includes the generated ``<name>.h``; for a tracking spec it is :data:`TRACK_REFERENCE_FILE`, the
        cart-pole's tracking law written by hand.

    Returns
    -------
    dict of str to str
        One entry, the file name -> the C text.

    Raises
    ------
    CodegenError
        From :func:`reference_context` or :func:`track_reference_context`, when the plant is not the
        cart-pole's shape.
    """
    if spec.kind == "tracking":
        ctx = track_template_context(spec)
        return {TRACK_REFERENCE_FILE: ENV.get_template("track-reference.c.j2").render(
            track_reference_context(spec, ctx))}
    return {REFERENCE_FILE: ENV.get_template("reference.c.j2").render(reference_context(spec))}
