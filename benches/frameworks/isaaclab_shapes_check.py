"""The emitted reward's Isaac Lab adapter on Isaac Lab's API shapes and order of operations.

Isaac Lab needs Isaac Sim, which cannot be installed here, so this runs the
adapter (`isaaclab_wire`, `isaaclab_signals`) against a stand-in: a fake
`isaaclab.managers` (`ManagerTermBase(cfg, env)`, term configs; class terms
built as `func(cfg=..., env=...)` and called with exactly their `params`, as
Isaac Lab checks) and an env whose `step` runs Isaac Lab's order (ManagerBasedRLEnv
at commit 017acff: physics, episode counter, terminations, rewards, then
`_reset_idx` (state written, reward manager reset before the command manager
resamples), then the command update, then the observations), on a random
state with the data names of `ArticulationData` and joints in another order
than the spec's. Needs torch and `cargo build --release`:

    python benches/frameworks/isaaclab_shapes_check.py [PATH/TO/pbrsc]

It checks the potential term against 2 (Phi(s') - Phi(s)) with Phi(s0) of the
post-reset state (new command), every plain term against its formula, and
exits 1 on a difference above 1e-6.
"""

import inspect
import sys
import tempfile
import types
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mjlab_check  # noqa: E402  (its `emit`)

JOINTS = [f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")]


def fake_isaaclab():
    managers = types.ModuleType("isaaclab.managers")

    class ManagerTermBase:
        def __init__(self, cfg, env):
            self.cfg, self._env = cfg, env

    class TermCfg:
        def __init__(self, func=None, weight=1.0, params=None):
            self.func, self.weight, self.params = func, weight, params or {}

    class ObservationGroupCfg:
        pass

    managers.ManagerTermBase = ManagerTermBase
    managers.RewardTermCfg = managers.ObservationTermCfg = TermCfg
    managers.ObservationGroupCfg = ObservationGroupCfg
    sys.modules["isaaclab"] = types.ModuleType("isaaclab")
    sys.modules["isaaclab.managers"] = managers
    return managers


def build(cfg, env, base):
    """Isaac Lab's term construction: a class func becomes func(cfg=, env=), and
    its __call__'s arguments after env must be exactly the params' keys."""
    func = cfg.func(cfg=cfg, env=env) if isinstance(cfg.func, type) else cfg.func
    if isinstance(cfg.func, type) and not isinstance(func, base):
        raise TypeError("class terms must subclass ManagerTermBase")
    args = list(inspect.signature(func.__call__).parameters)[1:]
    if sorted(args) != sorted(cfg.params):
        raise ValueError(f"term arguments {args} do not match params {list(cfg.params)}")
    return func


class Env:
    def __init__(self, cfg, managers, n=4, length=12, seed=0):
        self.g = torch.Generator().manual_seed(seed)
        self.num_envs, self.device, self.step_dt, self.length = n, "cpu", 0.02, length
        self.common_step_counter = 0
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        data = types.SimpleNamespace()
        self.data = data
        data.joint_names = JOINTS
        self.scene = {"robot": types.SimpleNamespace(data=data, joint_names=JOINTS)}
        self.cmd = torch.zeros(n, 3)
        self.command_manager = types.SimpleNamespace(get_command=lambda name: self.cmd)
        self.action_manager = types.SimpleNamespace(action=torch.zeros(n, 12))
        self.termination_manager = types.SimpleNamespace(
            terminated=torch.zeros(n, dtype=torch.bool), time_outs=torch.zeros(n, dtype=torch.bool))
        self.randomize(torch.arange(n))
        self.resample(torch.arange(n))
        self.rewards = {k: (v, build(v, self, managers.ManagerTermBase)) for k, v in vars(cfg.rewards).items()}
        self.observers = [build(t, self, managers.ManagerTermBase) for g in vars(cfg.observations).values()
                          for t in vars(g).values() if hasattr(t, "func")]

    def rand(self, *shape):
        return torch.rand(*shape, generator=self.g) * 2 - 1

    def randomize(self, ids):
        d, n = self.data, self.num_envs
        for name, shape in [("root_lin_vel_b", (3,)), ("root_ang_vel_b", (3,)), ("joint_pos", (12,)),
                            ("joint_vel", (12,))]:
            full = getattr(d, name, torch.zeros(n, *shape))
            full[ids] = self.rand(len(ids), *shape)
            setattr(d, name, full)
        d.root_pos_w = torch.zeros(n, 3)
        d.projected_gravity_b = torch.tensor([0.0, 0.0, -1.0]).repeat(n, 1)
        d.default_joint_pos = torch.zeros(n, 12)
        d.joint_pos_limits = torch.stack([-torch.ones(n, 12), torch.ones(n, 12)], dim=-1)

    def resample(self, ids):
        self.cmd[ids] = self.rand(len(ids), 3)

    def step(self, action):
        self.action_manager.action = action.clone()
        self.randomize(torch.arange(self.num_envs))  # physics
        self.episode_length_buf += 1
        self.common_step_counter += 1
        t = self.termination_manager
        t.time_outs = self.episode_length_buf >= self.length
        t.terminated = (torch.rand(self.num_envs, generator=self.g) < 0.05) & ~t.time_outs
        self.at_reward = self.probe(self)
        values = {k: func(self, **cfg.params) * cfg.weight * self.step_dt for k, (cfg, func) in self.rewards.items()}
        done = (t.terminated | t.time_outs).nonzero().flatten()
        if len(done):
            self.randomize(done)                          # reset events: the state written
            for _, func in self.rewards.values():         # reward manager reset ...
                if hasattr(func, "reset"):
                    func.reset(env_ids=done)
            self.resample(done)                           # ... before the command manager's
            self.action_manager.action[done] = 0.0
            self.episode_length_buf[done] = 0
        for obs in self.observers:                        # observations, last
            obs(self)
        return values

    def reset(self):
        ids = torch.arange(self.num_envs)
        self.randomize(ids)
        for _, func in self.rewards.values():
            if hasattr(func, "reset"):
                func.reset(env_ids=ids)
        self.resample(ids)
        for obs in self.observers:
            obs(self)


def main():
    pbrsc = Path(sys.argv[1]) if len(sys.argv) > 1 else mjlab_check.ROOT / "target" / "release" / "pbrsc"
    managers = fake_isaaclab()
    module = mjlab_check.emit(pbrsc, Path(tempfile.mkdtemp()) / "pbrsc_reward.py")
    cfg = types.SimpleNamespace(rewards=types.SimpleNamespace(), observations=types.SimpleNamespace())
    module.isaaclab_wire(cfg, command="base_velocity")
    def phi(env):
        v, c = env.data.root_lin_vel_b, env.cmd
        return torch.exp(-(((c[:, :2] - v[:, :2]) ** 2).sum(1) + v[:, 2] ** 2) / 0.25)

    Env.probe = staticmethod(phi)
    env = Env(cfg, managers)
    order = [JOINTS.index(j) for j in module.JOINTS]

    env.reset()
    prev, prev_a = phi(env), torch.zeros(env.num_envs, 12)
    worst, first = {"lin_vel": 0.0, "action_rate": 0.0, "track_pot": 0.0}, 0
    for _ in range(100):
        a = env.rand(env.num_envs, 12)
        first += int((env.episode_length_buf == 0).sum())
        values = env.step(a)
        t = env.termination_manager
        done = t.terminated | t.time_outs
        now = phi_at_reward = env.at_reward  # Phi(s'), at the reward call
        want = {
            "lin_vel": 2.0 * env.step_dt * now,
            "action_rate": -0.1 * env.step_dt * ((a[:, order] - prev_a[:, order]) ** 2).sum(1),
            "track_pot": torch.where(done, torch.zeros_like(now), 2.0 * (phi_at_reward - prev)),
        }
        for k in worst:
            worst[k] = max(worst[k], float((values[k] - want[k]).abs().max()))
        prev = torch.where(done, phi(env), phi_at_reward)
        prev_a = torch.where(done[:, None], torch.zeros_like(a), a)
    print(f"Isaac Lab stand-in, {env.num_envs} envs, 100 steps, {first} first steps of episodes")
    for k, gap in worst.items():
        print(f"  max |pbrsc - reference| {k:<12} {gap:.2e}")
    return 1 if any(g > 1e-6 for g in worst.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
