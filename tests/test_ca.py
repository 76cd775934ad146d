"""Tests of the pure cellular-automaton engine (ca_biped.ca.rules)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from ca_biped.ca.rules import (
    EIGHT_STATE,
    PERRY_BOUNDARIES_PCT,
    RULES,
    SIX_STATE,
    GaitState,
    GaitVariant,
    Leg,
    PairKind,
    SubPhase,
    advance_code,
    build_prediction_table,
    classify_pair,
    contralateral,
    format_bits,
    merge_code,
    parse_bits,
    predict_next,
    validate_code,
)
from ca_biped.exceptions import ConfigError, StateCodeError

# Table 2 of the paper (left leg -> right leg), typed from the paper.
TABLE_2 = [
    ("0000", "1100"),
    ("0001", "1101"),
    ("0010", "1110"),
    ("0011", "1111"),
    ("0100", "1000"),
    ("0101", "1001"),
    ("0110", "1010"),
    ("0111", "1011"),
]
# Table 3 of the paper (right leg -> left leg), typed from the paper.
TABLE_3 = [
    ("1000", "0100"),
    ("1001", "0101"),
    ("1010", "0110"),
    ("1011", "0111"),
    ("1100", "0000"),
    ("1101", "0001"),
    ("1110", "0010"),
    ("1111", "0011"),
]
# Table 1 of the paper: sub-phase name -> 3-bit code.
TABLE_1 = [
    ("IC", "000"),
    ("LR", "001"),
    ("MSt", "010"),
    ("TSt", "011"),
    ("PSw", "100"),
    ("ISw", "101"),
    ("MSw", "110"),
    ("TSw", "111"),
]
EIGHT_ORDER = [name for name, _ in TABLE_1]
SIX_ORDER = ["IC", "MSt", "TSt", "ISw", "MSw", "TSw"]
BAD_CODES = [-1, 16, 3.0, True, False, None, "10000", "12", "10a0", "8", [8], np.True_]


# --------------------------------------------------------------------------- tables


def test_literal_tables_agree_with_the_stated_rule() -> None:
    """Double-check the hand-typed tables against xyz -> (xyz + 4) mod 8, leg flipped."""
    for src, dst in TABLE_2 + TABLE_3:
        assert dst[0] != src[0]
        assert int(dst[1:], 2) == (int(src[1:], 2) + 4) % 8
    assert len({src for src, _ in TABLE_2 + TABLE_3}) == 16


@pytest.mark.parametrize(("src", "dst"), TABLE_2 + TABLE_3)
def test_rules_match_paper_tables_2_and_3(src: str, dst: str) -> None:
    assert RULES[int(src, 2)] == int(dst, 2)
    assert contralateral(int(src, 2)) == int(dst, 2)
    assert GaitState.from_bits(src).contralateral().bits == dst


def test_rules_table_has_exactly_the_16_paper_rules() -> None:
    assert dict(RULES) == {int(a, 2): int(b, 2) for a, b in TABLE_2 + TABLE_3}


def test_rules_table_is_read_only() -> None:
    with pytest.raises(TypeError):
        RULES[0] = 0  # type: ignore[index]


def test_table_1_codes_and_stance() -> None:
    for name, bits in TABLE_1:
        sp = SubPhase[name]
        assert sp.name == name
        assert sp.bits == bits
        assert sp.is_stance == (name in {"IC", "LR", "MSt", "TSt", "PSw"})
        assert sp.is_swing == (not sp.is_stance)
    assert SubPhase.PSw.full_name == "pre-swing"


def test_perry_boundaries() -> None:
    assert PERRY_BOUNDARIES_PCT == (0, 2, 10, 30, 50, 60, 73, 87, 100)
    assert EIGHT_STATE.boundaries_pct == PERRY_BOUNDARIES_PCT


@pytest.mark.parametrize("variant", [EIGHT_STATE, SIX_STATE], ids=lambda v: v.name)
def test_rule_is_an_involution(variant: GaitVariant) -> None:
    for code in variant.index_of:
        other = contralateral(code, variant)
        assert other >> 3 != code >> 3  # always the other leg
        assert contralateral(other, variant) == code


def test_left_ic_is_right_psw_example() -> None:
    left_ic = GaitState(Leg.LEFT, SubPhase.IC)
    assert left_ic.contralateral() == GaitState(Leg.RIGHT, SubPhase.PSw)
    assert GaitState.from_bits("1100").contralateral() == left_ic


# --------------------------------------------------------------------------- states


def test_gait_state_codes_and_bits() -> None:
    state = GaitState.from_bits("1000")
    assert state == GaitState(Leg.RIGHT, SubPhase.IC)
    assert state.code == 8
    assert state.bits == "1000"
    assert state.is_stance
    assert str(state) == "right IC (1000)"
    for code in range(16):
        s = GaitState.from_code(code)
        assert s.code == code
        assert s.bits == format(code, "04b")
        assert GaitState.from_bits(s.bits) == s
        assert s.leg is Leg(code >> 3)
        assert parse_bits(format_bits(code)) == code


def test_gait_state_accepts_plain_ints_as_enums() -> None:
    s = GaitState(1, 4)  # type: ignore[arg-type]
    assert s.leg is Leg.RIGHT
    assert s.sub_phase is SubPhase.PSw


@pytest.mark.parametrize(("leg", "sub"), [(2, 0), (-1, 0), (True, 0), (0, 8), (0, -1), (0, 1.0)])
def test_gait_state_rejects_bad_fields(leg: object, sub: object) -> None:
    with pytest.raises(StateCodeError):
        GaitState(leg, sub)  # type: ignore[arg-type]


def test_numpy_integers_are_accepted() -> None:
    assert validate_code(np.int64(12)) == 12
    assert contralateral(np.uint8(0)) == 12


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("bad", BAD_CODES, ids=repr)
def test_bad_codes_raise_state_code_error(bad: object) -> None:
    for fn in (validate_code, contralateral, GaitState.from_code, format_bits, merge_code):
        with pytest.raises(StateCodeError) as info:
            fn(bad)  # type: ignore[operator]
        assert isinstance(info.value, ValueError)
        assert repr(bad) in str(info.value) or str(bad) in str(info.value)
        assert "0..15" in str(info.value)
    with pytest.raises(StateCodeError):
        classify_pair(bad, 0)
    with pytest.raises(StateCodeError):
        predict_next(0, bad)


@pytest.mark.parametrize(
    "bad", ["10000", "12", "10a0", "", "100", " 100", "1OOO", 1000, None, b"1000"]
)
def test_bad_bit_strings_raise(bad: object) -> None:
    with pytest.raises(StateCodeError, match="4 characters") as info:
        parse_bits(bad)
    assert repr(bad) in str(info.value)
    with pytest.raises(StateCodeError):
        GaitState.from_bits(bad)


def test_leg_bit_mismatch_raises() -> None:
    with pytest.raises(StateCodeError, match=r"9 \(1001\) is a right-leg code") as info:
        GaitState.from_code(9, leg=Leg.LEFT)
    assert "left" in str(info.value)
    with pytest.raises(StateCodeError, match="left-leg code"):
        GaitState.from_bits("0011", leg=Leg.RIGHT)
    with pytest.raises(StateCodeError):
        validate_code(3, leg=1)
    assert GaitState.from_code(9, leg=Leg.RIGHT).sub_phase is SubPhase.LR
    with pytest.raises(StateCodeError, match="leg must be"):
        validate_code(3, leg=2)


def test_codes_outside_a_variant_raise() -> None:
    for code in (1, 4, 9, 12):  # LR and PSw do not exist in the six-state variant
        with pytest.raises(StateCodeError, match="six-state"):
            contralateral(code, SIX_STATE)
        with pytest.raises(StateCodeError):
            classify_pair(0, code, SIX_STATE)


# --------------------------------------------------------------------------- Eq. 5


def _expected_kind(prev: int, cur: int, order: list[str]) -> PairKind:
    """Independent rule: count steps forwards and backwards along the list of names."""
    if prev >> 3 != cur >> 3:
        return PairKind.LEG_CHANGE
    names = [n for n, _ in TABLE_1]
    a = order.index(names[prev & 7])
    b = order.index(names[cur & 7])
    forward = 0
    while (a + forward) % len(order) != b:
        forward += 1
    backward = 0
    while (a - backward) % len(order) != b:
        backward += 1
    if forward == 0:
        return PairKind.REPEAT
    if forward == 1:
        return PairKind.VALID
    return PairKind.BACKWARD if backward < forward else PairKind.SKIP


def _expected_next(cur: int, order: list[str]) -> int:
    names = [n for n, _ in TABLE_1]
    nxt = order[(order.index(names[cur & 7]) + 1) % len(order)]
    return (cur & 8) | names.index(nxt)


@pytest.mark.parametrize(
    ("variant", "order"), [(EIGHT_STATE, EIGHT_ORDER), (SIX_STATE, SIX_ORDER)], ids=["8", "6"]
)
def test_all_pairs_partition_into_kinds(variant: GaitVariant, order: list[str]) -> None:
    codes = [c for c in range(16) if c in variant.index_of]
    counts = dict.fromkeys(PairKind, 0)
    for prev in codes:
        for cur in codes:
            expected = _expected_kind(prev, cur, order)
            assert classify_pair(prev, cur, variant) is expected, (prev, cur)
            counts[expected] += 1
            if expected is PairKind.VALID:
                assert predict_next(prev, cur, variant) == _expected_next(cur, order)
            else:
                with pytest.raises(StateCodeError) as info:
                    predict_next(prev, cur, variant)
                msg = str(info.value)
                assert expected.value in msg
                assert f"{prev:04b}" in msg
                assert f"{cur:04b}" in msg
    assert sum(counts.values()) == len(codes) ** 2
    n = len(order)
    # Per leg: n valid pairs, n repeats; the other n*(n-2) same-leg pairs split between
    # forward skips (2 .. n/2 steps) and backward steps (1 .. n/2 - 1 steps back).
    assert counts[PairKind.VALID] == 2 * n
    assert counts[PairKind.REPEAT] == 2 * n
    assert counts[PairKind.LEG_CHANGE] == 2 * n * n
    assert counts[PairKind.SKIP] == 2 * n * (n // 2 - 1)
    assert counts[PairKind.BACKWARD] == 2 * n * (n // 2 - 1)


def test_eight_state_pair_kind_counts_for_all_256_pairs() -> None:
    kinds = [classify_pair(p, c) for p in range(16) for c in range(16)]
    assert len(kinds) == 256
    assert kinds.count(PairKind.VALID) == 16
    assert kinds.count(PairKind.REPEAT) == 16
    assert kinds.count(PairKind.LEG_CHANGE) == 128
    assert kinds.count(PairKind.SKIP) == 48
    assert kinds.count(PairKind.BACKWARD) == 48


def test_named_invalid_pairs() -> None:
    assert classify_pair(0b0000, 0b0001) is PairKind.VALID
    assert classify_pair(0b0111, 0b0000) is PairKind.VALID  # TSw -> IC wraps
    assert classify_pair(0b0010, 0b0010) is PairKind.REPEAT
    assert classify_pair(0b0110, 0b0000) is PairKind.SKIP  # MSw -> IC skips TSw
    assert classify_pair(0b0011, 0b0010) is PairKind.BACKWARD
    assert classify_pair(0b0000, 0b1001) is PairKind.LEG_CHANGE
    with pytest.raises(StateCodeError, match="skip"):
        predict_next(0b0110, 0b0000)


@pytest.mark.parametrize(("variant", "n"), [(EIGHT_STATE, 8), (SIX_STATE, 6)], ids=["8", "6"])
def test_consecutive_predictions_return_to_start(variant: GaitVariant, n: int) -> None:
    for leg in Leg:
        codes = variant.codes(leg)
        assert len(codes) == n
        for k in range(n):
            prev, cur = codes[k], codes[(k + 1) % n]
            start = (prev, cur)
            seen = []
            for _ in range(n):
                prev, cur = cur, predict_next(prev, cur, variant)
                seen.append(cur)
            assert (prev, cur) == start
            assert sorted(seen) == sorted(codes)  # every state visited once


def test_advance_code_and_prediction_table() -> None:
    assert advance_code(0b0111) == 0b0000
    assert advance_code(0b1000, 3) == 0b1011
    assert advance_code(0b0000, -1) == 0b0111
    assert advance_code(0b0000, 1, SIX_STATE) == 0b0010
    table = build_prediction_table(EIGHT_STATE)
    for p in range(16):
        for c in range(16):
            kind = classify_pair(p, c)
            assert (table[p * 16 + c] is None) == (kind is not PairKind.VALID)


# --------------------------------------------------------------------------- six states


def test_six_state_variant_states_and_boundaries() -> None:
    assert SIX_STATE.labels == tuple(SIX_ORDER)
    assert SIX_STATE.codes(Leg.LEFT) == (0b000, 0b010, 0b011, 0b101, 0b110, 0b111)
    assert SIX_STATE.codes(Leg.RIGHT) == (0b1000, 0b1010, 0b1011, 0b1101, 0b1110, 0b1111)
    assert SIX_STATE.boundaries_pct == (0, 10, 30, 50, 73, 87, 100)
    assert SIX_STATE.n_stance == 3
    assert EIGHT_STATE.n_stance == 5
    assert SIX_STATE.first_swing is SubPhase.ISw
    assert "PSw" in SIX_STATE.descriptions[3]
    assert "LR" in SIX_STATE.descriptions[0]


def test_six_state_rules_pair_stance_with_swing_half_a_cycle_away() -> None:
    expected = {  # typed by hand: IC <-> ISw, MSt <-> MSw, TSt <-> TSw, leg flipped
        "0000": "1101",
        "0010": "1110",
        "0011": "1111",
        "0101": "1000",
        "0110": "1010",
        "0111": "1011",
        "1000": "0101",
        "1010": "0110",
        "1011": "0111",
        "1101": "0000",
        "1110": "0010",
        "1111": "0011",
    }
    assert {format(a, "04b"): format(b, "04b") for a, b in SIX_STATE.rules.items()} == expected
    for code in SIX_STATE.index_of:
        assert (
            SubPhase(code & 7).is_stance != SubPhase(contralateral(code, SIX_STATE) & 7).is_stance
        )


def test_six_state_rule_is_the_eight_state_rule_through_the_merge() -> None:
    for code in range(16):
        assert merge_code(contralateral(code)) == contralateral(merge_code(code), SIX_STATE)
    assert merge_code(0b0001) == 0b0000  # LR -> initial contact
    assert merge_code(0b1100) == 0b1101  # PSw -> initial swing
    assert merge_code(0b0110) == 0b0110


def test_variant_validation() -> None:
    with pytest.raises(ConfigError, match="even"):
        GaitVariant(
            "odd", (SubPhase.IC, SubPhase.MSt, SubPhase.ISw), ("a", "b", "c"), (0, 10, 50, 100)
        )
    with pytest.raises(ConfigError, match="start with IC"):
        GaitVariant("noic", (SubPhase.LR, SubPhase.ISw), ("a", "b"), (0, 50, 100))
    with pytest.raises(ConfigError, match="stance states followed by"):
        GaitVariant("allstance", (SubPhase.IC, SubPhase.PSw), ("a", "b"), (0, 50, 100))
    with pytest.raises(ConfigError, match="strictly increasing"):
        GaitVariant("b", (SubPhase.IC, SubPhase.ISw), ("a", "b"), (0, 0, 100))
    with pytest.raises(ConfigError, match="toe_off_pct"):
        GaitVariant("t", (SubPhase.IC, SubPhase.ISw), ("a", "b"), (0, 50, 100), toe_off_pct=20.0)
    two = GaitVariant("two", (SubPhase.IC, SubPhase.ISw), ("stance", "swing"), (0, 60, 100))
    assert two.rules[0] == 0b1101
    assert contralateral(0b1101, two) == 0


# --------------------------------------------------------------------------- purity


def test_modules_do_not_import_mujoco_or_numpy() -> None:
    code = textwrap.dedent(
        """
        import sys, types
        import ca_biped.ca.rules, ca_biped.ca.scheduler
        assert "mujoco" not in sys.modules, "mujoco imported"
        for mod in (ca_biped.ca.rules, ca_biped.ca.scheduler):
            for value in vars(mod).values():
                name = getattr(value, "__module__", None) or getattr(value, "__name__", "")
                if isinstance(value, types.ModuleType):
                    name = value.__name__
                assert not str(name).startswith(("numpy", "mujoco")), (mod, name)
        print("ok")
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
