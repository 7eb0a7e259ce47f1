"""HomeLitModule: losses per model kind, validation metrics, resume, checkpoint mismatch."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from torch.utils.data import DataLoader, Dataset

from home_lab.checkpoints import load_checkpoint
from home_lab.evaluation.completion import Completion
from home_lab.evaluation.runner import Evaluator
from home_lab.geometry import Grid
from home_lab.lit_module import HomeLitModule
from home_lab.models.backbone import PaperCNN
from home_lab.models.baseline import ConstantVelocityForecaster
from home_lab.models.completion import TrajectoryCompletion
from home_lab.models.heads import HeatmapHead, RegressionHead
from home_lab.models.home import HomeModel
from home_lab.samplers import MRSampler
from home_lab.types import Batch

SIZE, RES, C, T_H, T_F = 32, 1.0, 5, 6, 8
INPUT_GRID = Grid(SIZE, RES)


def toy_batch(seed: int, b: int = 8) -> Batch:
    """A world where the endpoint is drawn on raster channel 0 and the history moves elsewhere.

    The target drives straight along +x at 5 m/s, but its future ends at a random point that
    the raster marks: a model can read the answer off the raster, constant velocity cannot.
    """
    rng = np.random.default_rng(seed)
    end = rng.uniform(-10, 10, (b, 2)).astype(np.float32)
    raster = np.zeros((b, C, SIZE, SIZE), np.uint8)
    col, row = INPUT_GRID.pixel_index(end).T
    raster[np.arange(b), 0, row, col] = 255
    t = np.arange(-(T_H - 1), 1) * 0.1
    hist = np.zeros((b, 3, T_H, 4), np.float32)
    hist[:, 0, :, 0] = 5.0 * t
    hist[:, :, :, 3] = t
    hist[:, 1, :, :2] = rng.normal(0, 5, (b, 1, 2))
    mask = np.zeros((b, 3), bool)
    mask[:, 0], mask[::2, 1] = True, True
    frac = (np.arange(1, T_F + 1) / T_F)[None, :, None]
    future = (end[:, None] * frac).astype(np.float32)
    return Batch(
        raster=torch.from_numpy(raster), history=torch.from_numpy(hist),
        agent_mask=torch.from_numpy(mask), future=torch.from_numpy(future),
        future_valid=torch.ones(b, T_F, dtype=torch.bool),
        has_future=torch.ones(b, dtype=torch.bool),
        origin=torch.zeros(b, 2, dtype=torch.float64), heading=torch.zeros(b, dtype=torch.float64),
        seq_id=[f"s{seed}_{i}" for i in range(b)], city=["TOY"] * b,
    )  # fmt: skip


class ToyBatches(Dataset):
    def __init__(self, n: int, offset: int) -> None:
        self.batches = [toy_batch(offset + i) for i in range(n)]

    def __len__(self) -> int:
        return len(self.batches)

    def __getitem__(self, i: int) -> Batch:
        return self.batches[i]


def loader(n: int, offset: int) -> DataLoader:
    return DataLoader(ToyBatches(n, offset), batch_size=None, shuffle=False)


def tiny_home(head: str = "heatmap", width: int = 8) -> HomeModel:
    heads = {
        "heatmap": partial(HeatmapHead, decoder_channels=(16, 8, 8)),
        "regression": partial(RegressionHead, num_modes=6, hidden_dims=(32,)),
    }
    cnn = partial(PaperCNN, channels=(width, 16, 16), convs_per_stage=(1, 1, 1))
    return HomeModel(
        cnn, heads[head], in_channels=C, input_size=SIZE, range_channels=16,
        history_conv_channels=8, history_dim=8, attention_dim=8, resolution_m=RES,
    )  # fmt: skip


def lit(model: torch.nn.Module, lr: float = 3e-3) -> HomeLitModule:
    return HomeLitModule(
        model,
        optimizer=partial(torch.optim.Adam, lr=lr),
        scheduler=partial(torch.optim.lr_scheduler.MultiStepLR, milestones=[2, 3], gamma=0.5),
        sampler=MRSampler(k=6, resolution_m=RES, radius_m=1.8),
    )


def trainer(epochs: int, root: Path | None = None, devices: int = 1, **kw: object) -> L.Trainer:
    return L.Trainer(
        max_epochs=epochs, accelerator="cpu", devices=devices, logger=False,
        enable_checkpointing=root is not None, enable_progress_bar=False,
        enable_model_summary=False, default_root_dir=root, num_sanity_val_steps=0, **kw,
    )  # fmt: skip


@pytest.fixture(autouse=True)
def _seed() -> None:
    L.seed_everything(0, verbose=False)


@pytest.mark.slow
def test_heatmap_fit_learns_and_beats_constant_velocity() -> None:
    module = lit(tiny_home())
    tr = trainer(10)
    first = module.loss(toy_batch(0))[0].item()
    tr.fit(module, loader(8, 0), loader(2, 100))
    assert module.loss(toy_batch(0))[0].item() < 0.5 * first
    got = {k: float(v) for k, v in tr.callback_metrics.items()}
    assert {"val/minFDE_1", "val/MR_1", "val/minFDE_6", "val/MR_6", "val/loss"} <= set(got)
    cv = trainer(1).validate(HomeLitModule(ConstantVelocityForecaster(T_F)), loader(2, 100))
    assert cv[0]["val/MR_6"] > 0.8  # the toy world defeats constant velocity
    assert got["val/MR_6"] < min(0.5, cv[0]["val/MR_6"])
    assert got["val/minFDE_6"] <= got["val/minFDE_1"] + 1e-6


def test_regression_and_completion_fit() -> None:
    module = lit(tiny_home("regression"))
    first = module.loss(toy_batch(0))[0].item()
    trainer(3).fit(module, loader(4, 0), loader(1, 100))
    assert module.loss(toy_batch(0))[0].item() < first
    comp = lit(TrajectoryCompletion(history_steps=T_H, future_steps=T_F), lr=1e-2)
    first = comp.loss(toy_batch(0))[0].item()
    tr = trainer(4)
    tr.fit(comp, loader(4, 0), loader(1, 100))
    assert comp.loss(toy_batch(0))[0].item() < 0.5 * first
    assert {"val/minADE_1", "val/minFDE_1"} <= set(tr.callback_metrics)


def test_metrics_match_numpy_on_one_batch() -> None:
    module = lit(tiny_home()).eval()
    batch = toy_batch(5)
    with torch.no_grad():
        fc = module.forecasts(batch, 6).headline()
    ends, prob = fc.endpoints, fc.prob
    assert prob is None and ends.shape == (8, 6, 2)
    d = np.linalg.norm(ends.numpy() - batch.future[:, -1:].numpy(), axis=-1)  # (B, K)
    res = trainer(1).validate(module, DataLoader([batch], batch_size=None))[0]
    assert res["val/minFDE_1"] == pytest.approx(d[:, 0].mean(), rel=1e-5)
    assert res["val/minFDE_6"] == pytest.approx(d.min(1).mean(), rel=1e-5)
    assert res["val/MR_6"] == pytest.approx((d.min(1) > 2.0).mean())


@pytest.mark.parametrize("head", ["heatmap", "regression"])
def test_forecast_completes_sampled_endpoints(head: str) -> None:
    module = lit(tiny_home(head)).eval()
    mlp = TrajectoryCompletion(history_steps=T_H, future_steps=T_F, pin_endpoint=True)
    evaluator = Evaluator(module, Completion(mlp, future_steps=T_F), module.sampler)
    batch = toy_batch(7)
    with torch.no_grad():
        ends = module.forecasts(batch, 6).headline().endpoints
        fc = next(iter(evaluator.model_forecasts(batch)[0].values()))
    traj, prob = fc.traj, fc.prob
    assert traj.shape == (8, 6, T_F, 2) and prob.shape == (8, 6)
    torch.testing.assert_close(traj[:, :, -1], ends.float())  # one trajectory per endpoint
    torch.testing.assert_close(prob.sum(1), torch.ones(8))
    cv = HomeLitModule(ConstantVelocityForecaster(T_F)).forecasts(batch, 6).headline()
    assert cv.trajectories is not None
    np.testing.assert_allclose(cv.trajectories[:, 0, -1].numpy(), [[4.0, 0.0]] * 8, atol=1e-5)


def test_resume_continues_exactly(tmp_path: Path) -> None:
    straight = lit(tiny_home())
    trainer(3).fit(straight, loader(3, 0))
    ckpt_cb = ModelCheckpoint(dirpath=tmp_path, save_last=True)
    L.seed_everything(0, verbose=False)
    first = lit(tiny_home())
    trainer(2, tmp_path, callbacks=[ckpt_cb]).fit(first, loader(3, 0))
    resumed = lit(tiny_home())
    tr = trainer(3, tmp_path)
    tr.fit(resumed, loader(3, 0), ckpt_path=str(tmp_path / "last.ckpt"))
    assert tr.current_epoch == 3
    assert tr.lr_scheduler_configs[0].scheduler.last_epoch == 3
    expected, got = straight.state_dict(), resumed.state_dict()
    assert list(expected) == list(got)
    for name, value in expected.items():
        torch.testing.assert_close(got[name], value, msg=name)


@pytest.mark.faults
class RecordLR(L.Callback):
    """The learning rate each optimiser step uses (read before the step)."""

    def __init__(self) -> None:
        self.lrs: list[float] = []

    def on_train_batch_start(self, trainer: L.Trainer, *args: object) -> None:
        self.lrs.append(trainer.optimizers[0].param_groups[0]["lr"])


def test_a_step_scheduler_gets_the_runs_steps_and_follows_one_cycle() -> None:
    """OneCycleLR stepped per optimiser step over exactly the run's steps (3 epochs x 4)."""
    peak, div, final_div, warm = 1e-2, 10.0, 100.0, 0.25
    one_cycle = partial(
        torch.optim.lr_scheduler.OneCycleLR, max_lr=peak, pct_start=warm, div_factor=div,
        final_div_factor=final_div, anneal_strategy="cos", cycle_momentum=False,
    )  # fmt: skip
    module = HomeLitModule(
        tiny_home(), optimizer=partial(torch.optim.Adam, lr=1.0), scheduler=one_cycle,
        scheduler_interval="step", sampler=MRSampler(k=6, resolution_m=RES, radius_m=1.8),
    )  # fmt: skip
    record = RecordLR()
    trainer(3, callbacks=[record]).fit(module, loader(4, 0))

    def cosine(start: float, end: float, frac: np.ndarray) -> np.ndarray:
        return end + (start - end) / 2 * (1 + np.cos(np.pi * frac))

    top = warm * 12 - 1  # the step at the peak
    i = np.arange(12.0)
    start, end = peak / div, peak / div / final_div
    want = np.where(
        i <= top, cosine(start, peak, i / top), cosine(peak, end, (i - top) / (11 - top))
    )
    np.testing.assert_allclose(record.lrs, want, rtol=1e-9)
    assert record.lrs[-1] == pytest.approx(end)  # the last step ends the cycle


