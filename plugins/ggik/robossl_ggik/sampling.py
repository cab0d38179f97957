"""Sampling IK solutions, Algorithm 1 of the dissertation (section 4.6).

``Z_N ~ p(Z | G~)``, ``P_N = GNN_dec(G~, Z_N)``, ``theta_N = fromPoints(P_N)``, then keep the
``M`` configurations with the lowest pose error ``|Log(T^-1 T_goal)|``. All goals and all
samples go through the networks, the joint recovery and FK as one batch, or as a few
batches of ``max_graphs`` graphs when that bounds the memory (:func:`sample_solutions`).
The selection and its :class:`~robossl_robots.ik.Solutions` are the robot library's, shared
with IK that samples no model.
"""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING

import torch

from robossl.errors import ConfigError
from robossl.validation import PositiveInt, validated
from robossl_ggik import graph as graphs
from robossl_ggik.graph import graph_batch
from robossl_robots.ik import Solutions, select_best

if TYPE_CHECKING:  # the networks (and Lightning) load only where a model is used
    from robossl_ggik.model import GGIK


def check_model(model) -> None:
    """Reject anything but a GGIK model (the annotation cannot check it: the model module is
    imported here, on use, so that refining from random seeds never loads the networks)."""
    from robossl_ggik.model import GGIK

    if not isinstance(model, GGIK):
        raise ConfigError(f"model must be a robossl_ggik GGIK model, got {type(model).__name__}")


def check_keep(num_samples: int, keep: int) -> None:
    """Reject keeping more samples than are drawn (each count's own range is annotated)."""
    if keep > num_samples:
        raise ConfigError(f"keep={keep} must be at most num_samples={num_samples}")


@validated
@torch.no_grad()
def sample_configurations(
    model: GGIK,
    robot,
    goals: torch.Tensor,
    num_samples: PositiveInt,
    generator: torch.Generator | None = None,
    snap_anchors: bool = True,
    chunk_edges: PositiveInt | None = None,
) -> torch.Tensor:
    """Algorithm 1 up to ``fromPoints``: ``(G, 4, 4)`` goals -> ``(G, N, dof)`` joint angles.

    With ``snap_anchors`` the decoded points of anchor nodes are replaced by their known
    positions before the joint recovery, and the goal's orientation fixes the last angle.
    ``chunk_edges``: node pairs per decoder pass (:meth:`GGIK.sample_points`); None: every
    graph at once on a GPU, this CPU's calibrated chunk on a CPU.
    """
    g = _partial_graphs(model, robot, goals)
    points = model.sample_points(g, num_samples, generator, chunk_edges)
    points = points.to(torch.float64).cpu()
    if snap_anchors:
        # Anchor positions are known exactly (base frame, goal's pn, qn): use them.
        known = g["pos"].to(torch.float64).cpu()[:, None].expand_as(points)
        points = torch.where(g["anchor"].cpu()[:, None, :, None], known, points)
    num_goals, n, nodes = points.shape[:3]
    goal = goals.to(torch.float64)[:, None].expand(num_goals, n, 4, 4).reshape(-1, 4, 4)
    q = graphs.joint_angles_from_points(points.reshape(-1, nodes, 3), robot, goal=goal)
    return q.reshape(num_goals, n, -1)


def _partial_graphs(model: GGIK, robot, goals: torch.Tensor) -> dict[str, torch.Tensor]:
    """The goals' partial graphs as one dense batch on the model's device and dtype."""
    dtype = next(model.parameters()).dtype
    device = next(model.parameters()).device
    g = graph_batch(graphs.partial_graph(robot, goals))
    return {
        k: v.to(device=device, dtype=dtype if v.is_floating_point() else v.dtype)
        for k, v in g.items()
    }


@validated
@torch.no_grad()
def decoder_chunk(model: GGIK, robot, chunk_edges: PositiveInt | None = None) -> int | None:
    """The chunk sampling will use: ``chunk_edges`` as given, else the calibrated one.

    On a CPU with ``chunk_edges`` None this is this machine's measured chunk for the
    model's width, timed now on one goal of ``robot`` if it never was (with a generator of
    its own: the caller's random numbers are untouched). Timed evaluators call it first,
    so that no timed call pays for the calibration. On a GPU: None (every graph at once).
    """
    check_model(model)
    if chunk_edges is not None or next(model.parameters()).device.type != "cpu":
        return chunk_edges
    own = torch.Generator().manual_seed(0)
    g = _partial_graphs(model, robot, robot.fk(robot.sample(1, own)))
    h_partial, prior = model.encode_prior(g)
    flat = prior.sample(1, own)[0]
    return model.calibrated_chunk_edges(g, h_partial, flat, torch.zeros(1, dtype=torch.long))


@validated
def sample_solutions(
    model: GGIK,
    robot,
    goals: torch.Tensor,
    num_samples: PositiveInt = 32,
    keep: PositiveInt = 32,
    generator: torch.Generator | None = None,
    max_graphs: PositiveInt | None = None,
    chunk_edges: PositiveInt | None = None,
) -> Solutions:
    """Algorithm 1: ``num_samples`` per goal, the best ``keep`` by pose error.

    One pass decodes (goals x samples) graphs at once; ``max_graphs`` bounds that to
    ``max(1, max_graphs // num_samples)`` goals per pass (the dense EGNN holds N^2 messages
    of width ``hidden`` per graph). None: all goals in one pass. Within a pass the decoder
    takes ``chunk_edges`` node pairs at a time (see :func:`sample_configurations`).
    """
    check_model(model)
    check_keep(num_samples, keep)
    step = goals.shape[0] if max_graphs is None else max(1, max_graphs // num_samples)
    parts = [
        _sample_chunk(model, robot, goals[i : i + step], num_samples, keep, generator, chunk_edges)
        for i in range(0, goals.shape[0], max(step, 1))
    ]
    if len(parts) == 1:
        return parts[0]
    names = [f.name for f in fields(Solutions)]
    return Solutions(*(torch.cat([getattr(p, n) for p in parts]) for n in names))


def _sample_chunk(model, robot, goals, num_samples, keep, generator, chunk_edges) -> Solutions:
    q = sample_configurations(model, robot, goals, num_samples, generator, chunk_edges=chunk_edges)
    return select_best(robot, q, goals.to(q.dtype), keep)
