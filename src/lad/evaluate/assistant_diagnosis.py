"""Why an assistant's laps need the instructor: every intervention, the 10 s before it, classified by cause.

:func:`diagnose_laps` drives laps with a remote assistant (or any assistant exposing a belief), records each
tick's trace and, beside it, what the assistant believed: its guess of the goal (``guess_ids``), how sure it
was (``confidence``) and how much of the steering it took (``share``, the confidence where an assistant has no
``share``). :func:`classify_interventions` then looks at the ``window`` seconds before every instructor
intervention and names one cause, the first that applies, in this order:

========================== ============================================================================
cause                      the window before the intervention
========================== ============================================================================
``wrong_goal``             the assistant steered (a share of at least ``steered``, help on) for
                           ``steered_share`` of the window, and its guess was not the driver's goal for at
                           least ``wrong_share`` of those ticks
``stuck_at_goal``          the right goal, and the chair within ``goal_radius`` of it at the intervention
                           (the turn to a goal's heading in a dead end, the last door)
``linear_angular_conflict`` the driver's linear and the optimal linear of opposite signs (one forward,
                           the other backing up, both beyond ``deadband``) for ``conflict_share`` of the
                           ticks while the assistant steered: the angular meant for one direction of
                           travel driven in the other
``latency_oscillation``    the assistant's angular changed sign (beyond ``deadband``) ``flips`` times or
                           more
``assistant_off_plan``     the right goal, but the assistant's angular more than ``off_plan`` from the
                           optimal angular on average
``driver_alone``           the assistant left the steering to the driver (mean share below 0.3)
``other``                  none of the above (the disability, the course)
========================== ============================================================================

The optimal command (``intended``) is read here, by the diagnosis, never by the assistant.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lad.triad.trace import Trace

CAUSES = ("wrong_goal", "stuck_at_goal", "linear_angular_conflict", "latency_oscillation", "assistant_off_plan",
          "driver_alone", "other")


@dataclass(frozen=True, kw_only=True)
class DiagnosisConfig:
    """The thresholds of :func:`classify_interventions` (see the module docstring)."""

    window: float = 10.0  # [s] looked at before each intervention
    steered: float = 0.3  # [-] a share of the steering from which the assistant counts as steering
    steered_share: float = 0.2  # [-] of the window's ticks the assistant must have steered for a wrong goal ...
    wrong_share: float = 0.5  # [-] ... and of those ticks, the share with a wrong guess
    goal_radius: float = 2.0  # [m]
    deadband: float = 0.1  # [-] joystick units below which a command has no sign
    conflict_share: float = 0.2  # [-] of the window's ticks
    flips: int = 8  # sign changes of the assistant's angular in the window
    off_plan: float = 0.3  # [-] mean |assistant - optimal| angular, joystick units


@dataclass(frozen=True)
class BeliefTrace:
    """What the assistant believed at every tick: ``(T, B)`` each."""

    guess: np.ndarray  # (T, B) int: the goal id it steered for (0: none)
    confidence: np.ndarray  # (T, B) [-] its posterior of that goal
    share: np.ndarray  # (T, B) [-] its share of the steering (0: the driver's stick passed through)


@dataclass(frozen=True)
class Intervention:
    """One instructor intervention and its cause."""

    wheelchair: int
    tick: int
    time: float  # [s]
    goal: int  # the driver's goal
    guess: int  # the assistant's guess at the intervention
    cause: str


@dataclass(frozen=True)
class Diagnosis:
    """The interventions of a run and their causes."""

    interventions: tuple[Intervention, ...]
    laps: int
    finished: int
    counts: dict[str, int] = field(default_factory=dict)

    def table(self) -> str:
        """A Markdown table: cause, count, per lap, share."""
        total = max(1, len(self.interventions))
        lines = ["| cause | interventions | per lap | share |", "|---|---:|---:|---:|"]
        for cause in CAUSES:
            n = self.counts.get(cause, 0)
            lines.append(f"| {cause} | {n} | {n / self.laps:.1f} | {n / total:.0%} |")
        lines.append(f"| **all** | {len(self.interventions)} | {len(self.interventions) / self.laps:.1f} | |")
        return "\n".join(lines) + "\n"


def record_beliefs(lap, assistant) -> Callable[[], None]:
    """A callback that appends the assistant's guess, confidence and share after each ``lap.step()``."""
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def snapshot() -> None:
        goal_ids = np.asarray(assistant.goal_ids)
        index = np.asarray(assistant.guess)
        guess = np.where(index >= 0, goal_ids[np.clip(index, 0, len(goal_ids) - 1)], 0)
        confidence = np.asarray(assistant.confidence, dtype=np.float64)
        share = np.asarray(getattr(assistant, "share", confidence), dtype=np.float64)
        rows.append((guess.copy(), confidence.copy(), share.copy()))

    snapshot.rows = rows  # type: ignore[attr-defined]
    return snapshot


