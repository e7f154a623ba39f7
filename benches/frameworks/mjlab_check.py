"""The emitted reward inside mjlab, checked against mjlab's own terms, resets included.

Run (needs a Python with mjlab 1.6.0 and a torch that has `torch.jit.script`,
e.g. torch 2.15.0; `pip install mjlab==1.6.0 torch==2.15.0`):

    cargo build --release
    python benches/frameworks/mjlab_check.py [--envs 4] [--steps 120]

It compiles `benches/frameworks/mjlab_go1.reward` (mjlab's
`track_linear_velocity` and `action_rate_l2` written in the language, and the
first as a potential of weight 2) for the Go2 robot file, emits it as Python,
wires it into mjlab's `Mjlab-Velocity-Flat-Unitree-Go1` task with
`mjlab_wire` (joints mapped by name: Go1's and Go2's are named alike), and
steps 0.5 s episodes with random actions. Per env per step it compares:

- each plain pbrsc term with mjlab's own term of the same name and weight;
- the potential term with 2 (Phi(s') - Phi(s)), Phi being mjlab's own
  `track_linear_velocity` value at each reward call, and at an episode's
  first step Phi(s) that of the state the episode starts from (evaluated
  after `env.step` or `env.reset` returns: commands resampled, the state
  written and forwarded), 0 at the step that ends an episode (pbrsc's rule);
- that `Episode_Reward/<term>` is logged for each pbrsc term, and that the
  reward buffer equals the sum of mjlab's and pbrsc's terms.

It prints the largest differences and exits 1 if any exceeds 1e-6.
"""

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TASK = "Mjlab-Velocity-Flat-Unitree-Go1"


def emit(pbrsc, out):
    spec = HERE / "mjlab_go1.reward"
    subprocess.run([str(pbrsc), "compile", str(spec), "--emit", "python", "--out", str(out)], check=True)
    loader = importlib.util.spec_from_file_location("pbrsc_reward", out)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--pbrsc", type=Path, default=ROOT / "target" / "release" / "pbrsc")
    args = parser.parse_args()

    import torch
    import mjlab.tasks  # noqa: F401  (registers the tasks)
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.registry import load_env_cfg
    from mjlab.tasks.velocity import mdp

    reward = emit(args.pbrsc, Path(tempfile.mkdtemp()) / "pbrsc_reward.py")
    torch.manual_seed(0)
    cfg = load_env_cfg(TASK)
    cfg.scene.num_envs = args.envs
    cfg.episode_length_s = 0.5
    cfg.seed = 1
    # The reward reads the base frame origin's velocity, as mjlab's terms do.
    reward.mjlab_wire(cfg, command="twist", base_velocity="link")
    env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
    manager = env.reward_manager
    names = list(manager.active_terms)
    col = {name: i for i, name in enumerate(names)}
    std = math.sqrt(0.25)

    def phi(env):
        return mdp.track_linear_velocity(env, std=std, command_name="twist")

    env.reset()
    phi_prev = phi(env).clone()
    worst = {"track_linear_velocity": 0.0, "action_rate_l2": 0.0, "track_pot": 0.0, "total": 0.0}
    resets, first_steps = 0, 0
    logged = set()
    for _ in range(args.steps):
        action = 2 * torch.rand(env.num_envs, env.action_manager.total_action_dim) - 1
        was_first = env.episode_length_buf == 0
        _, rew, terminated, time_outs, extras = env.step(action)
        step = manager._step_reward  # value * weight per term, this step
        dt = env.step_dt
        for ours, theirs in (("lin_vel", "track_linear_velocity"), ("action_rate", "action_rate_l2")):
            gap = (step[:, col[ours]] - step[:, col[theirs]]).abs().max()
            worst[theirs] = max(worst[theirs], float(gap))
        done = terminated | time_outs
        # Phi(s') of this step's resulting state: mjlab's term value at the reward call.
        phi_next = step[:, col["track_linear_velocity"]] / 2.0
        want = torch.where(done, torch.zeros_like(phi_next), 2.0 * (phi_next - phi_prev))
        got = step[:, col["track_pot"]] * dt
        worst["track_pot"] = max(worst["track_pot"], float((got - want).abs().max()))
        first_steps += int(was_first.sum())
        total = (step * dt).sum(dim=1)
        worst["total"] = max(worst["total"], float((total - rew).abs().max()))
        logged.update(k for k in extras.get("log", {}) if k.startswith("Episode_Reward/"))
        # Phi(s) of the next step: mjlab's term value at this reward call, but
        # for the envs just reset, that of the state their episode starts from.
        phi_prev = torch.where(done, phi(env), phi_next).clone()
        resets += int(done.sum())
    missing = [n for n in reward.TERMS if "Episode_Reward/" + n not in logged]
    print(f"{TASK}, {env.num_envs} envs, {args.steps} steps, {resets} resets, "
          f"{first_steps} first steps of episodes")
    for name, gap in worst.items():
        print(f"  max |pbrsc - reference| {name:<24} {gap:.2e}")
    print(f"  Episode_Reward/<term> logged for every pbrsc term: {not missing} {missing or ''}")
    env.close()
    return 1 if missing or any(g > 1e-6 for g in worst.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
