"""The model layer: symbolic models, model files, compiled kernels, results, limits, outputs."""
