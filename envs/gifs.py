"""Write an animated GIF of one episode of each environment, driven by its model-based baseline.

    python -m mr_gym.envs.gifs [--out docs/gifs] [--size 240]

The README shows these; the frames come from ``render_mode="rgb_array"`` (headless).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

from mr_gym import envs
from mr_gym.envs.baselines import baseline_for


def episode_frames(env_id: str, seed: int = 0, every: int = 2, policy_factory=baseline_for, env_kwargs=None):
    """Every ``every``-th frame of one seeded episode under ``policy_factory(env)``, and the seconds between them."""
    env = gym.make(env_id, render_mode="rgb_array", **(env_kwargs or {}))
    policy = policy_factory(env)
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    done, t = False, 0
    while not done:
        obs, _, term, trunc, _ = env.step(policy(obs))
        done = term or trunc
        t += 1
        if t % every == 0:
            frames.append(env.render())
    env.close()
    return frames, env.unwrapped.task.physics.dt * every


def write_gif(frames, path: Path, frame_seconds: float, size: int):
    imgs = [Image.fromarray(np.asarray(f)).resize((size, size), Image.LANCZOS) for f in frames]
    imgs = [im.convert("P", palette=Image.ADAPTIVE, colors=64) for im in imgs]
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=int(1000 * frame_seconds), loop=0, optimize=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/gifs")
    ap.add_argument("--size", type=int, default=240)
    ap.add_argument("--env", nargs="*", default=list(envs.ENV_IDS))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for env_id in args.env:
        frames, dt = episode_frames(env_id)
        path = out / (env_id.split("/")[1].replace("-v0", "").lower() + ".gif")
        write_gif(frames, path, dt, args.size)
        print(f"{env_id}: {len(frames)} frames -> {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
