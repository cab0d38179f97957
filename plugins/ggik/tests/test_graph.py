"""Distance graphs: structure, masks, and the round trip points -> distances -> points -> q."""

import pytest
import torch

from robossl.errors import ConfigError
from robossl_ggik import graph as gr
from robossl_robots import kinematics as kin
from robossl_robots import robots


def test_node_layout_and_base_points(panda, generator):
    q = panda.sample(8, generator)
    g = gr.graph_from_config(panda, q)
    assert g.pos.shape == (8, 18, 3) and g.dist.shape == (8, 18, 18)
    base = torch.tensor([[0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 0, 1.0]], dtype=torch.float64)
    torch.testing.assert_close(g.pos[:, :4], base.expand(8, 4, 3))
    T = panda.fk(q)
    torch.testing.assert_close(g.pos[:, 16], T[:, :3, 3])  # pn
    torch.testing.assert_close(g.pos[:, 17], T[:, :3, 3] + T[:, :3, 2])  # qn
    torch.testing.assert_close(
        (g.pos[:, 5::2] - g.pos[:, 4::2]).norm(dim=-1), torch.ones(8, 7, dtype=torch.float64)
    )  # |q_i - p_i| = 1
    # section 4.3.3: base {p0, x, y, q0}, joints/links, end effector {pn, qn}
    assert g.node_type[0].argmax(-1).tolist() == [0] * 4 + [1] * 12 + [2] * 2
    assert (g.node_type.sum(-1) == 1).all()
    torch.testing.assert_close(g.goal, kin.se3_log(T))
    assert g.anchor[0].nonzero().flatten().tolist() == [0, 1, 2, 3, 16, 17]


def test_node_types_of_padded_mixed_dof_batches():
    chains, _, _, dof = robots.stack([robots.get("ur10"), robots.get("panda")])
    g = gr.graph_from_config(chains, torch.zeros(2, 7, dtype=torch.float64), dof)
    ur10 = g.node_type[0].argmax(-1)[:16].tolist()
    assert ur10 == [0] * 4 + [1] * 10 + [2] * 2
    assert not g.node_type[0, 16:].any()  # padding
    # the authors' layout, what the models before section 4.3.3's types read
    old = gr.authors_node_type(g.node_mask).to(torch.float64)
    assert old[1, 1:3].tolist() == [[1, 0, 0], [1, 0, 0]]
    assert (old[1, [0, 3, 4, 16, 17], 1] == 1).all() and not old[..., 2].any()
    assert old[0, :16].sum().item() == 16 and not old[0, 16:].any()


def test_known_edges_are_the_partial_graph(panda):
    g = gr.graph_from_config(panda, panda.sample(1))
    known = g.known[0]
    assert torch.equal(known, known.T) and not known.diagonal().any()
    # 6 base, 8 axis pairs p_i q_i, 7 x 4 between neighbours, 8 base-to-end-effector pairs
    assert int(known.sum()) // 2 == 6 + 8 + 28 + 8 - 1  # p0-q0 is both base and structure
    assert known[gr.p_index(2), gr.q_index(3)] and not known[gr.p_index(2), gr.p_index(4)]
    assert known[1, 16] and not known[1, 4]


def test_structure_distances_do_not_depend_on_q(any_robot, generator):
    q = any_robot.sample(50, generator)
    g = gr.graph_from_config(any_robot, q)
    structure = g.known & ~(g.anchor.unsqueeze(-1) & g.anchor.unsqueeze(-2))
    spread = torch.where(structure, g.dist, 0).amax(0) - torch.where(structure, g.dist, 0).amin(0)
    assert spread.max() < 1e-12
    # ... while most distances of the solution graph do (coincident joint points stay put)
    solution = ~g.known[0] & g.node_mask[0].unsqueeze(-1) & ~torch.eye(g.num_nodes, dtype=bool)
    assert (g.dist.amax(0) - g.dist.amin(0))[solution].median() > 0.1


