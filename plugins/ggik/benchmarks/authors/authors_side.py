"""The authors' GGIK code timed on the calls of the GGIK speed issue; run in their environment.

Run by ``compare.py`` with the Python of the environment ``setup_env.sh`` builds, never in
the project's: it imports their packages (``generative_graphik``, ``graphik``,
``liegroups``) and nothing of ours. Their model is built by their argument parser from the
flags of their ``train.sh`` (``--device cpu``), randomly initialised (times do not depend
on the weights). With ``all``, one process measures everything of one round (the training
batches first, so that the first one's step memory is measured before anything else
grew) and prints one JSON line:

- ``sample``: seconds per call of ``Model.forward_eval`` followed by ``batchIKmultiDOF``
  with the goal's orientation (their sampling and joint recovery, as their TRAC-IK
  experiment calls them) for each (goals, samples) row; several goals are one PyG batch,
  passed as one graph of all their nodes (their ``forward_eval`` offsets the repeated edge
  index by ``nodes_per_single_graph``);
- ``train BATCH``: problems/s of one optimiser step (their ``preprocess`` once, then
  ``forward``, ``loss``, backward, AdamW) on a batch of Panda problems from their data
  generation (``generate_specific_robot_data``), and the rise of the peak resident set
  during the first step, as ``plugins/ggik/benchmarks/training.py`` measures ours.

    /tmp/ggik-authors/bin/python authors_side.py all [--batches 128 64] [--rows 1x32 64x32 1x1024]
    /tmp/ggik-authors/bin/python authors_side.py count   # their parameter count
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy_aliases  # noqa: E402,F401  (before urdfpy is imported)
import torch  # noqa: E402

#: Their ``train.sh`` flags (its data paths and ids do not shape the model; the parser
#: requires a storage path, never written here).
TRAIN_SH = [
    "--norm_layer", "LayerNorm", "--debug", "True", "--device", "cpu", "--n_worker", "0",
    "--n_beta_scaling_epoch", "1", "--lr", "3e-4", "--n_batch", "128",
    "--num_graph_mlp_layers", "2", "--num_egnn_mlp_layers", "2",
    "--graph_mlp_hidden_size", "128", "--mlp_hidden_size", "128",
    "--dim_latent_node_out", "16", "--dim_latent", "64", "--gnn_type", "egnn",
    "--num_gnn_layers", "5", "--num_node_features_out", "3", "--num_coordinates_in", "3",
    "--num_features_in", "3", "--num_edge_features_in", "1",
    "--num_prior_mixture_components", "16", "--num_likelihood_mixture_components", "1",
    "--num_anchor_nodes", "4", "--train_prior", "True", "--n_epoch", "1",
    "--n_scheduler_epoch", "60", "--dim_goal", "6", "--non_linearity", "silu",
    "--rec_gain", "10", "--storage_base_path", "unused",
]  # fmt: skip


def authors_model():
    """Their ``Model`` from their parser on ``train.sh``'s flags, seeded."""
    from generative_graphik.args.parser import parse_training_args
    from generative_graphik.model import Model

    argv, sys.argv = sys.argv, [sys.argv[0], *TRAIN_SH]
    try:
        args = parse_training_args()
    finally:
        sys.argv = argv
    torch.manual_seed(0)
    return Model(args)


def panda_graph():
    """Their Panda: ``RobotURDF`` on graphIK's ``panda_arm.urdf`` with the Panda's limits."""
    import graphik
    import numpy as np
    from graphik.graphs import ProblemGraphRevolute
    from graphik.utils.roboturdf import RobotURDF

    lower = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    upper = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    urdf = RobotURDF(graphik.__path__[0] + "/robots/urdfs/panda_arm.urdf")
    return ProblemGraphRevolute(urdf.make_Revolute3d(lower, upper))


