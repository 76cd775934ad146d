"""The pure cellular-automaton (CA) gait-phase engine.

After Semwal, Gaud & Nandi, "Human Gait State Prediction Using Cellular Automata and
Classification Using ELM". This module is plain Python (no numpy, no mujoco): it only
defines the state codes, the contralateral rules and the next-state prediction; the
clock that moves a leg through its states lives in :mod:`ca_biped.ca.scheduler`.

States (paper, Table 1)
-----------------------
A gait state is a 4-bit code ``l xyz``: the high bit ``l`` is the leg (0 = left,
1 = right), the low three bits ``xyz`` are Perry's sub-phase of that leg, as percent of
that leg's own gait cycle (:data:`PERRY_BOUNDARIES_PCT`)::

    000 IC  initial contact   0-2 %   stance
    001 LR  loading response  2-10 %  stance
    010 MSt mid stance       10-30 %  stance
    011 TSt terminal stance  30-50 %  stance
    100 PSw pre-swing        50-60 %  stance
    101 ISw initial swing    60-73 %  swing
    110 MSw mid swing        73-87 %  swing
    111 TSw terminal swing   87-100 % swing

So ``1000`` is the right leg in IC.

Contralateral rules (paper, Tables 2 and 3)
-------------------------------------------
The 16 rules say which state of the other leg accompanies a state of one leg::

    left  0xyz  ->  right 1 ((xyz + 4) mod 8)      e.g. 0000 (L IC)  -> 1100 (R PSw)
    right 1xyz  ->  left  0 ((xyz + 4) mod 8)      e.g. 1100 (R PSw) -> 0000 (L IC)

Flipping the leg bit and adding 4 modulo 8 to the low bits is the same as flipping bits
3 and 2, i.e. ``code ^ 0b1100``; the rule is therefore an involution (applying it twice
gives back the original code). It encodes the half-cycle offset between the legs: a
heel strike of one leg (IC) happens while the other leg is in pre-swing (double support).

**Discrepancy in the paper.** The paper also states these relations as text equations
(Eqs. 8-14), but Eqs. 11-14 are shifted by one sub-phase against Tables 2-3: e.g. Eq. 11
says "left PSw -> right LR" while Table 2 says ``0100 -> 1000`` (left PSw -> right IC).
The shifted reading does not compose to an involution with the tables (left PSw -> right
LR by Eq. 11, but right LR -> left ISw by Table 3, not back to left PSw). This module
follows the tables, which are self-consistent; :data:`RULES` is exactly Tables 2 and 3.

Next-state prediction (paper, Eq. 5)
------------------------------------
``S(t+1) = f(S(t), S(t-1))``: for a valid consecutive pair of one leg's states
``(previous, current) = (k, k+1 mod n)`` the CA predicts ``k+2 mod n`` (forward
walking). Other pairs are *reported*, never mapped to a guess; :func:`classify_pair`
returns their :class:`PairKind` without raising, :func:`predict_next` raises
:class:`~ca_biped.exceptions.StateCodeError` naming the pair and its kind. With
``d = (index(current) - index(previous)) mod n`` in the variant's cycle order:

* leg bits differ            -> ``LEG_CHANGE``
* ``d == 0``                 -> ``REPEAT``
* ``d == 1``                 -> ``VALID``
* ``2 <= d <= n // 2``       -> ``SKIP`` (forward jump over one or more states; the
  half-cycle jump counts as forward, the walking direction)
* ``d > n // 2``             -> ``BACKWARD`` (the shorter way round is backwards)

Six-state variant
-----------------
:data:`SIX_STATE` merges Perry's IC into LR ("initial contact", 0-10 %) and PSw into
ISw ("initial swing", 50-73 %). It keeps the 3-bit sub-phase codes of the first member
of each remaining state and drops the two merged-away codes, so its states are::

    000 IC  (IC + LR)    0-10 %  stance
    010 MSt             10-30 %  stance
    011 TSt             30-50 %  stance
    101 ISw (PSw + ISw) 50-73 %  swing
    110 MSw             73-87 %  swing
    111 TSw             87-100 % swing

Its contralateral rule moves half the cycle in state order (index ``i -> i + 3 mod 6``),
pairing each stance state with a swing state: IC <-> ISw, MSt <-> MSw, TSt <-> TSw
(codes ``0 <-> 5``, ``2 <-> 6``, ``3 <-> 7``, with the leg bit flipped). It is an
involution, and it is exactly the eight-state rule seen through the merge: for every
8-state code ``c``, ``merge(rule8(c)) == rule6(merge(c))`` (:func:`merge_code`), because
the merged pairs {IC, LR} and {PSw, ISw} are mapped onto each other by ``+4 mod 8``.
The start of each merged state is where its first Perry member starts (IC at 0 %, the
merged ISw at 50 %, the old PSw start), so "half a cycle away" holds exactly for
IC <-> ISw, as it does for IC <-> PSw in the eight-state model. Because pre-swing is
counted as swing here, the six-state model has no double-support state.
"""

