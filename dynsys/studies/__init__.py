"""Studies built on the engine: the paper's particle study (:mod:`dynsys.studies.particle`).

A study names the states of one model and sweeps it; it sits above
:mod:`dynsys.analysis`, which knows nothing of any particular model.
"""