def sampling_call(model, graph, goals: int, samples: int):
    """A closure running their sampling + joint recovery for ``goals`` random Panda goals."""
    from generative_graphik.utils.dataset_generation import generate_data_point
    from generative_graphik.utils.torch_utils import batchIKmultiDOF
    from torch_geometric.data import Batch

    problems = [generate_data_point(graph) for _ in range(goals)]
    for p in problems:
        p.T_ee = p.T_ee[None]  # one (1, 4, 4) pose per graph, so a batch holds (goals, 4, 4)
    batch = Batch.from_data_list(problems)
    t_final = batch.T_ee.reshape(-1, 4, 4).clone()  # before preprocess turns it into a log
    data = model.preprocess(batch)
    nodes = int(data.num_nodes)
    t0 = data.T0.reshape(-1, 4, 4).repeat(samples, 1, 1)
    joints = data.num_joints.repeat(samples)
    t_goal = t_final.to(torch.float32).repeat(samples, 1, 1)
    h = torch.cat((data.type, data.goal_data_repeated_per_node), dim=-1)

    def call():
        points = model.forward_eval(
            x=data.pos,
            h=h,
            edge_attr=data.edge_attr,
            edge_attr_partial=data.edge_attr_partial,
            edge_index=data.edge_index_full,
            partial_goal_mask=data.partial_goal_mask,
            nodes_per_single_graph=nodes,
            num_samples=samples,
            batch_size=1,
        )
        q = batchIKmultiDOF(points.reshape(-1, 3), t0, joints, T_final=t_goal)
        assert q.shape == (samples * goals * 7,)
        return q

    return call


def best_seconds(fn, repeats: int) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def sample(rows: list[str], repeats: int) -> dict:
    model = authors_model().eval()
    graph = panda_graph()
    out = {"parameters": sum(p.numel() for p in model.parameters())}
    with torch.no_grad():
        for row in rows:
            goals, samples = (int(v) for v in row.split("x"))
            out[row] = best_seconds(sampling_call(model, graph, goals, samples), repeats)
    return out


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        return int(next(line for line in f if line.startswith(field + ":")).split()[1])


def train(batch_size: int, repeats: int) -> dict:
    from generative_graphik.utils.dataset_generation import (
        CachedDataset,
        generate_specific_robot_data,
    )
    from torch_geometric.loader import DataLoader

    torch.manual_seed(0)
    params = {"randomize": False, "randomize_percentage": 0.2}
    data, slices = generate_specific_robot_data(["panda"], batch_size, params)
    batch = next(iter(DataLoader(CachedDataset(data, slices), batch_size=batch_size)))
    model = authors_model().train()
    opt = torch.optim.AdamW(model.parameters(), lr=3e-4)
    with torch.no_grad():
        d = model.preprocess(batch)
    h = torch.cat((d.type, d.goal_data_repeated_per_node), dim=-1)

    def step():
        res = model.forward(
            x=d.pos,
            h=h,
            edge_attr=d.edge_attr,
            edge_attr_partial=d.edge_attr_partial,
            edge_index=d.edge_index_full,
            partial_goal_mask=d.partial_goal_mask,
        )
        loss, _ = model.loss(
            res=res,
            epoch=0,
            batch_size=batch_size,
            goal_pos=d.pos,
            partial_goal_mask=d.partial_goal_mask,
        )
        opt.zero_grad()
        loss.backward()
        opt.step()

    rss_before = _status_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the peak-RSS mark (Linux)
    step()  # the first step also allocates AdamW's state
    step_mb = (_status_kb("VmHWM") - rss_before) / 1024
    seconds = best_seconds(step, repeats)
    return {"problems_s": batch_size / seconds, "step_mb": step_mb}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["all", "count"])
    parser.add_argument("--batches", nargs="+", type=int, default=[128, 64])
    parser.add_argument("--rows", nargs="+", default=["1x32", "64x32", "1x1024"])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.what == "count":
        print(json.dumps({"parameters": sum(p.numel() for p in authors_model().parameters())}))
        return
    # Training first: the first batch's step memory is measured before anything else grew.
    out = {f"train {b}": train(b, args.repeats) for b in args.batches}
    out.update(sample(args.rows, args.repeats))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
