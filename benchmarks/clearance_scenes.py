"""Obstacle scenes the default strategy-2 run collides with, and the ``clearance`` criterion in them.

For each arm (Panda, UR5, xArm7 on their preset circle, strategy 2 with its default criterion,
rest_posture), the default run is simulated and the paths of points along the arm are read from
its log: the joint origins and the midpoints between successive ones, the tool's own body left
out (the last joint's: a position task can only turn it about the tool, and an obstacle in its way
is in the path's way). A sphere is placed beside each point where the point is farthest along
each world axis. A scene is kept where the default run's clearance falls within 5 mm of the
sphere or into it while the start is at least 3 cm clear, the tool's body stays 5 cm away, and the
self-motion can move the nearest link off the sphere: |Nᵀ∇d| ≥ 0.05 m/rad at the default run's
closest approach (below that the path itself drives the link there, and no criterion of the
redundant joints can keep it off); the deepest scenes first, a few per arm, 15 cm apart.

Each scene is then run with ``rest_posture+clearance`` (or with the tables given), and the
clearance of every logged posture of both runs is computed again, independently of nnac's
collision model: coal's ``pin.computeDistances`` on the URDF's own collision geometry (meshes as
meshes, not their hulls; the base left out). Printed as a markdown table: the clearance of both
runs, the RMS of the tool error over the last 5 s, the status, the largest λ·dt of the loop along
each run (its gains are derived at the start), and the cost of a control step
(``ClosedLoop.step`` along each run's states, the two runs' steps alternated; thread CPU time: p50,
p99) with rest_posture alone and with the clearance.

    python benchmarks/clearance_scenes.py [--arms panda ur5 xarm7] [--per-arm 3] [--radius 0.05]
        [--clearance '{"safety": 0.15, "weight": 2}'] [--rest '{"weight": 0.2}'] [--random SEED]

``--random SEED`` places the spheres at random on the default run instead (:func:`random_scenes`:
no leverage filter, the radius drawn), scenes the picker above would not choose.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import coal
import numpy as np
import pinocchio as pin

import nnac
from nnac.control.stability import loop_stiffness
from nnac.model.collision import CollisionModel, clearances, posture_data
from nnac.model.collision_geometry import CAPSULE_SHARE
from nnac.model.obstacles import Obstacle
from nnac.model.pinocchio_model import build_geometry
from nnac.model.reach import reach
from nnac.sim.closest_approach import closest_approach

#: The default run's clearance a scene must reach [m] (the arm passes through the sphere, or within
#: 5 mm of it), the start's clearance it must keep [m], and the tool body's distance [m].
PASSES = 0.005
START_CLEAR = 0.03
TOOL_CLEAR = 0.05
#: The least |Nᵀ∇d| [m/rad] at the default run's closest approach: below it the self-motion can
#: hardly move the nearest link off the sphere (the path itself drives the link there).
LEVERAGE = 0.05
#: How far beside a point the sphere's surface is placed [m] (beyond the point's farthest place).
OFFSETS = (0.06, 0.08, 0.10, 0.12, 0.15)
#: Scenes of one arm are at least this far apart [m].
APART = 0.15
#: ``--random``: the radii drawn [m], and how many placements are tried per arm at most.
RANDOM_RADII = (0.03, 0.05, 0.08)
RANDOM_TRIES = 2000
#: What the criterion run must show.
REQUIRED_CLEARANCE = 0.02
REQUIRED_RMS = 5e-3


def scenario(arm: str, criterion: str, obstacles=()):
    """The arm's preset scenario, strategy 2 with ``criterion``, among ``obstacles``."""
    base = nnac.scenario_for(arm)
    strategy = {**base.strategy, "kind": "augmented", "criterion": criterion}
    return replace(base, strategy=strategy, obstacles=tuple(obstacles))


