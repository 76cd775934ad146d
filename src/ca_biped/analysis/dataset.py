"""Gait-phase data sets from rollout logs: per-leg features and labels, one group per log.

Samples
-------
Every logged state sample gives one sample *per leg* (both legs pooled). For the leg in
question ("this leg") the features are, in :data:`KINEMATIC_FEATURES` order::

    this hip, knee, ankle angle [rad]     other hip, knee, ankle angle [rad]
    this hip, knee, ankle velocity [rad/s] other hip, knee, ankle velocity [rad/s]

i.e. the 12 joint angles and angular velocities of Semwal, Gaud & Nandi's feature set,
mirrored so that this leg always comes first. Optionally the two foot-contact flags
(this foot, other foot; :data:`CONTACT_FEATURES`) are appended; they are kept separate
because they make stance vs swing trivial.

Why both legs pooled: the gait is symmetric (the CA rule maps a leg's state onto the
other's by a half-cycle shift), so "which sub-phase is this leg in, given this leg's and
the other leg's joints" is the same question for both legs; pooling doubles the training
data and gives one classifier instead of two. Each sample keeps its leg, so per-leg
scores are still available, and :meth:`PhaseDataset.select_leg` gives the classic
one-leg target (8 classes from the 12 features of one leg's point of view).

Labels (sub-phase codes 0..7 = IC, LR, MSt, TSt, PSw, ISw, MSw, TSw):

* ``ca_label``: the CA's sub-phase of the leg as logged (``ca_code & 7``);
* ``event_label``: an offline ground truth from the recorded vertical foot forces:
  heel strikes and toe-offs by :func:`~ca_biped.analysis.gait_events.detect_gait_events` (the
  one event definition, :mod:`ca_biped.control.events`, which survives heel rebounds), and
  each complete stride (heel strike to the next heel strike of the same foot) divided by
  Perry's percentages (:func:`~ca_biped.analysis.gait_events.label_perry_phases`). Samples outside
  complete strides get -1 and are left out of every event-based score; their number is
  reported per rollout.

Samples without a CA code (before the first ``/ca/phase`` message) are dropped, and so
are samples with non-finite features (with a :class:`PhaseDataWarning` naming the log).

Every sample keeps its rollout as its group (one group per log file), for the grouped
splits of :mod:`ca_biped.analysis.model_selection`. The logs themselves come from
``ca-biped dataset`` (:mod:`ca_biped.studies.training_set`) or any other rollouts.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, NamedTuple

import numpy as np
import numpy.typing as npt

from ca_biped import constants as C
from ca_biped.analysis.gait_events import (
    detect_gait_events,
    label_perry_phases,
)
from ca_biped.ca.rules import SubPhase
from ca_biped.control.events import CONTACT_THRESHOLD_N
from ca_biped.exceptions import ConfigError, LogFormatError, NotEnoughDataError

if TYPE_CHECKING:
    from ca_biped.logs.reader import RolloutLog

# ca_biped.logs.reader (mcap) is imported where used: the ``ca-biped`` command line imports
# this module when it starts, and every command would pay for it.

__all__ = [
    "CONTACT_FEATURES",
    "KINEMATIC_FEATURES",
    "LEG_CHOICES",
    "N_PHASES",
    "PHASE_NAMES",
    "PhaseDataWarning",
    "PhaseDataset",
    "RolloutInfo",
    "build_phase_dataset",
    "expand_log_paths",
]

#: Short names of the sub-phase classes, indexed by code.
PHASE_NAMES: Final[tuple[str, ...]] = tuple(p.name for p in SubPhase)
N_PHASES: Final = len(PHASE_NAMES)
_JOINT_KINDS: Final = C.JOINT_KINDS  # hip, knee, ankle: the per-leg joint order of the log
#: Names of the 12 kinematic features ("this" leg first, see the module docstring).
KINEMATIC_FEATURES: Final[tuple[str, ...]] = (
    *(f"this_{j}_rad" for j in _JOINT_KINDS),
    *(f"other_{j}_rad" for j in _JOINT_KINDS),
    *(f"this_{j}_rad_per_s" for j in _JOINT_KINDS),
    *(f"other_{j}_rad_per_s" for j in _JOINT_KINDS),
)
#: Names of the optional contact features (1.0 = foot in contact).
CONTACT_FEATURES: Final[tuple[str, ...]] = ("this_foot_contact", "other_foot_contact")
#: Which legs' samples form the classification target.
LEG_CHOICES: Final[tuple[str, ...]] = ("both", "left", "right")

_LEG_BIT: Final = 0b1000
_SUB_MASK: Final = 0b0111


class PhaseDataWarning(UserWarning):
    """A log is usable but something in it is worth knowing (dropped samples, a fall, ...)."""


# ----------------------------------------------------------------------------- the data set


class RolloutInfo(NamedTuple):
    """What one log contributed to a :class:`PhaseDataset` (one group)."""

    path: str
    seed: int | None
    slope_deg: float | None
    push: dict[str, float] | None  # force_n [N], start_s [s], duration_s [s]
    speed_class: str | None
    termination: str  # "completed", "fell", "interrupted", "diverged" or "unfinished"
    logged_samples: int  # state samples in the log
    no_ca_code: int  # of those, dropped: no CA code yet
    non_finite: int  # of those, dropped: non-finite joint angle or velocity
    used_samples: int  # state samples kept (the data set has two rows per sample)
    heel_strikes: tuple[int, int]  # detected (left, right)
    event_unlabelled: tuple[int, int]  # kept samples outside complete strides (left, right)

    @property
    def fell(self) -> bool:
        """True if the rollout ended in a fall (its data up to the fall is kept)."""
        return self.termination == "fell"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        out = self._asdict()
        out["heel_strikes"] = list(self.heel_strikes)
        out["event_unlabelled"] = list(self.event_unlabelled)
        out["fell"] = self.fell
        return out


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class PhaseDataset:
    """Pooled per-leg samples of a set of rollouts (see the module docstring).

    Attributes:
        kinematic: (n, 12) features, :data:`KINEMATIC_FEATURES` [rad, rad/s].
        contacts: (n, 2) foot-contact flags as 0.0/1.0, :data:`CONTACT_FEATURES`.
        ca_label: (n,) CA sub-phase code 0..7 of the sample's leg.
        event_label: (n,) event-based sub-phase code 0..7, or -1 outside complete strides.
        group: (n,) index of the sample's rollout in ``rollouts``.
        leg: (n,) 0 = left, 1 = right.
        time_s: (n,) sample time [s].
        rollouts: One entry per group.
        warnings: Messages about the data (each also issued as a :class:`PhaseDataWarning`).
    """

    kinematic: np.ndarray
    contacts: np.ndarray
    ca_label: np.ndarray
    event_label: np.ndarray
    group: np.ndarray
    leg: np.ndarray
    time_s: np.ndarray
    rollouts: tuple[RolloutInfo, ...]
    warnings: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = self.kinematic.shape[0] if self.kinematic.ndim == 2 else -1
        if self.kinematic.shape != (n, len(KINEMATIC_FEATURES)):
            raise ValueError(
                f"kinematic must have shape (n, {len(KINEMATIC_FEATURES)}), got "
                f"{self.kinematic.shape}"
            )
        if self.contacts.shape != (n, len(CONTACT_FEATURES)):
            raise ValueError(f"contacts must have shape ({n}, 2), got {self.contacts.shape}")
        for name in ("ca_label", "event_label", "group", "leg", "time_s"):
            shape = getattr(self, name).shape
            if shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {shape}")
        if n and not (np.all((self.ca_label >= 0) & (self.ca_label < N_PHASES))):
            raise ValueError("ca_label must hold sub-phase codes 0..7")
        if n and not np.all((self.event_label >= -1) & (self.event_label < N_PHASES)):
            raise ValueError("event_label must hold sub-phase codes 0..7 or -1")
        if n and not np.all((self.group >= 0) & (self.group < len(self.rollouts))):
            raise ValueError(f"group must index rollouts (0..{len(self.rollouts) - 1})")
        if n and not np.all((self.leg == 0) | (self.leg == 1)):
            raise ValueError("leg must be 0 (left) or 1 (right)")

    @property
    def n_samples(self) -> int:
        """Number of rows (per-leg samples)."""
        return int(self.ca_label.shape[0])

    @property
    def n_groups(self) -> int:
        """Number of rollouts with at least one sample in the data set."""
        return int(np.unique(self.group).size)

    @property
    def event_unlabelled(self) -> int:
        """Rows outside complete strides (event label -1)."""
        return int(np.count_nonzero(self.event_label < 0))

    @staticmethod
    def feature_names(with_contacts: bool = False) -> tuple[str, ...]:
        """Names of the columns of :meth:`features`."""
        return KINEMATIC_FEATURES + (CONTACT_FEATURES if with_contacts else ())

    def features(self, with_contacts: bool = False) -> np.ndarray:
        """(n, 12) kinematic features, or (n, 14) with the contact flags appended."""
        if with_contacts:
            return np.hstack([self.kinematic, self.contacts])
        return np.array(self.kinematic)

    def select(self, mask: npt.ArrayLike) -> PhaseDataset:
        """The rows where ``mask`` is True (rollouts and warnings are kept)."""
        keep = np.asarray(mask, dtype=bool)
        if keep.shape != (self.n_samples,):
            raise ValueError(f"mask must have shape ({self.n_samples},), got {keep.shape}")
        return PhaseDataset(
            kinematic=_frozen(self.kinematic[keep]),
            contacts=_frozen(self.contacts[keep]),
            ca_label=_frozen(self.ca_label[keep]),
            event_label=_frozen(self.event_label[keep]),
            group=_frozen(self.group[keep]),
            leg=_frozen(self.leg[keep]),
            time_s=_frozen(self.time_s[keep]),
            rollouts=self.rollouts,
            warnings=self.warnings,
        )

    def select_leg(self, leg: str) -> PhaseDataset:
        """``"both"``: all rows; ``"left"`` / ``"right"``: that leg's rows only."""
        if leg not in LEG_CHOICES:
            raise ConfigError(f"leg must be one of {', '.join(LEG_CHOICES)}; got {leg!r}")
        if leg == "both":
            return self
        return self.select(self.leg == C.LEGS.index(leg))


