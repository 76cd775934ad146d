"""The cellular automaton: state codes and rules, and the phase scheduler (pure Python:
no numpy, no MuJoCo)."""
