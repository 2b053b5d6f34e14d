"""Stage 6: C code for the control law, its build, a ctypes wrapper and benchmarks (host and embedded).

``lmict.symbolic`` never imports ``lmict.codegen``.
"""

from __future__ import annotations

from pathlib import Path

from ..symbolic.errors import CodegenError
from .sources import API, GENERATOR_VERSION, CSpec, c_identifier, make_spec, render, write_tree


def generate(ctrl, out_dir, precision: str = "double", name: str | None = None,
             sha256: str | None = None, *, force: bool = False) -> list[Path]:
    """Render and write the generated folder (``<plant>.c``, ``.h``, ``.py``, ``Makefile``, ``README.md``)."""
    return write_tree(render(make_spec(ctrl, precision, name, sha256)), out_dir, force=force)


from .bench import run_bench  # noqa: E402
from .build import CFLAGS, ControllerLib, build_shared, load  # noqa: E402
from .montecarlo import MCKernel, monte_carlo, monte_carlo_compiled  # noqa: E402

__all__ = ["API", "CFLAGS", "GENERATOR_VERSION", "CSpec", "CodegenError", "ControllerLib", "MCKernel",
           "build_shared", "c_identifier", "generate", "load", "make_spec", "monte_carlo", "monte_carlo_compiled",
           "render", "run_bench", "write_tree"]
