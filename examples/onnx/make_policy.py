#!/usr/bin/env python3
"""A controller rivernav did not write: a few lines of numpy + onnx.

It steers away from the bank it sees more of: the green in the lower left half of the frame
against the lower right half. Its contract (in the model's metadata) asks for 64x48 frames,
NHWC, BGR, bytes 0-255, and says its output is normalised to [-1, 1].

    pip install numpy onnx
    python3 examples/onnx/make_policy.py green_bank.onnx
    rivernav fly --map map1 --controller onnx:green_bank.onnx --record flight.rrd
"""
import json
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

H, W = 48, 64
weights = np.zeros((1, H, W, 3), np.float32)  # NHWC; BGR, so green is channel 1
weights[0, H // 2 :, : W // 2, 1] = -1.0  # more green on the left: turn right (negative)
weights[0, H // 2 :, W // 2 :, 1] = 1.0
weights /= (H // 2) * (W // 2) * 40.0  # a 40-level difference gives about tanh(1)

graph = helper.make_graph(
    [
        helper.make_node("Mul", ["image", "w"], ["weighted"]),
        helper.make_node("ReduceSum", ["weighted", "axes"], ["sum"], keepdims=1),
        helper.make_node("Flatten", ["sum"], ["flat"], axis=1),
        helper.make_node("Tanh", ["flat"], ["turn"]),
    ],
    "green_bank",
    [helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", H, W, 3])],
    [helper.make_tensor_value_info("turn", TensorProto.FLOAT, ["N", 1])],
    [numpy_helper.from_array(weights, "w"), numpy_helper.from_array(np.array([1, 2, 3], np.int64), "axes")],
)
model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
contract = {
    "input": {"width": W, "height": H, "layout": "NHWC", "colour": "BGR", "scale": "byte"},
    "output": {"units": "normalised"},
}
helper.set_model_props(model, {"rivernav.contract": json.dumps(contract)})
onnx.checker.check_model(model)
onnx.save(model, sys.argv[1] if len(sys.argv) > 1 else "green_bank.onnx")
