"""ca-biped: cellular-automaton gait-phase control of a planar human-proportioned biped.

After Semwal, Gaud & Nandi, "Human Gait State Prediction Using Cellular Automata and
Classification Using ELM".
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
