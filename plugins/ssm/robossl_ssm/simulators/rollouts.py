"""Rollout collection under the fixed Gaussian random policy, in the core's worker pool.

Kept free of torch and Lightning so that a spawned worker starts in about a second (importing
Lightning alone takes ~10 s on this machine): a worker imports this module, builds one
environment and collects episodes. Episode ``i`` is a pure function of ``(seed, i)``
(:func:`robossl.sim.episode_seed`), so the result does not depend on the number of workers.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec, episode_seed, map_episodes
from robossl_ssm.simulators import reseed, state_names

__all__ = ["collect_episode", "collect_rollouts", "probe_simulator"]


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


class _RolloutWorker:
    """A worker's environment and the policy it collects under (built once per worker)."""

    def __init__(self, env: Any, seed: int, length: int, mean: np.ndarray, std: np.ndarray):
        self.env, self.seed, self.length, self.mean, self.std = env, seed, length, mean, std


def _collect(worker: _RolloutWorker, episode: int) -> dict[str, np.ndarray]:
    return collect_episode(
        worker.env, episode_seed(worker.seed, episode), worker.length, worker.mean, worker.std
    )


def collect_rollouts(
    simulator: SimulatorSpec,
    num_episodes: int,
    episode_length: int,
    seed: int,
    action_mean: float | Sequence[float] = 0.0,
    action_std: float | Sequence[float] = 0.5,
    num_workers: int = 2,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """Collect ``num_episodes`` episodes in ``num_workers`` processes (0: in this process).

    Returns:
        Arrays stacked over episodes in episode order: ``image (N, T, H, W) uint8``,
        ``action (N, T, m)``, ``state (N, T, k)`` and whatever else the simulator observes.
    """
    from tqdm.auto import tqdm

    mean, std = np.asarray(action_mean, float), np.asarray(action_std, float)
    _check_policy(probe_simulator(simulator)["action_shape"], mean, std)
    init = functools.partial(_RolloutWorker, seed=seed, length=episode_length, mean=mean, std=std)
    episodes = map_episodes(simulator, init, _collect, range(num_episodes), num_workers)
    bar = tqdm(
        episodes, total=num_episodes, desc="ssm rollouts", unit="episode", disable=not progress
    )
    rollouts = list(bar)
    return {k: np.stack([r[k] for r in rollouts]) for k in rollouts[0]}


def probe_simulator(simulator: SimulatorSpec) -> dict[str, Any]:
    """Build one environment here (without rendering) to fail early on a bad simulator config.

    Returns:
        ``action_shape`` and ``state_names`` of the simulator.
    """
    env = simulator()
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
