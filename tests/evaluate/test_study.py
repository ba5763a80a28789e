"""The intention-inference study: protocol balance, IIHS, stimuli caching and bags, the simulated participant."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from lad.evaluate.study.participant import GoalFields, ParticipantConfig, cue_loglik, infer_goal
from lad.evaluate.study.protocol import COMBINATIONS, ProtocolConfig, participant_trials, williams_square
from lad.evaluate.study.scores import (
    Stat,
    TrialResult,
    iihs,
    participants_markdown,
    read_results_csv,
    summarise,
    summary_markdown,
    write_results_csv,
)
from lad.evaluate.study.simulate import StudyContext, drives_by_goal, every_drive, simulate_study
from lad.evaluate.study.stimuli import StimulusSpec, drive_from_bag, drive_from_trace, generate_drives, load_drive
from lad.triad.trace import Trace
from lad.world.catalogue import get_course

GOALS = (9, 10, 8)


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory):
    cache = tmp_path_factory.mktemp("stimuli")
    spec = StimulusSpec(course="test", start=3, goals=GOALS, repetitions=1, seed=0)
    return spec, cache, generate_drives(spec, cache)


@pytest.fixture(scope="module")
def context(stimuli):
    return StudyContext.build(get_course("test"), stimuli[2])


# -- protocol --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_williams_square_is_balanced(n):
    rows = williams_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for position in range(n):  # every condition equally often in every position
        counts = np.bincount([row[position] for row in rows], minlength=n)
        assert (counts == counts[0]).all()
    follows = np.zeros((n, n), dtype=int)  # every ordered pair equally often adjacent
    for row in rows:
        for a, b in itertools.pairwise(row):
            follows[a, b] += 1
    off = follows[~np.eye(n, dtype=bool)]
    assert (off == off[0]).all() and np.trace(follows) == 0


def test_participants_follow_the_thesis_protocol():
    by_goal = {g: [f"g{g}-r1", f"g{g}-r2"] for g in range(1, 10)}
    firsts = []
    for p in range(4):
        trials = participant_trials(p, by_goal, seed=7)
        assert len(trials) == 20 and [t.index for t in trials] == list(range(20))
        blocks = [trials[i:i + 5] for i in range(0, 20, 5)]
        assert sorted(b[0].combination for b in blocks) == sorted(COMBINATIONS)  # each combination once, in a block
        analysed = [sorted(t.goal for t in b if t.analysed) for b in blocks]
        assert all(a == analysed[0] for a in analysed) and len(analysed[0]) == 3  # the same three goals recur
        for b in blocks:
            fillers = [t.goal for t in b if not t.analysed]
            assert len(fillers) == 2 and not set(fillers) & set(analysed[0])
            assert all(t.drive in by_goal[t.goal] for t in b)
        firsts.append(blocks[0][0].combination)
    assert sorted(firsts) == sorted(COMBINATIONS)  # four participants: each combination comes first once
    assert participant_trials(2, by_goal, seed=7) == participant_trials(2, by_goal, seed=7)
    assert participant_trials(2, by_goal, seed=7) != participant_trials(2, by_goal, seed=8)


def test_protocol_rejects_too_few_goals():
    with pytest.raises(Exception, match="goals"):
        participant_trials(0, {1: ["a"], 2: ["b"], 3: ["c"]}, seed=0)
    assert len(participant_trials(0, {1: ["a"], 2: ["b"]}, seed=0,
                              config=ProtocolConfig(trials_per_combination=2, analysed_goals=1))) == 8


# -- scores ----------------------------------------------------------------------------------------------------
def test_iihs_follows_equation_3_1():
    assert iihs(False, 0.1) == 0.0  # a wrong guess never helps
    assert iihs(True, 1.0) == 0.0  # a right guess at the goal does not help either
    assert iihs(True, 0.0) == 1.0
    assert iihs(True, 0.25) == pytest.approx(0.75)
    assert iihs(True, 1.7) == 0.0 and iihs(True, -0.2) == 1.0  # clipped into [0, 1]


def test_summary_and_csv_round_trip(tmp_path):
    rows = [TrialResult(participant="a", trial=i, combination=c, drive="d", goal=1, picked=1 if i % 2 else 2,
                        takeover_time=5.0 * (i + 1), duration=40.0, analysed=i != 3)
            for i, c in enumerate(["map", "map", "gaze", "gaze", "map"])]
    path = write_results_csv(rows, tmp_path / "r.csv")
    assert read_results_csv(path) == rows
    summary = {s.combination: s for s in summarise(rows)}
    assert summary["map"].n == 3 and summary["gaze"].n == 1  # trial 3 is not analysed
    assert summary["map"].accuracy.mean == pytest.approx(1 / 3)
    assert summary["map"].iihs.mean == pytest.approx((1 - 10 / 40) / 3)
    assert "| map |" in summary_markdown(summarise(rows))
    per_person = participants_markdown(rows, ["map", "haptic", "gaze"])
    assert f"| a | {(1 - 10 / 40) / 3:.3f} | — | 0.000 | map |" in per_person
    stat = Stat.of([1.0, 2.0, 3.0, 4.0])
    assert stat.mean == 2.5 and stat.std == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert stat.ci95 == pytest.approx(3.182446 * stat.std / 2, rel=1e-5)  # t(0.975, 3) = 3.1824
    assert math.isnan(Stat.of([1.0]).std) and Stat.of([]).n == 0


# -- stimuli ---------------------------------------------------------------------------------------------------
def test_drives_reach_their_goals_and_are_cached(stimuli):
    spec, cache, drives = stimuli
    course = get_course("test")
    assert [d.goal for d in drives] == list(GOALS) and all(d.start == 3 for d in drives)
    for d in drives:
        goal = course.goals[d.goal]
        assert math.hypot(d.pose[-1, 0] - goal.x, d.pose[-1, 1] - goal.y) < 0.5  # ends at its goal
        assert d.time[0] == 0 and d.duration >= d.time[-1] - 1e-9
        assert np.abs(d.stick).max() <= 1 and np.isfinite(d.gaze).all()
    again = generate_drives(spec, cache)  # from the cache: the same drives
    assert len(list(cache.glob("*.npz"))) == len(GOALS)
    for a, b in zip(drives, again, strict=True):
        assert np.array_equal(a.pose, b.pose) and np.array_equal(a.stick, b.stick)


def test_the_driver_has_a_tremor(stimuli):
    """The stick shakes at the tremor's 6 Hz around the driver's intention: its spectrum peaks at 4-8 Hz."""
    d = max(stimuli[2], key=lambda d: d.n_ticks)
    trace = Trace.load(next(stimuli[1].glob(f"*-g{d.goal}-r1.npz")))
    wobble = trace.executed[:, 0, 1] - trace.intended[:, 0, 1]
    spectrum = np.abs(np.fft.rfft(wobble - wobble.mean()))
    freqs = np.fft.rfftfreq(len(wobble), d=trace.dt)
    assert 3.5 <= freqs[np.argmax(spectrum[1:]) + 1] <= 5.0  # 6 Hz aliased by the 10 Hz loop reads as 4 Hz


def test_bag_round_trip_gives_the_same_drive(stimuli, tmp_path):
    from lad.data.bag_writer import record_lap
    from lad.sim.spec_yaml import get_spec

    spec, cache, drives = stimuli
    course = get_course("test")
    path = next(cache.glob("*-g10-r1.npz"))
    trace = Trace.load(path)
    bag = record_lap(trace, 0, tmp_path / "drive", spec=get_spec("arta"), course=course)
    from_bag = drive_from_bag(bag, course)
    from_trace = drive_from_trace(trace, name="x")
    assert from_bag.goal == 10 and from_bag.start == 3
    assert from_bag.n_ticks == from_trace.n_ticks
    np.testing.assert_allclose(from_bag.pose, from_trace.pose, atol=1e-6)
    np.testing.assert_allclose(from_bag.stick, from_trace.stick, atol=1e-6)
    np.testing.assert_allclose(from_bag.gaze, from_trace.gaze, atol=1e-9)
    assert load_drive(path, course).name == path.stem


# -- simulated participant -------------------------------------------------------------------------------------
def test_map_posterior_ends_on_the_true_goal(context):
    """At the end of a drive the chair is at its goal, where the goal's cost-to-go is lowest."""
    config = ParticipantConfig()
    for drive in context.drives.values():
        inference = infer_goal(drive, COMBINATIONS["map"], context.fields, config, context.joystick_to_twist)
        assert context.fields.goals[int(np.argmax(inference.posterior[-1]))] == drive.goal
        assert 0 < inference.takeover_time <= drive.duration
        np.testing.assert_allclose(inference.posterior.sum(axis=1), 1.0)


