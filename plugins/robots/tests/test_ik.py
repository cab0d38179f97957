"""inverse_kinematics and select_best: sorted solutions, reproducible seeds, checked inputs."""

import pytest
import torch

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots.ik import inverse_kinematics, select_best


def test_select_best_keeps_the_lowest_errors(panda, generator):
    goal_q = panda.sample(2, generator)
    goals = panda.fk(goal_q)
    noise = torch.linspace(0.0, 0.5, 6, dtype=torch.float64)
    q = goal_q[:, None] + noise[torch.randperm(6, generator=generator)][None, :, None]
    best = select_best(panda, q, goals, keep=2)
    # the exact solution (noise 0) and the next-smallest perturbation come first
    assert torch.allclose(best.q[:, 0], goal_q)
    assert (best.pose_err[:, 0] < 1e-9).all()
    assert (best.pose_err[:, 0] <= best.pose_err[:, 1]).all()


def test_random_restarts_solve_reachable_goals_best_first(panda, generator):
    goals = panda.fk(panda.sample(6, generator))
    sol = inverse_kinematics(panda, goals, keep=4, generator=generator)
    assert sol.q.shape == (6, 4, 7) and sol.q.dtype == torch.float64
    assert (sol.pos_err[:, 0] < 1e-4).all() and (sol.rot_err[:, 0] < 1e-4).all()
    assert (sol.pose_err.diff(dim=1) >= 0).all()
    pos, rot = kin.pose_error(panda.fk(sol.q), goals[:, None])
    torch.testing.assert_close(sol.pos_err, pos)
    torch.testing.assert_close(sol.rot_err, rot)


def test_one_pose_and_a_seeded_generator_give_one_answer(panda):
    goal = panda.fk(panda.sample(1, torch.Generator().manual_seed(2)))[0]
    a, b = (
        inverse_kinematics(panda, goal, keep=3, generator=torch.Generator().manual_seed(5))
        for _ in range(2)
    )
    assert a.q.shape == (1, 3, 7)
    torch.testing.assert_close(a.q, b.q, rtol=0, atol=0)


def test_given_seeds_are_refined_first(panda, generator):
    q_true = panda.sample(2, generator)
    seeds = (q_true[:, None] + 0.01).expand(2, 3, 7).contiguous()
    sol = inverse_kinematics(panda, panda.fk(q_true), keep=2, seeds=seeds, stop="any")
    assert (sol.pos_err[:, 0] < 1e-4).all()
    # the redundant arm converges in its null space, next to the seeds, not radians away
    assert (sol.q[:, 0] - q_true).abs().max() < 0.05


def test_bad_goals_and_seeds_are_named(panda):
    with pytest.raises(ConfigError, match="goals must have shape"):
        inverse_kinematics(panda, torch.eye(4)[None, None])
    with pytest.raises(ConfigError, match="rigid transforms"):
        inverse_kinematics(panda, 2 * torch.eye(4))
    with pytest.raises(ConfigError, match="q0 must have shape"):
        inverse_kinematics(panda, torch.eye(4), seeds=torch.zeros(1, 2, 6))
    with pytest.raises(ConfigError, match="keep"):
        inverse_kinematics(panda, torch.eye(4), keep=0)
