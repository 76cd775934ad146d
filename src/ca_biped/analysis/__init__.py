"""Offline analysis of recorded walks and logs: gait events, metrics, Floquet multipliers,
the ELM, the phase data set and its classification."""