from __future__ import annotations

import enum
import itertools
import math
import operator
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Final

from ca_biped.exceptions import ConfigError, StateCodeError

__all__ = [
    "EIGHT_STATE",
    "PERRY_BOUNDARIES_PCT",
    "RULES",
    "SIX_STATE",
    "SIX_STATE_BOUNDARIES_PCT",
    "SUB_PHASE_MASK",
    "GaitState",
    "GaitVariant",
    "Leg",
    "PairKind",
    "SubPhase",
    "advance_code",
    "build_prediction_table",
    "classify_pair",
    "contralateral",
    "format_bits",
    "merge_code",
    "parse_bits",
    "predict_next",
    "sub_phase_of",
    "validate_boundaries_pct",
    "validate_code",
]

#: Perry's sub-phase boundaries as percent of one leg's gait cycle (IC starts at 0 %,
#: LR at 2 %, ..., TSw ends at 100 %).
PERRY_BOUNDARIES_PCT: Final = (0.0, 2.0, 10.0, 30.0, 50.0, 60.0, 73.0, 87.0, 100.0)

#: Boundaries of the six-state variant [% of cycle]: IC+LR, MSt, TSt, PSw+ISw, MSw, TSw.
SIX_STATE_BOUNDARIES_PCT: Final = (0, 10, 30, 50, 73, 87, 100)

_LEG_BIT: Final = 0b1000
#: The low three bits of a state code are its sub-phase (Table 1); the high bit is the leg.
SUB_PHASE_MASK: Final = 0b0111


def sub_phase_of(code: int) -> int:
    """The 3-bit sub-phase (a :class:`SubPhase` value) of a 4-bit state code.

    No validation and a plain int, for the control loop; use :meth:`GaitState.from_code`
    to check a code.
    """
    return code & SUB_PHASE_MASK


class SubPhase(enum.IntEnum):
    """Perry's eight gait sub-phases; the value is the 3-bit code of Table 1."""

    IC = 0
    LR = 1
    MSt = 2
    TSt = 3
    PSw = 4
    ISw = 5
    MSw = 6
    TSw = 7

    @property
    def is_stance(self) -> bool:
        """True for IC..PSw (foot on the ground), False for ISw..TSw."""
        return self.value <= SubPhase.PSw.value

    @property
    def is_swing(self) -> bool:
        """True for ISw..TSw."""
        return self.value > SubPhase.PSw.value

    @property
    def bits(self) -> str:
        """The 3-bit code as a string, e.g. ``"100"`` for PSw."""
        return format(self.value, "03b")

    @property
    def full_name(self) -> str:
        """Perry's name, e.g. ``"pre-swing"``."""
        return _FULL_NAMES[self.value]


_FULL_NAMES: Final = (
    "initial contact",
    "loading response",
    "mid stance",
    "terminal stance",
    "pre-swing",
    "initial swing",
    "mid swing",
    "terminal swing",
)


class Leg(enum.IntEnum):
    """The leg bit of a state code (the high bit): 0 left, 1 right."""

    LEFT = 0
    RIGHT = 1

    @property
    def other(self) -> Leg:
        """The contralateral leg."""
        return Leg(1 - self.value)


class PairKind(enum.Enum):
    """Kind of a (previous, current) pair of state codes for Eq. 5 (see module doc)."""

    VALID = "valid"
    REPEAT = "repeat"
    SKIP = "skip"
    BACKWARD = "backward"
    LEG_CHANGE = "leg change"


