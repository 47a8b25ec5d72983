"""Experiments with the FOST controllers on the simulated arm (downstream of both)."""
