"""The one checkpoint loader: safe unpickling, format upgrades, and a check that it fits.

Checkpoints are Lightning's (``state_dict`` of the LightningModule, whose network is under
``net.``). :func:`load_checkpoint` reads one with ``weights_only=True``, upgrades the layouts
of earlier HOME-lab versions (:func:`upgrade_state_dict`) and checks it against the module the
config builds (:func:`check_state_dict`), so a mismatch names what differs instead of loading
a half-fitting network.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

# Earlier layouts -> today's: the LightningModule held its network as ``model`` until the
# wiring redesign (0.2); it is ``net`` now.
_RENAMED_PREFIXES = (("model.", "net."),)


def describe(net: nn.Module) -> str:
    """A one-line description of a network's classes (stored in checkpoints)."""
    parts = [type(net).__name__]
    for name in ("backbone", "head"):
        sub = getattr(net, name, None)
        if sub is not None:
            parts.append(f"{name}={type(sub).__name__}")
    return " ".join(parts)


def upgrade_state_dict(checkpoint: dict[str, Any]) -> None:
    """Rename the keys of earlier HOME-lab layouts in ``checkpoint['state_dict']`` in place."""
    state = checkpoint.get("state_dict")
    if not isinstance(state, dict):
        return
    for old, new in _RENAMED_PREFIXES:
        if any(k.startswith(old) for k in state) and not any(k.startswith(new) for k in state):
            checkpoint["state_dict"] = {
                (new + k[len(old) :] if k.startswith(old) else k): v for k, v in state.items()
            }
            state = checkpoint["state_dict"]


def check_state_dict(
    checkpoint: dict[str, Any], expected: dict[str, torch.Tensor], model_desc: str
) -> None:
    """Raise a ValueError naming what differs if a checkpoint does not fit the module."""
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


def read_checkpoint(path: str | Path, field: str = "ckpt_path") -> dict[str, Any]:
    """Read a Lightning checkpoint (weights only), upgraded to today's layout.

    Args:
        path: the ``.ckpt`` file.
        field: the config option that named it (for the error messages).

    Raises:
        FileNotFoundError: no such file.
        ValueError: not a readable checkpoint (truncated, corrupt, another format).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{field}: checkpoint file not found: {p}")
    try:
        ckpt = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises RuntimeError, UnpicklingError, EOFError, ...
        raise ValueError(
            f"{field}: {p} is not a readable checkpoint (truncated or corrupt?): {err}"
        ) from err
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt:
        raise ValueError(f"{field}: {p} is not a Lightning checkpoint (no 'state_dict')")
    upgrade_state_dict(ckpt)
    return ckpt


def check_checkpoint(
    module: nn.Module, path: str | Path, field: str = "ckpt_path"
) -> dict[str, Any]:
    """Read ``path`` (:func:`read_checkpoint`) and check that it fits ``module``; every error
    names ``field`` and the path."""
    ckpt = read_checkpoint(path, field)
    net = getattr(module, "net", module)
    try:
        check_state_dict(ckpt, module.state_dict(), describe(net))
    except ValueError as err:
        raise ValueError(f"{field}: {path}: {err}") from None
    return ckpt


def load_checkpoint(module: nn.Module, path: str | Path, field: str = "ckpt_path") -> nn.Module:
    """Load the weights of ``path`` into ``module`` after checking that they fit; eval mode."""
    module.load_state_dict(check_checkpoint(module, path, field)["state_dict"])
    return module.eval()
