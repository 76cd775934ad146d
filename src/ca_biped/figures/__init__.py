"""Figures and reports drawn from logs."""
