"""Layer 12: robust certificates when plant parameters are only known to lie in intervals.

:mod:`.synthesis` parses the uncertain parameters into a :class:`~.synthesis.ParameterBox`, encloses the
mismatch between the nominal and the true inversion, folds it into the polytope and searches the largest
certified scale; :mod:`.enclosure` computes the interval enclosures of that mismatch; :mod:`.lmis` forms,
solves and exactly re-checks the robust LMIs; :mod:`.saved` re-proves the robust entry of a design file;
:mod:`.simulation` runs the Monte Carlo on true plants drawn from the box. The layer may import from the layers
below it (errors through design, evaluate, sampled), never from tracking, files or the library.
"""
