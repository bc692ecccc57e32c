"""A teacher's own exercise, as TOML (the form docs/guide/teaching.md shows): read by
rpam.load_exercises in tests/rpam/teaching and served by the explorer in tests/app
(RPAM_EXERCISES_FILE)."""

OWN = """
[my-lock]
title = "Locking at a larger b"
computation = "lock_phi"
question = "With b = A/ω = {b:.2f}, below which φ does Spencer's model lock?"
unit = "deg"
tolerance = 0.25
hints = ["Use the lock map."]
vary.b = { min = 0.5, max = 0.9, step = 0.05 }
settings = { models = "double-shearing", A = "{A}", omega = "{omega}" }
"""
