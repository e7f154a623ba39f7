"""Checks `pbrsc export` with onnxruntime: the exported model's actions against the checkpoint's actor run in NumPy.

Usage, from anywhere: `python3 benches/peers/onnx_check.py RUN [--checkpoint N] [--no-venv] [--pbrsc BINARY]`.

It builds pbrsc (release; `--pbrsc` names another binary instead), exports RUN's policy to a temporary file, loads it
with onnxruntime, and feeds it random observation rows (batches of 1 and of
1000, so the batch dimension is really free). The reference is the actor
read straight from the checkpoint (a safetensors file: rsl_rl's
`actor.<k>.weight` / `.bias` tensors) and run in float64 NumPy, Linear and
ELU as rsl_rl builds it. It also prints the metadata a robot-side runtime
reads. Without --no-venv it runs in target/peers-venv (run.py's environment,
requirements.txt); with it, in the Python that runs it (numpy and
onnxruntime needed). Not part of `cargo test`.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run import ROOT, PeersError, cargo, ensure_venv, venv_python  # noqa: E402

TOLERANCE = 1e-5


def read_safetensors(path):
    """name -> float64 array of every F32 tensor of a safetensors file."""
    import numpy as np

    data = Path(path).read_bytes()
    size = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + size])
    body = data[8 + size :]
    out = {}
    for name, info in header.items():
        if name == "__metadata__" or info["dtype"] != "F32":
            continue
        start, end = info["data_offsets"]
        out[name] = np.frombuffer(body[start:end], dtype="<f4").reshape(info["shape"]).astype(np.float64)
    return out


def actor_forward(tensors, obs):
    """rsl_rl's actor: Linear, ELU, ..., Linear (modules 0, 2, 4, ...)."""
    import numpy as np

    layers = sorted({int(n.split(".")[1]) for n in tensors if n.startswith("actor.")})
    x = obs.astype(np.float64)
    for i, k in enumerate(layers):
        x = x @ tensors[f"actor.{k}.weight"].T + tensors[f"actor.{k}.bias"]
        if i + 1 < len(layers):
            x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
    return x


def newest_checkpoint(run, which):
    found = sorted((run / "checkpoints").glob("iter_*.ckpt"))
    if which is not None:
        found = [p for p in found if p.name == f"iter_{which:06}.ckpt"]
    if not found:
        raise PeersError(f"{run}: no such checkpoint")
    return found[-1]


def check(run, which, pbrsc=None):
    import numpy as np
    import onnxruntime as ort

    checkpoint = newest_checkpoint(run, which)
    iteration = int(checkpoint.stem.split("_")[1])
    if pbrsc is None:
        cargo(["build", "--release", "--bin", "pbrsc"], capture=False)
        pbrsc = ROOT / "target" / "release" / "pbrsc"
    with tempfile.TemporaryDirectory() as tmp:
        model_path = Path(tmp) / "policy.onnx"
        result = subprocess.run(
            [str(pbrsc), "export", str(run), "--checkpoint", str(iteration), "--out", str(model_path)],
            text=True, capture_output=True,
        )
        if result.returncode != 0:
            raise PeersError(f"pbrsc export failed: {result.stderr.strip()}")
        print(result.stdout.strip())
        session = ort.InferenceSession(str(model_path), providers=["CPUExecutionProvider"])
        meta = session.get_modelmeta().custom_metadata_map
        inputs, outputs = session.get_inputs(), session.get_outputs()
        print(f"onnxruntime {ort.__version__}: input {inputs[0].name} {inputs[0].shape}, "
              f"output {outputs[0].name} {outputs[0].shape}")
        for key in ("joint_order", "default_pose", "action_scale", "control_dt", "variant", "spec_fingerprint"):
            print(f"  {key}: {meta.get(key)}")
        tensors = read_safetensors(checkpoint)
        rng = np.random.default_rng(1)
        worst = 0.0
        for rows in (1, 1000):
            obs = rng.uniform(-2, 2, size=(rows, inputs[0].shape[1])).astype(np.float32)
            got = session.run([outputs[0].name], {inputs[0].name: obs})[0]
            want = actor_forward(tensors, obs)
            err = np.abs(got - want) / np.maximum(np.abs(want), 1.0)
            worst = max(worst, float(err.max()))
        print(f"largest difference from the checkpoint's actor (relative, at least 1 absolute): {worst:.2e}")
        if worst > TOLERANCE:
            raise PeersError(f"the exported model differs from the checkpoint by {worst:.2e} > {TOLERANCE}")
        print("ok")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder made by `pbrsc train`")
    parser.add_argument("--checkpoint", type=int, help="the iteration to export (default: the newest)")
    parser.add_argument("--no-venv", action="store_true", help="run in this Python (it needs numpy, onnxruntime)")
    parser.add_argument("--pbrsc", type=Path, help="the pbrsc binary to export with (default: build the release one)")
    args = parser.parse_args()
    try:
        if not args.no_venv:
            ensure_venv()
            os.execv(venv_python(), [str(venv_python()), __file__, *sys.argv[1:], "--no-venv"])
        check(args.run.resolve(), args.checkpoint, args.pbrsc.resolve() if args.pbrsc else None)
    except PeersError as e:
        sys.exit(f"onnx_check: {e}")


if __name__ == "__main__":
    main()
