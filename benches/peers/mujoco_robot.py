"""MuJoCo peer: the MIT Humanoid converted from pbrsc's URDF, and its physics robot-steps/s.

The conversion is done here, at run time, from `assets/mit_humanoid.urdf`, so
that both simulators read one robot description:
- links welded by fixed joints (the arms) become bodies without joints that
  MuJoCo's compiler fuses into their parent (`fusestatic`), as pbrsc merges them;
- each joint's `rotor_inertia` becomes MuJoCo `armature` on its DoF, as pbrsc
  gives it to rapier's multibody;
- a free base, a ground plane, friction 1.0 (pbrsc's `sim.friction`), the
  URDF's collision boxes and cylinders; robot shapes touch the ground only;
- the PD law `clip(Kp (target - q) - Kd qd, +-effort)` as a position actuator
  per joint (kp 30, kv 5, force range the URDF's effort), computed from the
  state at every 1 ms step, as pbrsc's explicit PD.

Integrator: Euler (MuJoCo's semi-implicit Euler), because it keeps the PD law
explicit as pbrsc and Isaac Gym apply it; `implicitfast` would integrate the
actuator's damping implicitly (a different, more damped law) and RK4 costs four
evaluations per step. Solver, cone and iterations are MuJoCo's defaults.
"""

import math
import time
import xml.etree.ElementTree as ET

import numpy as np

KP, KD = 30.0, 5.0
DT = 0.001
DECIMATION = 10
# pbrsc's `control.default_pose` and `reset` ranges (src/env/humanoid/config.rs).
DEFAULT_POSE = {"hip_pitch": -0.2, "knee": 0.25}
RESET_RANGES = {
    "hip_yaw": (-0.1, 0.1),
    "hip_abad": (-0.2, 0.2),
    "hip_pitch": (-0.2, 0.2),
    "knee": (0.6, 0.7),
    "ankle": (-0.3, 0.3),
}
RESET_HEIGHT, RESET_RPY, RESET_LIN, RESET_ANG, RESET_QD = 0.72, math.pi / 10, 0.5, 0.5, 0.1
# The schema's joint order (src/schema), which the URDF must follow too.
JOINT_ORDER = [
    f"{side}_{j}"
    for side in ("left", "right")
    for j in ("hip_yaw", "hip_abad", "hip_pitch", "knee", "ankle")
]


class ConversionError(Exception):
    """The URDF holds something this converter does not handle."""


def _floats(text, n, where):
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        raise ConversionError(f"{where}: `{text}` is not a list of numbers") from None
    if len(values) != n:
        raise ConversionError(f"{where}: expected {n} numbers, found `{text}`")
    return values


