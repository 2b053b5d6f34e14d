"""Layer 12: robust certificates when plant parameters are only known to lie in intervals.

:mod:`.perturbation` turns the uncertain parameters into a :class:`~.perturbation.ParameterBox`, writes the
mismatch between the nominal and the true inversion and folds an enclosure of it into the polytope;
:mod:`.corners` encloses the mismatch as a polytope over the parameter box's corners plus a small residual;
:mod:`.lmis` forms, solves and exactly re-checks the robust LMIs (one set per corner, a common X and common
gains); :mod:`.synthesis` designs on them and searches the largest certified scale; :mod:`.saved`
re-proves the robust entry of a design file; :mod:`.simulation` runs the Monte Carlo on true plants drawn from
the box. The layer may import from the layers below it (errors through design, evaluate, sampled), never from
tracking, files or the library.
"""
