"""Benchmarks of the simulator (``lad bench sim``): exact lidar throughput and simulator ticks per second.

Two scenes, as DESIGN.md's performance budget defines them:

- **(a) the peers' scene**: a round robot (r = 0.3 m) with one 360° scanner of 720 beams and 10 m range at its
  centre, in the 20 × 20 m ``corridor_rooms`` course (a corridor with side rooms and doorways, about 200 wall
  segments). IR-SIM, when installed, runs the same scene in the same process for a ratio.
- **(b) ARTA on the test course**: the adult wheelchair with its three scanners at 0.5° resolution.

One tick is lidar + dynamics + collision (the simulator's ``step``). The robots wander by the same reactive
rule on their own scans as the IR-SIM robot (:mod:`lad.evaluate.wander`), computed outside the timed region,
so both simulators do the same work. "One core" means numba limited to one thread; the batch of 64 uses every thread.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numba as nb
import numpy as np

from lad.core.errors import InputError
from lad.evaluate.wander import wander_twist
from lad.sim.lidar import LidarRig
from lad.sim.scanner import ScannerSpec
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec import WheelchairSpec
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course
from lad.world.generator import generate

PEER_ROBOT_RADIUS = 0.3  # [m]


@dataclass(frozen=True, kw_only=True)
class TickRate:
    """Simulator throughput for one scene and batch size."""

    scene: str
    batch: int
    threads: int
    ticks: int  # wheelchair-ticks timed
    seconds: float  # [s] inside Simulator.step
    contacts: int  # wheelchair-ticks that ended in contact
    distance: float  # [m] driven by the whole batch while timed (the robots really travel)
    dt: float = 0.1  # [s] simulated time per tick

    @property
    def ticks_per_second(self) -> float:
        """[wheelchair-ticks / s] aggregated over the batch."""
        return self.ticks / self.seconds

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second, summed over the batch."""
        return self.ticks_per_second * self.dt


def peer_robot() -> WheelchairSpec:
    """The peers' robot: a 0.3 m disc (a 32-gon) with one 720-beam 10 m 360° scanner at its centre."""
    angles = np.linspace(0.0, 2 * math.pi, 32, endpoint=False)
    disc = PEER_ROBOT_RADIUS * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    lidar = ScannerSpec(name="lidar", x=0.0, y=0.0, yaw=0.0, angle_min=0.0, angle_increment=2 * math.pi / 720,
                        n_beams=720, range_min=0.0, range_max=10.0, noise_std=0.0)
    return WheelchairSpec(name="peer-disc", description="round robot of the peers' benchmark", footprint=disc,
                          wheel_separation=0.4, wheel_radius=0.1, max_linear_speed=1.0, max_reverse_speed=0.5,
                          max_angular_speed=1.5, max_linear_acceleration=1.0, max_angular_acceleration=3.0,
                          scanners=(lidar,))


def peer_simulator(segments: np.ndarray) -> Simulator:
    """The simulator of scene (a): the peer robot, its scanner above the body (no self-occlusion), no noise."""
    robot = peer_robot()
    return Simulator(segments, robot, config=SimConfig(scan_noise=False), rig=LidarRig(robot.scanners, None))


def peers_scene():
    """``(segments (N, 4), start poses (G, 3))`` of scene (a): corridor_rooms, seed 0, default size."""
    layout = generate("corridor_rooms", 0)
    return layout.segments, np.array([g.as_array() for g in layout.goals.values()])