def arm_points(robot, qs: np.ndarray) -> dict[str, np.ndarray]:
    """World paths (N, 3) of the joint origins after the first and the midpoints between them,
    the last joint's (the tool's body) left out."""
    model = robot.task_kinematics.model
    data = model.createData()
    joints = range(2, model.njoints - 1)
    paths = {f"joint {j}": np.empty((len(qs), 3)) for j in joints}
    for j in joints:
        if j + 1 < model.njoints - 1:
            paths[f"joints {j}-{j + 1}"] = np.empty((len(qs), 3))
    for k, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        for j in joints:
            paths[f"joint {j}"][k] = data.oMi[j].translation
            if f"joints {j}-{j + 1}" in paths:
                middle = 0.5 * (data.oMi[j].translation + data.oMi[j + 1].translation)
                paths[f"joints {j}-{j + 1}"][k] = middle
    return paths


def tool_body_clearance(robot, obstacle, qs: np.ndarray, model: CollisionModel) -> float:
    """The least distance [m] between the last joint's shapes (the tool's body) and ``obstacle``
    (``model`` the collision model of both); +inf where the last joint carries no shape."""
    last = model.model.njoints - 1
    pairs = np.array(
        [p for p in model.obstacle_pairs if model.joints[model.pair_shapes[p][0]] == last],
        dtype=np.int64,
    )
    if not pairs.size:
        return np.inf
    collision, data = model.data(), model.model.createData()
    return min(model.nearest(posture_data(robot, q, data), collision, pairs).distance for q in qs)


def leverage(robot, obstacle, qs: np.ndarray, along: np.ndarray, model: CollisionModel) -> float:
    """|Nᵀ∇d| [m/rad] at the default run's closest approach (``along`` its clearances at ``qs``,
    ``model`` the collision model of the arm and ``obstacle``): how fast the self-motion can move
    the nearest link away from ``obstacle`` (:mod:`nnac.sim.closest_approach`)."""
    return closest_approach(robot, (obstacle,), qs, along, np.zeros(len(qs)), model=model).leverage


def find_scenes(arm: str, robot, qs: np.ndarray, radius: float, count: int):
    """Up to ``count`` spheres of ``radius`` the default run (postures ``qs``) passes through or
    near, and how many candidates each filter left out (see the module docstring)."""
    candidates = []
    for name, path in arm_points(robot, qs).items():
        for axis in range(3):
            for sign in (1.0, -1.0):
                k = int(np.argmax(sign * path[:, axis]))
                unit = np.zeros(3)
                unit[axis] = sign
                for offset in OFFSETS:
                    centre = path[k] + (offset + radius) * unit
                    obstacle = Obstacle("sphere", tuple(float(c) for c in np.round(centre, 3)),
                                        radius=radius, name="obstacle 1")  # fmt: skip
                    along = clearances(robot, (obstacle,), qs)
                    if along[0] >= START_CLEAR and along.min() <= PASSES:
                        where = f"{'+-'[sign < 0]}{'xyz'[axis]} of {name}"
                        candidates.append((along.min(), where, obstacle, along))
    chosen: list[dict] = []
    left_out = {"tool body": 0, "leverage": 0}
    for depth, where, obstacle, along in sorted(candidates, key=lambda c: c[0]):
        centre = np.array(obstacle.center)
        if any(np.linalg.norm(centre - np.array(s["obstacle"].center)) < APART for s in chosen):
            continue
        model = CollisionModel(robot, (obstacle,))  # one for both of the filters below
        if tool_body_clearance(robot, obstacle, qs, model) < TOOL_CLEAR:
            left_out["tool body"] += 1
            continue
        lever = leverage(robot, obstacle, qs, along, model)
        if lever < LEVERAGE:
            left_out["leverage"] += 1
            continue
        chosen.append({"arm": arm, "where": where, "obstacle": obstacle, "default_min": depth,
                       "leverage": lever})  # fmt: skip
        if len(chosen) == count:
            break
    return chosen, left_out


