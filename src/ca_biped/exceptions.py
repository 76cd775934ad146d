"""The exception hierarchy of ca-biped, in one place.

Every error the package raises on purpose derives from :class:`CaBipedError`.
Errors about bad arguments also derive from :class:`ValueError`, so callers that
only know the standard library can still catch them.
"""

from __future__ import annotations

__all__ = [
    "CaBipedError",
    "ConfigError",
    "LogFormatError",
    "ModelError",
    "NotEnoughDataError",
    "PriorityViolationError",
    "SectionNotReachedError",
    "SimulationDivergedError",
    "StateCodeError",
    "TimeStampError",
]


class CaBipedError(Exception):
    """Base class of every error ca-biped raises on purpose."""


class ModelError(CaBipedError, ValueError):
    """The MJCF model is missing, malformed or lacks an element the package needs."""


class ConfigError(CaBipedError, ValueError):
    """A configuration field is out of its valid range."""


class StateCodeError(CaBipedError, ValueError):
    """A cellular-automaton state code is not a valid 4-bit gait state."""


class PriorityViolationError(CaBipedError):
    """The scheduler was asked to put both legs in swing at once."""


class ControllerStateError(CaBipedError, RuntimeError):
    """A controller was used out of order (for example updated before its reset)."""


class SimulationDivergedError(CaBipedError):
    """The physics produced a non-finite state or MuJoCo reported an instability.

    Attributes:
        time: Simulation time at which the divergence was detected [s].
        cause: Human-readable reason (which quantity was non-finite, or MuJoCo's warning).
    """

    def __init__(self, time: float, cause: str) -> None:
        super().__init__(f"simulation diverged at t = {time:.6f} s: {cause}")
        self.time = time
        self.cause = cause


class LogFormatError(CaBipedError, ValueError):
    """A file is not an MCAP file, or not a ca-biped rollout log, or lacks a needed channel."""


class NotEnoughDataError(CaBipedError, ValueError):
    """An analysis was given too little data (no full stride, a single rollout, ...)."""


class SectionNotReachedError(CaBipedError):
    """A stride-to-stride (Poincare return) map could not reach its section.

    Raised by a return map when the walker fell, timed out or otherwise failed to
    reach the next Poincare section (e.g. the next heel strike). Stability analyses
    propagate it instead of computing multipliers from a failed map.
    """


class TimeStampError(CaBipedError, ValueError):
    """A time stamp is not finite or goes backwards (e.g. scheduler updates out of order)."""
