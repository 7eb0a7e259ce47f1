"""Evaluation: one network pass, every sampler, metrics, calibration, submission files.

``python -m home_lab.evaluate ckpt_path=... sampler=all`` writes ``metrics.json`` (the
contract shared with the reports, ``kind: evaluation``) with, per sampler label, the K = 1
and K = 6 metrics, p-minADE / p-minFDE / brier-minFDE at K = 6, and ``MR_k`` / ``minFDE_k``
for k = 1..10; on the synthetic world, the same for its oracle (``oracle``) and its observable
reference (``observable``, :mod:`home_lab.synth.oracle`); the calibration table and the
endpoint NLL. See :mod:`home_lab.evaluation.runner` for what is computed and
:meth:`home_lab.samplers.Sampler.sample_sets` for how the two K of each sampler are obtained.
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
