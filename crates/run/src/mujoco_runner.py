"""Plays a pbrsc policy in MuJoCo, with observations built as pbrsc builds them.

Written by `pbrsc export RUN --mujoco DIR` beside `policy.onnx` (the policy,
whose metadata says how to feed it and apply its actions), `robot.xml` (the
robot with pbrsc's PD actuators, contact as stiff as MuJoCo allows at the
physics step) and `robot_default_contact.xml` (MuJoCo's default contact).
Needs `mujoco`, `numpy` and `onnxruntime`.

    python run_mujoco.py                        # 16 robots, 10 s at 1.0 m/s, from standing
    python run_mujoco.py --command 0.5,0,1.0 --start random --model robot_default_contact.xml

It prints the settled tracking (from 1 s into each episode; the base's
centre-of-mass velocity in the base frame and its yaw rate), the mean height
and the falls (a termination body touching the ground, or the base tilted or
lower than the robot's limits), and writes them to `mujoco_summary.json`.
Everything the observation needs is read from the model's metadata
(`observation_blocks`, `clock`, `default_pose`, `action_scale`, ...); the
functions below are importable (`Controller`, `reset`, `step`).
"""

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

SETTLE_S = 1.0


def read_metadata(session):
    """The model's metadata, JSON values parsed."""
    out = {}
    for key, text in session.get_modelmeta().custom_metadata_map.items():
        try:
            out[key] = json.loads(text)
        except ValueError:
            out[key] = text
    version = int(out.get("metadata_version", 1))
    if version != 2:
        raise SystemExit(f"this runner reads metadata version 2; the model has {version}")
    return out


class Controller:
    """One robot's policy loop: the observation from MuJoCo's state, the action, the PD targets."""

    def __init__(self, model, session, meta):
        self.model, self.session, self.meta = model, session, meta
        joints = meta["joint_order"]
        self.qadr = np.array([model.jnt_qposadr[model.joint(j).id] for j in joints])
        self.vadr = np.array([model.jnt_dofadr[model.joint(j).id] for j in joints])
        self.act_ids = np.array([model.actuator(j).id for j in joints])
        self.feet = [model.body(f).id for f in meta["feet"]]
        self.default = np.asarray(meta["default_pose"], dtype=np.float64)
        self.last_action = np.zeros(len(joints))
        self.phase = 0.0
        self.control_dt = float(meta["physics_dt"]) * int(meta["decimation"])

    def base(self, data):
        """(height, COM velocity in the base frame, angular velocity in the base frame, gravity in the base frame)."""
        rot = data.xmat[1].reshape(3, 3)
        w_body = data.qvel[3:6]
        # MuJoCo's free joint: the origin's velocity in world axes; pbrsc observes the centre of mass's.
        v_com_world = data.qvel[:3] + np.cross(rot @ w_body, rot @ self.model.body_ipos[1])
        return data.qpos[2], rot.T @ v_com_world, np.array(w_body), rot.T @ np.array([0.0, 0.0, -1.0])

    def foot_contacts(self, data):
        """1 per foot whose vertical contact force exceeds the threshold, now."""
        import mujoco

        force = {b: 0.0 for b in self.feet}
        f6 = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            for geom, sign in ((c.geom1, -1.0), (c.geom2, 1.0)):
                b = self.model.geom_bodyid[geom]
                if b in force:
                    mujoco.mj_contactForce(self.model, data, i, f6)
                    force[b] += sign * (c.frame.reshape(3, 3).T @ f6[:3])[2]
        limit = float(self.meta["foot_contact_force"])
        return np.array([1.0 if abs(force[b]) > limit else 0.0 for b in self.feet])

    def observe(self, data, command, contacts=None):
        """The observation row, as pbrsc builds it (no noise)."""
        z, v, w, g = self.base(data)
        q, qd = data.qpos[self.qadr], data.qvel[self.vadr]
        if contacts is None:
            contacts = self.foot_contacts(data)
        p = 2.0 * math.pi * self.phase
        s = math.sin(p)
        values = {
            "height": [z], "lin_vel": v, "ang_vel": w, "gravity": g, "commands": command,
            "clock": [s / (2.0 * math.sqrt(s * s + 0.04)) + 0.5, s, math.cos(p)],
            "joint_pos": q, "joint_pos_rel": q - self.default, "joint_vel": qd,
            "actions": self.last_action, "contacts": contacts,
        }
        row = []
        for block in self.meta["observation_blocks"]:
            vals = np.asarray(values[block["block"]], dtype=np.float64)
            scale = np.asarray(block["scale"], dtype=np.float64)
            row.extend(vals * (scale if scale.size == vals.size else scale[0]))
        clip = float(self.meta["observation_clip"])
        return np.clip(np.asarray(row, dtype=np.float32), -clip, clip)

    def act(self, obs):
        """The policy's mean action, clipped as pbrsc clips it."""
        out = self.session.run(None, {self.session.get_inputs()[0].name: obs[None, :]})[0][0]
        clip = float(self.meta["action_clip"])
        return np.clip(out.astype(np.float64), -clip, clip)

    def targets(self, action):
        return self.default + float(self.meta["action_scale"]) * action


