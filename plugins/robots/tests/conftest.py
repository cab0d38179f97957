"""Shared fixtures of the robot library's tests: seeded generators and the robots of chapter 4."""

from robossl_robots.testing import any_robot, generator, panda  # noqa: F401 (fixtures)
