"""How much of the driving the remote assistant steers, why not more, and whether its goal is right when it does.

Drives laps with the remote assistant (help always) for each driver, side by side in one batched run, and
records at every tick what the assistant decided: the share its belief allows (``share_of(agreement)``, the
hand-over), its authority (lowered while the driver resists), the share it decided and the share that reached
the chair (``applied``, decided ``latency`` earlier). Per driver, over the laps' active ticks, it prints:

- ``unsure``: the fraction of ticks where the belief allows no share (the likely goals' ways part, or no goal
  is likely enough), ``partial`` and ``sure`` (some share, all of it);
- ``yielded``: ticks where the belief allows a share but the authority is below 0.5 (the driver resisted);
- ``gated``: ticks where belief and authority allow a share but none was decided (the help not yet noticed,
  or the driver's linear opposes its own);
- ``mean applied``: the time-averaged share of the steering that reached the chair, and what bounds it
  (the mean of the belief's share, times the authority);
- where it steers (applied >= 0.3): the fraction of those ticks with the guess = the driver's goal, with the
  guess's way running with the goal's way for the next 3 m (steering down it helps either way), and the mean
  ``|stick - optimal|`` angular of the chair's stick (arbitrated) against the driver's own (executed).

The driver's goal and the optimal command are read by this harness, never by the assistant. Development
courses only:

    PYTHONPATH=src python docs/investigations/remote-assistant/steering_time.py --course validation --track 2 \
        --drivers driver-1,driver-2,driver-3,driver-4,driver-5 --laps 2
"""

from __future__ import annotations

import argparse

import numpy as np

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig
from lad.control.dwa import DriveLimits
from lad.core.kinematics import wrap_angle
from lad.evaluate.metrics import METRICS, lap_metrics
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course