def random_scenes(arm: str, robot, qs: np.ndarray, count: int, seed: int):
    """``count`` spheres placed at random on the default run (postures ``qs``), not by the picker:
    a random point of the arm (:func:`arm_points`) at a random posture, a radius of
    :data:`RANDOM_RADII`, the surface a random −1 to +2 cm from the point in a random direction;
    kept where the run passes through or within 5 mm of it, the start 3 cm clear and the tool's
    body 5 cm away, whatever the self-motion's leverage (it is printed)."""
    rng = np.random.default_rng(seed)
    paths = arm_points(robot, qs)
    names = list(paths)
    chosen, left_out = [], {"tool body": 0, "leverage": 0}  # no leverage filter here
    for _ in range(RANDOM_TRIES if names else 0):  # a two-joint arm has no point but the tool's
        name, k = names[rng.integers(len(names))], rng.integers(len(qs))
        radius = float(rng.choice(RANDOM_RADII))
        unit = rng.normal(size=3)
        centre = paths[name][k] + unit / np.linalg.norm(unit) * (radius + rng.uniform(-0.01, 0.02))
        obstacle = Obstacle("sphere", tuple(float(c) for c in np.round(centre, 3)),
                            radius=radius, name="obstacle 1")  # fmt: skip
        model = CollisionModel(robot, (obstacle,))
        along = clearances(robot, (obstacle,), qs, model)
        if along[0] < START_CLEAR or along.min() > PASSES:
            continue
        if tool_body_clearance(robot, obstacle, qs, model) < TOOL_CLEAR:
            left_out["tool body"] += 1
            continue
        lever = leverage(robot, obstacle, qs, along, model)
        chosen.append({"arm": arm, "where": f"{name} (‖Nᵀ∇d‖ {lever:.3f} m/rad)",
                       "obstacle": obstacle, "default_min": along.min(), "leverage": lever})  # fmt: skip
        if len(chosen) == count:
            break
    return chosen, left_out


def capsule_clearances(robot, obstacles, qs: np.ndarray) -> np.ndarray:
    """For an arm whose URDF has no collision geometry: the least distance [m] at each posture
    between spheres and the capsules nnac makes it of (each joint's origin to its child's, the
    last to the tool frame; radius CAPSULE_SHARE of the reach), from Pinocchio's placements and
    a point-to-segment distance here, not nnac's collision model or coal."""
    model, data = robot.model, robot.model.createData()
    radius = CAPSULE_SHARE * reach(robot)[1]
    tool = model.frames[robot.tool_frame_id]
    out = np.empty(len(qs))
    for k, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, q)
        nearest = np.inf
        for joint in range(1, model.njoints):
            children = [c for c in range(1, model.njoints) if model.parents[c] == joint]
            if children:
                end = data.oMi[children[0]].translation
            elif tool.parentJoint == joint:
                end = data.oMf[robot.tool_frame_id].translation
            else:
                continue
            start = data.oMi[joint].translation
            for obstacle in obstacles:
                centre, axis = np.asarray(obstacle.center, dtype=float), end - start
                t = np.clip((centre - start) @ axis / max(axis @ axis, 1e-300), 0.0, 1.0)
                gap = np.linalg.norm(centre - start - t * axis) - radius - obstacle.radius
                nearest = min(nearest, gap)
        out[k] = nearest
    return out


def urdf_clearances(robot, obstacles, qs: np.ndarray) -> np.ndarray:
    """The least distance [m] at each posture between the URDF's own collision geometry (meshes
    as coal reads them, not their hulls; the base left out) and spheres, by ``pin.computeDistances``;
    :func:`capsule_clearances` for an arm whose URDF has none."""
    geometry = build_geometry(robot.description, robot.package_dirs, robot.locked_joints,
                              pin.GeometryType.COLLISION)  # fmt: skip
    if not any(item.parentJoint != 0 for item in geometry.geometryObjects):
        return capsule_clearances(robot, obstacles, qs)
    arm = geometry.ngeoms
    for obstacle in obstacles:
        placement = pin.SE3(np.eye(3), np.array(obstacle.center, dtype=float))
        geometry.addGeometryObject(
            pin.GeometryObject(obstacle.name, 0, 0, placement, coal.Sphere(obstacle.radius))
        )
    for a in range(arm):
        if geometry.geometryObjects[a].parentJoint != 0:
            for o in range(arm, geometry.ngeoms):
                geometry.addCollisionPair(pin.CollisionPair(a, o))
    model = robot.task_kinematics.model
    data, geometry_data = model.createData(), geometry.createData()
    out = np.empty(len(qs))
    for k, q in enumerate(qs):
        pin.computeDistances(model, data, geometry, geometry_data, q)
        out[k] = min(result.min_distance for result in geometry_data.distanceResults)
    return out


