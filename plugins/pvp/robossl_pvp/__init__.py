"""robossl chapter 5: placing via picking (PvP), dissertation sections 5.3-5.4.

A robot collects its own placing demonstrations by grasping objects that already sit where
they belong and reversing the retrieval; a behaviour-cloning policy trained on them places
objects from states it has never seen.
"""
