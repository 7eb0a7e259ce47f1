"""One network pass over a split; every sampler on the same heatmaps; metrics per sampler.

For each batch the :class:`Evaluator` asks the model for its forecasts once
(:meth:`~home_lab.lit_module.HomeLitModule.forecasts`: one network pass, every sampler label
at K and K_max), then, per label: completes the K endpoints into
trajectories, weights each by the heatmap mass within ``probability_radius_m`` of its
endpoint, scores the headline metrics (K = 1, 6) and the MR_k / minFDE_k curve
(k = 1..K_max); for the calibration it records the expected miss of the ``calibration_label``
sampler's K endpoints against the observed miss, and the NLL of the true endpoint; it fits
the power calibration of every label's K probabilities (and of the expected miss) and, given
the fit of a val evaluation, scores the calibrated probabilities
(:mod:`home_lab.evaluation.calibration_map`). A
regression head has one label, ``regression`` (its modes ranked by probability), the
constant-velocity baseline one label, ``constant_velocity``. With references (the synthetic
world's oracle and observable reference) the same samplers run on their heatmaps of the same
samples.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from home_lab.evaluation.calibration import endpoint_nll, reliability
from home_lab.evaluation.calibration_map import PowerCalibration, apply_miss_power, fit_miss_power
from home_lab.evaluation.completion import Completion
from home_lab.evaluation.oracle import OracleForecaster
from home_lab.evaluation.scoring import (
    Scores,
    curve_values,
    headline_values,
    paired_se,
    standard_error,
)
from home_lab.lit_module import HomeLitModule
from home_lab.metrics.heatmap_mass import heatmap_mass
from home_lab.models.forecasts import Forecasts
from home_lab.samplers import Sampler, endpoint_probabilities
from home_lab.types import MISS_THRESHOLD_M, Batch


@dataclass
class Forecast:
    """Forecasts of one label on one batch: endpoints (B, K, 2) m, trajectories
    (B, K, T_f, 2) m, probabilities (B, K), curve endpoints (B, K_max, 2) m and their
    probabilities (B, K_max) or None (sampler order), expected miss (B,) or None."""

    ends: torch.Tensor
    traj: torch.Tensor
    prob: torch.Tensor
    curve: torch.Tensor
    curve_prob: torch.Tensor | None
    expected_miss: torch.Tensor | None = None


@dataclass
class EvalResult:
    """What :meth:`Evaluator.run` returns (plain values, see ``metrics.json``)."""

    samplers: dict[str, dict[str, object]]
    references: dict[str, dict[str, dict[str, object]]]
    calibration: dict[str, object] | None
    nll: float | None
    num_samples: int
    num_labelled: int
    predictions: dict[str, dict[str, list[np.ndarray]]] = field(default_factory=dict)
    calibration_fit: dict[str, dict[str, Any]] | None = None
    calibration_after: dict[str, object] | None = None
    heatmap_mass: dict[str, Any] | None = None


class Evaluator:
    """Evaluates a trained module with several samplers from one forward pass per batch.

    Args:
        module: the trained HomeLitModule (eval mode is set here).
        completion: endpoints -> trajectories.
        sampler: the sampler(s) for heatmap heads and the references (e.g. AllSamplers).
        ks: K of the headline metrics.
        k_max: largest k of the MR_k curve.
        probability_radius_m: disk radius of the trajectory probabilities (paper: 2 m).
        calibration_label: sampler label whose endpoints the calibration uses.
        calibration_bins: number of bins of the reliability table.
        calibration_binning: ``quantile`` (equal-count) or ``uniform`` (equal-width) bins.
        calibration_fit: the ``calibration_fit`` of a val evaluation to apply (its powers),
            or None; every label with K >= 2 must be in it.
        calibration_source: where ``calibration_fit`` came from (named in errors).
        references: name -> reference forecaster (the synthetic world's ``oracle`` and
            ``observable``), scored with the same samplers on the same samples.
        keep: labels whose predictions are kept (for submissions / inspection); "*" = all.
        rules: the metric rules of the headline metrics (``argoverse1`` | ``argoverse2``,
            :mod:`home_lab.metrics.rules`: the data set's).
        exact_curve: see :meth:`~home_lab.samplers.Sampler.sample_sets`.
    """

    def __init__(
        self,
        module: HomeLitModule,
        completion: Completion,
        sampler: Sampler | None,
        ks: Sequence[int] = (1, 6),
        k_max: int = 10,
        probability_radius_m: float = 2.0,
        calibration_label: str = "mr",
        calibration_bins: int = 10,
        references: Mapping[str, OracleForecaster] | None = None,
        keep: Sequence[str] = (),
        exact_curve: bool = False,
        calibration_binning: str = "quantile",
        calibration_fit: Mapping[str, Mapping[str, Any]] | None = None,
        calibration_source: str = "",
        rules: str = "argoverse1",
    ) -> None:
        if module.has_heatmap and sampler is None:
            raise ValueError("Evaluator: a heatmap model needs a sampler")
        if sampler is not None:
            module.sampler = sampler  # the forecasts of heatmap kinds use it
        self.module, self.completion, self.sampler = module.eval(), completion, sampler
        self.k = max(ks)
        self.ks, self.k_max, self.radius_m = tuple(ks), k_max, probability_radius_m
        self.calibration_label, self.bins = calibration_label, calibration_bins
        self.references = dict(references or {})
        self.keep, self.exact_curve = tuple(keep), exact_curve
        self.rules = rules
        self.scores = Scores()
        self.reference_scores = {name: Scores() for name in self.references}
        self.reference_aligned = {name: True for name in self.references}  # every scored scene
        self.expected: list[np.ndarray] = []
        self.observed: list[np.ndarray] = []
        self.nll: list[np.ndarray] = []
        self.masses: dict[str, list[np.ndarray]] = {}
        self.kept: dict[str, dict[str, list[np.ndarray]]] = {}
        self.used_calibration_label = calibration_label
        self.binning, self.fitted = calibration_binning, calibration_fit
        self.power_cal = PowerCalibration(self.k, calibration_fit, calibration_source)

    # --- forecasts ------------------------------------------------------------------------

    def _complete(self, fc: Forecasts, history: torch.Tensor) -> dict[str, Forecast]:
        """Trajectories and probabilities of every label of the model's forecasts."""
        out: dict[str, Forecast] = {}
        todo = [label for label, f in fc.labels.items() if f.trajectories is None]
        if todo:  # one completion call for every label that forecasts endpoints only
            stacked = torch.cat([fc.labels[label].endpoints.float() for label in todo], dim=1)
            sizes = [fc.labels[label].endpoints.shape[1] for label in todo]
            done = dict(
                zip(todo, self.completion(history, stacked).split(sizes, dim=1), strict=True)
            )
        for label, f in fc.labels.items():
            traj = f.trajectories if f.trajectories is not None else done[label]
            prob, miss = f.prob, None
            if fc.heatmap is not None and fc.grid is not None:
                ep = endpoint_probabilities(
                    fc.heatmap, f.endpoints, fc.grid.resolution_m, self.radius_m
                )
                prob, miss = (ep.prob if prob is None else prob), ep.miss
            assert prob is not None, f"label {label}: no probabilities and no heatmap"
            out[label] = Forecast(f.endpoints, traj, prob, f.curve, f.curve_prob, miss)
        return out

    def model_forecasts(self, batch: Batch) -> tuple[dict[str, Forecast], torch.Tensor | None]:
        """{label: Forecast} of the model on ``batch``, and its heatmap (B, H, W) or None."""
        fc = self.module.forecasts(batch, self.k, self.k_max, self.exact_curve)
        return self._complete(fc, batch.history[:, 0]), fc.heatmap

    def reference_forecasts(
        self, reference: OracleForecaster, batch: Batch
    ) -> tuple[torch.Tensor, dict[str, Forecast]]:
        """(B,) bool known samples and the reference's {label: Forecast} on them."""
        assert self.sampler is not None
        known, local = reference.local_futures(batch)
        if not known.any():
            return known, {}
        heat = reference.heatmaps(local)
        sets = self.sampler.sample_sets(heat, self.k, self.k_max, self.exact_curve)
        out = {}
        for label, picks in sets.picks.items():
            ep = endpoint_probabilities(heat, picks, self.sampler.resolution_m, self.radius_m)
            traj = OracleForecaster.trajectories(local, picks)
            out[label] = Forecast(picks, traj, ep.prob, sets.curve[label], None, ep.miss)
        return known, out

    # --- accumulation ---------------------------------------------------------------------

    def _score(
        self, scores: Scores, fc: dict[str, Forecast], ok: torch.Tensor, fut: torch.Tensor
    ) -> None:
        """Score every label; labels of equal shapes are stacked into one metric call."""
        if not ok.any():
            return
        groups: dict[tuple[object, ...], list[str]] = {}
        for label, f in fc.items():
            key = (f.traj.shape, f.curve.shape, f.curve_prob is None)
            groups.setdefault(key, []).append(label)
        n = int(ok.sum())
        for labels in groups.values():
            fs = [fc[label] for label in labels]
            traj = torch.cat([f.traj[ok] for f in fs])
            prob = torch.cat([f.prob[ok] for f in fs])
            target = fut[ok].repeat(len(fs), 1, 1)
            values = headline_values(traj, prob, target, self.ks, self.rules)
            curve = torch.cat([f.curve[ok] for f in fs])
            probs = [f.curve_prob[ok] for f in fs if f.curve_prob is not None]
            cp = torch.cat(probs) if len(probs) == len(fs) else None
            values.update(curve_values(curve, target[:, -1], cp, self.k_max))
            for i, label in enumerate(labels):
                scores.add(label, {k: v[i * n : (i + 1) * n] for k, v in values.items()})

    def _keep(self, batch: Batch, fc: dict[str, Forecast], ok: torch.Tensor) -> None:
        for label, f in fc.items():
            if "*" not in self.keep and label not in self.keep:
                continue
            d = self.kept.setdefault(label, {})
            for name, v in (
                ("ends", f.ends),
                ("traj", f.traj),
                ("prob", f.prob),
                ("curve", f.curve),
            ):
                d.setdefault(name, []).append(v.detach().cpu().float().numpy())
            d.setdefault("seq_id", []).append(np.array(batch.seq_id))
            d.setdefault("origin", []).append(batch.origin.numpy())
            d.setdefault("heading", []).append(batch.heading.numpy())
            d.setdefault("future", []).append(batch.future.cpu().numpy())
            d.setdefault("labelled", []).append(ok.cpu().numpy())

    @torch.no_grad()
    def step(self, batch: Batch) -> None:
        """Evaluate one batch."""
        ok = batch.labelled
        fut = batch.future.float()
        fc, heat = self.model_forecasts(batch)
        self._score(self.scores, fc, ok, fut)
        self._keep(batch, fc, ok)
        if ok.any():
            for name, f in fc.items():
                self.power_cal.add(name, f.traj[ok], f.prob[ok], fut[ok])
        label = self.calibration_label if self.calibration_label in fc else next(iter(fc))
        cal = fc[label]
        if heat is not None and cal.expected_miss is not None and ok.any():
            self.used_calibration_label = label
            miss = (cal.ends - fut[:, None, -1]).norm(dim=-1).min(dim=1).values > MISS_THRESHOLD_M
            self.expected.append(cal.expected_miss[ok].double().cpu().numpy())
            self.observed.append(miss[ok].double().cpu().numpy())
            grid = self.module.forecaster.heatmap_grid
            assert grid is not None
            self.nll.append(endpoint_nll(heat[ok], fut[ok][:, -1], grid.resolution_m).cpu().numpy())
            masses = heatmap_mass(heat[ok], grid, fut[ok][:, -1], cal.ends[ok])
            for name, v in masses.items():
                self.masses.setdefault(name, []).append(v.cpu().numpy())
        for name, reference in self.references.items():  # references work on the host
            known, rfc = self.reference_forecasts(reference, batch)
            self._score(self.reference_scores[name], rfc, ok.cpu()[known], fut.cpu()[known])
            if bool((ok.cpu() & ~known.cpu()).any()):  # a scene the model scored, it did not
                self.reference_aligned[name] = False

    def run(self, batches: Iterable[Batch]) -> EvalResult:
        """Evaluate every batch; returns the summary."""
        n = n_ok = 0
        for batch in batches:
            self.step(batch)
            n += len(batch)
            n_ok += int(batch.labelled.sum().item())
        cal, fit, after = self._calibration()
        samplers = self.scores.summary()
        for label, entry in self.power_cal.calibrated().items():
            samplers[label]["calibrated"] = entry
        references = {name: sc.summary() for name, sc in self.reference_scores.items()}
        for name, summary in references.items():  # paired with the model on the same scenes
            if self.reference_aligned[name]:
                for label, block in summary.items():
                    block["se_vs_model"] = paired_se(
                        self.scores, self.reference_scores[name], label
                    )
        return EvalResult(
            samplers=samplers,
            references={name: r for name, r in references.items() if r},
            calibration=cal,
            nll=float(np.concatenate(self.nll).mean()) if self.nll else None,
            num_samples=n,
            num_labelled=n_ok,
            predictions=self.kept,
            calibration_fit=fit,
            calibration_after=after,
            heatmap_mass=self._mass_summary(),
        )

    def _mass_summary(self) -> dict[str, Any] | None:
        """{statistic: {"mean", "se", "median"}} of the heatmap's mass (see heatmap_mass), and
        the ``sampler`` whose endpoints are the modes."""
        if not self.masses:
            return None
        out: dict[str, Any] = {}
        for name, parts in self.masses.items():
            v = np.concatenate(parts)
            out[name] = {"mean": float(v.mean()), "se": standard_error(v),
                         "median": float(np.median(v))}  # fmt: skip
        out["sampler"] = self.used_calibration_label
        return out

    def _calibration(self) -> tuple[Any, Any, Any]:
        """The reliability table, the fitted powers and the table after the fitted map."""
        fit = self.power_cal.fit() or None
        if not self.expected:
            return None, fit, None
        label = self.used_calibration_label
        e, o = np.concatenate(self.expected), np.concatenate(self.observed)
        cal = reliability(e, o, self.bins, self.binning)
        cal["sampler"] = label
        if fit is not None and label in fit:
            miss = fit_miss_power(e, o)
            fit[label].update({f"miss_{k}": v for k, v in miss.items()})
        b = (self.fitted or {}).get(label, {}).get("miss_power")
        if b is None:
            return cal, fit, None
        after = reliability(apply_miss_power(e, float(b)), o, self.bins, self.binning)
        after.update(sampler=label, miss_power=float(b))
        return cal, fit, after