def step_costs(runs, chunk: int = 500) -> list[tuple[float, float]]:
    """p50 and p99 [µs] of ``ClosedLoop.step`` along each (prepared, log) of ``runs``, the runs'
    steps alternated in chunks so that each sees the same machine; thread CPU time (another
    process's load does not count)."""
    loops = []
    for prepared, _ in runs:
        loop = prepared.loop()
        loop.reset(prepared.q0)
        loops.append(loop)
    times = [[] for _ in runs]
    steps = min(log.t.size for _, log in runs)
    clock = time.thread_time
    for start in range(0, steps, chunk):
        for (_, log), loop, out in zip(runs, loops, times):
            for k in range(start, min(start + chunk, steps)):
                begin = clock()
                loop.step(log.q[k], log.qd[k])
                out.append(clock() - begin)
    return [(float(np.percentile(t, 50) * 1e6), float(np.percentile(t, 99) * 1e6)) for t in times]


def worst_loop_rate(prepared, log, every: int = 100) -> float:
    """The largest λ·dt of the loop (:func:`nnac.control.stability.loop_stiffness`) at every
    ``every``-th logged posture, with the true M(q) and the damping on s the step had: K_v (the
    gains were derived at the start, the h rows' K_v as the run scheduled it, the log's
    ``h_kv_share``) and the robust term K_θ(‖θ̂‖ + θ_max) with the logged ‖θ̂‖."""
    robot, task, gains = prepared.robot, prepared.task, prepared.controller.gains
    kv, _ = gains.rows(robot.m, task.dimension - robot.m)
    shares = log.diagnostics.get("h_kv_share")
    worst = 0.0
    for k in range(0, log.q.shape[0], every):
        q = log.q[k]
        task.reset(q)
        _, jacobian = task.measure(q)
        damping = np.array(kv)
        if shares is not None:
            damping[robot.m :] *= shares[k]
        damping += gains.k_theta * (log.theta_norm[k] + gains.theta_max)
        rate = loop_stiffness(robot, jacobian, damping, q, prepared.scenario.period).product
        worst = max(worst, rate)
    return worst


def shortfall(prepared, log) -> str:
    """Why a scene falls short, read at its closest approach (:mod:`nnac.sim.closest_approach`:
    the leverage |Nᵀ∇d|, the barrier's push against the other terms' pull, the joints held at a
    limit), |h| there and the share of clipped steps; then the verdict's reasons."""
    approach = log.metadata.get("closest_approach")
    if approach is None:  # a run that diverged to non-finite postures
        return f"{log.status}" + "".join(f"; {r}" for r in log.metadata.get("verdict", ()))
    h = np.linalg.norm(log.h[int(np.argmin(log.clearance))]) if log.h is not None else np.nan
    clipped = np.any(log.saturated, axis=-1) if log.saturated.ndim > 1 else log.saturated
    return (
        f"at t = {approach['t_s']:.2f} s: |h| = {h:.3g}, push {approach['barrier_push']:.3g} "
        f"against pull {approach['other_pull']:.3g}, |Nᵀ∇d| = "
        f"{approach['leverage_m_per_rad']:.3g} m/rad, at a limit: "
        f"{', '.join(approach['joints_at_limit']) or 'none'}, clipped "
        f"{100 * np.mean(clipped):.1f} % of the steps"
        + "".join(f"; {reason}" for reason in log.metadata.get("verdict", ()))
    )


