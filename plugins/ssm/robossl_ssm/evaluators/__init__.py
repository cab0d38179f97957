"""Evaluators of chapter 3: prediction quality, latent maps, latent MPC, object regression.

Each evaluator class is an entry point of group ``robossl.evaluators`` and follows the core's
contract (:mod:`robossl.evaluation`): it reads the run through ``ctx``, draws its randomness
from ``evaluation.generator``/``rng``, writes tables and figures with the core's helpers and
returns its metrics, which the core logs. The models are reached through
:class:`robossl_ssm.latent.LatentSSM`, the data through the datamodule's ``test_batches`` /
``train_batches``.
"""
