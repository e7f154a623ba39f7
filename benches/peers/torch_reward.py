"""PyTorch peer of pbrsc's evaluator: the study's PBRS reward written as legged_gym writes rewards.

`LeggedReward` is the reward part of a legged_gym `LeggedRobot`: one
`_reward_<name>` method per term over the env buffers, scales multiplied by
dt at start-up, `compute_reward` summing `reward * scale` term by term, the
potential-based terms as the study's fork writes them
(`w * dt * (not reset) * (Phi(s') - Phi(s)) / dt`), and the action history
updated after the reward, as `post_physics_step` does. Every term of the PBRS
variant of `specs/shaped.reward` (which includes `specs/baseline.reward`), in
pbrsc's term order, so that `pbrsc eval` can check it term by term
(`check_against_pbrsc`).
"""

import csv
import math
import subprocess
import tempfile
import time
from pathlib import Path

import torch

from timing import median_time

SIGMA, DT, DT_RATE, Z_DES, Z_NOMINAL = 0.5, 0.01, 0.1, 0.62, 0.6565
TERMS = [
    # (name, scale): the baseline's weights, then the PBRS weights (1.0 each).
    ("lin_vel", 10.0),
    ("ang_vel", 5.0),
    ("action_rate", -1e-3),
    ("action_rate2", -1e-4),
    ("torques", -1e-4),
    ("torque_limits", -0.01),
    ("joint_limits", -10.0),
    ("termination", -100.0),
    ("orientation", 1.0),
    ("height", 1.0),
    ("joint_reg", 1.0),
]
POTENTIALS = ["orientation", "height", "joint_reg"]


