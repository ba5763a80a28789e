"""Setting a disability's severity: the one amplitude scale that brings its severity ratio to a target.

A disability's *character* (which components, in which order, pushing which way) stays; one scalar multiplies
all its amplitudes (:meth:`lad.agents.disability.Composite.scaled`). Scale 0 is the optimal driver (ratio 1),
and the ratio grows with the scale up to the cap factor, where every lap is censored. :func:`search_scale`
brackets the target ratio (doubling the scale while it falls short; scale 0 is the bracket's low end when the
first scale overshoots) and narrows the bracket by interpolating ``ratio − 1`` as a power of the scale between
its ends (each step kept at least a tenth of the bracket away from them, so a poor guess still shrinks it).
Every evaluation drives the same laps (courses, tracks, seed) against the same optimal laps, so the
measurement is a deterministic function of the scale.

Example:
    >>> result = search_scale(lambda scale: 1.0 + 0.5 * scale, 2.0, tolerance=0.01)
    >>> round(result.scale, 3), round(result.ratio, 3), result.converged
    (2.0, 2.0, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from lad.agents.disability import Composite
from lad.core.errors import ConfigError
from lad.evaluate.severity import (
    CAP_FACTOR,
    SeverityError,
    SeverityLap,
    mean_ratio,
    measure_severity,
    optimal_lap_times,
)


@dataclass(frozen=True)
class CalibrationStep:
    """One evaluation of the search: the amplitude scale tried and the severity ratio measured there."""

    scale: float
    ratio: float


@dataclass(frozen=True)
class ScaleSearch:
    """What :func:`search_scale` found.

    Attributes:
        target: the ratio asked for.
        scale: the scale whose ratio is closest to the target among those measured.
        ratio: that scale's measured ratio.
        converged: ``|ratio − target| ≤ tolerance × target``.
        steps: every evaluation in order.
    """

    target: float
    scale: float
    ratio: float
    converged: bool
    steps: tuple[CalibrationStep, ...]


def search_scale(measure: Callable[[float], float], target: float, *, initial: float = 1.0,
                 tolerance: float = 0.03, max_evaluations: int = 10, max_scale: float = 16.0,
                 on_step: Callable[[CalibrationStep], None] | None = None) -> ScaleSearch:
    """The amplitude scale at which ``measure(scale)`` (a ratio, 1 at scale 0, growing with it) reaches ``target``.

    Args:
        measure: the severity ratio at a scale.
        target: the ratio to reach (> 1).
        initial: the first scale tried (> 0), e.g. the catalogue's.
        tolerance: stop when the ratio is within ``tolerance × target`` of the target.
        max_evaluations: at most this many calls of ``measure``; the closest so far is returned when they run out
            (``converged`` False).
        max_scale: the largest scale tried while bracketing.
        on_step: called after every evaluation (a progress display).

    Raises:
        SeverityError: the target is above every ratio measured up to ``max_scale`` (the message gives the range).
    """
    if not (math.isfinite(target) and target > 1.0):
        raise ConfigError("search_scale", "target", target, "a ratio > 1 (1 is the optimal driver's lap time)")
    if not (math.isfinite(initial) and 0.0 < initial <= max_scale):
        raise ConfigError("search_scale", "initial", initial, f"a scale in (0, {max_scale:g}]")
    if int(max_evaluations) != max_evaluations or max_evaluations < 1:
        raise ConfigError("search_scale", "max_evaluations", max_evaluations, "a positive integer")
    steps: list[CalibrationStep] = []

    def evaluate(scale: float) -> float:
        ratio = float(measure(scale))
        steps.append(CalibrationStep(scale, ratio))
        if on_step is not None:
            on_step(steps[-1])
        return ratio

    def result() -> ScaleSearch:
        best = min(steps, key=lambda s: abs(s.ratio - target))
        return ScaleSearch(target, best.scale, best.ratio, abs(best.ratio - target) <= tolerance * target,
                           tuple(steps))

    def close(ratio: float) -> bool:
        return abs(ratio - target) <= tolerance * target

    low, low_ratio = 0.0, 1.0  # scale 0 is the optimal driver
    scale = float(initial)
    ratio = evaluate(scale)
    while ratio < target and not close(ratio):  # bracket: double until the target is passed
        low, low_ratio = scale, ratio
        if scale >= max_scale:
            ratios = [s.ratio for s in steps]
            raise SeverityError(f"ratio {target:g} is out of reach: scales {min(s.scale for s in steps):g}–"
                                f"{max_scale:g} reached ratios {min(ratios):.3g}–{max(ratios):.3g}; ask for a "
                                "ratio in that range (or a larger cap factor if the laps hit the cap)")
        if len(steps) >= max_evaluations:
            return result()
        scale = min(2.0 * scale, max_scale)
        ratio = evaluate(scale)
    high, high_ratio = scale, ratio
    while not close(ratio) and len(steps) < max_evaluations:
        width = high - low
        if width <= 1e-3 * high:  # the measurement jumps across the target here: the closest is the answer
            break
        guess = _power_law_guess(low, low_ratio, high, high_ratio, target)
        scale = min(max(guess, low + 0.1 * width), high - 0.1 * width)
        ratio = evaluate(scale)
        if ratio < target:
            low, low_ratio = scale, ratio
        else:
            high, high_ratio = scale, ratio
    return result()


def _power_law_guess(low: float, low_ratio: float, high: float, high_ratio: float, target: float) -> float:
    """The scale where ``ratio − 1 = c · scale^p`` through the bracket's ends reaches ``target`` (a straight line
    in log-log: the measured ratios grow about as the scale squared); ``p = 2`` while the low end is scale 0 or
    the ends do not rise."""
    p = 2.0
    if low > 0.0 and high_ratio > low_ratio > 1.0:
        p = math.log((high_ratio - 1.0) / (low_ratio - 1.0)) / math.log(high / low)
    return high * ((target - 1.0) / (high_ratio - 1.0)) ** (1.0 / p)


@dataclass(frozen=True)
class Calibration:
    """A calibrated disability: the search, the disability at its scale and that scale's laps."""

    search: ScaleSearch
    disability: Composite  # the character × search.scale
    laps: tuple[SeverityLap, ...]  # the measurement at search.scale