def test_each_cue_points_at_the_true_goal_on_average(context):
    """Averaged over a drive, the haptic and gaze terms carry information about the goal. The gaze term (with
    either reference) favours the true goal over every other. The haptic term favours it over the others'
    average: from goal 3 the stick alone barely tells goals 8 and 9 apart (on the drive to 9 their haptic
    terms are equal in 3 of its 10 tenths, and their means lie within 0.015 of each other: 0.084 against
    0.069 for goal 8 with numpy's range noise, 0.089 against 0.103 with the lidar kernel's)."""
    base = ParticipantConfig(beta_map=0.0)
    for drive in context.drives.values():
        g = context.fields.goals.index(drive.goal)
        haptic = cue_loglik(drive, frozenset({"haptic"}), context.fields, base, context.joystick_to_twist).mean(axis=0)
        assert haptic[g] > np.delete(haptic, g).mean(), (drive.name, haptic)
        for config in (base, ParticipantConfig(beta_map=0.0, gaze_reference="path")):
            gaze = cue_loglik(drive, frozenset({"gaze"}), context.fields, config,
                              context.joystick_to_twist).mean(axis=0)
            assert gaze[g] == gaze.max(), (drive.name, config.gaze_reference, gaze)


def test_goal_fields_are_finite_and_zero_at_the_goals(context):
    fields: GoalFields = context.fields
    assert np.isfinite(fields.values).all()
    at_goals = fields.at(fields.goal_xy)
    assert np.allclose(np.diag(at_goals), 0.0, atol=0.1)
    ahead = fields.along(fields.goal_xy[:1] + [0.0, 0.5], 0.3)
    assert ahead.shape == (1, len(fields.goals), 2)


