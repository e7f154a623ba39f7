"""pbrsc side by side with its peers (MuJoCo, PyTorch, torch.compile), measured in one run.

Usage, from anywhere: `python3 benches/peers/run.py [--rounds N] [--quick]`.

It makes its own Python environment (target/peers-venv, from
requirements.txt), builds pbrsc's benchmarks, then alternates each peer's
measurement with pbrsc's own (`cargo bench --bench env -- --steps ...`,
`--bench learner -- --peers`, `--bench eval -- --peers`) for `--rounds`
rounds, so that both sides see the same machine, and prints the ranges over
rounds and their ratios. Nothing of pbrsc's is taken from anywhere but this run.
"""

import argparse
import hashlib
import os
import re
import subprocess
import sys
import venv
from pathlib import Path

try:
    import numpy as np
except ImportError:  # the interpreter that starts the run: it re-runs itself in the venv
    np = None

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VENV = ROOT / "target" / "peers-venv"
REQUIREMENTS = HERE / "requirements.txt"
N_ROBOTS, CONTROL_STEPS = 512, 50
# pbrsc's physics: (env bench setting, what it is). Add a new engine's setting here.
ENGINES = [
    ("articulated", "pbrsc's articulated engine, 1 kHz (the default: armature, exact joints)"),
    ("multibody", "rapier multibody, 1 kHz (armature, exact joints)"),
    ("impulse", "rapier impulse joints, 1 kHz (no armature)"),
]


class PeersError(Exception):
    """A step of the run failed; the message says which and why."""


def venv_python():
    return VENV / "bin" / "python"


def ensure_venv():
    """Creates or updates target/peers-venv when requirements.txt changed."""
    stamp = VENV / "requirements.sha256"
    want = hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()
    if stamp.exists() and stamp.read_text() == want and venv_python().exists():
        return
    print(f"setting up {VENV.relative_to(ROOT)} from {REQUIREMENTS.relative_to(ROOT)} ...", flush=True)
    if not venv_python().exists():
        venv.EnvBuilder(with_pip=True, symlinks=os.name != "nt").create(VENV)
    result = subprocess.run([str(venv_python()), "-m", "pip", "install", "-q", "-r", str(REQUIREMENTS)])
    if result.returncode != 0:
        raise PeersError(f"pip could not install {REQUIREMENTS.relative_to(ROOT)} (exit {result.returncode})")
    stamp.write_text(want)


def cargo(args, env=None, capture=True):
    full_env = dict(os.environ, **(env or {}))
    result = subprocess.run(
        ["cargo", *args], cwd=ROOT, env=full_env, text=True,
        stdout=subprocess.PIPE if capture else None, stderr=subprocess.PIPE if capture else None,
    )
    if result.returncode != 0:
        tail = "\n".join((result.stderr or "").splitlines()[-15:])
        raise PeersError(f"`cargo {' '.join(args)}` failed (exit {result.returncode}):\n{tail}")
    return result.stdout


def build_pbrsc():
    print("building pbrsc's benchmarks and binary (release) ...", flush=True)
    cargo(["bench", "--no-run", "--bench", "env", "--bench", "learner", "--bench", "eval"], capture=False)
    cargo(["build", "--release", "--bin", "pbrsc"], capture=False)
    return ROOT / "target" / "release" / "pbrsc"


def pbrsc_physics(setting, threads):
    out = cargo(["bench", "--bench", "env", "--", "--steps", setting, str(N_ROBOTS), str(threads), str(CONTROL_STEPS)])
    m = re.search(r"([0-9.]+) physics robot-steps/s", out)
    if not m:
        raise PeersError(f"the env bench printed no robot-steps/s for `{setting}`:\n{out}")
    return float(m.group(1))


def pbrsc_keyed(bench, threads):
    """`key seconds` lines of a bench run with `--peers`."""
    out = cargo(["bench", "--bench", bench, "--", "--peers"], env={"RAYON_NUM_THREADS": str(threads)})
    values = {k: float(v) for k, v in re.findall(r"^peers (\w+) ([0-9.eE+-]+)$", out, re.M)}
    if not values:
        raise PeersError(f"the {bench} bench printed no `peers` lines:\n{out}")
    return values


def span(values, fmt):
    """The range of a figure over rounds (one value when they agree)."""
    lo, hi = min(values), max(values)
    return fmt(lo) if lo == hi or fmt(lo) == fmt(hi) else f"{fmt(lo)}-{fmt(hi)}"


