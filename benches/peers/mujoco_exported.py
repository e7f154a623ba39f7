"""MuJoCo peer for any robot pbrsc loads: the MJCF pbrsc writes of it, driven as pbrsc drives it.

`cargo bench --bench env -- --mjcf OUT.xml META.json` (with
`PBRSC_BENCH_ROBOT=path/robot.toml` for a robot file) writes the robot as
MJCF (pbrsc's bodies after fusing fixed joints, inertias, armature, damping,
friction, collision shapes with meshes as their hulls' points, a PD position
actuator per joint with pbrsc's gains and effort clip, Euler at pbrsc's
physics step) and META.json: the joint order, default pose, action scale,
rates, reset distribution, feet and terminations. This module reads both and

- draws reset states as pbrsc does, converting pbrsc's free-base velocity
  (the base's centre of mass, world frame; angular velocity in the world
  frame) into MuJoCo's free joint (the body origin's linear velocity in the
  world frame, the angular velocity in the body frame);
- measures physics robot-steps/s with `mujoco.rollout` (random targets held
  for a control step, as the env bench does);
- runs the behaviour protocol of the env bench's `--behaviour` (settle at the
  default pose; random actions until the first failure) and returns the same
  figures, so that the two engines' distributions can be compared.
"""

import json
import math

import numpy as np

from mujoco_robot import timed_rollout


def load(xml_path, meta_path):
    """The compiled MjModel and the driving description."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(xml_path))
    with open(meta_path, encoding="utf-8") as f:
        meta = json.load(f)
    names = [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)]
    if names != meta["joint_order"]:
        raise ValueError(f"actuators {names} are not pbrsc's joint order {meta['joint_order']}")
    return model, meta


def _rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def reset_state(model, data, meta, rng):
    """One reset drawn as pbrsc's resets draw it, written into `data`."""
    import mujoco

    r = meta["reset"]
    mujoco.mj_resetData(model, data)
    rot = _rpy_matrix(*rng.uniform(-r["max_rpy"], r["max_rpy"], 3)) if r["max_rpy"] > 0 else np.eye(3)
    data.qpos[:3] = [0.0, 0.0, r["height"]]
    mujoco.mju_mat2Quat(data.qpos[3:7], rot.flatten())
    for j, name in enumerate(meta["joint_order"]):
        jid = model.joint(name).id
        lo_hi = r["joint_ranges"][j]
        if lo_hi is not None:
            q = rng.uniform(lo_hi[0], lo_hi[1])
        else:
            q = meta["default_pose"][j] * rng.uniform(*r["joint_scale"])
        data.qpos[model.jnt_qposadr[jid]] = q
        data.qvel[model.jnt_dofadr[jid]] = rng.uniform(-r["max_joint_vel"], r["max_joint_vel"]) if r["max_joint_vel"] > 0 else 0.0
    v_com = rng.uniform(-r["max_lin_vel"], r["max_lin_vel"], 3)
    w_world = rng.uniform(-r["max_ang_vel"], r["max_ang_vel"], 3)
    # pbrsc: the base's centre of mass and the world frame; MuJoCo: the origin and the body frame.
    com_world = rot @ model.body_ipos[1]
    data.qvel[:3] = v_com - np.cross(w_world, com_world)
    data.qvel[3:6] = rot.T @ w_world
    mujoco.mj_forward(model, data)


def targets(meta, actions):
    """PD targets of actions in pbrsc's units: default pose + scale * action."""
    return np.asarray(meta["default_pose"]) + meta["action_scale"] * actions


def measure(model, meta, n_robots, threads, control_steps, repeats, seed=7):
    """Physics robot-steps/s of `mujoco.rollout` over n_robots from reset
    states, random actions in [-1, 1] held for a control step; best, worst."""
    import mujoco

    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states = np.zeros((n_robots, size))
    for k in range(n_robots):
        reset_state(model, data, meta, rng)
        mujoco.mj_getState(model, data, states[k], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    actions = rng.uniform(-1.0, 1.0, (n_robots, control_steps, model.nu))
    controls = np.repeat(targets(meta, actions), meta["decimation"], axis=1)
    lo, hi, _ = timed_rollout(model, states, controls, threads, repeats)
    return lo, hi


def _body_forces(model, data, bodies):
    """Per body id in `bodies`: the summed contact force on it (world frame)."""
    import mujoco

    out = {b: np.zeros(3) for b in bodies}
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        mujoco.mj_contactForce(model, data, i, f6)
        # The force c.frame gives acts on geom2 from geom1, in the contact frame.
        world = c.frame.reshape(3, 3).T @ f6[:3]
        if b2 in out:
            out[b2] += world
        if b1 in out:
            out[b1] -= world
    return out


def _failed(model, data, meta, term_ids):
    t = meta["terminations"]
    forces = _body_forces(model, data, term_ids)
    if any(np.linalg.norm(f) > t["contact_force"] for f in forces.values()):
        return True
    rot = data.xmat[1].reshape(3, 3)
    g = rot.T @ np.array([0.0, 0.0, -1.0])
    if abs(g[0]) > t["max_tilt"] or abs(g[1]) > t["max_tilt"]:
        return True
    if data.qpos[2] < t["min_height"]:
        return True
    return np.linalg.norm(data.qvel[:3]) > t["max_lin_vel"] or np.linalg.norm(data.qvel[3:6]) > t["max_ang_vel"]


def behaviour(model, meta, n=64, seed=5):
    """The env bench's `--behaviour` protocol in MuJoCo: same figures, same keys."""
    import mujoco

    rng = np.random.default_rng(seed)
    term_ids = [model.body(b).id for b in meta["terminations"]["bodies"]]
    feet = [model.body(b).id for b in meta["feet_bodies"]]
    dec = meta["decimation"]
    control_dt = meta["dt"] * dec
    qadr = [model.jnt_qposadr[model.joint(j).id] for j in meta["joint_order"]]
    out = {}
    for key, seconds, random in [("settle", 2.0, False), ("random", 4.0, True)]:
        steps = round(seconds / control_dt)
        runs = {"fail_time": [], "final_z": [], "final_q_err": [], "mean_z": [], "mean_foot_force": []}
        data = mujoco.MjData(model)
        for _ in range(n):
            reset_state(model, data, meta, rng)
            fail, z_sum, f_sum, alive = seconds, 0.0, 0.0, 0
            for step in range(steps):
                a = rng.uniform(-1.0, 1.0, model.nu) if random else np.zeros(model.nu)
                data.ctrl[:] = targets(meta, a)
                for _ in range(dec):
                    mujoco.mj_step(model, data)
                if fail < seconds:
                    continue
                if _failed(model, data, meta, term_ids):
                    fail = (step + 1) * control_dt
                    continue
                z_sum += data.qpos[2]
                forces = _body_forces(model, data, feet)
                f_sum += np.mean([forces[b][2] for b in feet])
                alive += 1
            q_err = np.mean(np.abs(data.qpos[qadr] - np.asarray(meta["default_pose"])))
            for k, v in [("fail_time", fail), ("final_z", data.qpos[2]), ("final_q_err", q_err),
                         ("mean_z", z_sum / max(alive, 1)), ("mean_foot_force", f_sum / max(alive, 1))]:
                runs[k].append(float(v))
        out[key] = runs
    return out
