"""Evaluators of chapter 4 (dissertation section 4.8), one module per experiment.

- :mod:`~robossl_ggik.evaluators.accuracy`: Tables 4.1 / 4.2 (errors of the kept samples);
- :mod:`~robossl_ggik.evaluators.generalization`: Table 4.3 (robots not seen in training);
- :mod:`~robossl_ggik.evaluators.multimodality`: Figs 4.4-4.6 (DBSCAN on the torus, scatter);
- :mod:`~robossl_ggik.evaluators.timing`: Fig 4.7 (time vs samples and DOF);
- :mod:`~robossl_ggik.evaluators.refinement`: Table 4.4 (GGIK, local solver + GGIK / random);
- :mod:`~robossl_ggik.evaluators.joint_limits`: Fig 4.8 (samples inside the joint limits).

Each is an entry point of group ``robossl.evaluators`` and follows ``robossl.evaluation``
(its tables, figures, per-evaluator generator and the shared model left as it was);
:mod:`.table_statistics` computes the dissertation's table columns and :mod:`.problems`
picks the test robots and goals.
"""