class LeggedReward:
    """The env buffers a reward reads, and legged_gym's reward machinery over them."""

    def __init__(self, n_envs):
        self.num_envs, self.dt = n_envs, DT
        z = lambda *shape: torch.zeros(*shape)  # noqa: E731
        self.commands, self.base_lin_vel, self.base_ang_vel = z(n_envs, 3), z(n_envs, 3), z(n_envs, 3)
        self.projected_gravity, self.root_height = z(n_envs, 3), z(n_envs)
        self.dof_pos, self.torques, self.actions = z(n_envs, 10), z(n_envs, 10), z(n_envs, 10)
        self.last_actions, self.last_last_actions = z(n_envs, 10), z(n_envs, 10)
        self.dof_pos_limits, self.torque_limits = z(10, 2), z(10)
        self.reset_buf, self.terminated = z(n_envs), z(n_envs)
        self.rew_buf, self.terms = z(n_envs), z(len(TERMS), n_envs)
        self.phi_prev = {name: z(n_envs) for name in POTENTIALS}
        self.soft_dof_pos_limit, self.soft_torque_limit = 0.9, 0.8
        self._prepare_reward_function()

    def _prepare_reward_function(self):
        # legged_gym multiplies every scale by dt once.
        self.reward_scales = {name: scale * self.dt for name, scale in TERMS}
        self.reward_names = [name for name, _ in TERMS]
        self.reward_functions = [getattr(self, "_reward_" + name) for name in self.reward_names]

    def set_limits(self, q_lo, q_hi, tau_max):
        """Soft limits at `soft_dof_pos_limit` of the range about its middle, as legged_gym."""
        middle, half = (q_lo + q_hi) / 2, (q_hi - q_lo) / 2 * self.soft_dof_pos_limit
        self.dof_pos_limits[:, 0], self.dof_pos_limits[:, 1] = middle - half, middle + half
        self.torque_limits[:] = tau_max

    def compute_reward(self):
        self.rew_buf[:] = 0.0
        for i, fn in enumerate(self.reward_functions):
            rew = fn() * self.reward_scales[self.reward_names[i]]
            self.terms[i] = rew
            self.rew_buf += rew
        # post_physics_step: the action history moves on after the reward.
        self.last_last_actions[:] = self.last_actions
        self.last_actions[:] = self.actions
        return self.rew_buf

    def reset_idx(self, env_ids):
        self.last_actions[env_ids] = 0.0
        self.last_last_actions[env_ids] = 0.0
        for name in POTENTIALS:
            self.phi_prev[name][env_ids] = getattr(self, "_phi_" + name)()[env_ids]

    # ---- baseline terms
    def _reward_lin_vel(self):
        error = (self.commands[:, :2] - self.base_lin_vel[:, :2]) / (1.0 + torch.abs(self.commands[:, :2]))
        return torch.exp(-torch.sum(torch.square(error), dim=1) / SIGMA)

    def _reward_ang_vel(self):
        error = (self.commands[:, 2] - self.base_ang_vel[:, 2]) * 2.0 / math.pi
        return torch.exp(-torch.square(error) / SIGMA)

    def _reward_action_rate(self):
        return torch.sum(torch.square((self.actions - self.last_actions) / DT_RATE), dim=1)

    def _reward_action_rate2(self):
        second = self.actions - 2.0 * self.last_actions + self.last_last_actions
        return torch.sum(torch.square(second / DT_RATE), dim=1)

    def _reward_torques(self):
        return torch.sum(torch.square(self.torques), dim=1)

    def _reward_torque_limits(self):
        over = torch.abs(self.torques) - self.torque_limits * self.soft_torque_limit
        return torch.sum(over.clip(min=0.0), dim=1)

    def _reward_joint_limits(self):
        out_of_limits = -(self.dof_pos - self.dof_pos_limits[:, 0]).clip(max=0.0)
        out_of_limits += (self.dof_pos - self.dof_pos_limits[:, 1]).clip(min=0.0)
        return torch.sum(out_of_limits, dim=1)

    def _reward_termination(self):
        return self.terminated

    # ---- potentials and their PBRS terms
    def _phi_orientation(self):
        return torch.exp(-torch.sum(torch.square(self.projected_gravity[:, :2]), dim=1) / SIGMA)

    def _phi_height(self):
        return torch.exp(-torch.square((self.root_height - Z_DES) / Z_NOMINAL) / SIGMA)

    def _phi_joint_reg(self):
        q = self.dof_pos
        sq = lambda x: torch.exp(-torch.square(x) / SIGMA)  # noqa: E731
        return (sq(q[:, 0]) + sq(q[:, 5]) + sq(q[:, 1] - q[:, 6]) + sq(q[:, 2] + q[:, 7])) / 4.0

    def _potential(self, name):
        phi = getattr(self, "_phi_" + name)()
        rew = (1.0 - self.reset_buf) * (phi - self.phi_prev[name]) / self.dt
        self.phi_prev[name][:] = phi
        return rew

    def _reward_orientation(self):
        return self._potential("orientation")

    def _reward_height(self):
        return self._potential("height")

    def _reward_joint_reg(self):
        return self._potential("joint_reg")


def fill_random(r, generator, done_rate=0.01):
    """Signals in the ranges of benches/eval.rs's batch."""
    n = r.num_envs
    u = lambda *shape, lo=-1.5, hi=1.5: torch.rand(*shape, generator=generator) * (hi - lo) + lo  # noqa: E731
    r.commands[:], r.base_lin_vel[:], r.base_ang_vel[:] = u(n, 3), u(n, 3), u(n, 3)
    r.projected_gravity[:], r.root_height[:] = u(n, 3), u(n)
    r.dof_pos[:], r.actions[:] = u(n, 10), u(n, 10)
    r.torques[:] = u(n, 10, lo=-90.0, hi=90.0)
    r.reset_buf[:] = (torch.rand(n, generator=generator) < done_rate).float()
    r.terminated[:] = 0.0
    r.set_limits(torch.full((10,), -1.5), torch.full((10,), 1.5), torch.full((10,), 72.0))


