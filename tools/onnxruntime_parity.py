#!/usr/bin/env python3
"""Batch-1 timing of rivernav's two networks on onnxruntime against rivernav's own paths.

Exports the shipped ResNet-8 and β-VAE encoder + MLP head with `rivernav export-onnx` (the
same graphs that fly as `onnx:`), times them on onnxruntime's CPU provider at batch 1 on one
and on two threads, then runs `rivernav bench controllers --json` (release) and prints the
packed path (`e2e`, `vae`) and the ONNX path (`onnx:e2e`, `onnx:vae`: the exported graphs as
users' models run, on the packed kernels or tract as `bench controllers` says) against it.

    pip install onnxruntime numpy
    cargo build --release
    python3 tools/onnxruntime_parity.py [--iterations 2000]
"""
import argparse, json, subprocess, tempfile, time
from pathlib import Path

import numpy as np
import onnxruntime as ort

ROOT = Path(__file__).resolve().parent.parent


def time_ort(path, threads, iterations):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = threads, 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    s = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).random((1, 3, 64, 64), dtype=np.float32)
    y = s.run(None, {"x": x})[0]
    assert y.shape == (1, 1) and np.isfinite(y).all(), f"{path}: output {y}"
    for _ in range(50):
        s.run(None, {"x": x})
    t = []
    for _ in range(iterations):
        a = time.perf_counter()
        s.run(None, {"x": x})
        t.append((time.perf_counter() - a) * 1e3)
    return float(np.mean(t)), float(np.std(t))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=2000)
    ap.add_argument("--rivernav", default=str(ROOT / "target/release/rivernav"))
    a = ap.parse_args()
    scratch = Path(tempfile.mkdtemp())
    models = {}
    for name in ("e2e", "vae"):
        models[name] = scratch / f"{name}.onnx"
        subprocess.run([a.rivernav, "export-onnx", "--controller", name, "--out", str(models[name])],
                       check=True, capture_output=True, cwd=ROOT)
    ours = json.loads(subprocess.run(
        [a.rivernav, "bench", "controllers", "--json", "--train-images", "0", "--iterations", str(a.iterations)],
        check=True, capture_output=True, text=True, cwd=ROOT).stdout)
    rows = {(r["controller"], r["threads"]): r for r in ours["controllers"]}
    print(f"batch 1, 64x64 input, network only, mean ± std ms over {a.iterations} runs "
          f"(onnxruntime {ort.__version__}; rivernav on {ours['cpu']})")
    print(f"{'net':>4} {'threads':>7} {'onnxruntime':>16} {'packed':>16} {'ratio':>6} {'onnx: path':>16} {'ratio':>6}")
    out = {}
    for name, path in models.items():
        for threads, label in ((1, "one"), (2, "all")):
            o = time_ort(path, threads, a.iterations)
            packed = rows[(name, label)]["network"]
            onnx = rows[(f"onnx:{name}", "one")]["network"]
            out[f"{name}/{threads}"] = {"onnxruntime_ms": o, "packed_ms": packed, "onnx_ms": onnx}
            print(f"{name:>4} {threads:>7} {o[0]:>9.3f} ± {o[1]:.3f} "
                  f"{packed['mean_ms']:>9.3f} ± {packed['std_ms']:.3f} {packed['mean_ms'] / o[0]:>5.2f}× "
                  f"{onnx['mean_ms']:>9.3f} ± {onnx['std_ms']:.3f} {onnx['mean_ms'] / o[0]:>5.2f}×")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