def expand_log_paths(paths: Iterable[str | Path]) -> list[Path]:
    """Files as given; directories replaced by their ``*.mcap`` files, sorted by name.

    Raises:
        NotEnoughDataError: No paths, or a directory without ``*.mcap`` files.
        LogFormatError: A path that does not exist.
    """
    out: list[Path] = []
    given = [Path(p) for p in paths]
    if not given:
        raise NotEnoughDataError("no rollout logs given: pass one or more *.mcap files or folders")
    for p in given:
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.name.endswith(".mcap"))
            if not found:
                raise NotEnoughDataError(f"{p}: folder holds no *.mcap rollout logs")
            out.extend(found)
        elif p.exists():
            out.append(p)
        else:
            raise LogFormatError(f"{p}: no such file or folder")
    return out


class _LogSamples(NamedTuple):
    kinematic: np.ndarray
    contacts: np.ndarray
    ca_label: np.ndarray
    event_label: np.ndarray
    leg: np.ndarray
    time_s: np.ndarray
    info: RolloutInfo


def _mirror(q: np.ndarray, dq: np.ndarray, leg: int) -> np.ndarray:
    """The 12 features from ``leg``'s point of view: this leg's joints first."""
    this = slice(3 * leg, 3 * leg + 3)
    other = slice(3 * (1 - leg), 3 * (1 - leg) + 3)
    return np.hstack([q[:, this], q[:, other], dq[:, this], dq[:, other]])


