"""Evaluation: one network pass, every sampler, metrics, calibration, submission files.

``python -m home_lab.evaluate ckpt_path=... sampler=all`` writes ``metrics.json`` (the
contract shared with the reports, ``kind: evaluation``) with ``rules``, the metric rules of
the data set (``argoverse1`` | ``argoverse2``, :mod:`home_lab.metrics.rules`), and, per
sampler label under those rules, the K = 1 and K = 6 metrics, brier-minFDE at K = 6 (and
p-minADE / p-minFDE under Argoverse 1 rules), and ``MR_k`` / ``minFDE_k`` for k = 1..10; on
the synthetic worlds, the same for their oracle (``oracle``) and observable reference
(``observable``, :mod:`home_lab.synth.oracle`); the calibration table and the endpoint NLL;
``kmeans_power_fit`` where ``sampler.kmeans_power=fit`` chose KMeans' heatmap power
(:mod:`home_lab.evaluation.kmeans_fit`).
A split whose samples have no future is not scored; ``submission.format=auto`` writes the
data set's submission file for it. See :mod:`home_lab.evaluation.runner` for what is
computed and :meth:`home_lab.samplers.Sampler.sample_sets` for how the two K of each sampler
are obtained.
"""

from home_lab.evaluation.calibration import endpoint_nll, reliability
from home_lab.evaluation.completion import Completion, kinematic_completion
from home_lab.evaluation.runner import EvalResult, Evaluator
from home_lab.evaluation.submission import write_argoverse1, write_argoverse2

__all__ = [
    "Completion",
    "EvalResult",
    "Evaluator",
    "endpoint_nll",
    "kinematic_completion",
    "reliability",
    "write_argoverse1",
    "write_argoverse2",
]