def test_a_step_scheduler_in_an_unbounded_run_is_a_clear_error() -> None:
    """max_epochs=-1 and no max_steps: no cycle length, so a ValueError naming the options."""
    module = HomeLitModule(
        tiny_home(), optimizer=partial(torch.optim.Adam, lr=1.0),
        scheduler=partial(torch.optim.lr_scheduler.OneCycleLR, max_lr=1e-2),
        scheduler_interval="step", sampler=MRSampler(k=6, resolution_m=RES, radius_m=1.8),
    )  # fmt: skip
    with pytest.raises(ValueError, match="max_epochs.*max_steps"):
        trainer(-1).fit(module, loader(2, 0))


def test_an_epoch_scheduler_steps_at_epoch_ends() -> None:
    record = RecordLR()
    trainer(3, callbacks=[record]).fit(lit(tiny_home(), lr=1e-2), loader(2, 0))
    assert record.lrs == pytest.approx([1e-2] * 4 + [5e-3] * 2)  # milestones [2, 3]


def test_mismatched_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    module = lit(tiny_home())
    tr = trainer(1, tmp_path)
    tr.fit(module, loader(1, 0))
    ckpt = next(tmp_path.rglob("*.ckpt"))
    other = lit(tiny_home(width=12))
    with pytest.raises(ValueError, match="does not match the configured model"):
        trainer(2, tmp_path).fit(other, loader(1, 0), ckpt_path=str(ckpt))


