"""Checks `pbrsc compile --emit python` on PyTorch: every shipped spec's module on tensors against the same module on NumPy arrays.

Usage, from anywhere: `python3 benches/peers/reward_check.py [--no-venv] [--pbrsc BINARY]`.

`cargo test` checks the generated modules with NumPy against the evaluator
(`tests/it/python_reward.rs`); CI has no torch. This script covers the other
namespace: it writes the module of every spec in `specs/` and `examples/`
and every variant with `pbrsc compile --emit python` (the release build, or
the binary `--pbrsc` names), runs each along a random trajectory with resets
on float32 NumPy arrays and on float32 PyTorch tensors (on the CPU, and on
CUDA when torch sees a GPU), and compares every total and term: at most
1e-5 apart (relative, at least 1 absolute), NaN where NaN, or it exits with
an error. Without --no-venv it runs in target/peers-venv (run.py's
environment, requirements.txt); with it, in the Python that runs it (numpy
and torch needed). Not part of `cargo test`.
"""

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run import ROOT, PeersError, cargo, ensure_venv, venv_python  # noqa: E402

TOLERANCE = 1e-5
N_ENVS, STEPS = 64, 30


def load(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def random_signals(module, rng, done_rate):
    """Every signal the module reads, [n] or [n, k] float32, flags 0 or 1."""
    import numpy as np

    s = {}
    for name, width in module.SIGNALS.items():
        shape = (N_ENVS, width) if width > 1 else (N_ENVS,)
        s[name] = rng.uniform(-1.5, 1.5, size=shape).astype(np.float32)
    done = (rng.random(N_ENVS) < done_rate).astype(np.float32)
    failed = done * (rng.random(N_ENVS) < 0.5)
    fixed = {"z": rng.uniform(0.3, 1.2, N_ENVS), "dt": np.full(N_ENVS, 0.02),
             "done": done, "failed": failed, "timeout": done - failed}
    for name, value in fixed.items():
        if name in s:
            s[name] = value.astype(np.float32)
    return s


def compare(path, device):
    """The largest difference between the module on NumPy and on torch."""
    import numpy as np
    import torch

    module = load(path)
    rng = np.random.default_rng(1)
    on_numpy, on_torch = module.Reward(N_ENVS), module.Reward(N_ENVS)

    def tensors(s):
        return {k: torch.from_numpy(v).to(device) for k, v in s.items()}

    first = random_signals(module, rng, 0.0)
    on_numpy.reset(None, first)
    on_torch.reset(None, tensors(first))
    worst = 0.0
    for _ in range(STEPS):
        s = random_signals(module, rng, 0.15)
        total, terms = on_numpy.step(s)
        total_t, terms_t = on_torch.step(tensors(s))
        if total_t.device.type != torch.device(device).type or total_t.dtype != torch.float32:
            raise PeersError(f"{path.name}: the torch result is {total_t.dtype} on {total_t.device}")
        pairs = [(total, total_t)] + [(terms[k], terms_t[k]) for k in module.TERMS]
        for a, b in pairs:
            b = b.cpu().numpy()
            if not np.array_equal(np.isnan(a), np.isnan(b)):
                raise PeersError(f"{path.name} on {device}: NaN in one namespace only")
            ok = ~np.isnan(a)
            d = np.abs(a[ok] - b[ok]) / np.maximum(np.abs(a[ok]), 1.0)
            worst = max(worst, float(d.max(initial=0.0)))
        ended = np.nonzero(s.get("done", np.zeros(N_ENVS)))[0]
        if len(ended):
            fresh = random_signals(module, rng, 0.0)
            on_numpy.reset(ended, fresh)
            on_torch.reset(torch.from_numpy(ended).to(device), tensors(fresh))
    return worst


def check(pbrsc):
    import torch

    if pbrsc is None:
        cargo(["build", "--release", "--bin", "pbrsc"], capture=False)
        pbrsc = ROOT / "target" / "release" / "pbrsc"
    specs = sorted([*ROOT.glob("specs/*.reward"), *ROOT.glob("examples/*.reward")])
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    print(f"torch {torch.__version__} on {', '.join(devices)} (CUDA available: {torch.cuda.is_available()})")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            for shaping in ("direct", "potential", "off"):
                out = Path(tmp) / f"{spec.stem}_{shaping}.py"
                result = subprocess.run(
                    [str(pbrsc), "compile", str(spec.relative_to(ROOT)), "--shaping", shaping,
                     "--emit", "python", "--out", str(out)],
                    cwd=ROOT, text=True, capture_output=True,
                )
                if result.returncode != 0:
                    raise PeersError(f"pbrsc compile {spec.name} failed: {result.stderr.strip()}")
                for device in devices:
                    worst = max(worst, compare(out, device))
    print(f"{len(specs) * 3} modules: largest difference between NumPy and torch "
          f"(relative, at least 1 absolute): {worst:.1e}")
    if worst > TOLERANCE:
        raise PeersError(f"NumPy and torch differ by {worst:.1e} > {TOLERANCE}")
    print("ok")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-venv", action="store_true", help="run in this Python (it needs numpy, torch)")
    parser.add_argument("--pbrsc", type=Path, help="the pbrsc binary (default: build the release one)")
    args = parser.parse_args()
    try:
        if not args.no_venv:
            ensure_venv()
            os.execv(venv_python(), [str(venv_python()), __file__, *sys.argv[1:], "--no-venv"])
        check(args.pbrsc.resolve() if args.pbrsc else None)
    except PeersError as e:
        sys.exit(f"reward_check: {e}")


if __name__ == "__main__":
    main()
