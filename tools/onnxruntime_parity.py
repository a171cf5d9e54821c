#!/usr/bin/env python3
"""Side-by-side batch-1 timing of rivernav's two networks against onnxruntime (issue 4).

Builds ONNX graphs of the shipped ResNet-8 and β-VAE encoder + MLP head from the weights in
assets/ (the same layers as src/nets/resnet8.rs, vae.rs, mlp_head.rs, evaluation mode),
times them on onnxruntime's CPU provider at batch 1 on one and on two threads, then runs
`rivernav bench controllers --json` (release) and prints both, with the ratio.

    pip install onnx onnxruntime numpy
    cargo build --release
    python3 tools/onnxruntime_parity.py [--iterations 2000]
"""
import argparse, json, struct, subprocess, sys, time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

ROOT = Path(__file__).resolve().parent.parent


def load_safetensors(path):
    """The tensors of a safetensors file as float32 numpy arrays (no extra dependency)."""
    raw = path.read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    body = raw[8 + n :]
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        if info["dtype"] != "F32":
            sys.exit(f"{path}: tensor {name} is {info['dtype']}, expected F32")
        a, b = info["data_offsets"]
        out[name] = np.frombuffer(body[a:b], dtype="<f4").reshape(info["shape"]).copy()
    return out


class Graph:
    """A small ONNX graph builder."""

    def __init__(self, weights):
        self.w, self.nodes, self.inits, self.n = weights, [], [], 0

    def init(self, name, array):
        self.inits.append(numpy_helper.from_array(np.asarray(array, np.float32), name))
        return name

    def op(self, kind, inputs, **attrs):
        self.n += 1
        out = f"t{self.n}"
        self.nodes.append(helper.make_node(kind, inputs, [out], **attrs))
        return out

    def conv(self, x, name, k, stride, pad):
        return self.op("Conv", [x, self.init(name + ".weight", self.w[name + ".weight"]),
                                self.init(name + ".bias", self.w[name + ".bias"])],
                       kernel_shape=[k, k], strides=[stride, stride], pads=[pad] * 4)

    def bn(self, x, name):
        p = lambda s: self.init(f"{name}.{s}", self.w[f"{name}.{s}"])
        return self.op("BatchNormalization", [x, p("weight"), p("bias"), p("running_mean"), p("running_var")],
                       epsilon=1e-5)

    def linear(self, x, name):
        return self.op("Gemm", [x, self.init(name + ".weight", self.w[name + ".weight"]),
                                self.init(name + ".bias", self.w[name + ".bias"])], transB=1)

    def model(self, x, y):
        graph = helper.make_graph(
            self.nodes, "net", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 64, 64])],
            [helper.make_tensor_value_info(y, TensorProto.FLOAT, [1, 1])], self.inits)
        m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
        onnx.checker.check_model(m)
        return m.SerializeToString()


def resnet8(w):
    g = Graph(w)
    h = g.op("MaxPool", [g.conv("x", "stem", 5, 2, 2)], kernel_shape=[2, 2], strides=[2, 2])
    for b in ("block1", "block2", "block3"):
        pre = g.op("Relu", [g.bn(h, f"{b}.bn1")])
        mid = g.op("Relu", [g.bn(g.conv(pre, f"{b}.conv1", 3, 2, 1), f"{b}.bn2")])
        h = g.op("Add", [g.conv(mid, f"{b}.conv2", 3, 1, 1), g.conv(h, f"{b}.shortcut", 1, 2, 0)])
    h = g.op("Relu", [g.op("Flatten", [h], axis=1)])
    y = g.op("Mul", [g.linear(h, "fc"), g.init("scale", [45.0])])
    return g.model("x", y)


def vae_mlp(enc, head):
    g = Graph({**{k[len("encoder."):]: v for k, v in enc.items() if k.startswith("encoder.")},
               **{"head." + k: v for k, v in head.items()}})
    h = "x"
    for i in range(1, 5):
        h = g.op("Relu", [g.conv(h, f"conv{i}", 4, 2, 1)])
    h = g.op("Relu", [g.linear(g.op("Flatten", [h], axis=1), "fc")])
    mu = g.linear(h, "mu")
    z = g.op("Relu", [g.linear(mu, "head.fc1")])
    z = g.op("Relu", [g.linear(z, "head.fc2")])
    y = g.op("Mul", [g.linear(z, "head.out"), g.init("scale", [45.0])])
    return g.model("x", y)


def time_ort(model, threads, iterations):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = threads, 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    s = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).random((1, 3, 64, 64), dtype=np.float32)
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
    assets = ROOT / "assets"
    models = {
        "e2e": resnet8(load_safetensors(assets / "e2e.safetensors")),
        "vae": vae_mlp(load_safetensors(assets / "vae.safetensors"), load_safetensors(assets / "vae_head.safetensors")),
    }
    ours = json.loads(subprocess.run(
        [a.rivernav, "bench", "controllers", "--json", "--train-images", "0", "--iterations", str(a.iterations)],
        check=True, capture_output=True, text=True, cwd=ROOT).stdout)
    print(f"batch 1, 64x64 input, network only, mean ± std ms over {a.iterations} runs (onnxruntime {ort.__version__})")
    print(f"{'net':>4} {'threads':>7} {'onnxruntime':>16} {'rivernav':>16} {'ratio':>6}")
    rows = {}
    for name, model in models.items():
        for threads, key in ((1, None), (2, "all_threads")):
            o = time_ort(model, threads, a.iterations)
            r = ours[name] if key is None else ours[name][key]
            mine = (r["network_mean_ms"], r["network_std_ms"])
            rows[f"{name}/{threads}"] = {"onnxruntime_ms": o, "rivernav_ms": mine, "ratio": mine[0] / o[0]}
            print(f"{name:>4} {threads:>7} {o[0]:>9.3f} ± {o[1]:.3f} {mine[0]:>9.3f} ± {mine[1]:.3f} {mine[0] / o[0]:>5.2f}×")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