def _check_ca_codes(path: Path, codes: np.ndarray) -> None:
    """Raise LogFormatError unless the codes are -1 or valid 4-bit codes of their leg."""
    for k, side in enumerate(C.LEGS):
        column = codes[:, k].astype(np.int64)
        known = column >= 0
        bad = (column < -1) | (column > 15) | (known & ((column & _LEG_BIT) != k * _LEG_BIT))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{path}: CA code {int(column[i])} of the {side} leg at sample {i} is not a "
                f"valid {side}-leg state (valid: {k * 8}..{k * 8 + 7}, or -1 for none)"
            )


def _event_labels(
    log: RolloutLog,
    time: np.ndarray,
    threshold_n: float,
    notes: list[str],
) -> tuple[np.ndarray, tuple[int, int]]:
    """(n, 2) event-based labels of both legs, and the heel strikes found per leg."""
    labels = np.full((time.size, 2), -1, dtype=np.int64)
    strikes = [0, 0]
    if time.size < 2:
        return labels, (0, 0)
    force = np.asarray(log.foot_normal_force, dtype=np.float64)
    for k, side in enumerate(C.LEGS):
        trace = force[:, k]
        finite = np.isfinite(trace)
        if not finite.all():
            notes.append(
                f"{log.path}: {int(np.count_nonzero(~finite))} non-finite {side} foot forces; "
                f"no event-based labels for the {side} leg"
            )
            continue
        try:
            events = detect_gait_events(log.time_s, trace, threshold_n=threshold_n)
        except ValueError as exc:  # e.g. time stamps that do not increase
            raise LogFormatError(f"{log.path}: {side} foot events: {exc}") from None
        strikes[k] = int(events.heel_strikes_s.size)
        if events.heel_strikes_s.size < 2:
            notes.append(
                f"{log.path}: {strikes[k]} {side} heel strike(s), no complete stride: no "
                f"event-based labels for the {side} leg"
            )
            continue
        labels[:, k] = label_perry_phases(time, events.heel_strikes_s)
    return labels, (strikes[0], strikes[1])


