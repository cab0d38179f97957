# Latent MPC tracking under occlusions (section 3.9.2, Figs. 3.10-3.11): Q = R = I, horizon 9,
# 24 steps; cost sum_k ||q_goal - q_k||^2 from the simulator's joint angles.
ssm:
  mpc:
    name: ssm.mpc
    steps: 24
    horizon: 9
    settings: [[1, 1], [1, 3], [2, 1], [2, 3], [3, 1], [3, 3]]   # [N_o, D] (Fig. 3.10)
    alternate: null        # [clean, obstructed] frames alternating (Fig. 3.11: [2, 2]); null: not run
    trials: 6
    repeats: 5
    initial_frames: 4
    goal_frames: 4
    goal_qpos: [3.14159]   # pendulum hanging down (dm_control: 0 is upright); null: goal_seed's start
    goal_seed: 12345
    joint_columns: [0]
    wrap_angles: true
    occlusion_level: 0.35
    u_max: null            # null: the simulator's action bound
    max_iters: 10
    tol: 1.0e-3
    line_search: false     # true: each QP step only as far as the model's rollout cost falls
    planner: qp            # qp: eq. 3.28 (CVXPY) | cem: cross-entropy method, same model and cost
                           # oracles (true simulator, diagnostics only; robossl_ssm/oracle_planning.py):
                           # oracle_dynamics: true dynamics, learned latent cost | oracle_joint: true joint cost
    cem_samples: 256       # plans per refit (cem and the oracles)
    weightings: [heteroscedastic, homoscedastic]
