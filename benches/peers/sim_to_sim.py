"""A trained policy in pbrsc and in MuJoCo, side by side: the sim-to-sim table.

Usage, from anywhere: `python3 benches/peers/sim_to_sim.py RUN[@ITERATION]... [--seconds 10] [--robots 16]`.

For each run folder it exports the policy with `pbrsc export RUN --mujoco`
(into target/sim-to-sim/<run>/), plays it in pbrsc (`pbrsc play`, pbrsc's
random reset, mean action) and in MuJoCo through the exported runner
(`run_mujoco.py`'s `play`: the exported contact from standing and from
pbrsc's random reset, MuJoCo's default contact from standing), at each
command, and prints one Markdown table per run. The settled figures are
from 1 s into each episode in both. A MuJoCo figure is "within 5 %" when
its settled forward velocity (and yaw rate, where one is commanded) is
within 5 % of pbrsc's. Findings go to target/sim-to-sim/sim_to_sim.json
before they are printed. It uses run.py's venv (target/peers-venv).
"""

import argparse
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import run as peers  # noqa: E402  (the venv and the build, shared with the physics bench)

COMMANDS = ["1.0,0,0", "0.5,0,0", "0.5,0,1.0"]
# (label, exported model, start): the cases MuJoCo plays.
CASES = [
    ("exported, standing", "robot.xml", "standing"),
    ("exported, random reset", "robot.xml", "random"),
    ("MuJoCo default, standing", "robot_default_contact.xml", "standing"),
]
TOLERANCE = 0.05


def pbrsc_play(pbrsc, run, iteration, command, seconds, robots, out):
    args = [str(pbrsc), "play", str(run), "--command", command, "--seconds", str(seconds),
            "--envs", str(robots), "--no-animation", "--out", str(out)]
    if iteration is not None:
        args += ["--checkpoint", str(iteration)]
    result = subprocess.run(args, capture_output=True, text=True)
    if result.returncode != 0:
        raise peers.PeersError(f"`{' '.join(args)}` failed:\n{result.stderr}")
    s = json.loads((out / "summary.json").read_text())
    return {"falls": s["falls"], "settled_vx": s["settled"]["mean_vx"],
            "settled_yaw_rate": s["settled"]["mean_yaw_rate"], "mean_height": s["mean_height"],
            "iteration": s["iteration"]}


def export(pbrsc, run, iteration, out):
    args = [str(pbrsc), "export", str(run), "--mujoco", str(out)]
    if iteration is not None:
        args += ["--checkpoint", str(iteration)]
    result = subprocess.run(args, capture_output=True, text=True)
    if result.returncode != 0:
        raise peers.PeersError(f"`{' '.join(args)}` failed:\n{result.stderr}")
    spec = importlib.util.spec_from_file_location(f"runner_{out.name}", out / "run_mujoco.py")
    runner = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(runner)
    return runner


def within(mine, theirs, command):
    """Whether MuJoCo's settled vx (and yaw rate, if commanded) is within the tolerance of pbrsc's."""
    keys = ["settled_vx"] + (["settled_yaw_rate"] if command[2] != 0 else [])
    for key in keys:
        if theirs[key] is None or abs(theirs[key] - mine[key]) > TOLERANCE * abs(mine[key]):
            return False
    return True


def measure(pbrsc, target, seconds, robots):
    """Every figure of one run folder, as values."""
    run, _, it = target.partition("@")
    run, iteration = Path(run), (int(it) if it else None)
    out = peers.ROOT / "target" / "sim-to-sim" / run.name
    runner = export(pbrsc, run, iteration, out)
    rows = []
    for command in COMMANDS:
        c = [float(x) for x in command.split(",")]
        mine = pbrsc_play(pbrsc, run, iteration, command, seconds, robots, out / f"play-{command}")
        cases = []
        for label, model, start in CASES:
            theirs = runner.play(out, model, c, seconds, robots, start, 1)
            cases.append({"case": label, **theirs, "within": within(mine, theirs, c)})
        rows.append({"command": c, "pbrsc": mine, "mujoco": cases})
    return {"run": run.name, "iteration": rows[0]["pbrsc"]["iteration"], "robots": robots,
            "seconds": seconds, "rows": rows}


def cell(r, command):
    yaw = f", yaw {r['settled_yaw_rate']:.3f}" if command[2] != 0 else ""
    vx = "-" if r["settled_vx"] is None else f"{r['settled_vx']:.3f}"
    return f"{vx}{yaw}, {r['falls']} fell"


def render(found):
    lines = [f"### `{found['run']}`, iteration {found['iteration']}", "",
             f"{found['robots']} robots, {found['seconds']:g} s per command; settled vx (m/s), yaw rate (rad/s)"
             " where commanded, and the robots that fell.", "",
             "| command | pbrsc play | " + " | ".join(f"MuJoCo, {c[0]}" for c in CASES) + " |",
             "|---" * (2 + len(CASES)) + "|"]
    for row in found["rows"]:
        c = row["command"]
        name = f"{c[0]:g} m/s" + (f" + {c[2]:g} rad/s" if c[2] else "")
        mj = [cell(m, c) + (" (within 5 %)" if m["within"] else "") for m in row["mujoco"]]
        lines.append(f"| {name} | {cell(row['pbrsc'], c)} | " + " | ".join(mj) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="RUN[@ITERATION]", help="run folders (and a checkpoint)")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--robots", type=int, default=16)
    parser.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    try:
        if not args.inside:
            peers.ensure_venv()
            os.execv(peers.venv_python(), [str(peers.venv_python()), __file__, *sys.argv[1:], "--inside"])
        peers.cargo(["build", "--release", "--bin", "pbrsc"], capture=False)
        pbrsc = peers.ROOT / "target" / "release" / "pbrsc"
        found = [measure(pbrsc, r, args.seconds, args.robots) for r in args.runs]
        path = peers.ROOT / "target" / "sim-to-sim" / "sim_to_sim.json"
        path.write_text(json.dumps(found, indent=2))
        print("\n\n".join(render(f) for f in found))
    except peers.PeersError as e:
        sys.exit(f"sim_to_sim: {e}")


if __name__ == "__main__":
    main()
