"""rivernav in Python: gymnasium environments over rivernav's engine, camera and pilots.

`RiverEnv` flies one UAV down a simulated river on camera alone: the action is the yaw
rate in deg/s (±45), the observation the 320×240 RGB camera frame (or the 64×64 network
input), the reward the metres of progress along the river. `info["expert_dps"]` is what the
expert pilot would fly from the observation: the label for behavioural cloning and DAgger.
`Pilot` gives any Table 2 pilot's command and takeover rule, for intervention-based DAgger.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ._rivernav import VERSION, Pilot, Sim, VecSim, read_dataset

__all__ = ["RiverEnv", "VectorRiverEnv", "Pilot", "read_dataset", "VERSION", "MAX_YAW_RATE_DPS"]
__version__ = VERSION

#: The yaw-rate limit, deg/s (the paper's ±45).
MAX_YAW_RATE_DPS = 45.0
_OBSERVATIONS = {"camera": (240, 320, 3), "network": (64, 64, 3)}


class RiverEnv(gym.Env):
    """One UAV over one map (catalogue name such as ``"map3"`` or a spec such as
    ``"hard:autumn:dark:seed=91"``), at ``height`` m (1–20) in ``light`` (``"dark"``,
    ``"normal"``, ``"bright"``; ``None``: the map's own).

    ``reset(seed=s)`` starts the flight that ``rivernav fly --seed s`` flies: the same
    actions give the same trajectory, bit for bit. ``observation="network"`` gives the
    64×64 input the networks see instead of the camera frame.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        map: str = "map1",
        height: float = 5.0,
        light: Optional[str] = None,
        seed: Optional[int] = None,
        render_mode: Optional[str] = "rgb_array",
        observation: str = "camera",
        max_steps: Optional[int] = None,
    ) -> None:
        if not isinstance(map, str):
            raise TypeError(f"map: a catalogue name or spec string, not {type(map).__name__}")
        if isinstance(height, bool) or not isinstance(height, (int, float)) or not math.isfinite(height):
            raise TypeError(f"height: a number of metres in 1–20, not {height!r}")
        if observation not in _OBSERVATIONS:
            raise ValueError(f"observation: 'camera' or 'network', not {observation!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: 'rgb_array' or None, not {render_mode!r}")
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise ValueError(f"max_steps: a whole number of steps ≥ 1, not {max_steps!r}")
        self._sim = Sim(map, float(height), light, max_steps)
        self._seed = seed
        self._observation = observation
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0, 255, _OBSERVATIONS[observation], np.uint8)
        self.action_space = spaces.Box(-MAX_YAW_RATE_DPS, MAX_YAW_RATE_DPS, (1,), np.float32)

    def _obs(self) -> np.ndarray:
        raw = self._sim.frame() if self._observation == "camera" else self._sim.network_input()
        # A read-only view of the bytes the engine rendered: no copy.
        return np.frombuffer(raw, dtype=np.uint8).reshape(_OBSERVATIONS[self._observation])

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed: a whole number ≥ 0, not {seed!r}")
        super().reset(seed=seed)
        if seed is None:
            seed = self._seed if self._seed is not None else int(self.np_random.integers(2**63))
        info = self._sim.reset(int(seed))
        return self._obs(), info

    def step(self, action: Any):
        a = np.asarray(action, dtype=np.float64)
        if a.shape not in ((), (1,)):
            raise ValueError(f"action: one yaw rate in deg/s (shape () or (1,)), not shape {a.shape}")
        value = float(a.reshape(()))
        if not math.isfinite(value):
            raise ValueError(f"action: the yaw rate must be finite, in −45…45 deg/s, not {value}")
        reward, terminated, truncated, info = self._sim.step(value)
        return self._obs(), reward, terminated, truncated, info

    def render(self) -> Optional[np.ndarray]:
        if self.render_mode != "rgb_array":
            return None
        return np.frombuffer(self._sim.frame(), dtype=np.uint8).reshape(240, 320, 3)

    def record(self, path: str) -> None:
        """Records the next flight (from the next ``reset``) into ``path`` (``.rrd``), with
        the layout ``rivernav fly --record`` writes; it opens in ``rivernav view`` and in a
        stock Rerun viewer (rerun-sdk 0.36.3)."""
        self._sim.record(str(path))

    def would_take_over(self, pilot: Pilot, yaw_rate_dps: float) -> bool:
        """Whether ``pilot`` would take over from an agent commanding ``yaw_rate_dps`` now
        (its takeover rule: held for its look-ahead, the command touches something or
        leaves the water)."""
        return self._sim.would_take_over(pilot, float(yaw_rate_dps))

    def pilot_command(self, pilot: Pilot) -> float:
        """What ``pilot`` would fly from the current state, deg/s."""
        return self._sim.pilot_command(pilot)

    def keep(self, label_dps: float, pilot: str, flown_by_pilot: bool = True,
             agent_dps: Optional[float] = None, iteration: int = 0) -> None:
        """Keeps the current observation as a data-set sample labelled ``label_dps`` (as
        ``rivernav dagger`` keeps a pilot's takeover step)."""
        self._sim.keep(float(label_dps), str(pilot), bool(flown_by_pilot),
                       None if agent_dps is None else float(agent_dps), int(iteration))

    def write_dataset(self, folder: str, iteration: int = 0, pilot: str = "python",
                      controller: str = "python") -> str:
        """Writes the samples kept since the last call as ``rivernav dagger``'s data-set
        chunk ``folder/iter-K/MAP.rnds``; ``rivernav.read_dataset`` (the same reader as
        ``rivernav dagger``'s) reads it back."""
        return str(self._sim.write_dataset(str(folder), int(iteration), pilot, controller))

    def close(self) -> None:
        self._sim.close()


