"""Dense descriptors the robot learns from its own RGB-D views (Dense Object Nets recipe).

- :mod:`.net`: the fully convolutional descriptor network;
- :mod:`.pairs`: pixel correspondences between two views of one scene from depth and the
  arm camera's poses, and the non-matches drawn beside them;
- :mod:`.loss`: the pixelwise contrastive loss;
- :mod:`.views`: ``photobot.views``, multi-view RGB-D renders of random scenes (a datamodule);
- :mod:`.model`: ``photobot.dense``, the network trained with the loss (a LightningModule);
- :mod:`.cross_instance`: PRIVILEGED pairs of two scenes matched by the simulator's object
  frames, with subject masks (the saliency head's labels);
- :mod:`.matcher`: :class:`~.matcher.DenseMatcher`, correspondences from the descriptors.
"""