def test_channels_last_gives_the_same_outputs() -> None:
    plain = lit(tiny_home()).eval()
    fast = lit(tiny_home()).eval()
    fast.load_state_dict(plain.state_dict())
    fast.channels_last = True
    fast.on_fit_start()
    conv = fast.net.backbone.layers[0][0].conv
    assert conv.weight.is_contiguous(memory_format=torch.channels_last)
    batch = toy_batch(3)
    with torch.no_grad():
        a, b = plain.forecasts(batch, 6).heatmap, fast.forecasts(batch, 6).heatmap
    assert a is not None and b is not None
    torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-4)


def test_compile_compiles_the_network_in_place() -> None:
    """``compile=true``: the network's forward goes through torch.compile once a trainer sets
    the model up, and its checkpoint keys stay those of the eager network."""
    plain, compiled = lit(tiny_home()), lit(tiny_home())
    compiled.compile_net = True
    plain.configure_model()
    compiled.configure_model()
    assert plain.net._compiled_call_impl is None
    assert compiled.net._compiled_call_impl is not None
    assert list(compiled.state_dict()) == list(plain.state_dict())


def test_bad_options_raise() -> None:
    with pytest.raises(ValueError, match="sampler"):
        HomeLitModule(tiny_home(), sampler=None)
    with pytest.raises(ValueError, match="resolution_m"):
        HomeLitModule(tiny_home(), sampler=MRSampler(k=6, resolution_m=0.5))
    with pytest.raises(ValueError, match="val_ks"):
        HomeLitModule(ConstantVelocityForecaster(), val_ks=())
    with pytest.raises(ValueError, match="scheduler_interval"):
        HomeLitModule(ConstantVelocityForecaster(), scheduler_interval="batch")
    with pytest.raises(TypeError, match="Forecaster"):
        HomeLitModule(torch.nn.Linear(2, 2))
    with pytest.raises(ValueError, match="k must be >= 1"):
        MRSampler(k=6, resolution_m=1)(torch.rand(1, 8, 8), k=0)