def test_partial_graph_matches_the_full_graph_on_known_edges(any_robot, generator):
    q = any_robot.sample(30, generator)
    full = gr.graph_from_config(any_robot, q)
    part = gr.partial_graph(any_robot, any_robot.fk(q))
    torch.testing.assert_close(part.dist, full.partial().dist)
    torch.testing.assert_close(part.pos, full.partial().pos)
    torch.testing.assert_close(part.goal, full.goal)
    assert torch.equal(part.known, full.known) and torch.equal(part.anchor, full.anchor)
    assert (part.pos[~part.anchor] == 0).all()


def test_round_trip_through_mds_recovers_the_joint_angles(any_robot, generator):
    q = any_robot.sample(64, generator)
    g = gr.graph_from_config(any_robot, q)
    points = gr.points_from_distances(g.dist)  # arbitrary rigid motion
    base = torch.zeros_like(g.anchor)
    base[:, :4] = True
    aligned = gr.align_points(points, g.pos, base)  # align on p0, x, y, q0
    torch.testing.assert_close(aligned, g.pos, atol=1e-9, rtol=0)
    goal = any_robot.fk(q)
    q_rec = gr.joint_angles_from_points(aligned, any_robot, goal=goal)
    torch.testing.assert_close(q_rec, q, atol=1e-8, rtol=0)
    torch.testing.assert_close(any_robot.fk(q_rec), goal, atol=1e-9, rtol=0)


def test_recovery_undoes_a_rigid_motion_without_alignment(panda, generator):
    q = panda.sample(16, generator)
    g = gr.graph_from_config(panda, q)
    motion = kin.se3_exp(torch.tensor([0.3, -0.2, 0.5, 0.4, -1.0, 2.0], dtype=torch.float64))
    moved = g.pos @ motion[:3, :3].T + motion[:3, 3]
    q_rec = gr.joint_angles_from_points(moved, panda, goal=panda.fk(q))
    torch.testing.assert_close(q_rec, q, atol=1e-9, rtol=0)


def test_random_robots_batched_with_different_dofs(generator):
    chains = [robots.random(dof, generator) for dof in (6, 7, 9, 7)]
    chain, lower, upper, dof = robots.stack(chains)
    q = lower + torch.rand(lower.shape, generator=generator, dtype=torch.float64) * (upper - lower)
    g = gr.graph_from_config(chain, q, dof)
    assert g.node_mask.sum(1).tolist() == [16, 18, 22, 18]
    assert g.anchor[0].nonzero().flatten().tolist() == [0, 1, 2, 3, 14, 15]  # cumsum(n+1)-1
    goals = kin.fk_chain(chain, q)
    for b, r in enumerate(chains):
        torch.testing.assert_close(g.pos[b, 2 * r.dof + 2], r.fk(q[b, : r.dof])[:3, 3])
    q_rec = gr.joint_angles_from_points(g.pos, chain, goal=goals, dof=dof)
    mask = torch.arange(9) < dof.unsqueeze(-1)
    torch.testing.assert_close(q_rec[mask], q[mask], atol=1e-8, rtol=0)
    part = gr.partial_graph(chain, goals, dof)
    torch.testing.assert_close(part.dist, g.partial().dist)


def test_float32_recovery_is_accurate_enough(panda, generator):
    q = panda.sample(256, generator)
    g = gr.graph_from_config(panda, q.float())
    q_rec = gr.joint_angles_from_points(g.pos, panda, goal=panda.fk(q.float()))
    assert q_rec.dtype == torch.float32
    pos, rot = kin.pose_error(panda.fk(q_rec.double()), panda.fk(q))
    assert pos.max() < 1e-4 and rot.max() < 1e-3


def test_bad_points_are_config_errors(panda):
    with pytest.raises(ConfigError, match="pos must have shape"):
        gr.joint_angles_from_points(torch.zeros(2, 10, 3), panda)
    with pytest.raises(ConfigError, match="NaN"):
        gr.joint_angles_from_points(torch.full((1, 18, 3), float("nan")), panda)