def measure_ticks(sim: Simulator, starts: np.ndarray, *, batch: int, ticks: int, threads: int, scene: str,
                  seed: int = 0, warmup: int = 50) -> TickRate:
    """Time ``ticks`` steps of ``batch`` wheelchairs starting at ``starts`` (cycled), numba on ``threads``."""
    poses = starts[np.arange(batch) % len(starts)]
    angles = 2 * np.pi * np.arange(sim.rig.n_channels) / sim.rig.n_channels  # merged channels in base_link
    radius = sim.spec.circumscribed_radius
    before = nb.get_num_threads()
    nb.set_num_threads(threads)
    try:
        obs = sim.reset(poses, seed=seed)
        for _ in range(warmup):  # compile, fill caches, get moving
            obs = sim.step(wander_twist(obs.scan, angles, radius, sim.range_max))
        elapsed, contacts, distance = 0.0, 0, 0.0
        for _ in range(ticks):
            twist = wander_twist(obs.scan, angles, radius, sim.range_max)
            before_poses = obs.poses
            start = time.perf_counter()
            obs = sim.step(twist)
            elapsed += time.perf_counter() - start
            contacts += int(obs.contact.sum())
            distance += float(np.hypot(*(obs.poses[:, :2] - before_poses[:, :2]).T).sum())
    finally:
        nb.set_num_threads(before)
    return TickRate(scene=scene, batch=batch, threads=threads, ticks=ticks * batch, seconds=elapsed,
                    contacts=contacts, distance=distance, dt=sim.config.dt)