def test_old_checkpoint_layout_loads(tmp_path: Path) -> None:
    """Checkpoints from before the redesign (network under ``model.``) load unchanged."""
    module = lit(tiny_home()).eval()
    old = {
        "state_dict": {"model." + k.removeprefix("net."): v for k, v in module.state_dict().items()}
    }
    torch.save(old, tmp_path / "old.ckpt")
    fresh = lit(tiny_home(width=8))
    load_checkpoint(fresh, tmp_path / "old.ckpt")
    for name, value in module.state_dict().items():
        torch.testing.assert_close(fresh.state_dict()[name], value, msg=name)
    (tmp_path / "cut.ckpt").write_bytes((tmp_path / "old.ckpt").read_bytes()[:100])
    with pytest.raises(ValueError, match="cut.ckpt is not a readable checkpoint"):
        load_checkpoint(fresh, tmp_path / "cut.ckpt")


class ToySamples(Dataset):
    """The toy world one sample at a time (for loaders with a DistributedSampler)."""

    def __init__(self, n_batches: int, offset: int) -> None:
        self.batches = [toy_batch(offset + i) for i in range(n_batches)]

    def __len__(self) -> int:
        return 8 * len(self.batches)

    def __getitem__(self, i: int) -> Batch:
        b, j = divmod(i, 8)
        full = self.batches[b]
        fields = {k: v[j : j + 1] for k, v in vars(full).items()}
        return Batch(**fields)


def collate_batches(items: list[Batch]) -> Batch:
    def cat(name: str) -> object:
        values = [getattr(x, name) for x in items]
        return torch.cat(values) if isinstance(values[0], torch.Tensor) else sum(values, [])

    return Batch(**{name: cat(name) for name in vars(items[0])})


@pytest.mark.slow
def test_ddp_cpu_validation_matches_single_process(tmp_path: Path) -> None:
    data = DataLoader(ToySamples(2, 200), batch_size=4, collate_fn=collate_batches)
    module = lit(tiny_home())
    ddp = trainer(1, tmp_path, devices=2, strategy="ddp_spawn")
    ddp.fit(module, loader(2, 0), data)  # validated by 2 processes, 8 samples each
    multi = {k: float(v) for k, v in ddp.callback_metrics.items() if k.startswith("val/")}
    ckpt = str(next(tmp_path.rglob("*.ckpt")))  # written after that validation
    single = trainer(1).validate(lit(tiny_home()), data, ckpt_path=ckpt)[0]
    assert set(multi) == set(single) and "val/MR_6" in single
    for name, value in single.items():
        assert multi[name] == pytest.approx(value, rel=1e-5, abs=1e-7), name
