# PvP placing demonstrations (sections 5.3.1-5.3.2): collected by the robot itself from the
# run's simulator, cached by their settings; robomimic-layout HDF5.
name: pvp.demos
num_demos: 128           # the dissertation's dataset size (Table 5.1)
target: plates           # language target of the grasp planner ("blue plate", "objects", ...)
ccg: true                # compliant control for grasping
tactile_regrasp: true
noise: true              # noise-augmented collection (5.3.2): the best row of Table 5.1
max_attempts: null       # null: 4 x num_demos episodes at most
valid_fraction: 0.1
batch_size: 32
num_workers: 2           # collection processes
loader_workers: 0
data_seed: null          # null: the run seed
source: pvp              # pvp | kinesthetic: the scripted variable-path teacher of Fig 5.8 (kinesthetic.py)
planner: mesh            # mesh (the simulator's shapes and poses: an oracle) | point_cloud (camera)
retrieval_speed: 0.15    # m/s (robossl_pvp/retrieval.py); placing starts are picked alike