def _sign(values: np.ndarray, deadband: float) -> np.ndarray:
    return np.where(values > deadband, 1, np.where(values < -deadband, -1, 0))


def classify_interventions(trace: Trace, beliefs: BeliefTrace, course_goals: dict[int, np.ndarray],
                           config: DiagnosisConfig | None = None) -> Diagnosis:
    """Name the cause of every intervention of ``trace`` from the ``window`` before it.

    Args:
        trace: the run's trace (``intervention``, ``goal``, ``pose``, ``intended``, ``executed``, ``assistant``,
            ``help``).
        beliefs: the assistant's guesses, confidences and shares, one row per tick of the trace.
        course_goals: goal id -> ``(3,)`` pose [m, m, rad].
        config: the thresholds.
    """
    config = config or DiagnosisConfig()
    span = int(round(config.window / trace.dt))
    found = []
    for t, b in zip(*np.nonzero(trace.intervention), strict=True):
        lo = max(0, t - span)
        ticks = slice(lo, t + 1)
        goal = int(trace.goal[t, b])
        helped = trace.help[ticks, b]
        guess = beliefs.guess[ticks, b]
        wrong = (guess != trace.goal[ticks, b]) & helped
        share = beliefs.share[ticks, b] * helped
        assistant = trace.assistant[ticks, b, 0]
        intended = trace.intended[ticks, b]
        executed = trace.executed[ticks, b]
        pose = trace.pose[t, b]
        near = goal in course_goals and np.hypot(*(pose[:2] - course_goals[goal][:2])) < config.goal_radius
        opposed = (_sign(executed[:, 0], config.deadband) * _sign(intended[:, 0], config.deadband) < 0) & (
            share >= config.steered)
        signs = _sign(assistant, config.deadband)
        signs = signs[(signs != 0) & helped]
        flips = int(np.count_nonzero(signs[1:] != signs[:-1])) if len(signs) > 1 else 0
        off = float(np.mean(np.abs(assistant - intended[:, 1])[helped])) if helped.any() else 0.0
        steered = share >= config.steered
        if np.mean(steered) >= config.steered_share and np.count_nonzero(wrong & steered) >= (
                config.wrong_share * np.count_nonzero(steered)):
            cause = "wrong_goal"
        elif near:
            cause = "stuck_at_goal"
        elif np.mean(opposed) >= config.conflict_share:
            cause = "linear_angular_conflict"
        elif flips >= config.flips:
            cause = "latency_oscillation"
        elif off >= config.off_plan:
            cause = "assistant_off_plan"
        elif float(np.mean(share)) < config.steered:
            cause = "driver_alone"
        else:
            cause = "other"
        found.append(Intervention(int(b), int(t), float(trace.time[t]), goal, int(beliefs.guess[t, b]), cause))
    counts = {cause: sum(1 for i in found if i.cause == cause) for cause in CAUSES}
    return Diagnosis(tuple(found), trace.batch_size, int(np.isfinite(trace.finish_time).sum()), counts)


def diagnose_laps(course, spec, driver: str, track: Sequence[int], *, laps: int, seed: int, max_lap_time: float,
                  make_remote: Callable, config: DiagnosisConfig | None = None,
                  progress: Callable[[int, int], None] | None = None) -> tuple[Trace, BeliefTrace, Diagnosis]:
    """Drive ``laps`` laps of ``track`` with the remote assistant (help always) and classify the interventions.

    Args:
        course: the course.
        spec: the wheelchair.
        driver: a disability's name.
        track: goal ids.
        laps: laps, side by side in one batched run.
        seed: the run's seed.
        max_lap_time: [s] laps not finished by then are cut off.
        make_remote: builds the remote assistant (e.g. :func:`lad.agents.remote_assistant.remote_assistant_factory`).
        config: the classification's thresholds.
        progress: called as ``progress(goals_reached, goals_total)``.
    """
    from lad.agents.help_policy import HelpPolicy
    from lad.triad.loop import Seat, Triad, TriadConfig

    seat = Seat(driver=driver, assistant="remote", help_policy=HelpPolicy(kind="always"))
    triad = Triad(course, spec, [seat] * laps, TriadConfig(max_lap_time=max_lap_time), make_remote=make_remote)
    assistant = triad.assistants[0]
    lap = triad.start_lap(track, seed=seed, progress=progress)
    snapshot = record_beliefs(lap, assistant)
    while not lap.done:
        lap.step()
        snapshot()
    trace = lap.trace()
    rows = snapshot.rows  # type: ignore[attr-defined]
    beliefs = BeliefTrace(*(np.stack([r[k] for r in rows]) for k in range(3)))
    goals = {g: pose.as_array() for g, pose in course.goals.items()}
    return trace, beliefs, classify_interventions(trace, beliefs, goals, config)
