"""Types, registries, pipeline, sampler and tracking. No plugin code lives here."""
