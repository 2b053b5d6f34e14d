"""Layer 13: certified tracking of feasible references, a variant of the regulation pipeline.

Bottom first: :mod:`.trajectory` (the references as data: samples, expressions of t), :mod:`.refcheck`
(feasibility and class proved at every instant, the claim along a reference), :mod:`.reference` (checks at the
samples, the planner), :mod:`.design` (the tracking inversion, :class:`~.design.TrackingProblem` -- the tracking
kind of a design problem --, the law), :mod:`.simulation` (the closed loop on the true plant), :mod:`.figures`.
The design itself is the regulation stages on the tracking inversion
(:func:`lmict.symbolic.pipeline.design_tracking`); what the library suggests to track is
:mod:`lmict.symbolic.library.tracking`.
"""