def measure(threads, n_envs=4096):
    """(eager seconds, torch.compile seconds, compile wall seconds) per reward call."""
    torch.set_num_threads(threads)
    generator = torch.Generator().manual_seed(2023)
    eager = LeggedReward(n_envs)
    fill_random(eager, generator)
    eager.reset_idx(torch.arange(n_envs))
    t_eager = median_time(eager.compute_reward)
    compiled_env = LeggedReward(n_envs)
    fill_random(compiled_env, generator)
    compiled_env.reset_idx(torch.arange(n_envs))
    compiled = torch.compile(compiled_env.compute_reward)
    with torch.no_grad():
        start = time.perf_counter()
        compiled()
        compile_seconds = time.perf_counter() - start
        t_compiled = median_time(compiled)
    return t_eager, t_compiled, compile_seconds


# ---- the cross-check against pbrsc's compiled evaluator

SIGNAL_COLUMNS = (
    ["z"] + [f"v[{i}]" for i in range(3)] + [f"omega[{i}]" for i in range(3)]
    + [f"g[{i}]" for i in range(3)] + [f"cmd[{i}]" for i in range(3)]
    + [f"{s}[{j}]" for s in ("q", "q_lo", "q_hi", "tau", "tau_max", "a") for j in range(10)]
    + ["dt", "failed", "timeout", "done"]
)


def _trajectory(rows, generator):
    u = lambda lo, hi: float(torch.rand(1, generator=generator) * (hi - lo) + lo)  # noqa: E731
    out = []
    for _ in range(rows):
        row = {c: u(-1.5, 1.5) for c in SIGNAL_COLUMNS}
        row.update({f"q_lo[{j}]": -1.3 for j in range(10)})
        row.update({f"q_hi[{j}]": 1.4 for j in range(10)})
        row.update({f"tau_max[{j}]": 72.0 for j in range(10)})
        row.update({f"tau[{j}]": u(-90.0, 90.0) for j in range(10)})
        ended = u(0.0, 1.0) < 0.15
        failed = ended and u(0.0, 1.0) < 0.5
        row.update({"dt": DT, "failed": float(failed), "timeout": float(ended and not failed), "done": float(ended)})
        out.append(row)
    return out


def _load(r, row):
    t = lambda names: torch.tensor([[row[n] for n in names]], dtype=torch.float32)  # noqa: E731
    r.root_height[:] = row["z"]
    r.base_lin_vel[:] = t([f"v[{i}]" for i in range(3)])
    r.base_ang_vel[:] = t([f"omega[{i}]" for i in range(3)])
    r.projected_gravity[:] = t([f"g[{i}]" for i in range(3)])
    r.commands[:] = t([f"cmd[{i}]" for i in range(3)])
    r.dof_pos[:], r.torques[:], r.actions[:] = (t([f"{s}[{j}]" for j in range(10)]) for s in ("q", "tau", "a"))
    r.set_limits(*(t([f"{s}[{j}]" for j in range(10)])[0] for s in ("q_lo", "q_hi", "tau_max")))
    r.reset_buf[:], r.terminated[:] = row["done"], row["failed"]


def check_against_pbrsc(pbrsc, spec, rows=80, seed=5):
    """Largest relative difference, over every term of every row, between this
    reward and `pbrsc eval SPEC --trajectory` on one random trajectory with
    episode ends. `pbrsc eval` starts an episode at the first row and after
    every row with `done`, resetting on that row's signals; so does this."""
    generator = torch.Generator().manual_seed(seed)
    trajectory = _trajectory(rows, generator)
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "trajectory.csv", Path(tmp) / "rewards.csv"
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=SIGNAL_COLUMNS)
            writer.writeheader()
            writer.writerows(trajectory)
        subprocess.run([pbrsc, "eval", spec, "--trajectory", str(path), "--out", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
        with out.open() as f:
            theirs = list(csv.DictReader(f))
    r, worst, new_episode = LeggedReward(1), 0.0, True
    for row, want in zip(trajectory, theirs, strict=True):
        _load(r, row)
        if new_episode:
            r.reset_idx(torch.arange(1))
        r.compute_reward()
        for i, (name, _) in enumerate(TERMS):
            got, expect = float(r.terms[i, 0]), float(want[name])
            worst = max(worst, abs(got - expect) / max(abs(expect), 1e-3))
        new_episode = row["done"] == 1.0
    return worst