# --------------------------------------------------------------------------- validation


def _as_int(value: object, what: str) -> int:
    """Return ``value`` as a plain int, rejecting bools, floats, None, strings, ..."""
    # bool is an int subclass and numpy.bool_ has no __index__; reject both explicitly so
    # that True is never read as code 1.
    if isinstance(value, bool) or type(value).__name__ in ("bool_", "bool"):
        raise StateCodeError(f"{what} must be an integer 0..15, got the bool {value!r}")
    try:
        return operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise StateCodeError(
            f"{what} must be an integer 0..15, got {value!r} of type {type(value).__name__}"
        ) from None


def format_bits(code: int) -> str:
    """Return the 4-character bit string of a code 0..15, e.g. ``8 -> "1000"``."""
    return format(validate_code(code), "04b")


def parse_bits(bits: object) -> int:
    """Return the code of a 4-character bit string of 0/1, e.g. ``"1000" -> 8``.

    Raises:
        StateCodeError: not a string, not exactly 4 characters, or a character other
            than ``0``/``1`` (e.g. ``"10000"``, ``"12"``, ``"10a0"``).
    """
    if not isinstance(bits, str):
        raise StateCodeError(
            f"state bits must be a string of exactly 4 characters 0/1, got {bits!r} "
            f"of type {type(bits).__name__}"
        )
    if len(bits) != 4 or any(ch not in "01" for ch in bits):
        raise StateCodeError(
            f"state bits must be exactly 4 characters of 0/1 (e.g. '1000'), got {bits!r}"
        )
    return int(bits, 2)


def validate_code(
    code: object,
    *,
    leg: Leg | int | None = None,
    variant: GaitVariant | None = None,
    what: str = "state code",
) -> int:
    """Check a 4-bit state code and return it as a plain int.

    Args:
        code: An integer 0..15 (numpy integers are accepted; bools are not).
        leg: If given, the code's leg bit must be this leg.
        variant: If given, the code's sub-phase must be one of the variant's states
            (the six-state variant has no LR and no PSw code).
        what: Name of the value in error messages.

    Raises:
        StateCodeError: not an integer, outside 0..15, wrong leg bit, or not a state of
            ``variant``.
    """
    value = _as_int(code, what)
    if not 0 <= value <= 15:
        raise StateCodeError(f"{what} must be an integer 0..15 (4 bits), got {value}")
    if leg is not None:
        leg_value = _as_leg(leg)
        if value >> 3 != leg_value:
            raise StateCodeError(
                f"{what} {value} ({value:04b}) is a {Leg(value >> 3).name.lower()}-leg code, "
                f"but a {Leg(leg_value).name.lower()}-leg code was asked for "
                f"({'8..15, high bit 1' if leg_value else '0..7, high bit 0'})"
            )
    if variant is not None and value not in variant.index_of:
        valid = ", ".join(f"{c:04b}" for c in sorted(variant.index_of))
        raise StateCodeError(
            f"{what} {value} ({value:04b}) is not a state of the {variant.name} variant; "
            f"valid codes: {valid}"
        )
    return value


def _as_leg(leg: object) -> int:
    if isinstance(leg, bool) or not isinstance(leg, int) or leg not in (0, 1):
        raise StateCodeError(f"leg must be Leg.LEFT (0) or Leg.RIGHT (1), got {leg!r}")
    return int(leg)


def _as_sub_phase(sub_phase: object) -> SubPhase:
    if isinstance(sub_phase, bool) or not isinstance(sub_phase, int) or not 0 <= sub_phase <= 7:
        raise StateCodeError(
            f"sub_phase must be a SubPhase or an integer 0..7 (IC..TSw), got {sub_phase!r}"
        )
    return SubPhase(sub_phase)


# --------------------------------------------------------------------------- gait state