def _quat_rpy(rpy):
    """URDF's fixed-axis roll, pitch, yaw as a MuJoCo quaternion (w x y z)."""
    r, p, y = (a / 2 for a in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y))
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def _matrix_rpy(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _quat_of_matrix(m):
    """A rotation matrix (columns: the frame's axes) as a quaternion (w x y z)."""
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    return [w, x, y, z]


def _origin(element, where):
    origin = element.find("origin") if element is not None else None
    if origin is None:
        return [0.0] * 3, [0.0] * 3
    xyz = _floats(origin.get("xyz", "0 0 0"), 3, f"{where} origin xyz")
    rpy = _floats(origin.get("rpy", "0 0 0"), 3, f"{where} origin rpy")
    return xyz, rpy


def _fmt(values):
    return " ".join(f"{v:.9g}" for v in values)


def _inertial(link, notes):
    """An MJCF <inertial> in principal axes. A tensor that breaks the triangle
    inequality (the feet's inflated Iyy) is refused by MuJoCo; its two smaller
    principal moments are raised equally until it holds, keeping the largest
    (pbrsc simulates the tensor as given)."""
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        raise ConversionError(f"link `{name}` has no <inertial>")
    xyz, rpy = _origin(inertial, f"link `{name}` inertial")
    mass = float(inertial.find("mass").get("value"))
    i = inertial.find("inertia")
    ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rot = _matrix_rpy(rpy)
    moments, axes = np.linalg.eigh(rot @ tensor @ rot.T)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    order = np.argsort(moments)
    small, large = moments[order[:2]], moments[order[2]]
    deficit = large - small.sum()
    if deficit > 0:
        moments[order[:2]] += deficit / 2 * (1 + 1e-6)
        notes.append(
            f"link `{name}`: principal moments {_fmt(small)} {large:.6g} break the triangle "
            f"inequality; the two smaller raised by {deficit / 2:.6g} each (largest kept)"
        )
    el = ET.Element("inertial")
    el.set("pos", _fmt(xyz))
    el.set("quat", _fmt(_quat_of_matrix(axes)))
    el.set("mass", f"{mass:.9g}")
    el.set("diaginertia", _fmt(moments))
    return el


def _geoms(link):
    out = []
    for c in link.findall("collision"):
        where = f"link `{link.get('name')}` collision"
        xyz, rpy = _origin(c, where)
        g = c.find("geometry")
        geom = ET.Element("geom")
        geom.set("pos", _fmt(xyz))
        geom.set("quat", _fmt(_quat_rpy(rpy)))
        if g.find("box") is not None:
            size = _floats(g.find("box").get("size"), 3, where)
            geom.set("type", "box")
            geom.set("size", _fmt(s / 2 for s in size))
        elif g.find("cylinder") is not None:
            cyl = g.find("cylinder")
            geom.set("type", "cylinder")
            geom.set("size", _fmt([float(cyl.get("radius")), float(cyl.get("length")) / 2]))
        elif g.find("sphere") is not None:
            geom.set("type", "sphere")
            geom.set("size", g.find("sphere").get("radius"))
        else:
            raise ConversionError(f"{where}: only box, cylinder and sphere are converted")
        # Robot shapes collide with the ground only (pbrsc's collision groups).
        geom.set("contype", "0")
        geom.set("conaffinity", "1")
        out.append(geom)
    return out


def _body(name, links, children, parent_joint, notes):
    link = links[name]
    body = ET.Element("body", name=name)
    if parent_joint is not None:
        xyz, rpy = _origin(parent_joint, f"joint `{parent_joint.get('name')}`")
        body.set("pos", _fmt(xyz))
        body.set("quat", _fmt(_quat_rpy(rpy)))
        kind = parent_joint.get("type")
        if kind in ("revolute", "continuous"):
            joint = ET.SubElement(body, "joint", name=parent_joint.get("name"), type="hinge")
            axis = parent_joint.find("axis")
            joint.set("axis", axis.get("xyz") if axis is not None else "1 0 0")
            limit = parent_joint.find("limit")
            if kind == "revolute" and limit is not None:
                joint.set("range", f"{limit.get('lower')} {limit.get('upper')}")
                joint.set("limited", "true")
            dynamics = parent_joint.find("dynamics")
            if dynamics is not None:
                joint.set("armature", dynamics.get("rotor_inertia", "0"))
                joint.set("damping", dynamics.get("damping", "0"))
                joint.set("frictionloss", dynamics.get("friction", "0"))
        elif kind != "fixed":
            raise ConversionError(f"joint `{parent_joint.get('name')}`: type `{kind}` is not converted")
    else:
        ET.SubElement(body, "freejoint", name="base")
    body.append(_inertial(link, notes))
    body.extend(_geoms(link))
    for joint, child in children.get(name, []):
        body.append(_body(child, links, children, joint, notes))
    return body


def urdf_to_mjcf(urdf_text, friction=1.0):
    """(MJCF text, efforts in joint order, notes) for the robot in `urdf_text`."""
    root = ET.fromstring(urdf_text)
    links = {link.get("name"): link for link in root.findall("link")}
    children, has_parent, efforts = {}, set(), {}
    for j in root.findall("joint"):
        parent, child = j.find("parent").get("link"), j.find("child").get("link")
        children.setdefault(parent, []).append((j, child))
        has_parent.add(child)
        if j.get("type") != "fixed":
            efforts[j.get("name")] = float(j.find("limit").get("effort"))
    roots = [n for n in links if n not in has_parent]
    if len(roots) != 1:
        raise ConversionError(f"expected one root link, found {roots}")
    notes = []
    mujoco = ET.Element("mujoco", model=root.get("name", "robot"))
    ET.SubElement(mujoco, "compiler", angle="radian", fusestatic="true", autolimits="true")
    ET.SubElement(mujoco, "option", timestep=str(DT), integrator="Euler", gravity="0 0 -9.81")
    default = ET.SubElement(mujoco, "default")
    ET.SubElement(default, "geom", friction=f"{friction} 0.005 0.0001", condim="3")
    world = ET.SubElement(mujoco, "worldbody")
    ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 1", contype="1", conaffinity="0")
    base = _body(roots[0], links, children, None, notes)
    base.set("pos", f"0 0 {RESET_HEIGHT}")
    world.append(base)
    actuators = ET.SubElement(mujoco, "actuator")
    for name in JOINT_ORDER:
        if name not in efforts:
            raise ConversionError(f"the URDF has no moving joint `{name}`")
        e = efforts[name]
        ET.SubElement(
            actuators, "position", name=name, joint=name, kp=str(KP), kv=str(KD),
            forcerange=f"{-e} {e}", forcelimited="true",
        )
    return ET.tostring(mujoco, encoding="unicode"), [efforts[n] for n in JOINT_ORDER], notes


def _part(name):
    return name.split("_", 1)[1]


def build_model(urdf_path):
    """The compiled MjModel, checked against what pbrsc simulates, and a report."""
    import mujoco

    with open(urdf_path, encoding="utf-8") as f:
        text = f.read()
    root = ET.fromstring(text)
    xml, efforts, notes = urdf_to_mjcf(text)
    model = mujoco.MjModel.from_xml_string(xml)
    joints = [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)]
    armature = [float(model.dof_armature[model.jnt_dofadr[model.joint(n).id]]) for n in joints]
    want_armature = {
        j.get("name"): float(j.find("dynamics").get("rotor_inertia", "0"))
        for j in root.findall("joint")
        if j.get("type") != "fixed" and j.find("dynamics") is not None
    }
    mass = float(model.body_subtreemass[1])
    checks = [
        (joints == JOINT_ORDER, f"actuated joints in pbrsc's order: {joints}"),
        (model.nbody == 12, f"{model.nbody - 1} bodies after fusing fixed joints (11 expected)"),
        (abs(mass - 24.3) < 0.2, f"total mass {mass:.3f} kg (about 24.3 expected)"),
        (
            all(abs(a - want_armature[n]) < 1e-9 for a, n in zip(armature, joints)),
            "armature = rotor_inertia: " + ", ".join(f"{n} {a:g}" for n, a in zip(joints, armature)),
        ),
        (model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER, "integrator Euler, dt 1 ms"),
    ]
    failed = [what for ok, what in checks if not ok]
    if failed:
        raise ConversionError("the converted model is not pbrsc's robot: " + "; ".join(failed))
    report = [what for _, what in checks] + notes
    return model, efforts, report


