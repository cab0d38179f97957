"""robossl-ggik: generative graphical inverse kinematics (dissertation chapter 4)."""
