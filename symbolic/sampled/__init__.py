"""Layer 11: the sampled-data loop, the law computed every H seconds and held in between (zero-order hold).

Its modules, bottom first: :mod:`.enclosures` holds the interval Jacobian enclosures and the metric of P that
both certificates use; :mod:`.emulation` certifies a continuous-time design at a sample period H (bounds of the
inter-sample drift and the largest certified period); :mod:`.lk` builds and checks exactly the
Lyapunov-Krasovskii LMIs of a design for the period; :mod:`.synthesis` designs the gains for H; :mod:`.period`
re-checks a saved sampled design, searches its h* and chooses between emulation and design for
``lmict design --sample-period``. The layer may import from the layers below it
(errors, base, intervals, sector, design and the ones beneath them, evaluate), never from robust, tracking,
files or the library.
"""
