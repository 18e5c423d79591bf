"""`seapot learn-source`: learn a source task with R-MAX and save its knowledge to one file.

The file (see `seapot.source.SourceKnowledge`) is what every transfer method reads later: the
source policy and value, one-step reachability and each state's sensor history.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from seapot.exceptions import ConfigError

NAME = "learn-source"
HELP = "learn a source task with R-MAX and save the source knowledge (.npz)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", required=True,
                        help="a Gymnasium env id with a discrete state, e.g. voxelhome/Household-v0, "
                             "Taxi-v4, FrozenLake-v1, or a MiniGrid id (MiniGrid-FourRooms-v0: "
                             "--env-kwargs go to seapot.envs.minigrid.MiniGridAdapter)")
    parser.add_argument("--episodes", type=int, required=True, help="learning episodes")
    parser.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    parser.add_argument("--out", required=True, help="output file (.npz)")
    parser.add_argument("--env-kwargs", default="{}",
                        help='JSON keyword arguments for gymnasium.make, e.g. \'{"slip": 0.1}\' '
                             '(MiniGrid: the adapter\'s, e.g. \'{"start": "random"}\')')
    parser.add_argument("--gamma", type=float, default=0.95, help="discount (default 0.95)")
    parser.add_argument("--m", type=int, default=1,
                        help="visits before a pair is known (default 1, the paper's)")
    parser.add_argument("--r-max", type=float, default=20.0,
                        help="reward per step of R-MAX's fictitious state (default 20)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from seapot.envs.contract import make_adapter
    from seapot.rmax import RMaxConfig
    from seapot.source import learn_source

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {args.episodes}")
    _check_out(args.out)
    env_kwargs = _env_kwargs(args.env_kwargs)
    env = make_env(args.env, env_kwargs)
    adapter = make_adapter(env)
    config = RMaxConfig(gamma=args.gamma, m=args.m, r_max=args.r_max)
    bar = tqdm(total=args.episodes, unit="ep", disable=args.no_progress, desc=args.env)
    returns: list[float] = []

    def on_episode(i, result, agent) -> None:
        returns.append(result.total_reward)
        bar.set_postfix(ret=f"{np.mean(returns[-20:]):.1f}", known=agent.n_known, refresh=False)
        bar.update(1)

    t0 = time.perf_counter()
    with bar:
        knowledge = learn_source(env, adapter, args.episodes, np.random.default_rng(args.seed),
                                 config, {"env_id": args.env, "env_kwargs": env_kwargs,
                                          "seed": args.seed}, on_episode)
    knowledge.save(args.out)
    tried = int(knowledge.tried().sum())
    print(f"{args.out}: {knowledge.n_states:,} states, {tried:,} pairs tried, "
          f"{knowledge.sensor_values.shape[0]:,} sensor readings; mean return of the last "
          f"{min(20, len(returns))} episodes {np.mean(returns[-20:]):.2f} "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0


def make_env(env_id: str, env_kwargs: dict):
    """`gymnasium.make`, importing voxelhome first for its ids; unknown ids are ConfigErrors."""
    import gymnasium as gym

    if env_id.startswith("voxelhome/"):
        import voxelhome  # noqa: F401  (registers the environments)
    try:
        if env_id.startswith("MiniGrid-"):  # the adapter states MiniGrid's contract; kwargs are its own
            from seapot.envs.minigrid import make

            return make(env_id, **env_kwargs)
        return gym.make(env_id, **env_kwargs)
    except gym.error.Error as exc:
        raise ConfigError(f"--env {env_id!r}: {exc}") from None
    except TypeError as exc:
        raise ConfigError(f"--env-kwargs {json.dumps(env_kwargs)} for {env_id}: {exc}") from None


def _check_out(path: str) -> None:
    """--out is a new file or a regular one: writing to a FIFO would block, to a device not save."""
    import os
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise ConfigError(f"--out {path}: cannot be used ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        raise ConfigError(f"--out {path}: is not a regular file (a directory, FIFO or device); give a .npz file name")


def _env_kwargs(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--env-kwargs is not JSON ({exc.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise ConfigError(f"--env-kwargs must be a JSON object, got {text!r}")
    return value
