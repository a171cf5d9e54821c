#!/usr/bin/env python3
"""A trainer for `rivernav dagger --controller onnx:... --train-cmd`: ridge regression on
16x16 thumbnails, written as ONNX. numpy + onnx only.

    rivernav dagger --controller onnx:start.onnx --pilot 11 --out runs/mine \
        --train-cmd 'python3 examples/onnx/train.py {dataset} {out}'

rivernav calls it once per iteration with the aggregated data set ({dataset}: images.npy,
N x 64 x 64 x 3 uint8 RGB; labels.npy, N float32, the pilot's command in deg/s, positive
left; samples.jsonl, who flew each) and the path of the model to write ({out}).
"""
import json
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

PX = 16  # the model sees 16x16 frames; rivernav resizes its camera frames to that
LAMBDA = 1.0

dataset, out = sys.argv[1], sys.argv[2]
images = np.load(f"{dataset}/images.npy").astype(np.float32) / 255.0
labels = np.load(f"{dataset}/labels.npy").astype(np.float64)
n, side = images.shape[0], images.shape[1]
k = side // PX
thumbs = images.reshape(n, PX, k, PX, k, 3).mean(axis=(2, 4))  # area average, N x 16 x 16 x 3
x = thumbs.transpose(0, 3, 1, 2).reshape(n, -1).astype(np.float64)  # NCHW, flattened
mean = x.mean(axis=0)
xc = x - mean
w = np.linalg.solve(xc.T @ xc + LAMBDA * np.eye(xc.shape[1]), xc.T @ (labels - labels.mean()))
b = labels.mean() - mean @ w
print(f"ridge on {n} samples: train RMSE {np.sqrt(np.mean((x @ w + b - labels) ** 2)):.2f} deg/s")

graph = helper.make_graph(
    [
        helper.make_node("Flatten", ["x"], ["flat"], axis=1),
        helper.make_node("Gemm", ["flat", "w", "b"], ["yaw_dps"], transB=1),
    ],
    "ridge_thumbnails",
    [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 3, PX, PX])],
    [helper.make_tensor_value_info("yaw_dps", TensorProto.FLOAT, ["N", 1])],
    [
        numpy_helper.from_array(w.astype(np.float32).reshape(1, -1), "w"),
        numpy_helper.from_array(np.array([b], np.float32), "b"),
    ],
)
model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
contract = {"input": {"width": PX, "height": PX}, "output": {"units": "deg_per_s"}}
helper.set_model_props(model, {"rivernav.contract": json.dumps(contract)})
onnx.checker.check_model(model)
onnx.save(model, out)
