"""Layer 3: how things are written, for printouts, figures and the report; printing only, no model changes.

Matrices of numbers and expressions with their shared subexpressions named (:mod:`.matrices`), model entries
in textbook form, each proved equal to the entry (:mod:`.entries`), and the user's names in plain text,
mathtext and HTML (:mod:`.names`).  It may import :mod:`lmict.symbolic.base` and :mod:`lmict.symbolic.expr` (and
:mod:`lmict.symbolic.errors`), nothing above.
"""
