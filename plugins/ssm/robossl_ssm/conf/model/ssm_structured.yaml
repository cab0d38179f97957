# Structured SLV model (dissertation sections 3.4-3.5): conv VAE around an RNN-weighted LGSSM,
# Kalman/RTS inference, ELBO of eq. 3.17. Sizes of the pendulum task (section 3.9.1, REFERENCE.md).
name: ssm.structured
action_dim: 1            # control size m: pendulum 1, reacher 2
dim_a: 2                 # measurement size l (pendulum 2, reacher 4)
dim_z: 3                 # latent state size n (pendulum 3, reacher 10)
num_bases: 15            # K base matrices mixed by the GRU
hidden_size: 128         # GRU units (section 3.8: 256, as experiment=ssm/pendulum sets)
lr: 3.0e-4               # Adam
window: 16               # training sub-sequence length (random crop per batch)
heteroscedastic: true    # eq. 3.20 weighting at inference (false: the homoscedastic baseline)
transition_noise: 0.08   # Q = 0.08 I
emission_noise: 1.0      # R = I
initial_cov: 20.0        # P0 = 20 I
likelihood: bernoulli    # bernoulli | gaussian decoder likelihood
rnn_grad_clip: null      # clip the transition network's gradient norm (section 3.8: 0.5)
weight_norm: false       # weight norm on every layer but the GRU (section 3.8: true)
kl_warmup_steps: 0      # ramp the latent terms of the ELBO from 0 to 1 over this many steps (0: off)
action_metric_weight: 0.0  # ours, not the dissertation's: latent distances proportional to the commands' (0: off)
action_metric_offsets: 3   # frames up to this many steps apart