def repeated(measure: Callable[[], TickRate], repeats: int) -> dict:
    """Run ``measure`` ``repeats`` times: the median run's fields plus the spread of ticks/s over the runs."""
    runs = sorted((measure() for _ in range(repeats)), key=lambda r: r.ticks_per_second)
    median = runs[len(runs) // 2]
    return asdict(median) | {"ticks_per_second": median.ticks_per_second,
                             "real_time_factor": median.real_time_factor,
                             "ticks_per_second_runs": [r.ticks_per_second for r in runs]}


def bench_sim(*, ticks: int = 2000, batch: int = 64, batch_ticks: int = 200, irsim_steps: int = 300,
              repeats: int = 3, course=None, progress: Callable[[str], None] | None = None) -> dict:
    """Run the whole simulator benchmark; returns a JSON-ready dict (see :func:`format_report`).

    With ``course`` (a course file or a built-in name), scene (c) is ARTA on it: one wheelchair on one core,
    timed alternately with scene (b)'s test course, run for run, so the two rates share the machine's load.
    """
    from lad.evaluate.peers.irsim import irsim_available, measure_irsim_steps_per_second
    from lad.sim.lidar_bench import measure_lidar_rays_per_second

    say = progress or (lambda _msg: None)
    threads = nb.config.NUMBA_NUM_THREADS
    segments, starts = peers_scene()
    say("lidar: exact rays per second (scene a)")
    lidar = measure_lidar_rays_per_second(segments, origins=_spread(starts, 4096), n_beams=720,
                                          range_max=10.0, batch=64)
    peer_sim = peer_simulator(segments)
    rates = []
    say("scene (a): one robot, one core")
    rates.append(repeated(lambda: measure_ticks(peer_sim, starts, batch=1, ticks=ticks, threads=1, scene="a"),
                          repeats))
    say(f"scene (a): {batch} robots, {threads} threads")
    rates.append(repeated(lambda: measure_ticks(peer_sim, starts, batch=batch, ticks=batch_ticks, threads=threads,
                                                scene="a"), repeats))
    test = get_course("test")
    arta = get_spec("arta")
    arta_sim = Simulator(test.segments, arta)
    arta_starts = np.array([g.as_array() for g in test.goals.values()])
    scene_c = None
    if course is None:
        say("scene (b): ARTA, one core")
        rates.append(repeated(lambda: measure_ticks(arta_sim, arta_starts, batch=1, ticks=ticks, threads=1,
                                                    scene="b"), repeats))
    else:
        the_course = course_with_goals(course)
        course_sim = Simulator(the_course.segments, arta)
        course_starts = np.array([g.as_array() for g in the_course.goals.values()])
        runs_b, runs_c, loads = [], [], [_load_average()]
        for k in range(repeats):  # alternating, so both see the same minutes of the shared machine
            say(f"scenes (b) and (c): ARTA, one core, run {k + 1} of {repeats}")
            runs_b.append(measure_ticks(arta_sim, arta_starts, batch=1, ticks=ticks, threads=1, scene="b"))
            runs_c.append(measure_ticks(course_sim, course_starts, batch=1, ticks=ticks, threads=1, scene="c"))
            loads.append(_load_average())
        rates.append(_summary(runs_b))
        rates.append(_summary(runs_c))
        ratios = sorted(c.ticks_per_second / b.ticks_per_second for b, c in zip(runs_b, runs_c, strict=True))
        scene_c = {"course": the_course.name, "source": str(course), "segments": int(len(the_course.segments)),
                   "ratio_runs": ratios, "ratio": ratios[len(ratios) // 2],
                   "load_average": [x for x in loads if x is not None]}
    say(f"scene (b): ARTA x {batch}, {threads} threads")
    rates.append(repeated(lambda: measure_ticks(arta_sim, arta_starts, batch=batch, ticks=batch_ticks,
                                                threads=threads, scene="b"), repeats))
    peer = None
    if irsim_available():
        say("IR-SIM: scene (a)")
        peer = measure_irsim_steps_per_second(segments, starts[0], n_steps=irsim_steps)
    arta_rays = sum(s.n_beams for s in arta.scanners)
    return {
        "machine": {"cpu": cpu_name(), "cores": threads, "python": platform.python_version(),
                    "numpy": np.__version__, "numba": nb.__version__},
        "scene_a": {"segments": int(len(segments)), "beams": 720, "range_max": 10.0, "robot": "disc r=0.3 m"},
        "scene_b": {"course": "test", "segments": int(len(test.segments)), "wheelchair": "arta",
                    "beams": arta_rays, "scanners": len(arta.scanners)},
        "scene_c": scene_c,
        "lidar": asdict(lidar) | {"scans_per_second_single_thread": lidar.scans_per_second_single_thread},
        "ticks": rates,
        "irsim": peer,
        "targets": {"lidar_rays_per_second": 20e6, "scene_a_ticks_per_second_one_core": 20_000,
                    "scene_c_share_of_b": 0.5},
    }


def _summary(runs: list[TickRate]) -> dict:
    """:func:`repeated`'s dict for runs already made."""
    runs = sorted(runs, key=lambda r: r.ticks_per_second)
    median = runs[len(runs) // 2]
    return asdict(median) | {"ticks_per_second": median.ticks_per_second,
                             "real_time_factor": median.real_time_factor,
                             "ticks_per_second_runs": [r.ticks_per_second for r in runs]}


def _spread(starts: np.ndarray, n: int) -> np.ndarray:
    """``n`` scanner poses: the course's goals with every heading (the scanner sits where people drive)."""
    yaws = np.linspace(-math.pi, math.pi, n // len(starts) + 1, endpoint=False)
    poses = np.array([[x, y, yaw] for x, y, _ in starts for yaw in yaws])
    return poses[:n]


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def format_report(result: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(measure, unit, value, target, verdict)`` for a table; tick rates as median (range) of the runs."""
    rows = []
    lidar = result["lidar"]
    target = result["targets"]["lidar_rays_per_second"]
    rows.append(("lidar (a), 1 core", "M rays/s", f"{lidar['rays_per_second_single_thread'] / 1e6:.1f}",
                 f"≥ {target / 1e6:.0f}", met_text(lidar["rays_per_second_single_thread"] >= target)))
    rows.append((f"lidar (a), {lidar['threads']} threads", "M rays/s",
                 f"{lidar['rays_per_second_all_threads'] / 1e6:.1f}", "", ""))
    one_core_a = None
    for r in result["ticks"]:
        cores = "1 core" if r["threads"] == 1 else f"{r['threads']} threads"
        label = f"sim ({r['scene']}), B={r['batch']}, {cores}"
        target_text, verdict = "", ""
        if r["scene"] == "a" and r["batch"] == 1:
            one_core_a = r["ticks_per_second"]
            t = result["targets"]["scene_a_ticks_per_second_one_core"]
            target_text, verdict = f"≥ {t:,}", met_text(r["ticks_per_second"] >= t)
        runs = r["ticks_per_second_runs"]
        spread = f" ({runs[0]:,.0f}–{runs[-1]:,.0f})" if len(runs) > 1 else ""
        rows.append((label, "ticks/s", f"{r['ticks_per_second']:,.0f}{spread}", target_text, verdict))
        rows.append((label, "× real time", f"{r['real_time_factor']:,.0f}", "", ""))
    scene_c = result.get("scene_c")
    if scene_c:
        target = result["targets"]["scene_c_share_of_b"]
        runs = scene_c["ratio_runs"]
        rows.append(("sim (c) ÷ sim (b), B=1, 1 core, run by run", "ratio",
                     f"{scene_c['ratio']:.2f} ({runs[0]:.2f}–{runs[-1]:.2f})", f"≥ {target:.2f}",
                     met_text(scene_c["ratio"] >= target)))
        loads = scene_c["load_average"]
        if loads:
            rows.append(("load average (1 min) while measured", "", f"{min(loads):.1f}–{max(loads):.1f}", "", ""))
    peer = result.get("irsim")
    if peer:
        rows.append((f"IR-SIM {peer['irsim_version']} (a)", "steps/s",
                     f"{peer['steps_per_second']:,.0f}", "", ""))
        if one_core_a:
            rows.append(("lad ÷ IR-SIM (a), 1 core each", "ratio",
                         f"{one_core_a / peer['steps_per_second']:,.0f}×", "", ""))
    else:
        rows.append(("IR-SIM (a)", "", "not installed", "pip install -e '.[bench]'", ""))
    return rows


def _span(rate: dict) -> str:
    runs = rate["ticks_per_second_runs"]
    return f"{runs[0]:,.0f}–{runs[-1]:,.0f}"


def met_text(ok: bool) -> str:
    return "met" if ok else "MISSED"




def course_with_goals(course):
    """The course ``course`` (a built-in name or a file) names, refused in one line when it has no track 1 to
    drive (a bare map: the benchmarks start at its goals)."""
    from lad.core.errors import CourseError

    the_course = get_course(str(course))
    if 1 not in the_course.tracks:
        raise CourseError(str(course), "tracks", sorted(the_course.tracks), "a course with goals and a track 1 "
                          f"(a bare map has none: lad world goals {course} --count 8 --out course.yaml)")
    return the_course


def triad_lap(*, batch: int, lap_time: float = 60.0, seed: int = 0, driver: str = "driver-3",
              course="test") -> Callable[[], tuple[int, float, float, float]]:
    """A function that runs one lap of :func:`measure_triad`'s triad and returns ``(wheelchair-ticks, wall
    seconds, CPU seconds, tick length [s])``; ``course`` is a built-in name or a course file."""
    from lad.agents.help_policy import HelpPolicy
    from lad.triad.loop import Seat, Triad, TriadConfig

    the_course = course_with_goals(course)
    seats = [Seat(driver=driver, assistant="simulated", help_policy=HelpPolicy(kind="always"))] * batch
    triad = Triad(the_course, get_spec("arta"), seats, TriadConfig(max_lap_time=lap_time))
    track = the_course.tracks[1]

    def lap() -> tuple[int, float, float, float]:
        start, cpu_start = time.perf_counter(), time.process_time()
        trace = triad.run_lap(track, seed=seed)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        return int(trace.active.sum()), elapsed, cpu, trace.dt  # wheelchair-ticks of running laps

    return lap


def measure_triad(*, batch: int, threads: int, lap_time: float = 60.0, seed: int = 0, repeats: int = 3,
                  driver: str = "driver-3", course="test") -> dict:
    """Closed-loop ticks per second of the triad: ``batch`` ARTAs with ``driver`` helped by the simulated
    assistant on request (ask-for-help, always), safety on, on ``course``'s track 1, for ``lap_time`` seconds
    of simulated time (the whole loop is timed: sensing, planning, DWA, disability, arbitration, safety,
    dynamics, instructor and the trace); the median of ``repeats`` runs, and every run's rate."""
    return measure_triads([triad_lap(batch=batch, lap_time=lap_time, seed=seed, driver=driver, course=course)],
                          batch=batch, threads=threads, repeats=repeats)[0]


def measure_triads(laps: list[Callable[[], tuple[int, float, float, float]]], *, batch: int, threads: int,
                   repeats: int) -> list[dict]:
    """:func:`measure_triad` for several triads (from :func:`triad_lap`), their timed laps alternating."""
    before = nb.get_num_threads()
    nb.set_num_threads(threads)
    try:
        # Warm up with the measured lap itself: numba compiles, and the planner computes the cost-to-go field
        # of every goal the lap reaches (once per course and goal, then cached), so the timed laps measure the
        # loop's steady state, as in a campaign's hundreds of laps on one course.
        for lap in laps:
            lap()
        results = [([], [], [_load_average()]) for _ in laps]
        dt = 0.1
        for _ in range(repeats):
            for lap, (runs, cpu_runs, loads) in zip(laps, results, strict=True):
                ticks, elapsed, cpu, dt = lap()
                runs.append(ticks / elapsed)
                cpu_runs.append(ticks / cpu)
                loads.append(_load_average())
    finally:
        nb.set_num_threads(before)
    return [_triad_summary(runs, cpu_runs, loads, batch, threads, dt) for runs, cpu_runs, loads in results]


def _triad_summary(runs: list[float], cpu_runs: list[float], loads: list, batch: int, threads: int,
                   dt: float) -> dict:
    in_order = list(runs)
    runs = sorted(runs)
    cpu_runs.sort()
    median = runs[len(runs) // 2]
    # On a shared machine the wall clock also counts the time other processes hold the core; the process's
    # CPU time (all its threads) does not, so its rate moves less with the load (it still feels the shared
    # caches and the other hyperthread).
    return {"batch": batch, "threads": threads, "ticks_per_second": median, "ticks_per_second_runs": runs,
            "real_time_factor": median * dt, "ticks_per_cpu_second": cpu_runs[len(cpu_runs) // 2],
            "ticks_per_cpu_second_runs": cpu_runs, "load_average": [x for x in loads if x is not None],
            "ticks_per_second_runs_in_order": in_order}


def _load_average() -> float | None:
    """The machine's 1-minute load average (None where the platform has none)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return None


def bench_triad(*, batch: int = 64, lap_time: float = 60.0, repeats: int = 5, course=None,
                driver: str = "driver-3", progress: Callable[[str], None] | None = None) -> dict:
    """The closed-loop benchmark (``lad bench triad``): one wheelchair on one core, ``batch`` on all cores,
    each the median of ``repeats`` timed laps. With ``course`` (a course file or a built-in name), one
    wheelchair on one core on it too, its laps alternating with the test course's, and their ratio.
    ``driver`` is every seat's driver: ``"optimal"``, a built-in disability or a disability file."""
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise InputError("bench_triad", "repeats", repeats, "a positive integer")
    say = progress or (lambda _msg: None)
    threads = nb.config.NUMBA_NUM_THREADS
    on_course = None
    if course is None:
        say("triad: one wheelchair, one core")
        single = measure_triad(batch=1, threads=1, lap_time=lap_time, repeats=int(repeats), driver=driver)
    else:
        say(f"triad: one wheelchair, one core, the test course and {course} alternately")
        laps = [triad_lap(batch=1, lap_time=lap_time, driver=driver),
                triad_lap(batch=1, lap_time=lap_time, driver=driver, course=course)]
        single, on_course = measure_triads(laps, batch=1, threads=1, repeats=int(repeats))
        ratios = sorted(c / t for t, c in zip(single["ticks_per_second_runs_in_order"],
                                               on_course["ticks_per_second_runs_in_order"], strict=True))
        from lad.world.catalogue import get_course

        the_course = get_course(str(course))
        on_course |= {"course": the_course.name, "source": str(course), "segments": int(len(the_course.segments)),
                      "ratio_runs": ratios, "ratio": ratios[len(ratios) // 2]}
    say(f"triad: {batch} wheelchairs, {threads} threads")
    many = measure_triad(batch=batch, threads=threads, lap_time=lap_time, repeats=int(repeats), driver=driver)
    return {"machine": {"cpu": cpu_name(), "cores": threads, "python": platform.python_version(),
                        "numpy": np.__version__, "numba": nb.__version__},
            "driver": str(driver), "single": single, "batch": many, "course": on_course,
            "targets": {"single_ticks_per_second": 5000, "batch_speedup": 1.6, "course_share_of_test": 0.5}}


def format_triad_report(result: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(measure, unit, value, target, verdict)``."""
    single, many, targets = result["single"], result["batch"], result["targets"]
    speedup = many["ticks_per_second"] / single["ticks_per_second"]
    rows = [
        ("triad, B=1, 1 core", "ticks/s", f"{single['ticks_per_second']:,.0f} ({_span(single)})",
         f"≥ {targets['single_ticks_per_second']:,}", met_text(single["ticks_per_second"]
                                                                >= targets["single_ticks_per_second"])),
        ("triad, B=1, 1 core", "× real time", f"{single['real_time_factor']:,.0f}", "≥ 500", ""),
        (f"triad, B={many['batch']}, {many['threads']} threads", "ticks/s",
         f"{many['ticks_per_second']:,.0f} ({_span(many)})", "", ""),
        (f"triad, B={many['batch']} ÷ B=1", "ratio", f"{speedup:.2f}×", f"≥ {targets['batch_speedup']}×",
         met_text(speedup >= targets["batch_speedup"])),
    ]
    if "ticks_per_cpu_second" in single:  # results recorded before CPU times were measured lack them
        runs = single["ticks_per_cpu_second_runs"]
        rows.insert(2, ("triad, B=1, 1 core, per CPU second", "ticks/s",
                        f"{single['ticks_per_cpu_second']:,.0f} ({runs[0]:,.0f}–{runs[-1]:,.0f})", "", ""))
        loads = single["load_average"] + many["load_average"]
        on_course = result.get("course")
        if on_course:
            target = result["targets"]["course_share_of_test"]
            runs = on_course["ratio_runs"]
            rows.insert(3, (f"triad on {on_course['course']} ({on_course['segments']:,} segments), B=1, 1 core",
                            "ticks/s", f"{on_course['ticks_per_second']:,.0f} ({_span(on_course)})", "", ""))
            rows.insert(4, (f"triad on {on_course['course']} ÷ on test, run by run", "ratio",
                            f"{on_course['ratio']:.2f} ({runs[0]:.2f}–{runs[-1]:.2f})", f"≥ {target:.2f}",
                            met_text(on_course["ratio"] >= target)))
            cpu_ratio = on_course["ticks_per_cpu_second"] / single["ticks_per_cpu_second"]
            rows.insert(5, (f"triad on {on_course['course']} ÷ on test, per CPU second (medians)", "ratio",
                            f"{cpu_ratio:.2f}", f"≥ {target:.2f}", met_text(cpu_ratio >= target)))
        if loads:
            rows.append(("load average (1 min) while measured", "", f"{min(loads):.1f}–{max(loads):.1f}",
                         "< 1 for a clean number", ""))
    return rows
