"""The Monte Carlo of :func:`lmict.symbolic.evaluate.montecarlo.monte_carlo` as one compiled kernel.

The reference implementation, :func:`lmict.symbolic.evaluate.montecarlo.monte_carlo`, calls a CasADi step mapped
over the runs once per time step from Python and does the checks in numpy.  Here CasADi writes the C of
that same step (RK4 at dt, the law at every stage: :func:`~lmict.symbolic.evaluate.batch.closed_loop_step`, and
V, the status and :math:`\\max|C\\bar e|/\\lambda` of the certificate), and a small driver rendered from
``templates/mc_kernel.c.j2`` loops over runs (OpenMP threads when the compiler has them) and steps, with
the checks in C; it is compiled by the machine's C compiler into a temporary folder and called through
ctypes.  The starts, the report and its violations are those of the reference
(:func:`~lmict.symbolic.evaluate.montecarlo.mc_starts`, :func:`~lmict.symbolic.evaluate.montecarlo.mc_report`).

With ``law_c`` (a folder written by ``lmict generate``) the law in the loop is the generated C itself,
called at every RK4 stage in the order of the reference's batched-law path (``verify --c``).  With a
sample period the law is evaluated at the samples and its tau held, RK4 of the plant in between, as in
the reference's zero-order hold.

:func:`monte_carlo` chooses: the kernel when a C compiler exists and the law is one it compiles (the
design's, a CasADi law or the generated C), else the reference.
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

from ..symbolic.base.progress import bar
from ..symbolic.design.controller import Controller
from ..symbolic.errors import CodegenError, MonteCarloError
from ..symbolic.evaluate.batch import DIVERGED, _zoh_step, closed_loop_step
from ..symbolic.evaluate.montecarlo import (
    MCReport,
    mc_report,
    mc_sampling,
    mc_starts,
)
from ..symbolic.evaluate.montecarlo import monte_carlo as monte_carlo_python
from .build import CFLAGS, _sources, have_compiler, run_cc
from .sources import ENV, GENERATOR_VERSION

ENGINES = ("auto", "compiled", "python")
KERNEL_FILE = "lmict-mc-kernel.c"
CASADI_FILE = "lmict_mc_casadi.c"
#: the CasADi C is not written for lmict's strict warnings: C99, -O2 and IEEE arithmetic only
CASADI_FLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-ffp-contract=off")
#: the accumulators of one run, in the kernel's order
ACC = ("alive", "V0", "decay", "mono", "tau", "out", "status")
#: runs per kernel call: the progress bar moves (and Ctrl-C is seen) between calls
CHUNK = 256
#: the kernel's step counter is a C long (at least 32 bits), its thread count an int: larger values are refused
MAX_STEPS = 2**31 - 1
MAX_THREADS = 1024


def _aux(ctrl: Controller) -> ca.SX:
    """[V, status, max over the outputs of :math:`\\max_i |(C\\bar e)_i|/\\lambda`] at x (0 without outputs)."""
    ex = ctrl.expressions
    ratios = []
    for o in ctrl.design.spec.outputs:
        y = ca.mtimes(ca.DM(np.atleast_2d(np.asarray(o.C, float))), ex["ebar"])
        m = ca.fabs(y[0])
        for i in range(1, y.shape[0]):
            m = ca.fmax(m, ca.fabs(y[i]))
        ratios.append(m / float(o.bound))
    r = ca.SX(0.0)
    for i, q in enumerate(ratios):
        r = q if i == 0 else ca.fmax(r, q)
    return ca.vertcat(ex["V"], ex["status"], r)


def _law_prefix(law_c: Path) -> tuple[str, list[Path]]:
    """The prefix and C sources of a generated folder; its law must be in double precision."""
    files = _sources(law_c)
    heads = [f for f in files if f.with_suffix(".h").is_file()]
    if len(heads) != 1:
        raise CodegenError(f"{law_c}: expected one generated controller <name>.c with its <name>.h, found "
                           f"{[f.name for f in files]}")
    prefix = heads[0].stem
    if not re.search(rf"typedef double {re.escape(prefix)}_real;", heads[0].with_suffix(".h").read_text()):
        raise CodegenError(f"{law_c}: the generated law is not in double precision; the kernel integrates in "
                           "double (generate with --precision double)")
    return prefix, files


class MCKernel:
    """The compiled Monte-Carlo kernel of one controller at one dt (``build_time``: seconds to generate and
    compile it).  ``law``: a CasADi law (tau first) instead of the design's; ``law_c``: a folder of
    generated C whose law closes the loop; ``hold`` > 0: the law sampled every ``hold`` steps and its tau
    held (the zero-order hold of a sample period ``hold * dt``)."""

    def __init__(self, ctrl: Controller, dt: float = 1e-3, law: ca.Function | None = None, *,
                 law_c: str | Path | None = None, hold: int = 0, cc: str | None = None):
        if not (math.isfinite(dt) and dt > 0):
            raise MonteCarloError(f"dt = {dt!r} must be a positive number of seconds")
        if not isinstance(hold, int) or isinstance(hold, bool) or hold < 0:
            raise MonteCarloError(f"hold = {hold!r} must be a whole number of steps >= 0")
        if law is not None and not isinstance(law, ca.Function):
            raise MonteCarloError("the compiled kernel takes a CasADi law (or law_c, a folder of generated C), "
                                  f"not {type(law).__name__}; use the python engine for a numpy law")
        if law is not None and law_c is not None:
            raise MonteCarloError("give law or law_c, not both")
        if law is not None and (law.n_in() != 1 or law.size_in(0) != (ctrl.nx, 1) or law.n_out() < 1
                                or law.size_out(0) != (ctrl.nu, 1)):
            raise MonteCarloError(f"the law {law.name()} must map x ({ctrl.nx} x 1) to tau ({ctrl.nu} x 1) first")
        t0 = time.perf_counter()
        self.ctrl, self.dt, self.hold = ctrl, float(dt), hold
        self.nx, self.nu = ctrl.nx, ctrl.nu
        x = ctrl.expressions["x"]
        funcs = [ca.Function("lmict_mc_aux", [x], [_aux(ctrl)])]
        prefix, law_files = None, []
        if law_c is not None:
            prefix, law_files = _law_prefix(Path(law_c))
            what = f"the generated C law {prefix}_control"
        else:
            what = "the design's law as CasADi C" if law is None else f"the CasADi law {law.name()} as C"
        fused = law_c is None and not hold            # the reference's closed_loop_step, one function
        if fused:
            xn, tau, _, _ = closed_loop_step(ctrl, self.dt, law=law)(x)
            funcs = [ca.Function("lmict_mc_F", [x], [xn, tau, _aux(ctrl)])]
        elif law_c is None:                           # the reference's zero-order hold: the law's tau(x)
            t = (law if law is not None else ctrl.tau_function)(x)
            funcs.append(ca.Function("lmict_mc_tau", [x], [t[0] if isinstance(t, (list, tuple)) else t]))
        if not fused:                                 # RK4 of the plant with tau given
            tau = ca.SX.sym("tau", self.nu)
            funcs.append(ca.Function("lmict_mc_zoh", [x, tau], [_zoh_step(ctrl, self.dt)(x, tau)]) if hold else
                         ca.Function("lmict_mc_f", [x, tau], [ctrl.dynamics(x, tau)]))
        self.law = what
        eq = ctrl.plant.equilibrium
        star = [*map(float, eq), *([0.0] * (self.nx - len(eq)))] if (law_c is not None and eq) else []
        text = ENV.get_template("mc_kernel.c.j2").render(
            plant=ctrl.plant.name, generator=GENERATOR_VERSION, nx=self.nx, nu=self.nu, diverged=DIVERGED,
            functions=[f.name() for f in funcs], n_w=max(f.sz_w() for f in funcs),
            n_iw=max(f.sz_iw() for f in funcs), law_header=f"{prefix}.h" if prefix else "", law_prefix=prefix,
            star=star, fused=fused, hold=hold, what=f"The law in the loop: {what}.")
        tmp = Path(tempfile.mkdtemp(prefix="lmict_mc_"))
        try:
            self.so, self.threads_available = self._build(tmp, text, funcs, law_files, cc)
            try:
                self._lib = ctypes.CDLL(str(self.so))
            except OSError as err:                   # a compiler that did not build a loadable library
                raise CodegenError(f"the Monte-Carlo kernel built by {cc or 'cc'} cannot be loaded ({err}); check "
                                   "the C compiler (CC), or run with --engine python") from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)   # the loaded library stays mapped
        self._bind()
        self.build_time = time.perf_counter() - t0

    @staticmethod
    def _build(tmp: Path, text: str, funcs: list[ca.Function], law_files: list[Path], cc: str | None):
        gen = ca.CodeGenerator(CASADI_FILE, {"with_header": False, "casadi_real": "double",
                                             "casadi_int": "long long int"})
        for f in funcs:
            gen.add(f)
        gen.generate(str(tmp) + "/")
        (tmp / KERNEL_FILE).write_text(text)
        objs = [tmp / "casadi.o", *(tmp / f"law{i}.o" for i in range(len(law_files)))]
        jobs = [[*CASADI_FLAGS, "-fPIC", "-c", "-o", str(objs[0]), str(tmp / CASADI_FILE)],
                *([*CFLAGS, "-fPIC", "-c", "-o", str(o), str(src)] for o, src in zip(objs[1:], law_files, strict=True))]
        inc = [f"-I{law_files[0].parent}"] if law_files else []
        so = tmp / "liblmict_mc.so"

        def kernel(omp: list[str]) -> None:
            run_cc([*CFLAGS, *omp, *inc, "-fPIC", "-c", "-o", str(tmp / "kernel.o"), str(tmp / KERNEL_FILE)], cc)

        def link(omp: list[str]) -> None:
            run_cc([*CFLAGS, *omp, "-shared", "-o", str(so), str(tmp / "kernel.o"), *map(str, objs), "-lm"], cc)

        with ThreadPoolExecutor(max_workers=2) as pool:     # the compilers run side by side
            done = [pool.submit(run_cc, job, cc) for job in jobs]
            try:
                kernel(["-fopenmp"])
                omp = True
            except CodegenError:                            # a compiler without OpenMP
                omp = False
            for f in done:
                f.result()
        if omp:
            try:
                link(["-fopenmp"])
                return so, True
            except CodegenError:                            # no OpenMP runtime to link
                pass
        kernel([])                                          # one thread
        link([])
        return so, False

    def _bind(self) -> None:
        lib = self._lib
        dp = ctypes.POINTER(ctypes.c_double)
        lib.lmict_mc_run.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_double, ctypes.c_double,
                                     ctypes.c_double, ctypes.c_double, dp, dp, dp, ctypes.c_int]
        lib.lmict_mc_run.restype = ctypes.c_int
        for f in ("lmict_mc_nx", "lmict_mc_nu", "lmict_mc_nacc", "lmict_mc_max_threads"):
            getattr(lib, f).restype = ctypes.c_int
            getattr(lib, f).argtypes = []
        if (lib.lmict_mc_nx(), lib.lmict_mc_nu(), lib.lmict_mc_nacc()) != (self.nx, self.nu, len(ACC)):
            raise CodegenError("the compiled Monte-Carlo kernel does not have this controller's sizes")

    def threads(self, threads: int | None = None) -> int:
        """The threads a run uses (``threads``, else OpenMP's default; 1 without OpenMP).

        Parameters
        ----------
        threads : int, optional
            The threads asked for, 1 .. :data:`MAX_THREADS`; None takes OpenMP's default.

        Returns
        -------
        int
            The threads the kernel will run (1 when it was built without OpenMP, whatever was asked).

        Raises
        ------
        MonteCarloError
            When ``threads`` is not an integer in [1, :data:`MAX_THREADS`].
        """
        if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool)
                                    or not 1 <= threads <= MAX_THREADS):
            raise MonteCarloError(f"threads = {threads!r} must be an integer in [1, {MAX_THREADS}]")
        if not self.threads_available:
            return 1
        return threads or max(1, self._lib.lmict_mc_max_threads())

    def describe(self, threads: int | None = None) -> str:
        """The engine as the Monte-Carlo report names it: threads, build time and the law in the loop.

        Parameters
        ----------
        threads : int, optional
            As :meth:`threads`.

        Returns
        -------
        str
            E.g. ``"compiled C kernel, 2 threads, built in 1.20 s; law: the design's law as CasADi C"``.
        """
        nt = self.threads(threads)
        return (f"compiled C kernel, {nt} thread{'s' if nt > 1 else ''}, built in {self.build_time:.2f} s; "
                f"law: {self.law}")

    def run(self, X0: np.ndarray, t_final: float, alpha: float, v_floor: float = 1e-13, *, g2: float = 1.0,
            threads: int | None = None, what: str = "Monte Carlo") -> tuple[np.ndarray, np.ndarray, dict]:
        """Integrate the runs from X0 (k, 2n) for ``t_final``: (final states, alive mask, the accumulators of
        :func:`~lmict.symbolic.evaluate.montecarlo.mc_report`).  The decay claimed: alpha in continuous time, the factor
        ``g2`` on V per sample with a hold.

        Parameters
        ----------
        X0 : (k, nx) ndarray
            Initial plant states (k >= 1, finite), robot states about an equilibrium with ``law_c``.
        t_final : float
            Simulated time [s] (>= 0), run in round(t_final / dt) steps.
        alpha : float
            The claimed decay rate [1/s] of the decay check :math:`V_k \\le V_0e^{-2\\alpha t_k}`.
        v_floor : float, optional
            Absolute slack on V of the decay and monotonicity checks.
        g2 : float, optional
            :math:`\\gamma^2`, the claimed factor on V per sample with a hold (1: invariance only).
        threads : int, optional
            As :meth:`threads`.
        what : str, optional
            The progress bar's label.

        Returns
        -------
        tuple of ((k, nx) ndarray, (k,) ndarray of bool, dict)
            The final states, which runs stayed finite, and the accumulators per run (``V0``, ``decay``,
            ``mono``, ``tau``, ``out``: the worst ratio of each check; ``status``: the OR of the statuses).

        Raises
        ------
        MonteCarloError
            When X0 is not (k >= 1, nx) or not finite, t_final is not finite and >= 0 or needs more than
            :data:`MAX_STEPS` steps, alpha, v_floor or g2 is not finite, or ``threads`` is out of range.
        CodegenError
            When the kernel cannot allocate its work vectors.
        """
        X0 = np.ascontiguousarray(X0, dtype=np.float64)
        if X0.ndim != 2 or X0.shape[1] != self.nx or X0.shape[0] < 1:
            raise MonteCarloError(f"initial states of shape {X0.shape}; expected (k >= 1, {self.nx})")
        if not np.all(np.isfinite(X0)):
            raise MonteCarloError("an initial state is not finite")
        if not (math.isfinite(t_final) and t_final >= 0):
            raise MonteCarloError(f"t_final = {t_final!r} must be a finite number of seconds >= 0")
        for name, v in (("alpha", alpha), ("v_floor", v_floor), ("g2", g2)):
            if not math.isfinite(v):
                raise MonteCarloError(f"{name} = {v!r} must be finite")
        nt = self.threads(threads)
        k = X0.shape[0]
        n_steps = int(round(t_final / self.dt))
        if n_steps > MAX_STEPS:                       # the kernel counts steps in a C long
            raise MonteCarloError(f"t_final = {t_final!r} s is {n_steps:.3g} steps of {self.dt:g} s; at most "
                                  f"{MAX_STEPS} steps (t_final <= {MAX_STEPS * self.dt:.3g} s)")
        Xf = np.zeros_like(X0)
        acc = np.zeros((k, len(ACC)))
        dp = ctypes.POINTER(ctypes.c_double)
        with bar(k, what, unit="run") as prog:
            for a in range(0, k, CHUNK):
                b = min(k, a + CHUNK)
                rc = self._lib.lmict_mc_run(b - a, n_steps, self.dt, float(alpha), float(v_floor), float(g2),
                                            X0[a:b].ctypes.data_as(dp), Xf[a:b].ctypes.data_as(dp),
                                            acc[a:b].ctypes.data_as(dp), nt)
                if rc != 0:
                    raise CodegenError("the Monte-Carlo kernel could not allocate its work vectors")
                prog.update(b - a)
        st = {name: acc[:, i] for i, name in enumerate(ACC)}
        st["status"] = st["status"].astype(np.int64)
        return Xf, st.pop("alive") != 0.0, st


def monte_carlo_compiled(ctrl: Controller, n: int = 1000, t_final: float = 5.0, seed: int = 0,
                         boundary_fraction: float = 0.5, dt: float = 1e-3, law: ca.Function | None = None, *,
                         decay_tol: float = 1e-6, v_floor: float = 1e-13, sample_period: float | None = None,
                         gamma: float | None = None, law_c: str | Path | None = None, threads: int | None = None,
                         kernel: MCKernel | None = None, cc: str | None = None) -> MCReport:
    """:func:`lmict.symbolic.evaluate.montecarlo.monte_carlo` through the compiled kernel: the same starts, checks and
    report, in continuous time or sampled at ``sample_period``.  ``kernel``: one built before for this
    controller, dt and hold (its law is used; its build time is then not in the report's wall time).

    Parameters
    ----------
    ctrl : Controller
        The designed controller (its P, alpha, outputs and torque limits are the claims checked).
    n : int, optional
        Number of runs (>= 1).
    t_final : float, optional
        Simulated time of each run [s].
    seed : int, optional
        Seed of the initial states (the same seed, the same starts in either engine).
    boundary_fraction : float, optional
        Fraction of the starts on the ellipsoid's boundary :math:`\\bar e^TP\\bar e = 1`, the rest inside
        (:func:`lmict.symbolic.evaluate.montecarlo.mc_starts`).
    dt : float, optional
        RK4 step [s]; with a sample period the largest step <= dt that divides it.
    law : casadi.Function, optional
        A law x -> tau (first output, (nu, 1)) in the loop instead of the design's (e.g. its double-precision
        program); None uses the design's law.
    decay_tol : float, optional
        Relative slack of the decay and monotonicity checks.
    v_floor : float, optional
        Absolute slack on V of those checks (rounding near V = 0).
    sample_period : float, optional
        h [s]: tau held for h (zero-order hold) and the sampled-data checks; None: continuous time.
    gamma : float, optional
        With a sample period, the claimed decay factor per sample (V(t_k) <= gamma^(2k) V_0); None means 1,
        the ellipsoid's invariance only.
    law_c : str or Path, optional
        A folder of generated double-precision C whose ``<name>_control`` closes the loop (robot states
        about an equilibrium); exclusive with ``law``.
    threads : int, optional
        OpenMP threads, 1 .. 1024; None uses OpenMP's default (1 without OpenMP).
    kernel : MCKernel, optional
        A kernel built before for this controller, dt and hold; None builds one (``law``, ``law_c``, ``cc``).
    cc : str, optional
        The C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    MCReport
        The report of :func:`lmict.symbolic.evaluate.montecarlo.mc_report`: how many runs passed each check,
        the worst ratios, the wall time and the engine.

    Raises
    ------
    MonteCarloError
        When ``n < 1``, the sample period is not positive, the kernel was built for another controller, dt
        or sample period, or an argument of :class:`MCKernel` or :meth:`MCKernel.run` is refused.
    """
    if n < 1:
        raise MonteCarloError(f"n = {n} must be >= 1")
    t_start = time.perf_counter()
    hold, dt, g2, alpha = mc_sampling(ctrl, dt, sample_period, gamma)
    if kernel is None:
        kernel = MCKernel(ctrl, dt, law, law_c=law_c, hold=hold, cc=cc)
    elif kernel.ctrl is not ctrl or kernel.hold != hold or kernel.dt != dt:
        raise MonteCarloError("the kernel was built for another controller, dt or sample period")
    E0, on, X0 = mc_starts(ctrl, n, seed, boundary_fraction)
    Xf, alive, st = kernel.run(X0, t_final, alpha, v_floor, g2=g2, threads=threads,
                               what=f"Monte Carlo {n} x {t_final:g} s (compiled)")
    return mc_report(ctrl, E0, on, Xf, alive, st, t_final=t_final, dt=kernel.dt, alpha=alpha,
                     decay_tol=decay_tol, sample_period=sample_period, t_start=t_start,
                     engine=kernel.describe(threads))


def choose_engine(engine: str = "auto", *, law: ca.Function | Callable | None = None, cc: str | None = None) -> str:
    """``compiled`` or ``python``: ``auto`` takes the kernel when a C compiler exists and the law is one it
    compiles (the design's, a CasADi law or generated C); ``compiled`` refuses what it cannot do.

    Parameters
    ----------
    engine : {"auto", "compiled", "python"}, optional
        The engine asked for.
    law : casadi.Function or callable, optional
        The law in the loop; a numpy callable (e.g. a ctypes library's batch law) runs only in Python.
    cc : str, optional
        The C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    str
        ``"compiled"`` or ``"python"``.

    Raises
    ------
    MonteCarloError
        When ``engine`` is unknown, or is ``compiled`` with a numpy law or without a C compiler.
    """
    if engine not in ENGINES:
        raise MonteCarloError(f"engine {engine!r}: expected one of {', '.join(ENGINES)}")
    if engine == "python":
        return engine
    why = ("a numpy law runs in Python" if law is not None and not isinstance(law, ca.Function) else
           "no C compiler found (install one or set CC)" if not have_compiler(cc) else "")
    if why and engine == "compiled":
        raise MonteCarloError(f"the compiled Monte-Carlo engine cannot run this check: {why}")
    return "python" if why else "compiled"


def monte_carlo(ctrl: Controller, n: int = 1000, t_final: float = 5.0, seed: int = 0,
                boundary_fraction: float = 0.5, dt: float = 1e-3, law: ca.Function | Callable | None = None, *,
                engine: str = "auto", decay_tol: float = 1e-6, v_floor: float = 1e-13,
                sample_period: float | None = None, gamma: float | None = None, law_c: str | Path | None = None,
                threads: int | None = None, cc: str | None = None) -> MCReport:
    """The Monte Carlo of a design by the engine :func:`choose_engine` picks (the report says which).

    Parameters
    ----------
    ctrl : Controller
        The designed controller (its P, alpha, outputs and torque limits are the claims checked).
    n : int, optional
        Number of runs (>= 1).
    t_final : float, optional
        Simulated time of each run [s].
    seed : int, optional
        Seed of the initial states (the same seed, the same starts in either engine).
    boundary_fraction : float, optional
        Fraction of the starts on the ellipsoid's boundary :math:`\\bar e^TP\\bar e = 1`, the rest inside
        (:func:`lmict.symbolic.evaluate.montecarlo.mc_starts`).
    dt : float, optional
        RK4 step [s]; with a sample period the largest step <= dt that divides it.
    law : casadi.Function or callable, optional
        A law x -> tau (first output, (nu, 1)) in the loop instead of the design's; a numpy callable runs in
        the python engine only.  None uses the design's law.
    decay_tol : float, optional
        Relative slack of the decay and monotonicity checks.
    v_floor : float, optional
        Absolute slack on V of those checks (rounding near V = 0).
    sample_period : float, optional
        h [s]: tau held for h (zero-order hold) and the sampled-data checks; None: continuous time.
    gamma : float, optional
        With a sample period, the claimed decay factor per sample (V(t_k) <= gamma^(2k) V_0); None means 1,
        the ellipsoid's invariance only.
    law_c : str or Path, optional
        A folder of generated double-precision C whose ``<name>_control`` closes the loop (robot states
        about an equilibrium); exclusive with ``law``.
    threads : int, optional
        OpenMP threads, 1 .. 1024; None uses OpenMP's default (1 without OpenMP).
    engine : {"auto", "compiled", "python"}, optional
        :func:`choose_engine`.
    cc : str, optional
        The C compiler; None means ``$CC``, else ``cc``.

    Returns
    -------
    MCReport
        The report of either engine (same starts, same checks).

    Raises
    ------
    MonteCarloError
        When the engine cannot run this check (:func:`choose_engine`), ``law_c`` is given to the python
        engine, or an argument is refused (:func:`monte_carlo_compiled`).
    """
    if choose_engine(engine, law=law, cc=cc) == "compiled":
        return monte_carlo_compiled(ctrl, n, t_final, seed, boundary_fraction, dt, law, decay_tol=decay_tol,
                                    v_floor=v_floor, sample_period=sample_period, gamma=gamma, law_c=law_c,
                                    threads=threads, cc=cc)
    if law_c is not None:
        raise MonteCarloError("law_c (generated C in the loop) needs the compiled engine; the python engine "
                              "takes the compiled library as a numpy law")
    return monte_carlo_python(ctrl, n, t_final, seed, boundary_fraction, dt, law, decay_tol=decay_tol,
                              v_floor=v_floor, sample_period=sample_period, gamma=gamma)


__all__ = ["ENGINES", "MCKernel", "choose_engine", "monte_carlo", "monte_carlo_compiled"]
