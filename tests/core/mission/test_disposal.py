"""The live disposal card's slices (mission/disposal.py): which samples each piece of work flies,
and after which the card shows an estimate."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from idsice_core.mission.disposal import FIRST_SLICE, pieces, slices


def test_the_first_slice_flies_as_two_halves_and_the_estimates_come_where_they_did():
    assert pieces(1000) == [(0, 50, False), (50, 100, True), (100, 200, True), (200, 400, True), (400, 800, True), (800, 1000, True)]
    assert [stop for _, stop, shown in pieces(1000) if shown] == [stop for _, stop in slices(1000)] == [100, 200, 400, 800, 1000]
    assert pieces(1) == [(0, 1, True)]  # nothing to halve


@given(samples=st.integers(1, 100_000), first=st.integers(1, 1000))
def test_the_pieces_fly_every_sample_once_in_order_and_show_each_slice(samples, first):
    got = pieces(samples, first)
    assert got[0][0] == 0 and got[-1][1] == samples and got[-1][2]
    assert all(a[1] == b[0] for a, b in zip(got, got[1:])) and all(start < stop for start, stop, _ in got)
    assert [stop for _, stop, shown in got if shown] == [stop for _, stop in slices(samples, first)]
    assert sum(not shown for *_, shown in got) <= 1  # only the first slice is cut
    assert got[0][1] <= max(1, min(first, samples) // 2) or len(got) == len(slices(samples, first))


def test_the_first_estimate_is_of_first_slice_samples():
    assert next(stop for _, stop, shown in pieces(1000) if shown) == FIRST_SLICE
