"""Thin adapters to external routing solvers (PyVRP, OR-Tools) on mrta's routing relaxation.

Installed with the ``peers`` extra; each adapter reuses the core's planner and validator.
"""
