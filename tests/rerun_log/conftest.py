from synthrig import manifest, synth  # noqa: F401  (shared fixtures)