def initial_states(model, n, rng):
    """n reset states drawn as pbrsc's resets draw them (src/env/humanoid/task.rs)."""
    import mujoco

    data = mujoco.MjData(model)
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states = np.zeros((n, size))
    names = [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)]
    for k in range(n):
        mujoco.mj_resetData(model, data)
        data.qpos[:3] = [0.0, 0.0, RESET_HEIGHT]
        mujoco.mju_euler2Quat(data.qpos[3:7], rng.uniform(-RESET_RPY, RESET_RPY, 3), "XYZ")
        # pbrsc draws the base's centre-of-mass velocity and the angular
        # velocity in the world frame; MuJoCo's free joint takes the body
        # origin's velocity (world frame) and the angular velocity in the body frame.
        v_com = rng.uniform(-RESET_LIN, RESET_LIN, 3)
        w_world = rng.uniform(-RESET_ANG, RESET_ANG, 3)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, data.qpos[3:7])
        rot = rot.reshape(3, 3)
        data.qvel[:3] = v_com - np.cross(w_world, rot @ model.body_ipos[1])
        data.qvel[3:6] = rot.T @ w_world
        for name in names:
            lo, hi = RESET_RANGES[_part(name)]
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = rng.uniform(lo, hi)
            data.qvel[model.jnt_dofadr[model.joint(name).id]] = rng.uniform(-RESET_QD, RESET_QD)
        mujoco.mj_forward(model, data)
        mujoco.mj_getState(model, data, states[k], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return states


def random_targets(n, control_steps, rng):
    """PD targets: the default pose plus uniform actions in [-1, 1] (pbrsc's
    env bench), each held for DECIMATION physics steps."""
    default = np.array([DEFAULT_POSE.get(_part(n_), 0.0) for n_ in JOINT_ORDER])
    actions = rng.uniform(-1.0, 1.0, (n, control_steps, len(JOINT_ORDER)))
    return np.repeat(default + actions, DECIMATION, axis=1)


def measure(model, n_robots, threads, control_steps, repeats, seed=7):
    """Physics robot-steps/s of `mujoco.rollout` over n_robots from reset
    states, best and worst of `repeats` rollouts, and the share of robots
    below 0.3 m (fallen) at the end."""
    rng = np.random.default_rng(seed)
    states = initial_states(model, n_robots, rng)
    controls = random_targets(n_robots, control_steps, rng)
    lo, hi, out = timed_rollout(model, states, controls, threads, repeats)
    fallen = float(np.mean(out[:, -1, 1 + 2] < 0.3))  # state = time, qpos...; qpos[2] is z
    return lo, hi, fallen


def timed_rollout(model, states, controls, threads, repeats):
    """`mujoco.rollout` of `controls` (robots x physics steps x actuators)
    from `states`, `repeats` times after a warm-up that builds the thread
    pool: the worst and best robot-steps/s, and the last rollout's states."""
    import mujoco
    from mujoco import rollout

    n_robots, nstep = controls.shape[0], controls.shape[1]
    datas = [mujoco.MjData(model) for _ in range(threads)]
    out = np.zeros((n_robots, nstep, states.shape[1]))
    rates = []
    for _ in range(repeats + 1):
        start = time.perf_counter()
        rollout.rollout(model, datas, states, controls, state=out, persistent_pool=threads > 1)
        rates.append(n_robots * nstep / (time.perf_counter() - start))
    if threads > 1:
        rollout.shutdown_persistent_pool()
    return min(rates[1:]), max(rates[1:]), out