def calibrate(character: Composite, target: float, courses: Sequence[str], laps: int, seed: int = 0, *,
              tracks: Mapping[str, Sequence[int]] | None = None, cap_factor: float = CAP_FACTOR,
              tolerance: float = 0.03, max_evaluations: int = 10, initial_scale: float = 1.0,
              wheelchair: str = "arta", workers: int | None = None,
              on_laps: Callable[[int, int], None] | None = None,
              on_step: Callable[[CalibrationStep], None] | None = None) -> Calibration:
    """Scale ``character``'s amplitudes until its severity ratio on ``courses`` reaches ``target``.

    Each evaluation is :func:`lad.evaluate.severity.measure_severity` of ``character.scaled(scale)`` on the same
    laps; the optimal driver's laps are driven once.

    Args:
        character: the disability at scale 1 (e.g. ``lad.agents.disabilities.get_character("driver-1")``).
        target: the severity ratio to reach, in (1, cap_factor).
        courses: training (or validation) courses; never the test course.
        laps: laps per track (one run of that many chairs side by side).
        seed: the runs' seed.
        tracks: per course the tracks to drive (default: all).
        cap_factor: laps are censored at this many optimal lap times (the largest ratio there is).
        tolerance: the relative distance to the target that ends the search.
        max_evaluations: the most severity measurements the search makes.
        initial_scale: the first scale tried (e.g. the catalogue's current one).
        wheelchair: the wheelchair spec's name.
        workers: processes for the laps (default: the CPU count).
        on_laps: ``on_laps(laps_done, laps_total)`` within each measurement (and the optimal laps first).
        on_step: called after each measurement with its scale and ratio.
    """
    if not (math.isfinite(target) and 1.0 < target < cap_factor):
        raise SeverityError(f"ratio {target:g} cannot be reached: a severity ratio lies between 1 (the optimal "
                            f"driver) and the cap factor {cap_factor:g} (every lap censored); ask for a ratio in "
                            "between, or raise the cap factor")
    optimal = optimal_lap_times(courses, laps, seed, tracks=tracks, wheelchair=wheelchair, workers=workers,
                                progress=on_laps)
    measured: dict[float, list[SeverityLap]] = {}

    def measure(scale: float) -> float:
        result = measure_severity(character.scaled(scale), courses, laps, seed, tracks=tracks, cap_factor=cap_factor,
                                  optimal_times=optimal, wheelchair=wheelchair, workers=workers, progress=on_laps)
        measured[scale] = result
        return mean_ratio(result)

    search = search_scale(measure, target, initial=initial_scale, tolerance=tolerance,
                          max_evaluations=max_evaluations, on_step=on_step)
    return Calibration(search, character.scaled(search.scale), tuple(measured[search.scale]))
