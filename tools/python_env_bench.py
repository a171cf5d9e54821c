"""Environment steps per second with rendering, from Python, against the Rust camera in the
same run: `RiverEnv` (one UAV) and `VectorRiverEnv(n)` (n UAVs, one batched submission),
each between two runs of `rivernav bench camera`, whose one-view and batched frame rates
are what a step from Python cannot beat (a step renders one frame per UAV).

    RIVERNAV_BIN=target/release/rivernav python tools/python_env_bench.py [--steps 600] [--n 8]

(with the package installed: `pip install ./python`).

Prints one JSON object; the ratios are the Python figures over the Rust medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time

import numpy as np

import rivernav


def rust_camera(binary: str, frames: int, views: int) -> dict:
    out = subprocess.run(
        [binary, "bench", "camera", "--frames", str(frames), "--batch", str(views), "--json"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


# `rivernav bench camera` renders map5; the environments fly it too, the expert's labels as
# actions, so that both draw the same scene.
MAP = "map5"


def single(steps: int) -> float:
    env = rivernav.RiverEnv(map=MAP, seed=3)
    _, info = env.reset(seed=3)
    started = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(np.float32(info["expert_dps"]))
        if terminated or truncated:
            _, info = env.reset()
    return steps / (time.perf_counter() - started)


def vector(steps: int, n: int) -> float:
    env = rivernav.VectorRiverEnv(n, map=MAP, seed=3)
    _, info = env.reset(seed=3)
    started = time.perf_counter()
    for _ in range(steps):
        actions = np.asarray(info["expert_dps"], dtype=np.float32).reshape(n, 1)
        _, _, _, _, info = env.step(actions)
    return steps * n / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="steps per measurement")
    parser.add_argument("--n", type=int, default=8, help="UAVs of the vector environment")
    args = parser.parse_args()
    binary = os.environ.get("RIVERNAV_BIN", "rivernav")
    before = rust_camera(binary, args.steps, args.n)
    one = single(args.steps)
    many = vector(args.steps // args.n * 4, args.n)
    after = rust_camera(binary, args.steps, args.n)
    rust_one = statistics.median([before["fps"], after["fps"]])
    rust_batch = statistics.median([before["batch_fps"], after["batch_fps"]])
    print(json.dumps({
        "python_steps_per_s": one,
        "python_vector_steps_per_s": many,
        "n": args.n,
        "rust_camera_fps": [before["fps"], after["fps"]],
        "rust_camera_batch_fps": [before["batch_fps"], after["batch_fps"]],
        "single_ratio": one / rust_one,
        "vector_ratio": many / rust_batch,
        "cpu": before["cpu"],
        "adapter": before["adapter"],
    }, indent=1))


if __name__ == "__main__":
    main()
