"""Specimens: particle recipes, particles from files and finished runs, bed statistics, E2 beds, E4 beams."""
