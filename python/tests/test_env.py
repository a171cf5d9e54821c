"""The Python package against the engine: gymnasium's checker, determinism, the same
flight as `rivernav fly`, recordings that rivernav reads, bad inputs, and the examples."""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rivernav

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def rivernav_bin() -> str:
    path = os.environ.get("RIVERNAV_BIN")
    assert path, "set RIVERNAV_BIN to the rivernav binary (.ci/run does)"
    return path


def test_check_env_passes():
    env = rivernav.RiverEnv(map="map3", seed=7, max_steps=40)
    check_env(env, skip_render_check=True)
    env_net = rivernav.RiverEnv(map="map3", seed=7, observation="network", max_steps=40)
    check_env(env_net, skip_render_check=True)
    obs, _ = env_net.reset(seed=1)
    assert obs.shape == (64, 64, 3) and obs.dtype == np.uint8


def test_the_same_seed_gives_the_same_observations():
    def fly(seed):
        env = rivernav.RiverEnv(map="map1", max_steps=30)
        obs, info = env.reset(seed=seed)
        frames = [obs.copy()]
        for _ in range(20):
            obs, _, _, _, info = env.step(info["expert_dps"])
            frames.append(obs.copy())
        return frames

    a, b = fly(5), fly(5)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[-1], a[0]), "the camera moves"


def test_expert_labels_fly_the_flight_rivernav_fly_flies(tmp_path):
    log = tmp_path / "steps.jsonl"
    subprocess.run(
        [rivernav_bin(), "fly", "--map", "map1", "--pilot", "expert", "--seed", "7",
         "--log", str(log), "--json"],
        check=True, capture_output=True, env={**os.environ, "XDG_RUNTIME_DIR": "/tmp"},
    )
    steps = [json.loads(line) for line in log.read_text().splitlines()]
    env = rivernav.RiverEnv(map="map1")
    _, info = env.reset(seed=7)
    positions = [info["position"]]
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(info["expert_dps"])
        done = terminated or truncated
        positions.append(info["position"])
    assert len(steps) == info["steps"]
    for k, s in enumerate(steps):
        assert np.array_equal(np.float32(s["position"]), np.float32(positions[k])), f"step {k}"


def record_expert_flight(path: Path, map: str, seed: int, max_steps: int) -> None:
    """Records a flight on `map` flown by the expert's labels, to its end."""
    env = rivernav.RiverEnv(map=map, max_steps=max_steps)
    env.record(str(path))
    _, info = env.reset(seed=seed)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(info["expert_dps"])
        done = terminated or truncated


def test_a_recording_opens_in_rivernav(tmp_path):
    path = tmp_path / "flight.rrd"
    record_expert_flight(path, "map2", seed=2, max_steps=30)
    assert path.exists(), "complete when the flight ends"
    out = subprocess.run(
        [rivernav_bin(), "bench", "read", str(path), "--json"],
        check=True, capture_output=True, text=True,
    )
    read = json.loads(out.stdout)
    assert read["chunks"] > 0 and read["rows"] >= 30
    refly = subprocess.run(
        [rivernav_bin(), "refly", str(path), "--at", "1", "--controller", "vae", "--out",
         str(tmp_path / "x.rrd")], capture_output=True, text=True,
    )
    assert refly.returncode != 0 and "a person flew it" in refly.stderr


def test_a_recording_passes_the_stock_rerun_verifier(tmp_path):
    # rerun-sdk's own command line, the same version as rivernav's SDK (.ci/run installs it).
    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    assert rerun, "pip install rerun-sdk==0.36.3 for its `rerun rrd verify`"
    path = tmp_path / "flight.rrd"
    record_expert_flight(path, "map3", seed=4, max_steps=40)
    verified = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True)
    said = verified.stdout + verified.stderr
    assert verified.returncode == 0 and "verified without error" in said, said


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        ({"map": "nosuchmap"}, ValueError, "nosuchmap"),
        ({"map": 3}, TypeError, "map"),
        ({"height": 250.0}, ValueError, "height"),
        ({"height": "high"}, TypeError, "height"),
        ({"light": "purple"}, ValueError, "light"),
        ({"observation": "lidar"}, ValueError, "observation"),
        ({"max_steps": 0}, ValueError, "max_steps"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs, error, words):
    with pytest.raises(error, match=words):
        rivernav.RiverEnv(**kwargs)


def test_bad_actions_and_pilots_are_refused():
    env = rivernav.RiverEnv(map="map1", max_steps=10)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0.0)
    env.reset(seed=0)
    for action in (float("nan"), math.inf):
        with pytest.raises(ValueError, match="finite"):
            env.step(action)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="99"):
        rivernav.Pilot(99)
    with pytest.raises(TypeError, match="pilot"):
        rivernav.Pilot(3.5)
    assert rivernav.Pilot(11).name == "pilot11"


def test_a_vector_env_renders_in_batches_what_each_env_sees_alone():
    envs = rivernav.VectorRiverEnv(3, seed=4, map="map1", max_steps=5)
    obs, info = envs.reset()
    assert obs.shape == (3, 240, 320, 3) and info["expert_dps"].shape == (3,)
    alone = []
    for k in range(3):
        env = rivernav.RiverEnv(map="map1", max_steps=5)
        o, i = env.reset(seed=4 + k)
        alone.append([o.copy()])
        for _ in range(5):
            o, *_, i = env.step(i["expert_dps"])
            alone[k].append(o.copy())
    together = [obs.copy()]
    ended = []
    for _ in range(6):
        obs, reward, terminated, truncated, info = envs.step(info["expert_dps"].reshape(3, 1))
        together.append(obs.copy())
        ended.append(terminated | truncated)
    for k in range(3):
        for t in range(6):
            # The batched render gives what one UAV's camera renders alone, within a grey level.
            diff = np.abs(together[t][k].astype(int) - alone[k][t].astype(int))
            assert diff.mean() < 0.5, f"UAV {k}, step {t}: {diff.mean()}"
    assert ended[4].all(), "max_steps=5 truncates every flight at its fifth step"
    assert (together[6] == together[0]).all(), "then each starts again"
    with pytest.raises(ValueError, match="one yaw rate per environment"):
        envs.step(np.zeros(2))


def test_the_examples_run():
    sys.path.insert(0, str(EXAMPLES))
    import behavioural_cloning
    import dagger

    assert behavioural_cloning.main(150) > 0
    rates = dagger.main(100)
    assert len(rates) == 3 and all(0.0 <= r <= 1.0 for r in rates)


def test_kept_samples_are_a_data_set_rivernav_dagger_reads(tmp_path):
    env = rivernav.RiverEnv(map="map2", max_steps=20)
    _, info = env.reset(seed=1)
    for t in range(10):
        env.keep(info["expert_dps"], "expert", flown_by_pilot=t % 2 == 0, agent_dps=0.0, iteration=1)
        _, _, _, _, info = env.step(info["expert_dps"])
    path = env.write_dataset(str(tmp_path / "dataset"), iteration=1, pilot="expert")
    assert path.endswith("iter-1/map2.rnds")
    header, samples = rivernav.read_dataset(path)
    assert json.loads(header)["iteration"] == 1 and len(samples) == 10
    assert [who for _, who in samples] == ["pilot", "agent"] * 5
    # A damaged chunk is refused with the file named.
    raw = bytearray(Path(path).read_bytes())
    raw[-5] ^= 0xFF
    Path(path).write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="map2.rnds"):
        rivernav.read_dataset(path)