def run(arm: str, criterion: str, obstacles=()):
    """The prepared run and its log (the log up to the stop where it diverged)."""
    prepared = scenario(arm, criterion, obstacles).prepare()
    try:
        return prepared, prepared.run()
    except nnac.exceptions.SimulationDivergedError as error:
        return prepared, error.log


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arms", nargs="+", default=["panda", "ur5", "xarm7"])
    parser.add_argument("--per-arm", type=int, default=3)
    parser.add_argument("--radius", type=float, default=0.05, help="sphere radius [m]")
    parser.add_argument("--every", type=int, default=1, help="check every k-th logged posture")
    parser.add_argument("--random", type=int, metavar="SEED",
                        help="place --per-arm spheres at random on each default run instead")  # fmt: skip
    parser.add_argument("--clearance", default="{}",
                        help='the clearance term\'s table as JSON, e.g. \'{"safety": 0.15, "weight": 2}\'')  # fmt: skip
    parser.add_argument("--rest", default="{}",
                        help="the rest posture's table as JSON, e.g. '{\"weight\": 0.2}'")  # fmt: skip
    arguments = parser.parse_args()
    table, rest = json.loads(arguments.clearance), json.loads(arguments.rest)
    criterion = [{"name": "rest_posture", **rest}, {"name": "clearance", **table}]
    print(f"criterion: {json.dumps(criterion)}\n")
    print("| arm | sphere beside | centre [m], radius | default run: min clearance [mm] | "
          "with clearance: min clearance [mm] | RMS last 5 s [mm] | status | "
          "worst λ·dt | step p50 / p99 [µs] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    failures, notes = [], []
    for arm in arguments.arms:
        prepared, default = run(arm, "rest_posture")
        qs = default.q[::20]
        if arguments.random is None:
            scenes, left_out = find_scenes(arm, prepared.robot, qs, arguments.radius,
                                           arguments.per_arm)  # fmt: skip
        else:
            scenes, left_out = random_scenes(arm, prepared.robot, qs, arguments.per_arm,
                                             arguments.random)  # fmt: skip
        notes.append(f"{arm}: {len(scenes)} scene(s); left out {left_out['tool body']} with the "
                     f"tool's body within {TOOL_CLEAR * 100:g} cm, {left_out['leverage']} with "
                     f"|Nᵀ∇d| < {LEVERAGE:g} m/rad")  # fmt: skip
        for scene in scenes:
            obstacle = scene["obstacle"]
            chosen, log = run(arm, criterion, (obstacle,))
            base_min = urdf_clearances(chosen.robot, (obstacle,), default.q[:: arguments.every])
            independent = urdf_clearances(chosen.robot, (obstacle,), log.q[:: arguments.every])
            (base_cost, cost) = step_costs([(prepared, default), (chosen, log)])
            rms = log.rms_error(5.0)
            centre = ", ".join(f"{c:.3f}" for c in obstacle.center)
            print(f"| {arm} | {scene['where']} | ({centre}), {obstacle.radius:g} | "
                  f"{base_min.min() * 1e3:.1f} | {independent.min() * 1e3:.1f} | "
                  f"{default.rms_error(5.0) * 1e3:.2f} → {rms * 1e3:.2f} | {log.status} | "
                  f"{worst_loop_rate(prepared, default):.2g} → {worst_loop_rate(chosen, log):.2g} | "
                  f"{base_cost[0]:.0f} / {base_cost[1]:.0f} → {cost[0]:.0f} / {cost[1]:.0f} |",
                  flush=True)  # fmt: skip
            if not (independent.min() >= REQUIRED_CLEARANCE and rms <= REQUIRED_RMS
                    and log.status == "complete"):  # fmt: skip
                failures.append(f"{arm} {scene['where']}: {shortfall(chosen, log)}")
    print()
    for note in notes:
        print(f"- {note}")
    if failures:
        print(
            f"- short of ≥ {REQUIRED_CLEARANCE * 1e3:g} mm, ≤ {REQUIRED_RMS * 1e3:g} mm RMS, "
            "complete:"
        )
        for failure in failures:
            print(f"  - {failure}")


if __name__ == "__main__":
    main()
