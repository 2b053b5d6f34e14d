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
from .sources import ENV, CSpec, c_float, template_context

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


def render_reference(spec: CSpec) -> dict[str, str]:
    """The hand-written law's C file, ``{REFERENCE_FILE: text}`` (a pure function of the spec).

    Parameters
    ----------
    spec : CSpec
        The generated law's spec; the file defines ``<name>_reference_control`` with the signature and the
        status contract of ``<name>_control`` and includes the generated ``<name>.h``.

    Returns
    -------
    dict of str to str
        One entry, :data:`REFERENCE_FILE` -> the C text.

    Raises
    ------
    CodegenError
        From :func:`reference_context`, when the plant is not the cart-pole's shape.
    """
    return {REFERENCE_FILE: ENV.get_template("reference.c.j2").render(reference_context(spec))}