@dataclass(frozen=True, slots=True)
class GaitState:
    """One leg's CA state: a leg and a Perry sub-phase (Table 1).

    Plain ints are accepted for ``leg`` (0/1) and ``sub_phase`` (0..7) and stored as the
    enums; anything else raises :class:`~ca_biped.exceptions.StateCodeError`.
    """

    leg: Leg
    sub_phase: SubPhase

    def __post_init__(self) -> None:
        object.__setattr__(self, "leg", Leg(_as_leg(self.leg)))
        object.__setattr__(self, "sub_phase", _as_sub_phase(self.sub_phase))

    @property
    def code(self) -> int:
        """The 4-bit state code 0..15 (leg bit << 3 | sub-phase)."""
        return (self.leg.value << 3) | self.sub_phase.value

    @property
    def bits(self) -> str:
        """The code as 4 characters, e.g. ``"1000"`` for the right leg in IC."""
        return format(self.code, "04b")

    @property
    def is_stance(self) -> bool:
        """True if the leg is in IC..PSw."""
        return self.sub_phase.is_stance

    @classmethod
    def from_code(cls, code: object, leg: Leg | int | None = None) -> GaitState:
        """Build from a code 0..15; with ``leg`` given, the code's leg bit must match."""
        value = validate_code(code, leg=leg)
        return cls(Leg(value >> 3), SubPhase(value & SUB_PHASE_MASK))

    @classmethod
    def from_bits(cls, bits: object, leg: Leg | int | None = None) -> GaitState:
        """Build from a 4-character bit string such as ``"1000"``."""
        return cls.from_code(parse_bits(bits), leg=leg)

    def contralateral(self) -> GaitState:
        """The other leg's state given by Tables 2-3 (e.g. left IC -> right PSw)."""
        return GaitState.from_code(RULES[self.code])

    def __str__(self) -> str:
        return f"{self.leg.name.lower()} {self.sub_phase.name} ({self.bits})"


# --------------------------------------------------------------------------- variants


def validate_boundaries_pct(boundaries: object, n_states: int, where: str) -> tuple[float, ...]:
    """Check a boundary tuple [%]: n_states + 1 finite numbers, 0 ... 100, increasing."""
    if not isinstance(boundaries, tuple):
        raise ConfigError(f"{where} must be a tuple of numbers [%], got {boundaries!r}")
    if len(boundaries) != n_states + 1:
        raise ConfigError(
            f"{where} needs {n_states + 1} values for {n_states} states, got "
            f"{len(boundaries)}: {boundaries!r}"
        )
    for b in boundaries:
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise ConfigError(f"{where} must hold finite numbers [%], got {b!r} in {boundaries!r}")
    if boundaries[0] != 0:
        raise ConfigError(f"{where} must start at 0 %, got {boundaries[0]!r} in {boundaries!r}")
    if boundaries[-1] != 100:
        raise ConfigError(f"{where} must end at 100 %, got {boundaries[-1]!r} in {boundaries!r}")
    for a, b in itertools.pairwise(boundaries):
        if not a < b:
            raise ConfigError(
                f"{where} must be strictly increasing, but {a!r} is followed by {b!r} "
                f"in {boundaries!r}"
            )
    return tuple(float(b) for b in boundaries)


