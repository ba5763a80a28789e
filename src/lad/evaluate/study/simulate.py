"""The study with simulated participants: every participant of the protocol answered by Bayesian goal inference."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from lad.core.errors import InputError
from lad.evaluate.study.participant import GoalFields, ParticipantConfig, belief, decide, infer_goal
from lad.evaluate.study.protocol import COMBINATIONS, ProtocolConfig, participant_trials
from lad.evaluate.study.scores import CombinationSummary, TrialResult, summarise
from lad.evaluate.study.stimuli import Drive
from lad.world.course import Course


def drives_by_goal(drives: Sequence[Drive]) -> dict[int, list[str]]:
    """Goal id -> names of its drives."""
    out: dict[int, list[str]] = {}
    for d in drives:
        out.setdefault(d.goal, []).append(d.name)
    return out


@dataclass(frozen=True)
class StudyContext:
    """What answering trials needs: the drives by name, the candidate goals' fields, the stick mapping."""

    course: Course
    drives: dict[str, Drive]
    fields: GoalFields
    joystick_to_twist: Callable

    @classmethod
    def build(cls, course: Course, drives: Sequence[Drive], wheelchair: str = "arta",
              goals: Sequence[int] | None = None) -> StudyContext:
        """Fields for ``goals`` (default: the drives' goals) on ``course`` for the wheelchair's footprint."""
        from lad.sim.spec_yaml import get_spec

        names = [d.name for d in drives]
        if len(set(names)) != len(names):
            raise InputError("study", "drives", names, "drives with distinct names")
        for d in drives:
            if d.course != course.name:
                raise InputError("study", f"drive {d.name}", d.course, f"a drive on the course {course.name!r}")
        spec = get_spec(wheelchair)
        goal_ids = tuple(goals) if goals is not None else tuple(sorted({d.goal for d in drives}))
        return cls(course, {d.name: d for d in drives}, GoalFields(course, goal_ids, spec.footprint),
                   spec.joystick_to_twist)


def simulate_study(context: StudyContext, *, participants: int, seed: int, config: ParticipantConfig | None = None,
                   protocol: ProtocolConfig | None = None, combinations: Sequence[str] = tuple(COMBINATIONS),
                   progress: Callable[[int, int], None] | None = None, participant=None) -> list[TrialResult]:
    """Every trial of ``participants`` simulated participants (the thesis' protocol), answered by the participant.

    Inferences are memoised per (drive, combination): a simulated participant answers a drive the same way
    every time it sees it (it does not learn), so participants differ by their goals, drives and orders only.
    ``participant``: an object whose ``infer(drive, cues)`` answers instead of the Bayesian participant of
    ``config`` (e.g. :class:`lad.evaluate.study.remote_participant.RemoteParticipant`).
    """
    config = config or ParticipantConfig()
    by_goal = drives_by_goal(list(context.drives.values()))
    cache: dict[tuple[str, str], tuple[int, float]] = {}
    results = []
    for p in range(participants):
        for trial in participant_trials(p, by_goal, seed=seed, config=protocol, combinations=tuple(combinations)):
            key = (trial.drive, trial.combination)
            if key not in cache:
                inference = _answer(context, context.drives[trial.drive], trial.combination, config, participant)
                cache[key] = (inference.picked, inference.takeover_time)
            picked, takeover = cache[key]
            drive = context.drives[trial.drive]
            results.append(TrialResult(participant=f"sim-{p + 1:02d}", trial=trial.index,
                                       combination=trial.combination, drive=trial.drive, goal=trial.goal,
                                       picked=picked, takeover_time=round(takeover, 3), duration=drive.duration,
                                       analysed=trial.analysed))
        if progress is not None:
            progress(p + 1, participants)
    return results


def _answer(context: StudyContext, drive: Drive, combination: str, config: ParticipantConfig, participant):
    if participant is not None:
        return participant.infer(drive, COMBINATIONS[combination])
    return infer_goal(drive, COMBINATIONS[combination], context.fields, config, context.joystick_to_twist)


def every_drive(context: StudyContext, *, config: ParticipantConfig | None = None,
                combinations: Sequence[str] = tuple(COMBINATIONS), participant=None) -> list[TrialResult]:
    """Every drive under every combination once (no protocol sampling): the cues' effect on all goals alike.
    ``participant`` as in :func:`simulate_study`."""
    config = config or ParticipantConfig()
    results = []
    for i, drive in enumerate(context.drives.values()):
        for combination in combinations:
            inference = _answer(context, drive, combination, config, participant)
            results.append(TrialResult(participant="sim", trial=i, combination=combination, drive=drive.name,
                                       goal=drive.goal, picked=inference.picked,
                                       takeover_time=round(inference.takeover_time, 3), duration=drive.duration,
                                       analysed=True))
    return results


def threshold_sweep(context: StudyContext, thresholds: Sequence[float], *, config: ParticipantConfig | None = None,
                    combinations: Sequence[str] = tuple(COMBINATIONS)
                    ) -> list[tuple[float, list[CombinationSummary]]]:
    """Every drive under every combination at each take-over threshold: the speed/accuracy trade-off of each
    combination (the posteriors do not depend on the threshold, so they are computed once)."""
    config = config or ParticipantConfig()
    beliefs = {(name, c): belief(d, COMBINATIONS[c], context.fields, config, context.joystick_to_twist)
               for name, d in context.drives.items() for c in combinations}
    out = []
    for threshold in thresholds:
        at = replace(config, threshold=float(threshold))
        results = []
        for i, (name, drive) in enumerate(context.drives.items()):
            for c in combinations:
                picked, takeover = decide(drive, beliefs[name, c], context.fields.goals, at)
                results.append(TrialResult(participant="sim", trial=i, combination=c, drive=name, goal=drive.goal,
                                           picked=picked, takeover_time=takeover, duration=drive.duration,
                                           analysed=True))
        out.append((float(threshold), summarise(results, list(combinations))))
    return out
