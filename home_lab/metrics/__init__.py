"""Argoverse forecasting metrics: functional (per sample) and torchmetrics classes."""

from home_lab.metrics.classes import (
    BrierMinFDE,
    MinADE,
    MinFDE,
    MissRate,
    ProbMinADE,
    ProbMinFDE,
    forecast_metrics,
)
from home_lab.metrics.functional import (
    brier_min_fde,
    min_ade,
    min_fde,
    miss_rate,
    p_min_ade,
    p_min_fde,
)

__all__ = [
    "BrierMinFDE",
    "MinADE",
    "MinFDE",
    "MissRate",
    "ProbMinADE",
    "ProbMinFDE",
    "brier_min_fde",
    "forecast_metrics",
    "min_ade",
    "min_fde",
    "miss_rate",
    "p_min_ade",
    "p_min_fde",
]