def ratio_span(a, b, best=min):
    """a/b of the best of each side (the least disturbed rounds; `best` is
    `min` for times, `max` for rates), then the range of a/b over rounds
    measured side by side."""
    rounds = span([x / y for x, y in zip(a, b)], lambda r: f"{r:.2f}x")
    return f"{best(a) / best(b):.2f}x" + (f" (rounds {rounds})" if len(a) > 1 else "")


def rate(v):
    return f"{v / 1e3:.1f}k"


def ms(v):
    return f"{v * 1e3:.1f} ms" if v >= 1e-2 else f"{v * 1e6:.0f} us"


def physics(rounds, quick):
    import mujoco_robot

    model, _, report = mujoco_robot.build_model(ROOT / "assets" / "mit_humanoid.urdf")
    print("\nMuJoCo model from assets/mit_humanoid.urdf:")
    for line in report:
        print(f"  {line}")
    print(f"\nphysics: {N_ROBOTS} robots, PD 30/5 clipped to the URDF's efforts, random targets held 10 steps, "
          f"{CONTROL_STEPS} control steps from reset states; robot-steps/s")
    settings = ENGINES[:1] if quick else ENGINES
    for threads in (1, 2):
        mj, ours, fallen = [], {s: [] for s, _ in settings}, []
        for _ in range(rounds):
            lo, hi, f = mujoco_robot.measure(model, N_ROBOTS, threads, CONTROL_STEPS, repeats=2)
            mj.append(hi)
            fallen.append(f)
            for s, _ in settings:
                ours[s].append(pbrsc_physics(s, threads))
        print(f"  {threads} thread{'s' if threads > 1 else ''}: MuJoCo 4.0 rollout (Euler, 1 kHz) "
              f"{span(mj, rate)}  ({100 * max(fallen):.0f}% of robots below 0.3 m at the end)")
        for s, what in settings:
            print(f"    pbrsc {s:<8} {span(ours[s], rate):>13}  {ratio_span(ours[s], mj, max):>12} of MuJoCo   {what}")


def export_robot(robot):
    """pbrsc's MJCF of a robot file and its driving description, in target/peers-robots/."""
    out = ROOT / "target" / "peers-robots" / Path(robot).parent.name
    out.mkdir(parents=True, exist_ok=True)
    xml, meta = out / "robot.xml", out / "meta.json"
    cargo(["bench", "--bench", "env", "--", "--mjcf", str(xml), str(meta)],
          env={"PBRSC_BENCH_ROBOT": str(Path(robot).resolve())})
    return xml, meta


def robot_physics(robot, rounds):
    """One robot file: speed against MuJoCo on the MJCF pbrsc writes, and the
    behaviour protocol on both engines."""
    import json
    import mujoco_exported

    env = {"PBRSC_BENCH_ROBOT": str(Path(robot).resolve())}
    model, meta = mujoco_exported.load(*export_robot(robot))
    print(f"\n{robot}: {meta['robot']}, {len(meta['joint_order'])} joints, {meta['bodies']} bodies, "
          f"{meta['mass']:.2f} kg, physics {1 / meta['dt']:.0f} Hz, decimation {meta['decimation']}")
    steps = max(1, round(0.5 / (meta["dt"] * meta["decimation"])))
    for threads in (1, 2):
        mj, ours = [], []
        for _ in range(rounds):
            mj.append(mujoco_exported.measure(model, meta, N_ROBOTS, threads, steps, repeats=2)[1])
            out = cargo(["bench", "--bench", "env", "--", "--steps", "articulated", str(N_ROBOTS), str(threads), str(steps)], env=env)
            ours.append(float(re.search(r"([0-9.]+) physics robot-steps/s", out).group(1)))
        print(f"  {threads} thread{'s' if threads > 1 else ''}: MuJoCo {span(mj, rate)}, pbrsc articulated "
              f"{span(ours, rate)}: {ratio_span(ours, mj, max)} of MuJoCo")
    theirs = mujoco_exported.behaviour(model, meta)
    ours = json.loads(cargo(["bench", "--bench", "env", "--", "--behaviour"], env=env).strip().splitlines()[-1])
    print("  behaviour, 64 robots from reset states (mean +- sd over robots): pbrsc | MuJoCo")
    for key, fig, what in [("settle", "final_z", "settle 2 s: base height (m)"),
                           ("settle", "final_q_err", "settle 2 s: mean |q - q_default| (rad)"),
                           ("settle", "fail_time", "settle 2 s: time to failure (s, 2 = none)"),
                           ("random", "fail_time", "random actions 4 s: time to failure (s, 4 = none)"),
                           ("random", "mean_z", "random actions: mean base height (m)"),
                           ("random", "mean_foot_force", "random actions: mean vertical foot force (N)")]:
        a, b = np.asarray(ours[key][fig]), np.asarray(theirs[key][fig])
        print(f"    {what:<52} {a.mean():8.3f} +- {a.std():6.3f} | {b.mean():8.3f} +- {b.std():6.3f}")


