"""Batch on a GPU: what goes to the device, and pinning (testable here without CUDA: the meta
device takes the copies, a stand-in ``pin_memory`` records the calls)."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from home_lab.types import Batch


def _batch(b: int = 2) -> Batch:
    return Batch(
        raster=torch.zeros(b, 3, 8, 8, dtype=torch.uint8), history=torch.zeros(b, 4, 5, 4),
        agent_mask=torch.ones(b, 4, dtype=torch.bool), future=torch.zeros(b, 6, 2),
        future_valid=torch.ones(b, 6, dtype=torch.bool), has_future=torch.ones(b, dtype=torch.bool),
        origin=torch.zeros(b, 2, dtype=torch.float64), heading=torch.zeros(b, dtype=torch.float64),
        seq_id=["a", "b"][:b], city=["X"] * b,
    )  # fmt: skip


def test_the_model_fields_go_to_the_device_and_the_rest_stays() -> None:
    moved = _batch().to_device(torch.device("meta"))
    tensors = [f.name for f in dataclasses.fields(Batch) if f.name not in ("seq_id", "city")]
    assert set(Batch.MODEL_FIELDS) == set(tensors) - {"origin", "heading"}
    for name in Batch.MODEL_FIELDS:
        assert getattr(moved, name).device.type == "meta", name
    assert moved.origin.device.type == "cpu" and moved.origin.dtype == torch.float64
    assert moved.seq_id == ["a", "b"]
    cpu = _batch()
    assert cpu.to_device(torch.device("cpu")) is cpu


def test_pin_memory_pins_every_tensor(monkeypatch: pytest.MonkeyPatch) -> None:
    pinned: list[tuple[int, ...]] = []

    def fake_pin(self: torch.Tensor) -> torch.Tensor:
        pinned.append(tuple(self.shape))
        return self.clone()

    monkeypatch.setattr(torch.Tensor, "pin_memory", fake_pin)
    b = _batch()
    out = b.pin_memory()
    assert isinstance(out, Batch) and len(pinned) == 8  # every tensor field, the ids untouched
    assert out.raster is not b.raster and torch.equal(out.raster, b.raster)
    assert out.city == ["X", "X"]
