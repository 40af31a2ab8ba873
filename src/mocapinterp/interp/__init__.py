"""Interpolation: one cubic-segment evaluator and the methods that feed it."""
