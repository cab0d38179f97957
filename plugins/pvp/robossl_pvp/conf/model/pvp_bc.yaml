# BC placing policy (section 5.3.3): ResNet18 on the current and 3 previous wrist frames
# (12 channels), MLP to a Gaussian (fixed std = MSE, "deterministic") or a 5-mode GMM.
name: pvp.bc
head: gmm                # gaussian | gmm (the two action representations of Table 5.1)
num_modes: 5
min_std: 1.0e-4          # added to the softplus scales of the mixture (robomimic's value)
width: 64                # 64: ResNet18; 8-16: a tiny network for CPU runs
hidden: [1024, 1024]     # MLP between the ResNet features and the head
lr: 1.0e-4               # Adam
weight_decay: 0.0
crop: 0                  # pixels off the side: random windows in training, the centre at control
