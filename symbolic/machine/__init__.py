"""Layer 6: the law as the machine computes it: its instruction list, lmict's own sin and cos, and the proved
bound on the rounding of its evaluation.

* :mod:`.program` — the straight-line :class:`~.program.Program` of a CasADi function (the operations the C
  performs, in order), replayed in numpy bit for bit as the C computes it;
* :mod:`.libtrig` — lmict's sin and cos (table, reduction, polynomials) with their constants;
* :mod:`.errorrules` — the running error analysis in interval arithmetic, value by value: the rules of IEEE
  arithmetic and the proved error of lmict's sin and cos;
* :mod:`.rounding` — rigorous bounds on |computed - exact| of the law's outputs over a box, in double or single
  precision (the grid cut at the law's switches, undecided switches split into their sides);
* :mod:`.reassociate` — rewrites of the tracking law's program that shorten its dependency chains (they change
  its roundings, not its real value);
* :mod:`.floating` — the rounding claim of a law (its bound, the input effect it has in the certificate's
  budget) and its re-check when a design file is loaded.

It may import :mod:`lmict.symbolic.intervals`, :mod:`lmict.symbolic.model` and the layers below them
(:mod:`lmict.symbolic.expr`, :mod:`lmict.symbolic.base`, :mod:`lmict.symbolic.errors`), nothing above.

The certificate (:mod:`lmict.symbolic.design.certificate`) uses the bound of the double law; code generation
(:mod:`lmict.codegen`) emits the program as C.
"""
