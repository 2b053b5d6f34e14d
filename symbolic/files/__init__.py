"""Layer 14: what lmict writes and reads back: design files, the HTML report and the printed verdict.

:mod:`.savefile` saves a design as canonical JSON with its hash and :mod:`.designfile` loads it by re-proving
every claim from the plant (a file is never trusted); :mod:`.report` gathers a design's certificate, simulations
and figures into one self-contained HTML page; :mod:`.verdict` prints what was proved. The layer may import from
every layer below it (errors through tracking); the plant library, the pipeline, codegen and the command line
above use it.
"""
