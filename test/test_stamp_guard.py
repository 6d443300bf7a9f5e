"""The one stamp guard (brachiation_common.stamp_guard), ROS-free: its placing and re-anchoring
rules, as the estimator (measurements) and the controller (estimates) both rely on them."""
import math

import pytest

from brachiation_common.stamp_guard import StampGuard, StampProblem

JUMP, COUNT, GAP = 10.0, 5, 1.0   # s, samples, s: the estimator's defaults
YEARS = 1.7e9                     # s: a wall-clock stamp (2023) against a simulated clock near 0


def guard():
    return StampGuard(max_stamp_jump=JUMP, reanchor_count=COUNT, reanchor_gap=GAP)


@pytest.mark.parametrize('t, last, problem', [
    (0.0, None, None),                        # the first sample is placed anywhere
    (YEARS, None, None),
    (-5.0, None, None),
    (1.001, 1.0, None),
    (1.0 + JUMP, 1.0, None),                  # exactly max_stamp_jump ahead: accepted
    (1.0, 1.0, StampProblem.DUPLICATE),
    (0.999, 1.0, StampProblem.BEFORE_LAST),
    (0.0, YEARS, StampProblem.BEFORE_LAST),   # a simulator reset under a wall-clock stream
    (1.0 + JUMP + 1e-9, 1.0, StampProblem.JUMP),
    (YEARS, 1.0, StampProblem.JUMP),          # years ahead
    (math.nan, 1.0, StampProblem.INVALID),
    (math.inf, 1.0, StampProblem.INVALID),
    (-math.inf, 1.0, StampProblem.INVALID),
    (math.nan, None, StampProblem.INVALID),   # non-finite even with nothing to compare with
])
def test_problem_places_a_stamp_against_the_last_accepted_one(t, last, problem):
    assert guard().problem(t, last) is problem


@pytest.mark.parametrize('start', [YEARS, 0.0, -3.0])
def test_reanchor_count_consistent_samples_off_the_stream_re_anchor_it(start):
    stamps = guard()
    results = [stamps.reanchored(start + 1e-3 * k, True) for k in range(COUNT)]
    assert results == [False] * (COUNT - 1) + [True], 'the COUNT-th consistent sample re-anchors'
    assert stamps.reanchors == 1


def test_one_wild_stamp_never_re_anchors_and_is_forgotten_after_the_stream_resumes():
    stamps = guard()
    assert stamps.problem(YEARS, 1.0) is StampProblem.JUMP
    assert not stamps.reanchored(YEARS, True)
    stamps.clear()                            # the caller clears on its next accepted sample
    assert [stamps.reanchored(YEARS + 1e-3 * k, True) for k in range(1, COUNT)] == \
        [False] * (COUNT - 1), 'the wild stamp before clear() must not count'
    assert stamps.reanchors == 0


def test_invalid_values_do_not_count_and_do_not_break_a_run():
    stamps = guard()
    outcome = []
    for k in range(COUNT + 2):
        valid = k not in (1, 3)               # two samples with unusable values in the run
        outcome.append(stamps.reanchored(100.0 + 1e-3 * k, valid))
    assert outcome == [False] * (COUNT + 1) + [True], \
        'only valid samples count; an invalid one neither counts nor restarts the run'


@pytest.mark.parametrize('second, why', [
    (100.0, 'same stamp: a burst of one re-sent sample is not a stream'),
    (99.999, 'stamps must increase'),
    (100.0 + GAP + 1e-6, 'more than reanchor_gap apart'),
])
def test_an_inconsistent_sample_restarts_the_run_of_candidates(second, why):
    stamps = guard()
    assert not stamps.reanchored(100.0, True)
    assert not stamps.reanchored(second, True)
    # the run restarted at `second`: COUNT - 1 more consistent samples are needed, not COUNT - 2
    later = [stamps.reanchored(second + 1e-3 * k, True) for k in range(1, COUNT)]
    assert later == [False] * (COUNT - 2) + [True], why


def test_a_burst_of_equal_stamps_never_re_anchors():
    stamps = guard()
    assert not any(stamps.reanchored(YEARS, True) for _ in range(10 * COUNT))
    assert stamps.reanchors == 0


def test_a_gap_of_exactly_reanchor_gap_is_consistent():
    stamps = guard()
    assert [stamps.reanchored(GAP * k, True) for k in range(COUNT)][-1] is True


def test_clear_forgets_the_candidates_and_reanchor_count_one_re_anchors_at_once():
    stamps = guard()
    for k in range(COUNT - 1):
        stamps.reanchored(50.0 + 1e-3 * k, True)
    stamps.clear()
    assert not stamps.reanchored(50.0 + 1e-3 * COUNT, True), 'cleared: the run starts again'
    single = StampGuard(max_stamp_jump=JUMP, reanchor_count=1, reanchor_gap=GAP)
    assert single.reanchored(YEARS, True) and single.reanchors == 1
