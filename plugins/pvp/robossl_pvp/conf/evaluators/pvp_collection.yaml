# Fig 5.7 (section 5.4.1): uninterrupted PvP collection with neither, either or both of CCG
# and TR, paired by run (same scene seeds); interventions by kind, cycles per intervention,
# demos kept and how many of them the simulator says are misplaced. The dissertation's size
# is 128 cycles per setting: 8 runs x 16 cycles (the default here).
pvp:
  collection:
    name: pvp.collection
    num_runs: 8            # uninterrupted runs per setting and contact, one reset each
    cycles_per_run: 16     # 8 x 16 = 128 cycles per setting, as the dissertation
    target: plates
    planner: point_cloud   # grasps on the scene camera's point cloud; "mesh": the simulator's meshes (oracle)
    contacts: [pad_pairs]  # pad contact settings (collection_ablation.CONTACTS), each reported
    # Injected perception error of the planned grasp poses, std per axis (metres, degrees);
    # off: the sensed grasps carry their own errors.
    grasp_noise_t: 0.0
    grasp_noise_deg: 0.0
    num_workers: 2         # worker processes for the runs (0: in the run's process)