class VectorRiverEnv(gym.vector.VectorEnv):
    """``n`` UAVs over one map, stepped together, their cameras rendered in batches through
    the camera's batched path (one GPU submission for up to 32 views). UAV ``i`` flies the
    flight of ``RiverEnv(seed=seed + i)``; one that ends starts again at the next step
    (gymnasium's next-step autoreset), with the next seed of its own sequence."""

    metadata = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        n: int,
        map: str = "map1",
        height: float = 5.0,
        light: Optional[str] = None,
        seed: int = 0,
        observation: str = "camera",
        max_steps: Optional[int] = None,
    ) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n: a whole number of environments ≥ 1, not {n!r}")
        if not isinstance(map, str):
            raise TypeError(f"map: a catalogue name or spec string, not {type(map).__name__}")
        if observation not in _OBSERVATIONS:
            raise ValueError(f"observation: 'camera' or 'network', not {observation!r}")
        self._sim = VecSim(n, map, float(height), light, max_steps)
        self._observation = observation
        self._seeds = [seed + k for k in range(n)]
        self._ended = np.zeros(n, dtype=bool)
        self.num_envs = n
        self.single_observation_space = spaces.Box(0, 255, _OBSERVATIONS[observation], np.uint8)
        self.single_action_space = spaces.Box(-MAX_YAW_RATE_DPS, MAX_YAW_RATE_DPS, (1,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, n)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, n)

    def _obs(self) -> np.ndarray:
        raw = self._sim.frames() if self._observation == "camera" else self._sim.network_inputs()
        return np.frombuffer(raw, dtype=np.uint8).reshape((self.num_envs, *_OBSERVATIONS[self._observation]))

    def _infos(self, infos: list) -> dict:
        out: dict = {}
        for i, info in enumerate(infos):
            out = self._add_info(out, info, i)
        return out

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed: a whole number ≥ 0, not {seed!r}")
            self._seeds = [int(seed) + k for k in range(self.num_envs)]
        infos = self._sim.reset(self._seeds)
        self._ended[:] = False
        return self._obs(), self._infos(infos)

    def step(self, actions: Any):
        a = np.asarray(actions, dtype=np.float64).reshape(-1)
        if a.shape != (self.num_envs,):
            raise ValueError(
                f"actions: one yaw rate per environment, shape ({self.num_envs}, 1), not {np.shape(actions)}"
            )
        # The next seed of each UAV that starts again.
        for i in np.flatnonzero(self._ended):
            self._seeds[i] += self.num_envs
        rewards, terminated, truncated, infos = self._sim.step(
            a.tolist(), self._ended.tolist(), self._seeds
        )
        terminated, truncated = np.array(terminated), np.array(truncated)
        self._ended = terminated | truncated
        return self._obs(), np.array(rewards), terminated, truncated, self._infos(infos)
