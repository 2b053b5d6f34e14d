"""Layer 11: the sampled-data loop: the emulation certificate of a continuous design (:mod:`.emulation`), and gains designed for the period (:mod:`.lk`, :mod:`.synthesis`)."""