def test_simulated_study_is_deterministic_and_scored(context):
    config = ParticipantConfig()
    protocol = ProtocolConfig(trials_per_combination=2, analysed_goals=1)
    results = simulate_study(context, participants=4, seed=1, config=config, protocol=protocol)
    assert len(results) == 4 * 4 * 2
    assert results == simulate_study(context, participants=4, seed=1, config=config, protocol=protocol)
    for r in results:
        assert 0 <= r.fraction_of_time <= 1 and r.iihs == iihs(r.correct, r.fraction_of_time)
    by_goal = drives_by_goal(list(context.drives.values()))
    assert sorted(by_goal) == sorted(GOALS)
    everything = every_drive(context, config=config)
    assert len(everything) == len(GOALS) * len(COMBINATIONS)
    # A participant that waits for certainty (threshold 1) takes over only at the end: never helpful.
    late = every_drive(context, config=ParticipantConfig(threshold=1.0))
    assert all(r.iihs < 0.05 for r in late)


def test_threshold_sweep_matches_single_runs(context):
    from lad.evaluate.study.simulate import threshold_sweep

    sweep = threshold_sweep(context, [0.7, 0.95])
    for threshold, summary in sweep:
        single = summarise(every_drive(context, config=ParticipantConfig(threshold=threshold)), list(COMBINATIONS))
        for a, b in zip(summary, single, strict=True):
            assert a.combination == b.combination
            assert a.iihs.mean == pytest.approx(b.iihs.mean, abs=1e-3)  # every_drive rounds times to 1 ms
            assert a.accuracy.mean == b.accuracy.mean


def test_the_drive_with_the_fewest_interventions_is_kept(tmp_path):
    """Of three candidate seeds, the kept drive has no more interventions than the first seed alone gives."""
    first = generate_drives(StimulusSpec(goals=(8, 9), repetitions=2, candidates=1), tmp_path / "one")
    best = generate_drives(StimulusSpec(goals=(8, 9), repetitions=2, candidates=3), tmp_path / "three")
    assert StimulusSpec(candidates=1).key() != StimulusSpec(candidates=3).key()
    for a, b in zip(first, best, strict=True):
        assert a.name == b.name and b.interventions <= a.interventions
        if a.interventions == 0:  # the first seed was already clean: the same drive
            assert np.array_equal(a.pose, b.pose)
