"""CoordConv, agent encoder masking and the target attention against references."""

from __future__ import annotations

import numpy as np
import torch

from home_lab.models.history import AgentEncoder
from home_lab.models.interaction import TargetAttention
from home_lab.models.layers import CoordConv1d, CoordConv2d


def test_coordconv2d_coordinate_channels() -> None:
    conv = CoordConv2d(1, 2, kernel_size=1, padding=0, bias=False)
    with torch.no_grad():
        conv.conv.weight.zero_()
        conv.conv.weight[0, 1] = 1.0  # output 0 = x channel
        conv.conv.weight[1, 2] = 1.0  # output 1 = y channel
    out = conv(torch.zeros(2, 1, 3, 5)).detach()
    np.testing.assert_allclose(out[0, 0, 1].numpy(), np.linspace(-1, 1, 5), atol=1e-6)
    np.testing.assert_allclose(out[1, 1, :, 2].numpy(), np.linspace(-1, 1, 3), atol=1e-6)
    plain = CoordConv2d(1, 2, coord=False)
    assert plain.conv.in_channels == 1 and conv.conv.in_channels == 3


def test_coordconv2d_equals_conv_on_concatenated_coordinates() -> None:
    torch.manual_seed(0)
    for stride in (1, 2):
        conv = CoordConv2d(3, 4, kernel_size=3, stride=stride, padding=1, bias=True)
        x = torch.randn(2, 3, 7, 6)
        ys, xs = torch.linspace(-1, 1, 7), torch.linspace(-1, 1, 6)
        coords = torch.stack(torch.meshgrid(ys, xs, indexing="ij")[::-1])[None].expand(2, 2, 7, 6)
        ref = conv.conv(torch.cat([x, coords], dim=1))  # the textbook CoordConv
        torch.testing.assert_close(conv(x), ref, rtol=1e-5, atol=1e-5)


def test_coordconv1d_position_channel() -> None:
    conv = CoordConv1d(2, 1, kernel_size=1, padding=0)
    with torch.no_grad():
        conv.conv.weight.zero_()
        conv.conv.weight[0, 2] = 1.0
    np.testing.assert_allclose(
        conv(torch.zeros(1, 2, 4))[0, 0].detach().numpy(), np.linspace(-1, 1, 4)
    )


def test_padded_agents_are_ignored(tiny_inputs) -> None:
    enc = AgentEncoder(conv_channels=8, hidden_dim=8).train()
    _, history, mask = tiny_inputs(batch=4, agents=4)
    target, nb = enc(history, mask)
    garbage = history.clone()
    garbage[:, 1:][~mask[:, 1:]] = 1e3  # padded rows full of junk
    target2, nb2 = enc(garbage, mask)  # train mode: BN statistics must not see the junk
    torch.testing.assert_close(target, target2)
    torch.testing.assert_close(nb, nb2)
    assert bool((nb[~mask[:, 1:]] == 0).all())
    assert nb.shape == (4, 3, 8) and target.shape == (4, 8)


def test_no_neighbours_in_the_whole_batch() -> None:
    enc = AgentEncoder(conv_channels=4, hidden_dim=6)
    history = torch.randn(2, 3, 5, 4)
    mask = torch.tensor([[True, False, False], [True, False, False]])
    target, nb = enc(history, mask)
    att = TargetAttention(6, 4)
    out = att(target, nb, mask[:, 1:])
    torch.testing.assert_close(out, att.norm(target))
    out.sum().backward()
    # unused modules still get (zero) gradients: DDP needs every parameter in the graph
    for p in [*enc.neighbour.parameters(), *att.query.parameters()]:
        assert p.grad is not None and bool((p.grad == 0).all())
    empty = att(target.detach(), torch.zeros(2, 0, 6), torch.zeros(2, 0, dtype=torch.bool))
    torch.testing.assert_close(empty, att.norm(target.detach()))


def _numpy_attention(att: TargetAttention, tgt: np.ndarray, nb: np.ndarray, mask: np.ndarray):
    w = {n: p.detach().double().numpy() for n, p in att.named_parameters()}
    q = tgt @ w["query.weight"].T + w["query.bias"]
    k = nb @ w["key.weight"].T + w["key.bias"]
    v = nb @ w["value.weight"].T + w["value.bias"]
    out = []
    for b in range(tgt.shape[0]):
        ctx = np.zeros(tgt.shape[1])
        real = np.flatnonzero(mask[b])
        if len(real):
            s = k[b, real] @ q[b] / np.sqrt(q.shape[1])
            a = np.exp(s - s.max())
            ctx = (a / a.sum()) @ v[b, real]
            ctx = ctx @ w["out.weight"].T + w["out.bias"]
        x = tgt[b] + ctx
        x = (x - x.mean()) / np.sqrt(x.var() + att.norm.eps)
        out.append(x * w["norm.weight"] + w["norm.bias"])
    return np.stack(out)


def test_attention_matches_numpy_reference() -> None:
    torch.manual_seed(1)
    att = TargetAttention(dim=6, attention_dim=4)
    with torch.no_grad():
        att.norm.weight.uniform_(0.5, 1.5)
        att.norm.bias.uniform_(-0.5, 0.5)
    tgt, nb = torch.randn(3, 6), torch.randn(3, 4, 6)
    mask = torch.tensor([[1, 1, 0, 1], [0, 0, 0, 0], [1, 0, 0, 0]], dtype=torch.bool)
    nb_junk = nb.clone()
    nb_junk[~mask] = 1e4  # masked neighbours must not matter
    got = att(tgt, nb_junk, mask).detach().double().numpy()
    ref = _numpy_attention(att, tgt.double().numpy(), nb.double().numpy(), mask.numpy())
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-5)
