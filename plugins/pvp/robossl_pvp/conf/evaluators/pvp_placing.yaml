# Table 5.1 (section 5.4.2): the policy places an object the robot has grasped in its goal and
# retrieved to a clearance pose; success on the simulator state (1.5 cm, 8 deg).
pvp:
  placing:
    name: pvp.placing
    num_rollouts: 30       # the dissertation's 20 or 30 per model
    max_steps: 60          # 5 Hz policy steps (demonstrations are ~10-30 long)
    num_open: 5            # consecutive open commands that end a rollout (eq 5.5's N)
    max_pick_attempts: 4   # picks tried per rollout before giving up
    target: plates
    starts: heldout        # heldout: picks from the run seed; train: the training demos' own starts
