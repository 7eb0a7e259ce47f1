"""The LightningModule: one for every model kind, which answers for its own behaviour.

The network it holds (``net``) is a :class:`~home_lab.models.forecasts.Forecaster`: HOME with
a heatmap, scalar-bottleneck or regression head, the trajectory-completion MLP, or the
constant-velocity baseline. Training calls ``net.loss(batch)``; validation and the evaluator
call ``net.forecasts(batch, ForecastQuery(sampler, k))``; this module adds the optimiser, the
scheduler, the memory format and the validation metrics, and asks nothing about the kind.

Validation logs ``val/loss``, and ``val/minFDE_k``, ``val/MR_k`` and ``val/minADE_k`` (where the
kind forecasts whole trajectories) for k in ``val_ks`` (Argoverse semantics,
:mod:`home_lab.metrics`), on the headline label (``mr`` if the sampler returns it); heatmap
kinds also log ``val/mass_near_truth`` and ``val/background_mass``, the heatmap's mass within
2 m of the truth and farther than 5 m from it and from the headline endpoints
(:mod:`home_lab.metrics.heatmap_mass`), so the learning curves show the heatmap as a
distribution epoch by epoch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import lightning as L
import torch
from torch import nn
from torchmetrics import MetricCollection

from home_lab.checkpoints import check_state_dict, describe, upgrade_state_dict
from home_lab.metrics import MinADE, MinFDE, MissRate
from home_lab.metrics.heatmap_mass import heatmap_mass
from home_lab.models.forecasts import Forecaster, ForecastQuery, Forecasts
from home_lab.samplers import Sampler
from home_lab.types import MISS_THRESHOLD_M, Batch

OptimizerFactory = Callable[[Iterable[nn.Parameter]], torch.optim.Optimizer]
SchedulerFactory = Callable[..., torch.optim.lr_scheduler.LRScheduler]
SCHEDULER_INTERVALS = ("epoch", "step")


class HomeLitModule(L.LightningModule):
    """Trains and validates a HOME-lab network.

    Args:
        net: the network (any :class:`~home_lab.models.forecasts.Forecaster` kind).
        sampler: heatmap -> endpoints, for heatmap kinds (called with ``k = max(val_ks)``);
            its ``resolution_m`` must be the heatmap's.
        optimizer: partial optimiser, called with the parameters (paper: Adam, lr 1e-3).
        scheduler: partial LR scheduler, called with the optimiser (paper: MultiStepLR halving
            at epochs 3, 6, 9, 13); with ``scheduler_interval="step"`` also with
            ``total_steps``, the run's optimiser steps (e.g. OneCycleLR).
        scheduler_interval: ``"epoch"`` or ``"step"``: when Lightning steps the scheduler.
        val_ks: the K of the validation metrics.
        channels_last: put the network and its input rasters in channels-last memory format.
        compile_net: ``torch.compile`` the network's forward (in place: its checkpoint keys do not
            change); the first steps then take minutes to compile.
        headline_label: the sampler label that validation scores.
    """

    def __init__(
        self,
        net: nn.Module,
        sampler: Sampler | None = None,
        optimizer: OptimizerFactory | None = None,
        scheduler: SchedulerFactory | None = None,
        scheduler_interval: str = "epoch",
        val_ks: Sequence[int] = (1, 6),
        channels_last: bool = False,
        compile_net: bool = False,
        headline_label: str = "mr",
    ) -> None:
        super().__init__()
        for attr in ("kind", "loss", "forecasts"):
            if not hasattr(net, attr):
                raise TypeError(
                    f"HomeLitModule: net {type(net).__name__} has no {attr!r}: a network must "
                    "implement home_lab.models.forecasts.Forecaster"
                )
        self.net = net
        self.sampler = sampler
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        if scheduler_interval not in SCHEDULER_INTERVALS:
            raise ValueError(
                f"HomeLitModule: scheduler_interval must be one of {SCHEDULER_INTERVALS}, "
                f"got {scheduler_interval!r}"
            )
        self.scheduler_interval = scheduler_interval
        self.channels_last = channels_last
        self.compile_net = compile_net
        self.headline_label = headline_label
        self.val_ks = tuple(val_ks)
        if not self.val_ks or min(self.val_ks) < 1:
            raise ValueError(f"HomeLitModule: val_ks must list K >= 1, got {list(val_ks)}")
        self._check_sampler()
        metrics: dict[str, Any] = {}
        for k in self.val_ks:
            metrics[f"minADE_{k}"] = MinADE(k)
            metrics[f"minFDE_{k}"] = MinFDE(k)
            metrics[f"MR_{k}"] = MissRate(k, MISS_THRESHOLD_M)
        self.val_metrics = MetricCollection(metrics, compute_groups=False).clone(prefix="val/")
        self.save_hyperparameters(ignore=["net", "optimizer", "scheduler", "sampler"])

    @property
    def forecaster(self) -> Forecaster:
        return self.net  # type: ignore[return-value]

    @property
    def kind(self) -> str:
        """The network's kind (heatmap, scalar_bottleneck, regression, completion, ...)."""
        return str(self.forecaster.kind)

    @property
    def has_heatmap(self) -> bool:
        return self.forecaster.heatmap_grid is not None

    def _check_sampler(self) -> None:
        grid = self.forecaster.heatmap_grid
        if grid is None:
            return
        if self.sampler is None:
            raise ValueError(f"HomeLitModule: a {self.kind} network needs a sampler")
        res = self.sampler.resolution_m
        if abs(res - grid.resolution_m) > 1e-9:
            raise ValueError(
                f"sampler.resolution_m = {res} differs from the heatmap's resolution "
                f"{grid.resolution_m} m (both must be the raster's resolution_m)"
            )

    # --- the kind's behaviour, in the memory format of this module ------------------------

    def prepared(self, batch: Batch) -> Batch:
        """``batch`` with its raster in the network's memory format."""
        if not self.channels_last:
            return batch
        raster = batch.raster.contiguous(memory_format=torch.channels_last)
        return dataclasses.replace(batch, raster=raster)

    def loss(self, batch: Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]] | None:
        """The network's training loss and its named parts (None: nothing to train)."""
        return self.forecaster.loss(self.prepared(batch))

    def forecasts(
        self, batch: Batch, k: int, k_max: int | None = None, exact_curve: bool = False
    ) -> Forecasts:
        """The network's forecasts of ``batch`` with this module's sampler."""
        query = ForecastQuery(self.sampler, k, k_max, exact_curve)
        return self.forecaster.forecasts(self.prepared(batch), query)

    # --- Lightning hooks ----------------------------------------------------------------

    def training_step(self, batch: Batch, batch_idx: int) -> torch.Tensor | None:
        out = self.loss(batch)
        if out is None:
            return None  # nothing to train
        loss, parts = out
        B = len(batch)
        self.log("train/loss", loss, prog_bar=True, batch_size=B)
        for name, value in parts.items():
            self.log(f"train/{name}", value, batch_size=B)
        return loss

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        B = len(batch)
        out = self.loss(batch)
        if out is not None:
            self.log("val/loss", out[0], sync_dist=True, batch_size=B)
        fc_all = self.forecasts(batch, max(self.val_ks))
        fc = fc_all.headline(self.headline_label)
        ok = batch.labelled
        if ok.any():
            target = batch.future[ok].float()  # (B', T_f, 2)
            if fc.trajectories is not None:
                pred = fc.trajectories[ok].float()  # (B', K, T_f, 2)
            else:  # endpoints only: minADE_k is the endpoint error, so it is not logged
                pred, target = fc.endpoints[ok][:, :, None].float(), target[:, -1:]
            p = None if fc.prob is None else fc.prob[ok]
            self.val_metrics.update(pred, target, p)
            if fc_all.heatmap is not None and fc_all.grid is not None:  # the heatmap's mass
                truth = batch.future[ok][:, -1].float()
                mass = heatmap_mass(fc_all.heatmap[ok], fc_all.grid, truth, fc.endpoints[ok])
                for name in ("mass_near_truth", "background_mass"):
                    self.log(
                        f"val/{name}", mass[name].mean(), sync_dist=True, batch_size=int(ok.sum())
                    )
        logged = {
            name: metric
            for name, metric in self.val_metrics.items()
            if fc.trajectories is not None or "minADE" not in name
        }
        self.log_dict(logged, batch_size=B)

    def configure_model(self) -> None:
        if self.compile_net:
            self.net.compile()

    def on_fit_start(self) -> None:
        if self.channels_last:
            self.net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]

    def configure_optimizers(self) -> Any:
        params = [p for p in self.net.parameters() if p.requires_grad]
        if not params:
            return None  # the constant-velocity baseline
        if self.optimizer_factory is None:
            raise ValueError("HomeLitModule: this network has parameters; configure an optimizer")
        opt = self.optimizer_factory(params)
        if self.scheduler_factory is None:
            return opt
        if self.scheduler_interval == "step":
            total = self.trainer.estimated_stepping_batches
            if not math.isfinite(total):
                raise ValueError(
                    "HomeLitModule: a scheduler stepped per optimiser step (scheduler_interval="
                    "'step', e.g. schedule=onecycle) needs a bounded run to spread its cycle "
                    "over: set trainer.max_epochs (not -1) or trainer.max_steps"
                )
            sched = self.scheduler_factory(opt, total_steps=int(total))
        else:
            sched = self.scheduler_factory(opt)
        lr_scheduler = {"scheduler": sched, "interval": self.scheduler_interval}
        return {"optimizer": opt, "lr_scheduler": lr_scheduler}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["home_lab_model"] = describe(self.net)
        checkpoint["home_lab_kind"] = self.kind

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        upgrade_state_dict(checkpoint)
        check_state_dict(checkpoint, self.state_dict(), describe(self.net))