def _checked_arrays(log: RolloutLog) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint angles [rad], velocities [rad/s] and CA codes of a log, after shape checks."""
    path = log.path
    n = log.n_samples
    if n == 0:
        raise LogFormatError(f"{path}: the log holds no state samples (/robot/state is empty)")
    q = np.asarray(log.joint_positions, dtype=np.float64)
    dq = np.asarray(log.joint_velocities, dtype=np.float64)
    codes = np.asarray(log.ca_code)
    if q.shape != (n, 6) or dq.shape != (n, 6) or codes.shape != (n, 2):
        raise LogFormatError(
            f"{path}: expected 6 joint angles, 6 joint velocities and 2 CA codes per sample, "
            f"got shapes {q.shape}, {dq.shape}, {codes.shape}"
        )
    if tuple(log.joint_names) != C.JOINT_NAMES:
        raise LogFormatError(
            f"{path}: joint order {tuple(log.joint_names)} is not the expected {C.JOINT_NAMES}"
        )
    _check_ca_codes(path, codes)
    return q, dq, codes


def _usable_rows(
    log: RolloutLog, q: np.ndarray, dq: np.ndarray, codes: np.ndarray, notes: list[str]
) -> tuple[np.ndarray, np.ndarray, int]:
    """(kept rows, rows with a CA code, number of rows with non-finite joint data).

    Kept rows have a CA code and finite joint data.
    """
    path = log.path
    has_code = np.all(codes >= 0, axis=1)
    if not has_code.any():
        raise LogFormatError(
            f"{path}: no sample has a CA code (no /ca/phase message before the last sample); "
            "the CA labels are missing"
        )
    finite = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(dq), axis=1)
    non_finite = int(np.count_nonzero(~finite))
    if non_finite:
        first = int(np.flatnonzero(~finite)[0])
        notes.append(
            f"{path}: dropped {non_finite} of {log.n_samples} samples with non-finite (NaN or "
            f"inf) joint angles or velocities, the first at t = {log.time_s[first]:.3f} s"
        )
    keep = has_code & finite
    if not keep.any():
        raise LogFormatError(f"{path}: no sample has both a CA code and finite joint data")
    return keep, has_code, non_finite


def _rollout_info(
    log: RolloutLog,
    keep: np.ndarray,
    has_code: np.ndarray,
    non_finite: int,
    strikes: tuple[int, int],
    event: np.ndarray,
    notes: list[str],
) -> RolloutInfo:
    """What the log contributes; notes a fall or an unusual termination."""
    run = log.run
    termination = log.termination
    if termination == "fell":
        notes.append(
            f"{log.path}: the rollout fell "
            f"({(log.result or {}).get('reason', 'no reason given')}); "
            "its data up to the fall is used"
        )
    elif termination not in ("completed", "interrupted"):
        notes.append(f"{log.path}: rollout termination {termination!r}; its data is used as logged")
    push = run.get("push")
    return RolloutInfo(
        path=str(log.path),
        seed=None if run.get("seed") is None else int(run["seed"]),
        slope_deg=None if run.get("slope_deg") is None else float(run["slope_deg"]),
        push=push if isinstance(push, dict) else None,
        speed_class=None if run.get("speed_class") is None else str(run["speed_class"]),
        termination=termination,
        logged_samples=log.n_samples,
        no_ca_code=int(np.count_nonzero(~has_code)),
        non_finite=non_finite,
        used_samples=int(np.count_nonzero(keep)),
        heel_strikes=strikes,
        event_unlabelled=(
            int(np.count_nonzero(event[:, 0] < 0)),
            int(np.count_nonzero(event[:, 1] < 0)),
        ),
    )


def _samples_from_log(log: RolloutLog, threshold_n: float, notes: list[str]) -> _LogSamples:
    q, dq, codes = _checked_arrays(log)
    keep, has_code, non_finite = _usable_rows(log, q, dq, codes, notes)
    event, strikes = _event_labels(log, np.asarray(log.time_s), threshold_n, notes)
    contacts = np.asarray(log.foot_in_contact, dtype=np.float64)
    time = np.asarray(log.time_s, dtype=np.float64)[keep]
    q, dq, codes, event, contacts = q[keep], dq[keep], codes[keep], event[keep], contacts[keep]
    info = _rollout_info(log, keep, has_code, non_finite, strikes, event, notes)
    legs = range(2)
    return _LogSamples(
        kinematic=np.vstack([_mirror(q, dq, k) for k in legs]),
        contacts=np.vstack([contacts[:, [k, 1 - k]] for k in legs]),
        ca_label=np.concatenate([codes[:, k].astype(np.int64) & _SUB_MASK for k in legs]),
        event_label=np.concatenate([event[:, k] for k in legs]),
        leg=np.concatenate([np.full(time.size, k, dtype=np.int64) for k in legs]),
        time_s=np.concatenate([time for _ in legs]),
        info=info,
    )


def _shared_sample_notes(
    infos: Sequence[RolloutInfo], kinematic: Sequence[np.ndarray]
) -> list[str]:
    """Warn about rollouts that share identical samples.

    Two rollouts with the same conditions (or the same start before a push) produce
    bit-identical samples; held out against each other they inflate the test score.
    The state at t = 0 is shared by every rollout on the same terrain, so a few shared
    samples are expected; more than 2 % of the smaller rollout is reported.
    """
    hashed = []
    for features in kinematic:
        rows = np.ascontiguousarray(features)
        hashed.append({rows[i].tobytes() for i in range(rows.shape[0])})
    notes = []
    for a in range(len(hashed)):
        for b in range(a + 1, len(hashed)):
            shared = len(hashed[a] & hashed[b])
            smaller = min(len(hashed[a]), len(hashed[b]))
            if smaller and shared > max(2, 0.02 * smaller):
                notes.append(
                    f"{infos[a].path} and {infos[b].path} share {shared} identical samples "
                    f"({100.0 * shared / smaller:.0f} % of the smaller): they repeat the same "
                    "motion, so a held-out score on one with the other in training is inflated"
                )
    return notes


def build_phase_dataset(
    logs: Iterable[str | Path | RolloutLog],
    *,
    threshold_n: float = CONTACT_THRESHOLD_N,
) -> PhaseDataset:
    """Build the pooled per-leg data set of a set of rollout logs (one group per log).

    Args:
        logs: Log files (``*.mcap``), folders of them, or already loaded logs.
        threshold_n: Contact threshold of the event detector [N] (the one event
            definition, :mod:`ca_biped.control.events`, is used for everything else).

    Returns:
        The data set. Problems that leave a log usable (a fall, dropped samples, no
        complete stride, rollouts sharing samples) are listed in its ``warnings`` and
        each issued as a :class:`PhaseDataWarning`.

    Raises:
        NotEnoughDataError: No logs.
        LogFormatError: A log that is not a rollout log, lacks a needed channel, has no
            samples, no CA codes or invalid CA codes; the message names the file.
    """
    from ca_biped.logs.reader import RolloutLog, load_log

    items: list[str | Path | RolloutLog] = []
    paths: list[str | Path] = []
    for item in logs:
        if isinstance(item, RolloutLog):
            items.append(item)
        else:
            paths.append(item)
    if paths:
        items.extend(expand_log_paths(paths))
    if not items:
        raise NotEnoughDataError("no rollout logs given: pass one or more *.mcap files or folders")
    notes: list[str] = []
    per_log: list[_LogSamples] = []
    for item in items:
        log = item if isinstance(item, RolloutLog) else load_log(item)
        per_log.append(_samples_from_log(log, threshold_n, notes))
    infos = tuple(s.info for s in per_log)
    seen: dict[str, int] = {}
    for i, info in enumerate(infos):
        if info.path in seen:
            raise ConfigError(
                f"{info.path} is given twice (as log {seen[info.path]} and {i}); a rollout "
                "must be one group"
            )
        seen[info.path] = i
    notes.extend(_shared_sample_notes(infos, [s.kinematic for s in per_log]))
    for note in notes:
        warnings.warn(note, PhaseDataWarning, stacklevel=2)
    group = np.concatenate(
        [np.full(s.ca_label.size, g, dtype=np.int64) for g, s in enumerate(per_log)]
    )
    return PhaseDataset(
        kinematic=_frozen(np.vstack([s.kinematic for s in per_log])),
        contacts=_frozen(np.vstack([s.contacts for s in per_log])),
        ca_label=_frozen(np.concatenate([s.ca_label for s in per_log])),
        event_label=_frozen(np.concatenate([s.event_label for s in per_log])),
        group=_frozen(group),
        leg=_frozen(np.concatenate([s.leg for s in per_log])),
        time_s=_frozen(np.concatenate([s.time_s for s in per_log])),
        rollouts=infos,
        warnings=tuple(notes),
    )