def learner(rounds):
    import torch_learner

    torch_update, torch_forward, ours_update, ours_forward = [], [], [], []
    for _ in range(rounds):
        u, f = torch_learner.measure(2)
        torch_update.append(u)
        torch_forward.append(f)
        ours = pbrsc_keyed("learner", 2)
        ours_update.append(ours["update"])
        ours_forward.append(ours["forward"])
    import torch

    print(f"\nlearner: actor and critic [256, 256, 256] ELU, 2 threads (PyTorch {torch.__version__} CPU, "
          f"{torch.backends.cpu.get_cpu_capability()})")
    print(f"  PPO update, 24,576 rows   PyTorch {span(torch_update, ms):>16}   pbrsc {span(ours_update, ms):>16}   "
          f"pbrsc {ratio_span(torch_update, ours_update)} faster")
    print(f"  policy forward, 4096 rows PyTorch {span(torch_forward, ms):>16}   pbrsc {span(ours_forward, ms):>16}   "
          f"pbrsc {ratio_span(torch_forward, ours_forward)} faster")


def reward(rounds, pbrsc):
    import torch_reward

    worst = torch_reward.check_against_pbrsc(str(pbrsc), str(ROOT / "specs" / "pbrs.reward"))
    if worst > 1e-4:
        raise PeersError(f"the PyTorch reward differs from `pbrsc eval` by {worst:.1e} (relative): not the same reward")
    # Each side on two threads (PyTorch's best here) and on one.
    eager, compiled, compiled_1, compile_s, ours, ours_2 = [], [], [], [], [], []
    for _ in range(rounds):
        e, c, s = torch_reward.measure(2)
        eager.append(e)
        compiled.append(c)
        compile_s.append(s)
        compiled_1.append(torch_reward.measure(1)[1])
        times = pbrsc_keyed("eval", 1)
        ours.append(times["compiled"])
        ours_2.append(times["compiled_2"])
    print("\nreward: PBRS variant of specs/shaped.reward, 11 terms, 4096 envs, one step "
          f"(PyTorch agrees with `pbrsc eval` term by term to {worst:.0e})")
    print(f"  legged_gym-style eager PyTorch (2 threads) {span(eager, ms):>18}   pbrsc {ratio_span(eager, ours_2)} faster (2 threads)")
    print(f"  torch.compile of it (2 threads)            {span(compiled, ms):>18}   pbrsc {ratio_span(compiled, ours_2)} faster (2 threads)"
          f"   (compiling took {span(compile_s, lambda s: f'{s:.1f} s')})")
    print(f"  torch.compile of it (1 thread)             {span(compiled_1, ms):>18}   pbrsc {ratio_span(compiled_1, ours)} faster (1 thread)")
    print(f"  pbrsc compiled evaluator (2 threads)       {span(ours_2, ms):>18}")
    print(f"  pbrsc compiled evaluator (1 thread)        {span(ours, ms):>18}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2, help="side-by-side rounds per figure (default 2)")
    parser.add_argument("--quick", action="store_true", help="one round, the default engine only")
    parser.add_argument("--only", choices=["reward", "learner", "physics"],
                        help="measure one of the three only (physics needs mujoco and numpy alone)")
    parser.add_argument("--robot", action="append", default=[], metavar="ROBOT.toml",
                        help="also measure this robot file against MuJoCo (speed and behaviour); repeatable")
    parser.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error("--rounds must be at least 1")
    try:
        if not args.inside:
            ensure_venv()
            os.execv(venv_python(), [str(venv_python()), __file__, *sys.argv[1:], "--inside"])
        sys.path.insert(0, str(HERE))
        pbrsc = build_pbrsc()
        rounds = 1 if args.quick else args.rounds
        print(f"\n{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
        if args.only in (None, "reward"):
            reward(rounds, pbrsc)
        if args.only in (None, "learner"):
            learner(rounds)
        if args.only in (None, "physics"):
            physics(rounds, args.quick)
            for robot in args.robot:
                robot_physics(robot, rounds)
        print(f"\nload average {os.getloadavg()[0]:.1f} at the end")
    except PeersError as e:
        sys.exit(f"peers: {e}")


if __name__ == "__main__":
    main()