@dataclass(frozen=True)
class GaitVariant:
    """A set of CA states in cycle order, with names, default boundaries and rules.

    The scheduler and the rest of the package handle every variant the same way: a leg
    moves through ``sub_phases`` in order; each state is identified by the 3-bit code of
    its :class:`SubPhase` (plus the leg bit), so codes stay comparable across variants.

    Attributes:
        name: Short name, e.g. ``"eight-state"``.
        sub_phases: The states in cycle order, starting with IC; stance states first.
        descriptions: One human-readable description per state.
        boundaries_pct: Default state boundaries [% of cycle], ``len(sub_phases) + 1``
            values from 0 to 100.
        toe_off_pct: Where a toe-off event puts the leg's clock [% of cycle]; None means
            the start of the first swing state. Must lie inside the first swing state.
        index_of: (derived) code 0..15 -> position of its state in ``sub_phases``.
        rules: (derived) the contralateral rule, code -> code, an involution.
    """

    name: str
    sub_phases: tuple[SubPhase, ...]
    descriptions: tuple[str, ...]
    boundaries_pct: tuple[float, ...]
    toe_off_pct: float | None = None
    index_of: Mapping[int, int] = field(init=False, repr=False, compare=False)
    rules: Mapping[int, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        phases = self.sub_phases
        n = len(phases)
        if not isinstance(phases, tuple) or not all(isinstance(p, SubPhase) for p in phases):
            raise ConfigError(f"sub_phases must be a tuple of SubPhase, got {phases!r}")
        if n < 2 or n % 2:
            # The contralateral rule moves half the cycle in state order (i -> i + n/2),
            # which needs an even number of states.
            raise ConfigError(f"sub_phases must hold an even number >= 2 of states, got {n}")
        if phases[0] is not SubPhase.IC:
            raise ConfigError(f"sub_phases must start with IC (heel strike), got {phases!r}")
        if any(a >= b for a, b in itertools.pairwise(phases)):
            raise ConfigError(f"sub_phases must be in increasing code order, got {phases!r}")
        n_stance = sum(p.is_stance for p in phases)
        if not 0 < n_stance < n or any(p.is_stance for p in phases[n_stance:]):
            raise ConfigError(
                f"sub_phases must be one or more stance states followed by one or more swing "
                f"states, got {phases!r}"
            )
        if len(self.descriptions) != n:
            raise ConfigError(
                f"descriptions needs {n} entries (one per state), got {len(self.descriptions)}"
            )
        validate_boundaries_pct(self.boundaries_pct, n, "boundaries_pct")
        self.resolve_toe_off_pct(self.boundaries_pct)

        index_of = {}
        for leg in (0, _LEG_BIT):
            for i, p in enumerate(phases):
                index_of[leg | p.value] = i
        rules = {}
        half = n // 2
        for code, i in index_of.items():
            rules[code] = (code & _LEG_BIT) ^ _LEG_BIT | phases[(i + half) % n].value
        object.__setattr__(self, "index_of", types.MappingProxyType(index_of))
        object.__setattr__(self, "rules", types.MappingProxyType(rules))

    @property
    def n_states(self) -> int:
        """Number of states per leg."""
        return len(self.sub_phases)

    @property
    def n_stance(self) -> int:
        """Number of stance states (they come first in :attr:`sub_phases`)."""
        return sum(p.is_stance for p in self.sub_phases)

    @property
    def labels(self) -> tuple[str, ...]:
        """Short state names, e.g. ``("IC", "LR", ...)``."""
        return tuple(p.name for p in self.sub_phases)

    @property
    def first_swing(self) -> SubPhase:
        """The swing state a toe-off leads to (ISw in both built-in variants)."""
        return self.sub_phases[self.n_stance]

    def codes(self, leg: Leg | int) -> tuple[int, ...]:
        """The leg's state codes in cycle order."""
        leg_bit = _as_leg(leg) << 3
        return tuple(leg_bit | p.value for p in self.sub_phases)

    def label_of(self, code: int) -> str:
        """Short name of a code's state, e.g. ``12 -> "PSw"``."""
        return SubPhase(validate_code(code, variant=self) & SUB_PHASE_MASK).name

    def resolve_toe_off_pct(self, boundaries_pct: tuple[float, ...]) -> float:
        """Return where a toe-off puts the clock [%] for the given boundaries.

        Raises:
            ConfigError: :attr:`toe_off_pct` is not inside the first swing state.
        """
        start = float(boundaries_pct[self.n_stance])
        end = float(boundaries_pct[self.n_stance + 1])
        if self.toe_off_pct is None:
            return start
        toe = self.toe_off_pct
        if isinstance(toe, bool) or not isinstance(toe, (int, float)) or not start <= toe < end:
            raise ConfigError(
                f"toe_off_pct of the {self.name} variant must lie in the first swing state "
                f"[{start:g}, {end:g}) %, got {toe!r}"
            )
        return float(toe)


EIGHT_STATE: Final = GaitVariant(
    name="eight-state",
    sub_phases=tuple(SubPhase),
    descriptions=_FULL_NAMES,
    boundaries_pct=PERRY_BOUNDARIES_PCT,
)

#: Toe-off ends Perry's pre-swing at 60 % of the cycle. In the six-state variant that
#: instant lies inside the merged initial-swing state (50-73 %); a toe-off event puts
#: the clock at 60 % so the clock stays aligned with the physical event (the remaining
#: swing lasts as long as in the eight-state model) instead of jumping back to 50 %.
SIX_STATE: Final = GaitVariant(
    name="six-state",
    sub_phases=(
        SubPhase.IC,
        SubPhase.MSt,
        SubPhase.TSt,
        SubPhase.ISw,
        SubPhase.MSw,
        SubPhase.TSw,
    ),
    descriptions=(
        "initial contact (Perry IC + LR)",
        "mid stance",
        "terminal stance",
        "initial swing (Perry PSw + ISw)",
        "mid swing",
        "terminal swing",
    ),
    boundaries_pct=SIX_STATE_BOUNDARIES_PCT,
    toe_off_pct=60.0,
)

#: The 16 contralateral rules of Tables 2 (left -> right) and 3 (right -> left),
#: code -> code (read-only mapping).
RULES: Final = EIGHT_STATE.rules


# --------------------------------------------------------------------------- rules


def contralateral(code: object, variant: GaitVariant = EIGHT_STATE) -> int:
    """The other leg's state code given by the contralateral rule.

    >>> format(contralateral(0b0000), "04b")  # left IC -> right PSw (Table 2)
    '1100'
    """
    return variant.rules[validate_code(code, variant=variant)]


def merge_code(code: object) -> int:
    """Map an eight-state code to the six-state code (LR -> IC, PSw -> ISw)."""
    value = validate_code(code)
    sub = value & SUB_PHASE_MASK
    if sub == SubPhase.LR:
        sub = SubPhase.IC
    elif sub == SubPhase.PSw:
        sub = SubPhase.ISw
    return (value & _LEG_BIT) | sub


def advance_code(code: object, steps: int = 1, variant: GaitVariant = EIGHT_STATE) -> int:
    """The code ``steps`` states further along the same leg's cycle (negative: back)."""
    value = validate_code(code, variant=variant)
    i = variant.index_of[value]
    return (value & _LEG_BIT) | variant.sub_phases[(i + steps) % variant.n_states].value


def classify_pair(prev: object, cur: object, variant: GaitVariant = EIGHT_STATE) -> PairKind:
    """Classify a (previous, current) pair of codes for Eq. 5 without raising on the kind.

    Raises:
        StateCodeError: only if a code itself is invalid (see :func:`validate_code`).
    """
    p = validate_code(prev, variant=variant, what="previous state code")
    c = validate_code(cur, variant=variant, what="current state code")
    return _classify(p, c, variant)


def _classify(p: int, c: int, variant: GaitVariant) -> PairKind:
    if (p ^ c) & _LEG_BIT:
        return PairKind.LEG_CHANGE
    n = variant.n_states
    d = (variant.index_of[c] - variant.index_of[p]) % n
    if d == 0:
        return PairKind.REPEAT
    if d == 1:
        return PairKind.VALID
    if d <= n // 2:
        return PairKind.SKIP
    return PairKind.BACKWARD


def predict_next(prev: object, cur: object, variant: GaitVariant = EIGHT_STATE) -> int:
    """Eq. 5: the next code S(t+1) from the current S(t) = ``cur`` and S(t-1) = ``prev``.

    Raises:
        StateCodeError: a code is invalid, or the pair is not a valid consecutive pair
            (the message names the pair and its :class:`PairKind`).
    """
    p = validate_code(prev, variant=variant, what="previous state code")
    c = validate_code(cur, variant=variant, what="current state code")
    kind = _classify(p, c, variant)
    if kind is not PairKind.VALID:
        raise StateCodeError(
            f"cannot predict from the pair (previous {p:04b}, current {c:04b}): it is a "
            f"{kind.value} pair; Eq. 5 needs two consecutive states (k, k+1) of one leg "
            f"in the {variant.name} cycle"
        )
    return advance_code(c, 1, variant)


def build_prediction_table(variant: GaitVariant) -> tuple[int | None, ...]:
    """Flat table ``t[prev * 16 + cur]`` of Eq. 5 predictions, None for invalid pairs.

    Codes that are not states of the variant also give None. Used by the scheduler so
    that a prediction is one tuple index instead of a function call.
    """
    table: list[int | None] = [None] * 256
    for p in variant.index_of:
        for c in variant.index_of:
            if _classify(p, c, variant) is PairKind.VALID:
                table[p * 16 + c] = advance_code(c, 1, variant)
    return tuple(table)