STEERS = 0.3  # [-] an applied share from which the assistant counts as steering (the diagnosis' ``steered``)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="validation")
    parser.add_argument("--track", type=int, default=2)
    parser.add_argument("--drivers", default="driver-2,driver-3,driver-5")
    parser.add_argument("--laps", type=int, default=2, help="laps per driver")
    parser.add_argument("--max-lap-time", type=float, default=900.0, help="[s]")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    course, spec = get_course(args.course), get_spec("arta")
    limits = DriveLimits.from_spec(spec)
    assistant = RemoteAssistant(course, limits, spec, RemoteAssistantConfig())
    drivers = args.drivers.split(",")
    seats = [Seat(driver=d, assistant=assistant, help_policy=HelpPolicy(kind="always"))
             for d in drivers for _ in range(args.laps)]
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=args.max_lap_time, record_scans=False))
    lap = triad.start_lap(tuple(course.tracks[args.track]), seed=args.seed)
    names = ("guess", "agreement", "share", "authority", "applied", "push")
    rows: list[tuple[np.ndarray, ...]] = []
    while not lap.done:
        lap.step()
        rows.append(tuple(np.array(getattr(assistant, name), dtype=np.float64) for name in names))
    trace = lap.trace()
    state = {name: np.stack([r[k] for r in rows]) for k, name in enumerate(names)}  # (T, B) each
    metrics = lap_metrics(trace)
    cfg = assistant.config
    base = cfg.share_of(state["agreement"])  # (T, B) the share its belief allows
    guess_ids = np.where(state["guess"] >= 0, assistant.goal_ids[np.clip(state["guess"].astype(int), 0, None)], 0)

    active = trace.active & (trace.goal > 0)  # (T, B)
    # Does the guess's way run with the driver's goal's way here (the hand-over's test, with the true goal)?
    ticks, seat_rows = np.nonzero(active)
    points = assistant.inference.fields.ahead(trace.pose[ticks, seat_rows, :2], cfg.route_lookahead)  # (N, G, 2)
    heading = np.arctan2(points[..., 1] - trace.pose[ticks, seat_rows, None, 1],
                         points[..., 0] - trace.pose[ticks, seat_rows, None, 0])  # (N, G)
    index = {int(g): k for k, g in enumerate(assistant.goal_ids)}
    true = np.array([index[int(g)] for g in trace.goal[ticks, seat_rows]])
    guessed = np.clip(state["guess"][ticks, seat_rows].astype(int), 0, None)
    rows_n = np.arange(len(ticks))
    same_way = np.zeros(active.shape, dtype=bool)
    apart = np.abs(wrap_angle(heading[rows_n, guessed] - heading[rows_n, true]))  # (N,) [rad]
    same_way[ticks, seat_rows] = apart < cfg.route_tolerance
    errors = {name: np.abs(getattr(trace, name)[..., 1] - trace.intended[..., 1])  # (T, B) angular, joystick units
              for name in ("arbitrated", "executed")}

    print(f"{args.course} track {args.track}, {args.laps} laps per driver, seed {args.seed}, cap {args.max_lap_time} s")
    for k, driver in enumerate(drivers):
        cols = slice(k * args.laps, (k + 1) * args.laps)
        on = active[:, cols]
        b, a, s, p = base[:, cols][on], state["authority"][:, cols][on], state["share"][:, cols][on], \
            state["applied"][:, cols][on]
        steer = state["applied"][:, cols] >= STEERS
        right = (guess_ids[:, cols] == trace.goal[:, cols])
        way = same_way[:, cols]
        def ang(name, cols=cols):
            return errors[name][:, cols]
        where = on & steer
        lap_values = "  ".join(f"{m} {np.nanmean(metrics[m][cols]):.3g}" for m in METRICS)
        print(f"\n{driver}: {lap_values}")
        print(f"  ticks {on.sum()}: unsure {np.mean(b == 0):.3f}  partial {np.mean((b > 0) & (b < 1)):.3f}  "
              f"sure {np.mean(b == 1):.3f}  yielded {np.mean((b > 0) & (a < 0.5)):.3f}  "
              f"gated {np.mean((b * a > 0) & (s == 0)):.3f}")
        print(f"  mean share: belief {b.mean():.3f}  x authority {np.mean(b * a):.3f}  decided {s.mean():.3f}  "
              f"applied {p.mean():.3f}  (mean authority {a.mean():.3f})")
        print(f"  steers (applied >= {STEERS}) {np.mean(p >= STEERS):.3f} of the ticks; there: guess right "
              f"{np.mean(right[where]):.3f}, same way as the goal {np.mean(way[where]):.3f}, wrong way "
              f"{np.mean(~way[where]):.3f}; |angular - optimal| chair {ang('arbitrated')[where].mean():.3f} "
              f"driver {ang('executed')[where].mean():.3f}")
        print(f"  all ticks: guess right {np.mean(right[on]):.3f}, same way {np.mean(way[on]):.3f}; "
              f"|angular - optimal| chair {ang('arbitrated')[on].mean():.3f} driver {ang('executed')[on].mean():.3f}")
        yielded = on & (base[:, cols] > 0) & (state["authority"][:, cols] < 0.5)
        print(f"  where yielded: guess right {np.mean(right[yielded]):.3f}, same way {np.mean(way[yielded]):.3f}; "
              f"|push| {np.abs(state['push'][:, cols][yielded]).mean():.3f}")
        # What the push would be if its own stick were the optimal one: the driver's hand alone, averaged as the
        # push is (resist_window); how often that alone passes resist_threshold.
        hand = trace.executed[:, cols, 1] - trace.intended[:, cols, 1]  # (T, laps)
        smooth, alpha = np.zeros(hand.shape[1]), cfg.dt / cfg.resist_window
        beyond = np.zeros(hand.shape, dtype=bool)
        for t in range(len(hand)):
            smooth += alpha * (hand[t] - smooth)
            beyond[t] = np.abs(smooth) > cfg.resist_threshold
        print(f"  the hand's own averaged push (executed - optimal) beyond resist_threshold: {np.mean(beyond[on]):.3f} "
              f"of the ticks")
        unsure = on & (base[:, cols] == 0)
        print(f"  where unsure: guess right {np.mean(right[unsure]):.3f}, same way {np.mean(way[unsure]):.3f}, "
              f"driver's |angular - optimal| {ang('executed')[unsure].mean():.3f}")


if __name__ == "__main__":
    main()
