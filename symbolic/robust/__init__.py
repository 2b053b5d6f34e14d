"""Layer 12: robust certificates when plant parameters are only known to lie in intervals.

:mod:`.perturbation` turns the uncertain parameters into a :class:`~.perturbation.ParameterBox`, encloses the
mismatch between the nominal and the true inversion and folds it into the polytope; :mod:`.synthesis` designs
on the folded polytope and searches the largest certified scale; :mod:`.enclosure` computes the interval
enclosures of that mismatch; :mod:`.lmis` forms, solves and exactly re-checks the robust LMIs; :mod:`.saved`
re-proves the robust entry of a design file; :mod:`.simulation` runs the Monte Carlo on true plants drawn from
the box. The layer may import from the layers below it (errors through design, evaluate, sampled), never from
tracking, files or the library.
"""
