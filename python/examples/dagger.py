"""Intervention-based DAgger in Python: a linear policy flies, a Table 2 pilot takes over
when its takeover rule judges the policy's command unsafe, the steps it flew are added to
the data, and the policy is refitted; three iterations, as in the paper."""

import sys

import numpy as np
import rivernav

from behavioural_cloning import demonstrate, features, fit


def main(steps: int = 300, pilot_name: str = "11", dataset: str = "") -> list:
    env = rivernav.RiverEnv(map="map2", observation="network", max_steps=steps)
    pilot = rivernav.Pilot(pilot_name)
    xs, ys = [], []
    # Iteration 0: the expert demonstrates.
    demonstrate(env, 0, steps, xs, ys)
    w = fit(xs, ys)
    rates = []
    for k in range(1, 4):
        obs, info = env.reset(seed=k)
        flown_by_pilot = 0
        for t in range(steps):
            agent = float(np.clip(features(obs) @ w, -45, 45))
            if env.would_take_over(pilot, agent):
                command = env.pilot_command(pilot)
                xs.append(features(obs))
                ys.append(command)
                flown_by_pilot += 1
                # The same sample rivernav dagger keeps of a takeover step.
                env.keep(command, pilot.name, flown_by_pilot=True, agent_dps=agent, iteration=k)
            else:
                command = agent
            obs, _, term, trunc, info = env.step(command)
            if term or trunc:
                break
        rates.append(flown_by_pilot / (t + 1))
        if dataset:
            env.write_dataset(dataset, iteration=k, pilot=pilot.name)
        w = fit(xs, ys)
        print(f"iteration {k}: pilot {pilot.name} flew {100 * rates[-1]:.1f} % of the steps; {len(ys)} samples")
    return rates


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
