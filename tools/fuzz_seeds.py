#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora that are made from scratch (tests/fuzz/README.md):
small MCAP files in each image encoding `replay-mcap` reads, small flight-shaped Rerun
recordings, small ONNX models. Needs `mcap`, `rerun-sdk` (0.36), `onnx`, `numpy` and
`Pillow` from PyPI.

    python tools/fuzz_seeds.py tests/fuzz/corpus
"""

import io
import json
import struct
import sys
from pathlib import Path

import numpy as np
import onnx
import rerun as rr
from mcap.writer import Writer
from onnx import TensorProto, helper
from PIL import Image


def varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def field(number: int, wire: int, payload: bytes) -> bytes:
    key = varint(number << 3 | wire)
    return key + (varint(len(payload)) + payload if wire == 2 else payload)


def image_bytes(fmt: str, w: int = 8, h: int = 6) -> bytes:
    pixels = (np.arange(w * h * 3, dtype=np.uint32) * 37 % 256).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(pixels.reshape(h, w, 3)).save(buf, format=fmt)
    return buf.getvalue()


def foxglove_compressed(data: bytes, fmt: str) -> bytes:
    # foxglove.CompressedImage: timestamp 1, frame_id 4, data 2, format 3.
    return field(4, 2, b"cam") + field(2, 2, data) + field(3, 2, fmt.encode())


def foxglove_raw(w: int, h: int, encoding: str) -> bytes:
    # foxglove.RawImage: width 2, height 3, encoding 4, step 5, data 6, frame_id 7.
    bpp = {"rgb8": 3, "bgra8": 4, "mono8": 1}[encoding]
    data = bytes(range(256)) * (w * h * bpp // 256 + 1)
    return (
        field(7, 2, b"cam")
        + field(2, 0, varint(w))
        + field(3, 0, varint(h))
        + field(4, 2, encoding.encode())
        + field(5, 0, varint(w * bpp))
        + field(6, 2, data[: w * h * bpp])
    )


def cdr_string(buf: bytearray, s: str) -> None:
    while len(buf) % 4:
        buf.append(0)
    raw = s.encode() + b"\0"
    buf += struct.pack("<I", len(raw)) + raw


def ros2_header(buf: bytearray) -> None:
    buf += struct.pack("<iI", 1, 2)
    cdr_string(buf, "cam")


def ros2_compressed(data: bytes, fmt: str) -> bytes:
    buf = bytearray(b"\x00\x01\x00\x00")  # CDR little-endian encapsulation
    ros2_header(buf)
    cdr_string(buf, fmt)
    while len(buf) % 4:
        buf.append(0)
    buf += struct.pack("<I", len(data)) + data
    return bytes(buf)


def ros2_raw(w: int, h: int) -> bytes:
    buf = bytearray(b"\x00\x01\x00\x00")
    ros2_header(buf)
    while len(buf) % 4:
        buf.append(0)
    buf += struct.pack("<II", h, w)
    cdr_string(buf, "bgr8")
    buf += b"\0"  # is_bigendian
    while len(buf) % 4:
        buf.append(0)
    step = w * 3 + 2  # padded rows
    buf += struct.pack("<I", step)
    buf += struct.pack("<I", step * h) + bytes(i * 7 % 256 for i in range(step * h))
    return bytes(buf)


def write_mcap(path: Path, schema: str, encoding: str, messages: list) -> None:
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name=schema, encoding=encoding, data=b"")
        message_encoding = "protobuf" if encoding == "protobuf" else "cdr"
        cid = w.register_channel(topic="/camera", message_encoding=message_encoding, schema_id=sid)
        for i, m in enumerate(messages):
            w.add_message(cid, log_time=i * 100_000_000, data=m, publish_time=i * 100_000_000)
        w.finish()


def mcap_seeds(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    jpeg, png = image_bytes("JPEG"), image_bytes("PNG")
    write_mcap(
        out / "foxglove_compressed.mcap",
        "foxglove.CompressedImage",
        "protobuf",
        [foxglove_compressed(jpeg, "jpeg"), foxglove_compressed(png, "png")],
    )
    write_mcap(
        out / "foxglove_raw.mcap",
        "foxglove.RawImage",
        "protobuf",
        [foxglove_raw(8, 6, "rgb8"), foxglove_raw(4, 3, "bgra8"), foxglove_raw(5, 2, "mono8")],
    )
    write_mcap(
        out / "ros2_compressed.mcap",
        "sensor_msgs/msg/CompressedImage",
        "ros2msg",
        [ros2_compressed(jpeg, "jpeg"), ros2_compressed(png, "png")],
    )
    write_mcap(out / "ros2_raw.mcap", "sensor_msgs/msg/Image", "ros2msg", [ros2_raw(6, 4)])


def rrd_seeds(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        "flight": "straight",
        "map": "easy:summer:normal:seed=1:len=100",
        "steps": 3,
        "sim_time_s": 0.3,
        "distance_m": 0.6,
        "progress_m": 10.6,
        "distance_before_first_failure_m": 0.6,
        "failures": [{"step": 2, "t_s": 0.2, "position": [1.0, 2.0], "cause": "tree", "tags": ["no_river"]}],
        "finished": False,
        "interventions": 0,
        "pilot_time_s": 0.0,
        "trajectory_sha256": "0" * 64,
        "wall_s": 0.01,
        "steps_per_s": 300.0,
    }
    meta = {"rivernav_version": "0.1.0", "map": "easy:seed=1:len=100", "controller": "straight"}
    rec = rr.RecordingStream("rivernav", recording_id="fuzz-seed")
    rec.save(str(out / "flight.rrd"))
    base = "flights/straight"
    rec.log(f"{base}/summary", rr.TextDocument(json.dumps(summary)), static=True)
    rec.log(
        f"{base}/meta",
        rr.TextDocument("# straight\n```json\n" + json.dumps(meta) + "\n```\n", media_type="text/markdown"),
        static=True,
    )
    for step in range(3):
        rec.set_time("step", sequence=step)
        rec.set_time("sim_time", duration=step * 0.1)
        rec.log(f"{base}/yaw/agent", rr.Scalars([step * 1.5]))
        rec.log(f"{base}/uav", rr.Points2D([[step * 0.2, 1.0]]))
        rec.log(f"{base}/path", rr.LineStrips2D([[[0.0, 0.0], [step * 0.2, 1.0]]]))
        rec.log(f"{base}/events", rr.TextLog(f"step {step}", level="INFO"))
        rec.log(f"{base}/camera/frame", rr.EncodedImage(contents=image_bytes("JPEG"), media_type="image/jpeg"))
    rec.flush()
    rec.disconnect()


def onnx_seeds(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    # A linear policy over the frame's mean colour, its contract in the metadata.
    w = helper.make_tensor("w", TensorProto.FLOAT, [3, 1], [0.5, -0.5, 0.1])
    nodes = [
        helper.make_node("GlobalAveragePool", ["image"], ["g"]),
        helper.make_node("Flatten", ["g"], ["flat"]),
        helper.make_node("MatMul", ["flat", "w"], ["y"]),
        helper.make_node("Tanh", ["y"], ["yaw"]),
    ]
    graph = helper.make_graph(
        nodes,
        "linear",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, 48, 64])],
        [helper.make_tensor_value_info("yaw", TensorProto.FLOAT, [1, 1])],
        [w],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    contract = {"input": {"width": 64, "height": 48}, "output": {"units": "normalised"}}
    helper.set_model_props(model, {"rivernav.contract": json.dumps(contract)})
    onnx.save(model, out / "linear.onnx")
    # A tiny convolution with a max-pool and a bias, the ops rivernav's own networks use.
    k = helper.make_tensor("k", TensorProto.FLOAT, [2, 3, 3, 3], np.full(54, 0.01, np.float32))
    b = helper.make_tensor("b", TensorProto.FLOAT, [2], [0.0, 0.1])
    fc = helper.make_tensor("fc", TensorProto.FLOAT, [2, 1], [0.5, -0.5])
    nodes = [
        helper.make_node("Conv", ["image", "k", "b"], ["c"], strides=[2, 2], pads=[1, 1, 1, 1]),
        helper.make_node("Relu", ["c"], ["r"]),
        helper.make_node("MaxPool", ["r"], ["p"], kernel_shape=[2, 2], strides=[2, 2]),
        helper.make_node("GlobalAveragePool", ["p"], ["g"]),
        helper.make_node("Flatten", ["g"], ["f"]),
        helper.make_node("MatMul", ["f", "fc"], ["yaw"]),
    ]
    graph = helper.make_graph(
        nodes,
        "conv",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, 64, 64])],
        [helper.make_tensor_value_info("yaw", TensorProto.FLOAT, [1, 1])],
        [k, b, fc],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.save(model, out / "conv.onnx")


if __name__ == "__main__":
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/fuzz/corpus")
    mcap_seeds(root / "mcap")
    rrd_seeds(root / "rrd")
    onnx_seeds(root / "onnx")
