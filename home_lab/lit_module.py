"""LightningModule glue: losses, validation sampling, metrics, optimiser and scheduler.

One module trains every model of HOME-lab; what it does depends on the model it holds:

* :class:`~home_lab.models.home.HomeModel` with a heatmap head (``heatmap``,
  ``scalar_bottleneck``): the paper's focal loss on a sigma = 4 px Gaussian at the true
  endpoint; validation samples K endpoints from the heatmap with the configured sampler (the
  paper's MR sampler by default).
* HomeModel with the ``regression`` head: winner-takes-all L1 + classification; validation
  ranks its K endpoints by their probabilities.
* :class:`~home_lab.models.completion.TrajectoryCompletion` (its own stage): trained on the
  ground-truth endpoints; validation reports ``val/ADE`` and ``val/FDE`` of the completed
  trajectories.
* :class:`~home_lab.models.baseline.ConstantVelocityForecaster`: nothing to train; validation
  reports its metrics, the reference every trained model is compared with.

Validation logs ``val/minFDE_k`` and ``val/MR_k`` (k in ``val_ks``, Argoverse semantics from
:mod:`home_lab.metrics`) on the endpoints, and ``val/loss``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import lightning as L
import torch
from torch import nn
from torchmetrics import MetricCollection

from home_lab.losses import completion_loss, focal_loss, gaussian_target, regression_losses
from home_lab.metrics import MinFDE, MissRate
from home_lab.models.baseline import ConstantVelocityForecaster
from home_lab.models.completion import TrajectoryCompletion
from home_lab.models.heads import HeadOutput
from home_lab.models.home import HomeModel
from home_lab.geometry import Grid
from home_lab.samplers import Sampler, endpoint_probabilities
from home_lab.types import Batch

OptimizerFactory = Callable[[Iterable[nn.Parameter]], torch.optim.Optimizer]
SchedulerFactory = Callable[[torch.optim.Optimizer], torch.optim.lr_scheduler.LRScheduler]


class HomeLitModule(L.LightningModule):
    """Trains and validates a HOME-lab model.

    Args:
        model: HomeModel, TrajectoryCompletion or ConstantVelocityForecaster.
        optimizer: partial optimiser, called with the parameters (paper: Adam, lr 1e-3).
        scheduler: partial epoch-wise LR scheduler (paper: MultiStepLR halving at 3, 6, 9, 13).
        sampler: heatmap -> endpoints for validation (needed for heatmap heads); its ``k``
            must be at least ``max(val_ks)``.
        output_resolution_m: metres per heatmap pixel (the raster's resolution).
        sigma_px: standard deviation of the Gaussian target, pixels.
        regression_temperature_m: temperature of the regression classification target.
        classification_weight: weight of the regression classification loss.
        val_ks: the K of the validation metrics.
        miss_threshold_m: miss distance of MR_k (2 m on Argoverse).
        channels_last: put the model and its input rasters in channels-last memory format.
    """

    def __init__(
        self,
        model: nn.Module,
        optimizer: OptimizerFactory | None = None,
        scheduler: SchedulerFactory | None = None,
        sampler: Sampler | None = None,
        output_resolution_m: float = 0.5,
        sigma_px: float = 4.0,
        regression_temperature_m: float = 1.0,
        classification_weight: float = 1.0,
        val_ks: Sequence[int] = (1, 6),
        miss_threshold_m: float = 2.0,
        channels_last: bool = False,
    ) -> None:
        super().__init__()
        if not isinstance(model, HomeModel | TrajectoryCompletion | ConstantVelocityForecaster):
            raise TypeError(f"HomeLitModule: unsupported model type {type(model).__name__}")
        self.model = model
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.sampler = sampler
        self.output_resolution_m = output_resolution_m
        self.sigma_px = sigma_px
        self.temperature_m = regression_temperature_m
        self.classification_weight = classification_weight
        self.channels_last = channels_last
        self.val_ks = tuple(val_ks)
        if not self.val_ks or min(self.val_ks) < 1:
            raise ValueError(f"HomeLitModule: val_ks must list K >= 1, got {list(val_ks)}")
        self._check_sampler()
        metrics: dict[str, Any] = {}
        for k in self.val_ks:
            metrics[f"minFDE_{k}"] = MinFDE(k)
            metrics[f"MR_{k}"] = MissRate(k, miss_threshold_m)
        self.val_metrics = MetricCollection(metrics, compute_groups=False).clone(prefix="val/")
        self.save_hyperparameters(ignore=["model", "optimizer", "scheduler", "sampler"])

    @property
    def has_heatmap(self) -> bool:
        return isinstance(self.model, HomeModel) and self.model.output_size is not None

    def _check_sampler(self) -> None:
        if not self.has_heatmap:
            return
        if self.sampler is None:
            raise ValueError("HomeLitModule: a heatmap head needs a sampler for validation")
        k = getattr(self.sampler, "k", None)
        if k is not None and k < max(self.val_ks):
            raise ValueError(f"sampler.k = {k} is below the largest val_ks {max(self.val_ks)}")
        res = getattr(self.sampler, "resolution_m", None)
        if res is not None and abs(res - self.output_resolution_m) > 1e-9:
            raise ValueError(
                f"sampler.resolution_m = {res} differs from the heatmap's output_resolution_m "
                f"= {self.output_resolution_m} (both must be the raster's resolution)"
            )

    # --- forward passes -----------------------------------------------------------------

    def _raster(self, batch: Batch) -> torch.Tensor:
        if self.channels_last:
            return batch.raster.contiguous(memory_format=torch.channels_last)
        return batch.raster

    def forward(self, batch: Batch) -> HeadOutput:
        """HomeModel forward on a batch."""
        assert isinstance(self.model, HomeModel)
        return self.model(self._raster(batch), batch.history, batch.agent_mask)

    @staticmethod
    def _labelled(batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """(B,) bool samples with a known endpoint, (B, 2) the endpoints (metres)."""
        ok = batch.has_future.bool() & batch.future_valid[:, -1].bool()
        return ok, batch.future[:, -1]

    def heatmap_grid(self, out: HeadOutput) -> Grid:
        assert out.heatmap_logits is not None
        return Grid(out.heatmap_logits.shape[-1], self.output_resolution_m)

    def loss(self, batch: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Training loss of the held model on a batch, and its named parts."""
        ok, end = self._labelled(batch)
        if isinstance(self.model, TrajectoryCompletion):
            traj = self.model(batch.history[:, 0], end[:, None])[:, 0]
            valid = batch.future_valid.bool() & ok[:, None]
            loss = completion_loss(traj, batch.future, valid)
            return loss, {"completion": loss}
        out = self(batch)
        if out.heatmap_logits is not None:
            target = gaussian_target(end, self.heatmap_grid(out), self.sigma_px)
            loss = focal_loss(out.heatmap_logits, target, ok)
            return loss, {"focal": loss}
        assert out.endpoints is not None and out.mode_logits is not None
        wta, cls = regression_losses(out.endpoints, out.mode_logits, end, ok, self.temperature_m)
        return wta + self.classification_weight * cls, {"wta_l1": wta, "classification": cls}

    def _endpoints(
        self, batch: Batch
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
        """Endpoints (B, K, 2), their probabilities (B, K) or None, the heatmap (B, H, W)."""
        if isinstance(self.model, ConstantVelocityForecaster):
            traj, prob = self.model(batch.history, batch.agent_mask)
            return traj[:, :, -1], prob, None
        out = self(batch)
        if out.heatmap_logits is None:
            assert out.endpoints is not None
            return out.endpoints, out.mode_probabilities, None
        assert self.sampler is not None
        heatmap = out.heatmap.float()
        picks = self.sampler(heatmap)
        return picks["mr"] if "mr" in picks else next(iter(picks.values())), None, heatmap

    def predict_endpoints(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Endpoints (B, K, 2) metres and their probabilities (B, K) (None: ordered picks)."""
        endpoints, prob, _ = self._endpoints(batch)
        return endpoints, prob

    def forecast(
        self,
        batch: Batch,
        completion: TrajectoryCompletion | None = None,
        probability_radius_m: float = 2.0,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """K full trajectories (B, K, T_f, 2) metres and their probabilities (B, K).

        Heatmap heads: the sampler's endpoints completed by ``completion``, each weighted by
        the heatmap mass within ``probability_radius_m`` of its endpoint (normalised over K).
        Regression: its endpoints completed, with the mode probabilities. Constant velocity:
        its own trajectories (``completion`` unused).
        """
        if isinstance(self.model, ConstantVelocityForecaster):
            return self.model(batch.history, batch.agent_mask)
        if completion is None:
            raise ValueError("forecast: this model predicts endpoints; pass a completion model")
        endpoints, prob, heatmap = self._endpoints(batch)
        traj = completion(batch.history[:, 0], endpoints.float())
        if heatmap is not None:
            prob = endpoint_probabilities(
                heatmap, endpoints, self.output_resolution_m, probability_radius_m
            ).prob
        assert prob is not None
        return traj, prob

    # --- Lightning hooks ----------------------------------------------------------------

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor | None:
        if isinstance(self.model, ConstantVelocityForecaster):
            return None  # nothing to train
        loss, parts = self.loss(batch)
        B = len(batch)
        self.log("train/loss", loss, prog_bar=True, batch_size=B)
        for name, value in parts.items():
            self.log(f"train/{name}", value, batch_size=B)
        return loss

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        B = len(batch)
        ok, end = self._labelled(batch)
        if isinstance(self.model, TrajectoryCompletion):
            loss, _ = self.loss(batch)
            traj = self.model(batch.history[:, 0], end[:, None])[:, 0]
            fde = (traj[:, -1] - end).norm(dim=-1)[ok]
            self.log("val/loss", loss, sync_dist=True, batch_size=B)
            self.log("val/ADE", loss, sync_dist=True, batch_size=B)
            self.log("val/FDE", fde.mean(), sync_dist=True, batch_size=max(1, len(fde)))
            return
        if not isinstance(self.model, ConstantVelocityForecaster):
            self.log("val/loss", self.loss(batch)[0], sync_dist=True, batch_size=B)
        endpoints, prob = self.predict_endpoints(batch)
        if ok.any():
            pred = endpoints[ok][:, :, None].float()  # (B', K, 1, 2)
            p = None if prob is None else prob[ok]
            self.val_metrics.update(pred, end[ok][:, None].float(), p)
        self.log_dict(self.val_metrics, batch_size=B)

    def on_fit_start(self) -> None:
        if self.channels_last:
            self.model.to(memory_format=torch.channels_last)  # type: ignore[call-overload]

    def configure_optimizers(self) -> Any:
        params = [p for p in self.model.parameters() if p.requires_grad]
        if not params:
            return None  # the constant-velocity baseline
        if self.optimizer_factory is None:
            raise ValueError("HomeLitModule: this model has parameters; configure an optimizer")
        opt = self.optimizer_factory(params)
        if self.scheduler_factory is None:
            return opt
        sched = self.scheduler_factory(opt)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "epoch"}}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["home_lab_model"] = describe(self.model)

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        check_state_dict(checkpoint, self.state_dict(), describe(self.model))


def describe(model: nn.Module) -> str:
    """A one-line description of a model's classes (stored in checkpoints)."""
    parts = [type(model).__name__]
    for name in ("backbone", "head"):
        sub = getattr(model, name, None)
        if sub is not None:
            parts.append(f"{name}={type(sub).__name__}")
    return " ".join(parts)


def check_state_dict(
    checkpoint: dict[str, Any], expected: dict[str, torch.Tensor], model_desc: str
) -> None:
    """Raise a ValueError naming what differs if a checkpoint does not fit the model."""
    state = checkpoint.get("state_dict", {})
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    shapes = [
        f"{k}: checkpoint {tuple(state[k].shape)} vs config {tuple(v.shape)}"
        for k, v in expected.items()
        if k in state and tuple(state[k].shape) != tuple(v.shape)
    ]
    if missing or unexpected or shapes:
        saved = checkpoint.get("home_lab_model", "unknown model")
        raise ValueError(
            f"checkpoint does not match the configured model: checkpoint holds [{saved}], "
            f"the config builds [{model_desc}]; missing keys {missing[:5]}, unexpected keys "
            f"{unexpected[:5]}, shape mismatches {shapes[:5]}. Use the model/backbone/head "
            "options the checkpoint was trained with (its run's config.yaml)."
        )
