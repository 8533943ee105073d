"""The paper's three sensor-set rules (Section III.A) as functions of the baseline levels."""

import pytest

from acsr_core.sensors import set_I, set_II, set_III

# node -> level: node n has level n/100, except a tie and a zero
LEVELS = {n: n / 100 for n in range(1, 21)}
LEVELS[3] = LEVELS[19]  # tie with node 19


def test_set_II_is_the_five_highest():
    assert set_II(LEVELS) == (3, 17, 18, 19, 20)


def test_ties_break_by_node_number():
    # 19 and 3 tie for second place: the smaller id wins it
    assert set_II(LEVELS, n=2) == (3, 20)


def test_set_I_is_restricted_to_the_efi_nodes():
    assert set_I(LEVELS, efi_nodes=[1, 2, 5, 7, 11, 13, 20]) == (5, 7, 11, 13, 20)
    assert set_I(LEVELS, efi_nodes=[1, 2, 3, 4, 5, 6]) == (2, 3, 4, 5, 6)


def test_set_III_skips_the_lowest():
    assert set_III(LEVELS, skip=0) == (1, 2, 4, 5, 6)  # node 3 sits with 19
    assert set_III(LEVELS, skip=6) == (8, 9, 10, 11, 12)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: set_II({}), "no baseline levels"),
        (lambda: set_II({1: float("nan")}), "finite"),
        (lambda: set_II(LEVELS, n=0), "n >= 1"),
        (lambda: set_II({1: 1.0, 2: 2.0}), "needs 5 candidates"),
        (lambda: set_I(LEVELS, efi_nodes=[1, 99]), r"\[99\]"),
        (lambda: set_III(LEVELS, skip=18), "cannot skip 18"),
        (lambda: set_III(LEVELS, skip=-1), "skip"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
