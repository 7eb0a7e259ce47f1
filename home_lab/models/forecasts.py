"""What every model kind answers: its loss on a batch and its forecasts of a batch.

A HOME-lab network is one of the :class:`Forecaster` kinds below; the LightningModule and the
evaluator call only :meth:`Forecaster.loss` and :meth:`Forecaster.forecasts`, so each kind
keeps its own behaviour (heatmap sampling, regression modes, completion of the true endpoint,
constant-velocity extrapolation) and nothing outside it asks which kind it is.

Kinds (``Forecaster.kind``, recorded in every run's ``metrics.json``):

* ``heatmap`` / ``scalar_bottleneck``: HOME with a heatmap head; endpoints are sampled from the
  heatmap by the sampler, probabilities come from the heatmap mass around each endpoint;
* ``regression``: HOME with the regression head, K modes and their probabilities;
* ``completion``: the trajectory-completion MLP, forecasting from the true endpoint (K = 1);
* ``constant_velocity``: the parameter-free baseline.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Protocol

import torch

from home_lab.geometry import Grid
from home_lab.samplers import Sampler
from home_lab.types import Batch

KINDS: Final = ("heatmap", "scalar_bottleneck", "regression", "completion", "constant_velocity")


@dataclass
class LabelForecast:
    """Forecasts of one label (one sampler, or the model's own modes) on a batch.

    Attributes:
        endpoints: (B, K, 2) metres, target frame.
        prob: (B, K) probabilities, or None (sampler order; the evaluator weighs them by
            heatmap mass).
        curve: (B, K', 2), K' >= K: the endpoints that score MR_k / minFDE_k for k <= K'.
        curve_prob: (B, K') or None.
        trajectories: (B, K, T_f, 2) metres where the model forecasts whole trajectories,
            else None (the evaluator completes the endpoints).
    """

    endpoints: torch.Tensor
    prob: torch.Tensor | None
    curve: torch.Tensor
    curve_prob: torch.Tensor | None = None
    trajectories: torch.Tensor | None = None


@dataclass
class Forecasts:
    """Every label's forecasts of a batch, and the heatmap they came from (heatmap kinds).

    Attributes:
        labels: {label: LabelForecast}, in the sampler's order (the first is the headline).
        heatmap: (B, H, W) probabilities on ``grid``, or None.
        grid: the heatmap's grid, or None.
    """

    labels: dict[str, LabelForecast]
    heatmap: torch.Tensor | None = None
    grid: Grid | None = None

    def headline(self, preferred: str = "mr") -> LabelForecast:
        """The ``preferred`` label's forecasts if present, else the first label's."""
        return self.labels.get(preferred) or next(iter(self.labels.values()))


@dataclass(frozen=True)
class ForecastQuery:
    """What a caller asks of :meth:`Forecaster.forecasts`.

    Attributes:
        sampler: heatmap -> endpoints (heatmap kinds; the other kinds ignore it).
        k: the headline K.
        k_max: the largest k of the MR_k curve (None: ``k``).
        exact_curve: see :meth:`~home_lab.samplers.Sampler.sample_sets`.
    """

    sampler: Sampler | None
    k: int
    k_max: int | None = None
    exact_curve: bool = False


class Forecaster(Protocol):
    """The interface of a HOME-lab network (an ``nn.Module``)."""

    kind: str

    @property
    def heatmap_grid(self) -> Grid | None:
        """The output heatmap's grid, or None for kinds without a heatmap."""
        ...

    def loss(self, batch: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]] | None:
        """Training loss on ``batch`` and its named parts; None: nothing to train."""
        ...

    def forecasts(self, batch: Batch, query: ForecastQuery) -> Forecasts:
        """K forecasts per sample (and up to ``query.k_max`` for the curve); ``batch``'s
        raster is in the memory format the network expects."""
        ...


def from_sample_sets(
    picks: dict[str, torch.Tensor], curve: dict[str, torch.Tensor]
) -> dict[str, LabelForecast]:
    """{label: LabelForecast} of sampled endpoints (no probabilities yet)."""
    return {label: LabelForecast(picks[label], None, curve[label]) for label in picks}
