"""Play one of the paper's policies as a Gymnasium agent on laxray/ShelfSearch-v0.

    python examples/gym_agent.py                      # DER-2, 3 episodes of 6 occluders
    python examples/gym_agent.py --policy dar --episodes 5 --occluders 8
    python examples/gym_agent.py --gif episode.gif    # also draw the first episode

Each episode prints its pushes and whether the target was found; the return is -1 per push.
An episode ends when the target is at least 90 % visible, after 10 pushes, or here when the
policy finds no feasible push (the environment would go on, each step a no-op costing -1).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import laxray  # registers the environments


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="der-2", help="der-1, der-2, dar, uniform, ...")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--occluders", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gif", default=None, help="write the first episode as a GIF")
    args = parser.parse_args()

    env = gym.make("laxray/ShelfSearch-v0", occluders=args.occluders,
                   render_mode="rgb_array" if args.gif else None)
    agent = laxray.agent(args.policy, env)
    found = 0
    for episode in range(args.episodes):
        obs, info = env.reset(seed=args.seed + episode)
        frames = [env.render()] if args.gif and episode == 0 else None
        total, done = 0.0, False
        while not done:
            action = agent.act(obs, info)  # the agent sees the observation, not the scene
            if agent.planned is None:  # no feasible push left: the search gives up
                print(f"  episode {episode}: the policy finds no feasible push")
                break
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
            push = info["push"]
            what = (f"body {push['body']} {push['direction']} {push['distance']:.3f} m"
                    if push else f"no-op ({info['invalid_reason']})")
            print(f"  episode {episode} step {info['step']}: {what}, "
                  f"{info['visible_fraction']:.0%} of the target visible")
            if frames is not None:
                frames.append(env.render())
        revealed = info["visible_fraction"] >= env.unwrapped.success
        found += revealed
        print(f"episode {episode}: {'found' if revealed else 'not found'}, return {total:g}")
        if frames is not None:
            from laxray.viz.episode import write_gif

            print(f"wrote {write_gif(frames, args.gif)} ({len(frames)} frames)")
    rate = found / max(args.episodes, 1)
    print(f"{agent.name}: found the target in {found} of {args.episodes} episodes "
          f"({np.round(100 * rate, 1)} %)")
    env.close()


if __name__ == "__main__":
    main()
