"""Behavioural cloning with numpy alone: fly map1 with the expert's labels, fit a ridge
regression from 16×16 grey thumbnails of the network input to the expert's yaw rate, then
let it fly alone and report how far it gets."""

import sys

import numpy as np
import rivernav


def features(obs: np.ndarray) -> np.ndarray:
    grey = obs.astype(np.float32).mean(axis=2) / 255.0  # 64×64
    thumb = grey.reshape(16, 4, 16, 4).mean(axis=(1, 3)).ravel()
    return np.append(thumb - 0.5, 1.0)


def demonstrate(env: rivernav.RiverEnv, seed: int, steps: int, xs: list, ys: list) -> None:
    """The expert flies one flight; each frame's features and the expert's command for it
    (its label) are appended to ``xs`` and ``ys``."""
    obs, info = env.reset(seed=seed)
    for _ in range(steps):
        xs.append(features(obs))
        ys.append(info["expert_dps"])
        obs, _, terminated, truncated, info = env.step(info["expert_dps"])
        if terminated or truncated:
            break


def fit(xs: list, ys: list) -> np.ndarray:
    """Ridge regression from features to yaw rate."""
    x, y = np.array(xs), np.array(ys)
    return np.linalg.solve(x.T @ x + 1e-2 * np.eye(x.shape[1]), x.T @ y)


def main(steps: int = 400) -> float:
    env = rivernav.RiverEnv(map="map1", observation="network", max_steps=steps)
    xs, ys = [], []
    for seed in (1, 2):
        demonstrate(env, seed, steps, xs, ys)
    w = fit(xs, ys)
    x, y = np.array(xs), np.array(ys)
    print(f"fitted on {len(y)} frames; training RMSE {np.sqrt(np.mean((x @ w - y) ** 2)):.2f} deg/s")

    obs, info = env.reset(seed=3)
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(float(np.clip(features(obs) @ w, -45, 45)))
        if terminated or truncated:
            break
    print(f"flying alone: {info['distance_m']:.1f} m, failure: {info['failure']}")
    return info["distance_m"]


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 400)
