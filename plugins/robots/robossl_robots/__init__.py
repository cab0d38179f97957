"""robossl-robots: the robot library the chapters share (a library: no entry points).

Robot models (DH tables, URDF chains, Algorithm 2's random robots) in :mod:`.robots`, batched
FK, Jacobians and SE(3) errors in :mod:`.kinematics`, the batched local IK solver in
:mod:`.local_solver` and :mod:`.ik`, and for the simulated Franka Panda its MJCF entity
(:mod:`.panda`), its calibration against the DH model (:mod:`.calibration`) and the choice of
one reachable, collision-free configuration (:mod:`.reach`). Importing the package imports
none of them, so a user of the kinematics never loads MuJoCo.
"""
