"""The method: types, geometry, plugin interfaces and registries, the pipeline, evaluation,
the energy and its sampler. It imports nothing of the run machinery (``furniseg.app``)."""
