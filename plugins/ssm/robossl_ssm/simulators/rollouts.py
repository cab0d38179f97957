"""Rollout collection under the fixed Gaussian random policy, in worker processes.

Kept free of torch and Lightning so that a spawned worker starts in about a second (importing
Lightning alone takes ~10 s on this machine): a worker imports this module, builds one
environment and collects chunks of episodes. Episode ``i`` is a pure function of
``(seed, i)``, so the result does not depend on the number of workers.
"""

from __future__ import annotations

import functools
import multiprocessing as mp
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from robossl.errors import ConfigError
from robossl_ssm.simulators import reseed, state_names

__all__ = [
    "collect_episode",
    "collect_rollouts",
    "describe_factory",
    "episode_seed",
    "probe_simulator",
]


def episode_seed(seed: int, episode: int) -> int:
    """The seed of episode ``episode`` of a collection seeded ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


def collect_episode(
    env, seed: int, episode_length: int, action_mean: np.ndarray, action_std: np.ndarray
) -> dict[str, np.ndarray]:
    """One episode of ``episode_length`` frames under the fixed Gaussian policy.

    The actions are ``mean + std * N(0, 1)`` in units of the action spec's half-range around
    its centre, clipped to the spec. The last action is drawn but has no recorded outcome.
    """
    spec = env.action_spec()
    centre, half = (spec.maximum + spec.minimum) / 2, (spec.maximum - spec.minimum) / 2
    rng = np.random.default_rng(seed)
    actions = centre + half * (
        action_mean + action_std * rng.standard_normal((episode_length, *spec.shape))
    )
    actions = np.clip(actions, spec.minimum, spec.maximum)
    reseed(env, seed)
    observations = [env.reset().observation]
    for t in range(episode_length - 1):
        observations.append(env.step(actions[t]).observation)
    out = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    out["action"] = actions
    return out


_worker_env: Any = None
_worker_error: BaseException | None = None


def _init_worker(factory: Callable[[], Any]) -> None:
    # An initializer that raises makes the pool respawn workers forever: keep the error and
    # raise it from the first task instead.
    global _worker_env, _worker_error
    try:
        _worker_env = factory()
    except Exception as err:
        _worker_error = err


def _collect_chunk(args: tuple) -> tuple[list[int], dict[str, np.ndarray]]:
    if _worker_error is not None:
        raise _worker_error
    episodes, seed, length, mean, std = args
    rollouts = [
        collect_episode(_worker_env, episode_seed(seed, i), length, mean, std) for i in episodes
    ]
    return episodes, {k: np.stack([r[k] for r in rollouts]) for k in rollouts[0]}


def collect_rollouts(
    factory: Callable[[], Any],
    num_episodes: int,
    episode_length: int,
    seed: int,
    action_mean: float | Sequence[float] = 0.0,
    action_std: float | Sequence[float] = 0.5,
    num_workers: int = 2,
    chunk_size: int = 4,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """Collect ``num_episodes`` episodes in ``num_workers`` processes (0: in this process).

    Returns:
        Arrays stacked over episodes in episode order: ``image (N, T, H, W) uint8``,
        ``action (N, T, m)``, ``state (N, T, k)`` and whatever else the simulator observes.
    """
    from tqdm.auto import tqdm

    mean, std = np.asarray(action_mean, float), np.asarray(action_std, float)
    _check_policy(probe_simulator(factory)["action_shape"], mean, std)
    chunks = [
        (list(range(s, min(s + chunk_size, num_episodes))), seed, episode_length, mean, std)
        for s in range(0, num_episodes, chunk_size)
    ]
    parts: dict[int, dict[str, np.ndarray]] = {}
    bar = tqdm(total=num_episodes, desc="ssm rollouts", unit="episode", disable=not progress)
    with bar:
        for episodes, arrays in _run_chunks(factory, chunks, num_workers):
            parts[episodes[0]] = arrays
            bar.update(len(episodes))
    ordered = [parts[k] for k in sorted(parts)]
    return {k: np.concatenate([p[k] for p in ordered]) for k in ordered[0]}


def probe_simulator(factory: Callable[[], Any]) -> dict[str, Any]:
    """Build one environment here (without rendering) to fail early on a bad simulator config.

    Returns:
        ``action_shape`` and ``state_names`` of the simulator.
    """
    env = factory()
    try:
        return {"action_shape": env.action_spec().shape, "state_names": state_names(env)}
    finally:
        env.close()


def _check_policy(action_shape: tuple[int, ...], mean: np.ndarray, std: np.ndarray) -> None:
    for name, value in (("action_mean", mean), ("action_std", std)):
        try:
            np.broadcast_to(value, action_shape)
        except ValueError:
            raise ConfigError(
                f"dataset.{name} has shape {value.shape}, but the simulator's actions have shape "
                f"{action_shape}; give a scalar or one value per action dimension"
            ) from None


def _run_chunks(factory, chunks, num_workers) -> Iterator[tuple[list[int], dict]]:
    if num_workers == 0:
        _init_worker(factory)
        yield from map(_collect_chunk, chunks)
        return
    # spawn: a forked child would inherit this process's OpenGL/EGL state.
    ctx = mp.get_context("spawn")
    with ctx.Pool(min(num_workers, len(chunks)), _init_worker, (factory,)) as pool:
        yield from pool.imap_unordered(_collect_chunk, chunks)


def describe_factory(factory: Any) -> dict[str, Any]:
    """A plain description of a simulator factory (a partial), for the cache key."""
    func, kwargs = factory, {}
    while isinstance(func, functools.partial):
        kwargs = {**func.keywords, **kwargs}
        func = func.func
    return {"simulator": f"{func.__module__}:{func.__qualname__}", "kwargs": kwargs}
