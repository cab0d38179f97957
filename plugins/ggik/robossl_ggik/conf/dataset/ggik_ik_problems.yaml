# IK problems from forward kinematics of uniformly sampled joint angles (section 4.7.1).
name: ggik.ik_problems
# A robot name (panda, ur10, kuka, lwa4d, lwa4p), a list of names (problems spread uniformly
# over them), or "random" (a new Algorithm-2 robot per problem, DOF drawn from random_dof).
robots: panda
random_dof: [6, 7]
joint_limits: true     # sample inside each robot's limits; false: the whole circle (-pi, pi]
num_train: 512000
num_val: 10000
batch_size: 128
num_workers: 0
