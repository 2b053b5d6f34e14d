"""Stage 6: C code for the control law, its build, a ctypes wrapper and benchmarks (host and embedded).

``lmict.symbolic`` never imports ``lmict.codegen``.
"""

from __future__ import annotations

from pathlib import Path

from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError
from . import sources
from .api import API
from .bench import bench_files, run_bench
from .build import CFLAGS, ControllerLib, build_shared, load
from .montecarlo import MCKernel, monte_carlo, monte_carlo_compiled
from .sources import GENERATOR_VERSION, CSpec, c_identifier, make_spec, write_tree


def render(spec: CSpec, *, bench: bool = False, reference: bool = False) -> dict[str, str]:
    """Render the generated folder ``{name: text}`` (pure function of the spec), and on request the benchmark's files.

    The folder is :func:`lmict.codegen.sources.render`.  ``bench=True`` adds
    :data:`~lmict.codegen.sources.BENCH_FILE` (the host timing harness) and ``reference=True``
    :data:`~lmict.codegen.handwritten.REFERENCE_FILE`, the hand-written cart-pole law that is the
    benchmarks' baseline (the harness checks that it computes the same torques, so a plant it does not
    describe is caught): :func:`lmict.codegen.bench.bench_files`.

    Parameters
    ----------
    spec : CSpec
        Everything the templates need (:func:`make_spec`).
    bench : bool, optional
        Add the host timing harness.
    reference : bool, optional
        Add the hand-written cart-pole law (and, with ``bench``, time it beside the generated one).

    Returns
    -------
    dict of str to str
        File name -> text: the five files of the folder, then the reference, then the harness.

    Raises
    ------
    CodegenError
        When ``reference`` is asked for a plant that is not the cart-pole's shape
        (:func:`lmict.codegen.handwritten.reference_context`).
    """
    return sources.render(spec) | bench_files(spec, harness=bench, reference=reference)


def generate(ctrl: Controller, out_dir: str | Path, precision: str = "double", name: str | None = None,
             sha256: str | None = None, *, force: bool = False) -> list[Path]:
    """Render and write the generated folder (``<plant>.c``, ``.h``, ``.py``, ``Makefile``, ``README.md``).

    Parameters
    ----------
    ctrl : Controller
        The designed controller (:func:`lmict.solve`, :class:`lmict.Controller`).
    out_dir : str or Path
        The folder to write (created if missing); only files lmict wrote are overwritten unless ``force``
        (:class:`~lmict.symbolic.base.output.OutputDir`).
    precision : {"double", "single"}, optional
        The floating type of the C law; single precision is certified only through a proved bound on its
        difference from the double law.
    name : str, optional
        The C prefix; None means the plant's name (:func:`c_identifier` must accept it).
    sha256 : str, optional
        The design hash quoted in the code; None means the hash of ``ctrl``'s design
        (:func:`lmict.codegen.sources.design_sha256`), e.g. pass that of the saved design file.
    force : bool, optional
        Overwrite files that lmict did not write.

    Returns
    -------
    list of Path
        The files written, in the order of :func:`lmict.codegen.sources.file_names`.
    """
    return write_tree(sources.render(make_spec(ctrl, precision, name, sha256)), out_dir, force=force)


__all__ = ["API", "CFLAGS", "GENERATOR_VERSION", "CSpec", "CodegenError", "ControllerLib", "MCKernel",
           "build_shared", "c_identifier", "generate", "load", "make_spec", "monte_carlo", "monte_carlo_compiled",
           "render", "run_bench", "write_tree"]
