"""Analyses: pure functions of a Result returning flat dicts of SI numbers."""
