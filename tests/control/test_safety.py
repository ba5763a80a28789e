"""The safety layer: open space untouched, stops before walls, keeps the direction, bends around obstacles,
remembers blind spots, and — with the real simulator in the loop — never lets the wheelchair touch anything."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from lad.control.safety import SafetyAction, SafetyConfig, SafetyFilter, SafetyMode
from lad.control.safety_kernels import _outline_distance
from lad.control.safety_memory import CAPACITY, remember_one
from lad.core.errors import ConfigError, InputError
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.sim.collision import footprint_hits_batch, min_distance
from lad.sim.lidar import LidarRig
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec_yaml import get_spec

ARTA = get_spec("arta")
ARTY = get_spec("arty")
SAFETY = SafetyFilter.from_wheelchair(ARTA)
RIG = LidarRig.from_wheelchair(ARTA)
ANGLES = np.arange(720) * (2 * math.pi / 720)
ROOM = polygon_segments(rectangle(-8, -8, 8, 8)[::-1])  # walls around free space
FRONT, BACK, HALF_WIDTH = 0.8, -0.3, 0.34  # [m] ARTA's footprint


def scan_at(segments, pose, rig=RIG):
    """Noise-free merged scan (1, 720) of a wheelchair at ``pose``."""
    return rig.scan(segments, np.asarray(pose, dtype=np.float64)[None])


def post(x, y, size=0.04):
    return solid_outline(rectangle(x - size / 2, y - size / 2, x + size / 2, y + size / 2))


def drive(segments, start, commands, *, spec=ARTA, config=None, memory=True, noise=True, seed=0):
    """Closed loop: twist commands ``(T, B, 2)`` [m/s, rad/s] through the safety layer into the simulator.

    Returns per tick the poses (T, B, 3), velocities (T, B, 2), contact flags (T, B) and debriefs.
    """
    sim = Simulator(segments, spec, config=SimConfig(scan_noise=noise))
    safety = SafetyFilter.from_wheelchair(spec, config)
    obs = sim.reset(np.asarray(start, dtype=np.float64).reshape(-1, 3), seed=seed)
    state = None
    poses, velocities, contacts, debriefs = [], [], [], []
    for command in commands:
        safe, debrief = safety.filter(command, obs.scan, obs.odometry,
                                      odom_poses=obs.poses if memory else None, memory=state)
        state = debrief.memory
        obs = sim.step(safe)
        poses.append(obs.poses)
        velocities.append(obs.odometry)
        contacts.append(obs.contact)
        debriefs.append(debrief)
        assert not footprint_hits_batch(spec.footprint, obs.poses, sim.segments).any(), "penetration"
    return np.array(poses), np.array(velocities), np.array(contacts), debriefs


# -- open space, invalid readings -------------------------------------------------------------------------

commands_within_limits = st.tuples(st.floats(-ARTA.max_reverse_speed, ARTA.max_linear_speed),
                                   st.floats(-ARTA.max_angular_speed, ARTA.max_angular_speed))


@settings(max_examples=80, deadline=None)
@given(command=commands_within_limits, velocity=commands_within_limits)
def test_open_space_leaves_every_command_unchanged(command, velocity):
    for scan in (scan_at(ROOM, [0.0, 0.0, 0.3]), np.full((1, 720), np.inf), np.full((1, 720), np.nan)):
        out, debrief = SAFETY.filter([command], scan, [velocity])
        np.testing.assert_array_equal(out, [command])
        assert debrief.action[0] == SafetyAction.NONE
        np.testing.assert_array_equal(debrief.scale, [[1.0, 1.0]])


def test_invalid_readings_are_ignored_and_no_return_is_free():
    wall = np.vstack([ROOM, solid_outline(rectangle(1.5, -2, 1.7, 2))])
    scan = scan_at(wall, [0.0, 0.0, 0.0])
    reference, debrief = SAFETY.filter([[1.0, 0.0]], scan, [[0.5, 0.0]])
    assert 0 < reference[0, 0] < 1.0
    assert debrief.free_distance[0] == pytest.approx(0.7, abs=3e-3)  # hits sit at their channel's angle
    holes = scan.copy()
    holes[0, 1::2] = np.nan  # every other channel invalid: the rest still shows the wall
    np.testing.assert_allclose(SAFETY.filter([[1.0, 0.0]], holes, [[0.5, 0.0]])[0], reference, atol=0.02)
    blank = np.where(np.isfinite(scan), np.nan, scan)
    np.testing.assert_array_equal(SAFETY.filter([[1.0, 0.0]], blank, [[0.5, 0.0]])[0], [[1.0, 0.0]])


def test_debrief_reports_the_nearest_reading_and_the_free_distance():
    scan = np.full((1, 720), np.inf)
    scan[0, 0] = 1.3  # straight ahead, 0.5 m beyond the front edge
    scan[0, 180] = 0.5  # 90° left, 0.16 m beside the side
    out, debrief = SAFETY.filter([[0.8, 0.0]], scan, [[0.0, 0.0]])
    assert debrief.nearest[0] == pytest.approx(0.5 - HALF_WIDTH)
    assert debrief.free_distance[0] == pytest.approx(1.3 - FRONT)
    cfg, room, a = SAFETY.config, 0.5 - SAFETY.config.stop_distance, ARTA.max_linear_acceleration
    ramp = ARTA.max_linear_speed * room / (cfg.slow_down_distance - cfg.stop_distance)
    braking = a * (-cfg.control_period + math.sqrt(cfg.control_period ** 2 + 2 * room / a))  # v T + v²/2a = room
    assert out[0, 0] == pytest.approx(min(ramp, braking))
    assert debrief.action[0] == SafetyAction.LINEAR_LIMITED
    assert debrief.scale[0, 0] == pytest.approx(out[0, 0] / 0.8)


@settings(max_examples=60, deadline=None)
@given(ranges=arrays(np.float64, 720, elements=st.one_of(st.floats(0.0, 6.0), st.just(np.inf), st.just(np.nan))),
       near=st.floats(0.0, 1.5), channel=st.integers(0, 719), spec=st.sampled_from([ARTA, ARTY]))
def test_the_nearest_reading_is_the_minimum_over_every_reading(ranges, near, channel, spec):
    safety = SafetyFilter.from_wheelchair(spec)
    scan = ranges.copy()
    scan[channel] = near  # one reading that may be far nearer than the rest, between the search's seeds
    _, debrief = safety.filter([[0.5, 0.2]], scan[None], [[0.0, 0.0]])
    points = scan[np.isfinite(scan), None] * safety.trig.T[np.isfinite(scan)]  # (N, 2) in base_link
    expected = min((_outline_distance(x, y, safety.edges) for x, y in points), default=np.inf)
    assert debrief.nearest[0] == expected  # the pruned search finds the same minimum, bit for bit


# -- stopping ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("speed", "wall_x", "gap_of"), [
    (1.0, 3.0, lambda p: 3.0 - (p[0] + FRONT)),  # forwards, full speed
    (-1.0, -3.0, lambda p: (p[0] + BACK) - (-3.0)),  # reversing
])
def test_slows_down_and_stops_before_a_wall(speed, wall_x, gap_of):
    wall = np.vstack([ROOM, solid_outline(rectangle(wall_x, -3, wall_x + math.copysign(0.2, wall_x), 3))])
    commands = np.tile([[speed, 0.0]], (120, 1, 1))
    poses, velocities, contacts, _ = drive(wall, [0.0, 0.0, 0.0], commands)
    assert not contacts.any()
    gaps = np.array([gap_of(p[0]) for p in poses])
    v = velocities[:, 0, 0]
    limit = ARTA.max_linear_speed if speed > 0 else ARTA.max_reverse_speed
    assert np.max(np.abs(v)) == pytest.approx(limit, abs=1e-6)  # full speed while the way is clear
    assert np.all(np.diff(gaps) <= 1e-3), "the wheelchair never backs off: it approaches and stops"
    assert abs(v[-1]) < 1e-3, "stopped"
    stop = SAFETY.config.stop_distance
    assert stop - 0.03 <= gaps[-1] <= stop + 0.05
    assert np.all(np.sign(v[np.abs(v) > 1e-9]) == np.sign(speed)), "never driven the other way"


def test_a_wheelchair_already_too_fast_brakes_at_once_and_still_does_not_touch():
    """At full speed 0.72 m before a wall (braking takes 0.625 m): too late for the stop distance, in time
    for the margin."""
    wall = np.vstack([ROOM, solid_outline(rectangle(FRONT + 0.72, -3, FRONT + 0.92, 3))])
    sim = Simulator(wall, ARTA, config=SimConfig(scan_noise=False))
    obs = sim.reset([[0.0, 0.0, 0.0]], velocities=[[1.0, 0.0]], seed=0)
    for tick in range(30):
        out, debrief = SAFETY.filter([[1.0, 0.0]], obs.scan, obs.odometry)
        if tick == 0:
            assert out[0, 0] < 0.9 and not debrief.action[0] & SafetyAction.UNAVOIDABLE
        obs = sim.step(out)
        assert not obs.contact.any()
    gap = FRONT + 0.72 - (obs.poses[0, 0] + FRONT)
    assert obs.odometry[0, 0] == 0.0 and SAFETY.config.footprint_margin < gap < SAFETY.config.stop_distance


# -- direction --------------------------------------------------------------------------------------------

scans = arrays(np.float64, (1, 720), elements=st.one_of(st.floats(0.3, 5.0), st.just(np.inf), st.just(np.nan)))


@settings(max_examples=150, deadline=None)
@given(scan=scans, command=commands_within_limits, velocity=commands_within_limits)
def test_collision_avoidance_never_reverses_an_axis(scan, command, velocity):
    out, debrief = SAFETY.filter([command], scan, [velocity])
    for axis in range(2):
        assert np.sign(out[0, axis]) in (np.sign(command[axis]), 0.0)
        assert abs(out[0, axis]) <= abs(command[axis]) + 1e-12
    assert not debrief.action[0] & SafetyAction.BENT


def test_rotation_in_place_stops_before_the_corner_swings_into_a_post():
    scene = np.vstack([ROOM, post(0.7, 0.46)])  # beside the front-left corner: 9° of left turn away
    poses, velocities, contacts, debriefs = drive(scene, [0.0, 0.0, 0.0], np.tile([[0.0, 1.0]], (40, 1, 1)))
    assert not contacts.any()
    assert any(d.action[0] & SafetyAction.ANGULAR_LIMITED for d in debriefs)
    assert velocities[-1, 0, 1] == 0.0 and 0.03 < poses[-1, 0, 2] < math.radians(9.4)
    assert min_distance(ARTA.footprint, poses[-1, 0], scene) > 0.0
    assert np.all(velocities[:, 0, 1] >= 0.0)  # it slows the turn, never turns back
    # Turning right swings the corner away: never limited, full angular speed.
    poses, velocities, contacts, debriefs = drive(scene, [0.0, 0.0, 0.0], np.tile([[0.0, -1.0]], (30, 1, 1)))
    assert not any(d.action[0] for d in debriefs) and velocities[:, 0, 1].min() == -ARTA.max_angular_speed


# -- obstacle avoidance -----------------------------------------------------------------------------------

@pytest.mark.parametrize(("side", "speed"), [(1, 0.8), (-1, 0.8), (1, -0.4), (-1, -0.4)])
def test_obstacle_avoidance_turns_away_from_a_wall_on_one_side(side, speed):
    oa = SafetyFilter.from_wheelchair(ARTA, SafetyConfig(mode="obstacle_avoidance"))
    x = 0.9 if speed > 0 else -0.9
    wall = np.vstack([ROOM, solid_outline(rectangle(x - 0.6, side * 0.55, x + 0.6, side * 0.75))])
    scan = scan_at(wall, [0.0, 0.0, 0.0])
    out, debrief = oa.filter([[speed, 0.0]], scan, [[speed, 0.0]])
    # Forwards, turn away from the wall's side; reversing, the rear swings away when turning towards it.
    assert np.sign(out[0, 1]) == -side * np.sign(speed)
    assert debrief.action[0] & SafetyAction.BENT
    ca, _ = SAFETY.filter([[speed, 0.0]], scan, [[speed, 0.0]])
    assert ca[0, 1] == 0.0  # collision avoidance never turns


# -- blind spots ------------------------------------------------------------------------------------------

def test_memory_covers_a_post_that_slid_into_the_blind_spot_beside_the_rear():
    """Driving past a post 7 cm beside the chair, then turning away from it: the tail swings into the post,
    which no scanner sees any more (ARTA is blind just beside its rear half). Only the memory knows it is there."""
    scene = np.vstack([ROOM, post(1.5, -(HALF_WIDTH + 0.07 + 0.02))])
    commands = np.concatenate([np.tile([[0.3, 0.0]], (50, 1, 1)), np.tile([[0.0, 1.0]], (30, 1, 1))])
    poses, _, contacts, _ = drive(scene, [0.0, 0.0, 0.0], commands, memory=True)
    assert abs(poses[49, 0, 0] - 1.5) < 0.2  # the post is beside the drive axle when the turn starts
    assert not contacts.any()
    _, _, contacts, _ = drive(scene, [0.0, 0.0, 0.0], commands, memory=False)
    assert contacts.any(), "without the memory the blind spot hides the post (why the memory exists)"


def test_memory_forgets_readings_the_scanners_see_again():
    scan = np.full((1, 720), np.inf)
    scan[0, 0] = 1.1  # visible, ahead, 0.3 m before the front edge: one tick from the blind strip
    start = np.zeros((1, 3))
    _, debrief = SAFETY.filter([[0.0, 0.0]], scan, [[0.0, 0.0]], odom_poses=start)
    memory = debrief.memory
    assert memory.counts[0] == 1
    _, debrief = SAFETY.filter([[0.0, 0.0]], np.full((1, 720), np.inf), [[0.0, 0.0]], odom_poses=start,
                               memory=memory)
    assert debrief.memory.counts[0] == 0, "still visible and not seen: gone"
    moved = np.array([[0.2, 0.0, 0.0]])  # now 0.1 m before the front edge, in the front blind strip
    _, debrief = SAFETY.filter([[0.0, 0.0]], np.full((1, 720), np.inf), [[0.0, 0.0]], odom_poses=moved,
                               memory=memory)
    remembered = debrief.memory.points[0, :debrief.memory.counts[0]]  # odometry frame, on a 1 cm grid
    np.testing.assert_allclose(remembered[0], [1.105, 0.005], atol=1e-12)
    # ... with the shadow behind it, as seen from the scanner that saw it, while that stays out of sight.
    assert len(remembered) > 1 and (remembered[1:, 0] > 1.1).all()
    assert debrief.nearest[0] == pytest.approx(0.1, abs=0.01)


@settings(max_examples=60, deadline=None)
@given(ranges=arrays(np.float64, 720, elements=st.one_of(st.floats(0.0, 2.0), st.just(np.inf), st.just(np.nan))),
       pose=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi)), far=st.booleans())
def test_remembered_readings_are_those_in_a_window_and_next_to_a_blind_spot(ranges, pose, far):
    scan = np.where(np.arange(720) % 7 == 0, ranges, np.inf) if far else ranges  # few readings, or many
    pose = np.array(pose)
    recalled = np.array([[0.25, -0.5], [1.0, 2.0]])  # kept first, as they are
    out = np.full((CAPACITY, 2), np.nan)
    count = remember_one(scan, SAFETY.trig, SAFETY.windows, recalled, 2, pose, SAFETY.blind.mask,
                         SAFETY.blind.radius, out)
    # The formulation without the kernel: readings in their channel's window whose cell is blind or next to one.
    blind = SAFETY.blind
    g = blind.mask.shape[0]
    kept = (SAFETY.windows[0] <= scan) & (scan <= SAFETY.windows[1])
    base = scan[kept, None] * SAFETY.trig.T[kept]  # (N, 2) base_link
    cells = np.floor((base + blind.radius) * (g / (2.0 * blind.radius))).astype(int)
    inside = ((cells >= 0) & (cells < g)).all(axis=1)
    zone = np.where(inside, blind.mask[np.clip(cells[:, 0], 0, g - 1), np.clip(cells[:, 1], 0, g - 1)], 0)
    base = base[(zone == 1) | (zone == 3)]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    odom = np.stack([pose[0] + c * base[:, 0] - s * base[:, 1], pose[1] + s * base[:, 0] + c * base[:, 1]], axis=1)
    assert count == 2 + len(odom)
    np.testing.assert_array_equal(out[:2], recalled)
    np.testing.assert_allclose(out[2:count], odom, atol=1e-12)


def test_memory_does_not_pile_up_when_going_back_and_forth_along_a_wall():
    scene = np.vstack([ROOM, solid_outline(rectangle(-3, -HALF_WIDTH - 0.26, 3, -HALF_WIDTH - 0.06))])
    spell = np.concatenate([np.tile([[0.4, 0.0]], (15, 1, 1)), np.tile([[-0.4, 0.3]], (8, 1, 1)),
                            np.tile([[-0.4, 0.0]], (15, 1, 1)), np.tile([[0.4, -0.3]], (8, 1, 1))])
    _, _, contacts, debriefs = drive(scene, [0.0, 0.0, 0.0], np.concatenate([spell] * 6))
    assert not contacts.any()
    remembered = np.array([d.memory.live_from[0] for d in debriefs])
    assert remembered.max() > 0 and remembered[-50:].max() <= 1.5 * remembered[:50].max() + 100
    assert not any(d.action[0] & SafetyAction.MEMORY_FULL for d in debriefs)


# -- the property: with the simulator in the loop, no contact -----------------------------------------------

obstacles = st.lists(st.tuples(st.floats(-3.5, 3.5), st.floats(-3.5, 3.5),  # centre [m]
                               st.sampled_from(["post", "box", "wall"]), st.floats(0, 1), st.booleans()),
                     min_size=2, max_size=9)


def build_scene(items):
    segments = [polygon_segments(rectangle(-4, -4, 4, 4)[::-1])]
    for cx, cy, kind, size, vertical in items:
        w, h = {"post": (0.03 + 0.15 * size,) * 2, "box": (0.2 + 1.2 * size, 1.4 - 1.2 * size),
                "wall": (1.5 + 2.5 * size, 0.1)}[kind]
        w, h = (h, w) if vertical else (w, h)
        segments.append(solid_outline(rectangle(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)))
    return np.vstack(segments)


def free_starts(rng, spec, segments, n, clearance):
    """Start poses with ``clearance`` [m] around the footprint: nothing hides in a blind spot at the start."""
    starts = []
    for _ in range(4000):
        pose = np.array([*rng.uniform(-3.5, 3.5, 2), rng.uniform(-math.pi, math.pi)])
        if not footprint_hits_batch(spec.footprint, pose[None], segments)[0] \
                and min_distance(spec.footprint, pose, segments) >= clearance:
            starts.append(pose)
            if len(starts) == n:
                break
    return np.array(starts).reshape(-1, 3)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(items=obstacles, seed=st.integers(0, 2**32 - 1), spec=st.sampled_from([ARTA, ARTY]),
       mode=st.sampled_from([SafetyMode.COLLISION_AVOIDANCE, SafetyMode.OBSTACLE_AVOIDANCE]))
def test_random_commands_never_bring_the_footprint_into_contact(items, seed, spec, mode):
    """Random joystick commands held for random spells, 8 wheelchairs, 25 s, range noise on: the contact flag
    is never raised (the footprint never even touches). Starts leave 0.3 m around the footprint, since an
    obstacle already inside a blind spot at the start is invisible to any filter that senses."""
    rng = np.random.default_rng(seed)
    segments = build_scene(items)
    starts = free_starts(rng, spec, segments, 8, clearance=0.3)
    joystick = np.empty((250, len(starts), 2))
    current = rng.uniform(-1, 1, (len(starts), 2))
    for t in range(len(joystick)):
        change = rng.random(len(starts)) < 0.15
        current[change] = rng.uniform(-1, 1, (int(change.sum()), 2))
        joystick[t] = current
    twists = spec.joystick_to_twist(joystick.reshape(-1, 2)).reshape(joystick.shape)
    poses, _, contacts, debriefs = drive(segments, starts, twists, spec=spec, config=SafetyConfig(mode=mode),
                                         seed=seed)
    assert not contacts.any(), f"contact at ticks {np.argwhere(contacts)[:5].tolist()}"
    travelled = np.hypot(*np.diff(poses[:, :, :2], axis=0).transpose(2, 0, 1)).sum(axis=0)  # (B,) [m]
    assert travelled.mean() > 0.5, "the wheelchairs did move: the property is not met by standing still"


# -- batches, purity, bad input ---------------------------------------------------------------------------

def test_a_large_batch_on_threads_equals_one_wheelchair_at_a_time():
    rng = np.random.default_rng(3)
    scene = np.vstack([ROOM, solid_outline(rectangle(0.9, -0.5, 1.3, 0.4)), post(-0.7, 0.3)])
    poses = np.column_stack([rng.uniform(-0.3, 0.3, (64, 2)), rng.uniform(-math.pi, math.pi, 64)])
    scans_ = RIG.scan(scene, poses)
    commands = rng.uniform(-1, 1, (64, 2))
    velocities = rng.uniform(-0.5, 0.5, (64, 2))
    before = (scans_.copy(), commands.copy(), velocities.copy())
    batch, debrief = SAFETY.filter(commands, scans_, velocities, odom_poses=poses)
    for array, original in zip((scans_, commands, velocities), before, strict=True):
        np.testing.assert_array_equal(array, original)  # pure
    for b in range(0, 64, 7):
        one, single = SAFETY.filter(commands[b:b + 1], scans_[b:b + 1], velocities[b:b + 1], odom_poses=poses[b:b + 1])
        np.testing.assert_array_equal(one[0], batch[b])
        assert single.action[0] == debrief.action[b] and single.nearest[0] == debrief.nearest[b]
    assert (debrief.action != 0).any()


def test_filter_with_memory_keeps_its_own_poses_and_checks_finiteness_and_shapes():
    rng = np.random.default_rng(5)
    scene = np.vstack([ROOM, solid_outline(rectangle(0.9, -0.5, 1.3, 0.4)), post(-0.7, 0.3)])
    poses = np.column_stack([rng.uniform(-0.3, 0.3, (3, 2)), rng.uniform(-math.pi, math.pi, 3)])
    memory = None
    for _ in range(4):
        scans_ = RIG.scan(scene, poses)
        commands, velocities = rng.uniform(-1, 1, (3, 2)), rng.uniform(-0.5, 0.5, (3, 2))
        out, debrief = SAFETY.filter(commands, scans_, velocities, odom_poses=poses, memory=memory)
        assert debrief.memory.poses is not poses  # a copy: the caller's array may change
        np.testing.assert_array_equal(debrief.memory.poses, poses)
        memory = debrief.memory
        poses = poses + rng.uniform(-0.02, 0.02, poses.shape)
    with pytest.raises(InputError, match="odom_poses"):
        SAFETY.filter(commands, scans_, velocities, odom_poses=np.full((3, 3), np.nan), memory=memory)
    for bad, field in (({"scans": scans_[:, :100]}, "scans"), ({"velocities": velocities[:2]}, "velocities"),
                       ({"odom_poses": poses[:, :2].copy()}, "odom_poses"),
                       ({"memory": SAFETY.empty_memory(poses[:2])}, "memory")):
        args = {"commands": commands, "scans": scans_, "velocities": velocities, "odom_poses": poses,
                "memory": memory} | bad
        with pytest.raises(InputError, match=field):  # refused, not read out of bounds
            SAFETY.filter(**args)


def test_off_passes_commands_through():
    off = SafetyFilter.from_wheelchair(ARTA, SafetyConfig(mode="off"))
    scan = np.full((1, 720), 0.9)  # something 0.1 m in front of the footprint all around
    out, debrief = off.filter([[2.0, -3.0]], scan, [[1.0, 0.0]])
    np.testing.assert_array_equal(out, [[2.0, -3.0]])
    assert debrief.nearest[0] == pytest.approx(0.9 - math.hypot(FRONT, HALF_WIDTH), abs=1e-5)  # front corners


@pytest.mark.parametrize("call", [
    lambda: SAFETY.filter([[0.5, 0.0]], np.full((1, 360), np.inf), [[0.0, 0.0]]),
    lambda: SAFETY.filter([[0.5, 0.0], [0.1, 0.1]], np.full((1, 720), np.inf), [[0.0, 0.0]]),
    lambda: SAFETY.filter([[np.nan, 0.0]], np.full((1, 720), np.inf), [[0.0, 0.0]]),
    lambda: SAFETY.filter([[0.5, 0.0]], np.full((1, 720), np.inf), [[0.0, np.inf]]),
    lambda: SAFETY.filter([[0.5, 0.0]], np.full((1, 720), np.inf), [[0.0, 0.0]], odom_poses=[[0.0, np.nan, 0.0]]),
    lambda: SafetyFilter(ARTA.footprint, ANGLES, ARTA.limits).filter(
        [[0.5, 0.0]], np.full((1, 720), np.inf), [[0.0, 0.0]], odom_poses=[[0.0, 0.0, 0.0]]),  # no scanners
    lambda: SafetyFilter([[0.0, 0.0], [1.0, 0.0]], ANGLES, ARTA.limits),
    lambda: SafetyFilter(ARTA.footprint + [2.0, 0.0], ANGLES, ARTA.limits),  # origin outside
    lambda: SafetyFilter(ARTA.footprint, ANGLES, [1.0, 0.5, 1.0]),
])
def test_bad_input_raises_an_input_error(call):
    with pytest.raises(InputError):
        call()


@pytest.mark.parametrize(("kwargs", "quoted"), [
    ({"mode": "brake"}, "'brake'"),
    ({"stop_distance": -0.1}, "-0.1"),
    ({"stop_distance": 0.5, "slow_down_distance": 0.4}, "0.4"),
    ({"footprint_margin": float("nan")}, "nan"),
    ({"control_period": 0.0}, "0.0"),
    ({"linear_deceleration": -1.0}, "-1.0"),
    ({"avoidance_gain": True}, "True"),
])
def test_config_rejects_bad_values_and_quotes_them(kwargs, quoted):
    with pytest.raises(ConfigError, match=quoted):
        SafetyConfig(**kwargs)
