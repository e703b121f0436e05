"""Damage analysis of a log: observables -> residuals -> detection -> features -> judgement (docs/diagnosis.md).

A pure library: it knows nothing of the database or of HTTP, and never sees the simulator's true state.
"""
