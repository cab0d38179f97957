"""robossl-ssm: structured and multimodal latent state-space models (dissertation chapter 3)."""