def reset(model, data, ctl, start, rng):
    """A standing start (default pose at the reset height, at rest) or pbrsc's random reset."""
    import mujoco

    r = ctl.meta["reset"]
    mujoco.mj_resetData(model, data)
    data.qpos[2] = r["height"]
    q = ctl.default.copy()
    if start == "random":
        for j, lo_hi in enumerate(r["joint_ranges"]):
            q[j] = rng.uniform(*lo_hi) if lo_hi is not None else ctl.default[j] * rng.uniform(*r["joint_scale"])
    data.qpos[ctl.qadr] = q
    ctl.last_action[:] = 0.0
    ctl.phase = rng.uniform(0.0, 1.0)
    mujoco.mj_forward(model, data)


def step(model, data, ctl, command):
    """One control step: observe, act, hold the targets for `decimation` physics steps, advance the clock."""
    import mujoco

    contacts = ctl.foot_contacts(data) if data.time > 0 else np.zeros(len(ctl.feet))
    action = ctl.act(ctl.observe(data, command, contacts))
    data.ctrl[ctl.act_ids] = ctl.targets(action)
    for _ in range(int(ctl.meta["decimation"])):
        mujoco.mj_step(model, data)
    ctl.last_action[:] = action
    ctl.phase = (ctl.phase + ctl.control_dt * float(ctl.meta["clock"]["frequency_hz"])) % 1.0


def fallen(model, data, ctl):
    """A termination body on the ground, or the base tilted or low, by the run's limits."""
    import mujoco

    t = ctl.meta["terminations"]
    bodies = {model.body(b).id for b in t["bodies"]}
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if model.geom_bodyid[c.geom1] in bodies or model.geom_bodyid[c.geom2] in bodies:
            mujoco.mj_contactForce(model, data, i, f6)
            if np.linalg.norm(f6[:3]) > t["contact_force"]:
                return True
    z, _, _, g = ctl.base(data)
    return abs(g[0]) > t["max_tilt"] or abs(g[1]) > t["max_tilt"] or z < t["min_height"]


def play(dir, model_file, command, seconds, robots, start, seed):
    import mujoco
    import onnxruntime

    session = onnxruntime.InferenceSession(str(dir / "policy.onnx"), providers=["CPUExecutionProvider"])
    meta = read_metadata(session)
    model = mujoco.MjModel.from_xml_path(str(dir / model_file))
    rng = np.random.default_rng(seed)
    ctl = Controller(model, session, meta)
    steps = round(seconds / ctl.control_dt)
    settled, heights, falls = [], [], 0
    for _ in range(robots):
        data = mujoco.MjData(model)
        reset(model, data, ctl, start, rng)
        for k in range(steps):
            step(model, data, ctl, np.asarray(command))
            if fallen(model, data, ctl):
                falls += 1
                reset(model, data, ctl, start, rng)
                continue
            z, v, w, _ = ctl.base(data)
            heights.append(z)
            if (k + 1) * ctl.control_dt >= SETTLE_S:
                settled.append((v[0], v[1], w[2]))
    s = np.asarray(settled) if settled else np.zeros((0, 3))
    return {
        "model": model_file, "command": list(command), "seconds": seconds, "robots": robots,
        "start": start, "falls": falls,
        "settled_vx": float(s[:, 0].mean()) if len(s) else None,
        "settled_vy": float(s[:, 1].mean()) if len(s) else None,
        "settled_yaw_rate": float(s[:, 2].mean()) if len(s) else None,
        "mean_height": float(np.mean(heights)) if heights else None,
        "robot": meta.get("robot"), "iteration": meta.get("iteration"),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dir", type=Path, default=Path(__file__).resolve().parent)
    parser.add_argument("--model", default="robot.xml", help="robot.xml or robot_default_contact.xml")
    parser.add_argument("--command", default="1.0,0,0", help="vx,vy,yaw_rate (m/s, m/s, rad/s)")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--robots", type=int, default=16)
    parser.add_argument("--start", choices=["standing", "random"], default="standing")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    try:
        command = [float(x) for x in args.command.split(",")]
        assert len(command) == 3
    except (ValueError, AssertionError):
        parser.error(f"--command {args.command}: three numbers, vx,vy,yaw_rate")
    summary = play(args.dir, args.model, command, args.seconds, args.robots, args.start, args.seed)
    print(json.dumps(summary, indent=2))
    (args.dir / "mujoco_summary.json").write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    sys.exit(main())
