#!/usr/bin/env python3
"""Independent numpy reference for vt-nets' forward passes (golden values).

Writes golden.json next to this file: for each case, the network config (as vt-nets' serde
config), the parameter layout this script assumes (tensor name, shape, in flat order), the
inputs and the outputs. The Rust test `crates/vt-nets/tests/golden.rs` builds the network from
the config, checks the layout matches, sets the parameters by the same formula and compares.

Written from the documented architecture (crate docs of `FusionActor`, `Mlp`), not from the
Rust code: linear layers are y = x @ W + b with W stored (in, out); layer norm is PyTorch's
(biased variance, eps inside the sqrt); attention is PyTorch's nn.MultiheadAttention
(in-projection [Wq | Wk | Wv], heads split along the feature axis, softmax(q k^T / sqrt(dh)) v,
out-projection); blocks are post-norm nn.TransformerEncoderLayer-style (residual + norm1, then
ReLU FFN + residual + norm2).

Deterministic values (no RNG): parameter k = 0.5 sin(0.0137 k^2 + 0.37 k + 0.11) (the quadratic
phase keeps neighbouring weights uncorrelated, so ReLUs are not all dead); input i (flat, row-major)
= sin(0.731 i + 0.2), except tactile-gate columns which are set per case.

Run:  python3 -m venv /tmp/npvenv && /tmp/npvenv/bin/pip install numpy
      /tmp/npvenv/bin/python tools/nets_golden/golden.py
"""
import json
import os

import numpy as np


def param_values(n):
    k = np.arange(n, dtype=np.float64)
    return 0.5 * np.sin(0.0137 * k * k + 0.37 * k + 0.11)


def input_values(n):
    i = np.arange(n, dtype=np.float64)
    return np.sin(0.731 * i + 0.2)


class Reader:
    """Hands out consecutive tensors of the flat parameter vector, recording the layout."""

    def __init__(self):
        self.layout = []
        self.n = 0

    def add(self, name, shape):
        self.layout.append((name, list(shape)))
        self.n += int(np.prod(shape))

    def bind(self, theta):
        out, off = {}, 0
        for name, shape in self.layout:
            size = int(np.prod(shape))
            out[name] = theta[off:off + size].reshape(shape)
            off += size
        return out


ACT = {"relu": lambda x: np.maximum(x, 0.0), "tanh": np.tanh, "identity": lambda x: x}


def mlp_layout(r, prefix, dims):
    for l in range(len(dims) - 1):
        r.add(f"{prefix}layers.{l}.weight", (dims[l], dims[l + 1]))
        r.add(f"{prefix}layers.{l}.bias", (dims[l + 1],))


def mlp_forward(p, prefix, dims, x, act, out_act):
    h = x
    n = len(dims) - 1
    for l in range(n):
        h = h @ p[f"{prefix}layers.{l}.weight"] + p[f"{prefix}layers.{l}.bias"]
        h = ACT[out_act if l == n - 1 else act](h)
    return h


def layer_norm(x, g, b, eps):
    mu = x.mean(axis=-1, keepdims=True)
    var = ((x - mu) ** 2).mean(axis=-1, keepdims=True)
    return (x - mu) / np.sqrt(var + eps) * g + b


def block_layout(r, name, d, f):
    r.add(f"{name}.attn.in_proj_weight", (d, 3 * d))
    r.add(f"{name}.attn.in_proj_bias", (3 * d,))
    r.add(f"{name}.attn.out_proj.weight", (d, d))
    r.add(f"{name}.attn.out_proj.bias", (d,))
    r.add(f"{name}.norm1.weight", (d,))
    r.add(f"{name}.norm1.bias", (d,))
    if f > 0:
        r.add(f"{name}.linear1.weight", (d, f))
        r.add(f"{name}.linear1.bias", (f,))
        r.add(f"{name}.linear2.weight", (f, d))
        r.add(f"{name}.linear2.bias", (d,))
        r.add(f"{name}.norm2.weight", (d,))
        r.add(f"{name}.norm2.bias", (d,))


def mha(p, name, xq, xkv, heads):
    # xq (B, Nq, D), xkv (B, Nk, D)
    d = xq.shape[-1]
    dh = d // heads
    w, b = p[f"{name}.attn.in_proj_weight"], p[f"{name}.attn.in_proj_bias"]
    q = xq @ w[:, :d] + b[:d]
    k = xkv @ w[:, d:2 * d] + b[d:2 * d]
    v = xkv @ w[:, 2 * d:] + b[2 * d:]
    B, nq, nk = xq.shape[0], xq.shape[1], xkv.shape[1]
    q = q.reshape(B, nq, heads, dh).transpose(0, 2, 1, 3)
    k = k.reshape(B, nk, heads, dh).transpose(0, 2, 1, 3)
    v = v.reshape(B, nk, heads, dh).transpose(0, 2, 1, 3)
    s = q @ k.transpose(0, 1, 3, 2) / np.sqrt(dh)
    s = s - s.max(axis=-1, keepdims=True)
    a = np.exp(s)
    a = a / a.sum(axis=-1, keepdims=True)
    o = (a @ v).transpose(0, 2, 1, 3).reshape(B, nq, d)
    return o @ p[f"{name}.attn.out_proj.weight"] + p[f"{name}.attn.out_proj.bias"]


def block(p, name, xq, xkv, cfg, mask=None):
    a = mha(p, name, xq, xkv, cfg["heads"])
    if mask is not None:
        a = a * mask[:, None, None]
    h = layer_norm(xq + a, p[f"{name}.norm1.weight"], p[f"{name}.norm1.bias"], cfg["ln_eps"])
    if cfg["ffn_hidden"] > 0:
        f = ACT[cfg["activation"]](h @ p[f"{name}.linear1.weight"] + p[f"{name}.linear1.bias"])
        f = f @ p[f"{name}.linear2.weight"] + p[f"{name}.linear2.bias"]
        h = layer_norm(h + f, p[f"{name}.norm2.weight"], p[f"{name}.norm2.bias"], cfg["ln_eps"])
    return h


def fusion_layout(cfg):
    r = Reader()
    nv, nt, d, f = cfg["visual_dim"], cfg["tactile_dim"], cfg["d_model"], cfg["ffn_hidden"]
    r.add("visual_tokens.weight", (nv, d))
    r.add("visual_tokens.bias", (nv, d))
    r.add("tactile_tokens.weight", (nt, d))
    r.add("tactile_tokens.bias", (nt, d))
    for l in range(cfg["self_layers"]):
        block_layout(r, f"visual_self.{l}", d, f)
        block_layout(r, f"tactile_self.{l}", d, f)
    block_layout(r, "visual_cross", d, f)
    block_layout(r, "tactile_cross", d, f)
    mlp_layout(r, "head.", [(nv + nt) * d] + cfg["head_hidden"] + [cfg["act_dim"]])
    return r


def fusion_forward(cfg, p, x):
    nv, nt, d = cfg["visual_dim"], cfg["tactile_dim"], cfg["d_model"]
    B = x.shape[0]
    xv, xt = x[:, :nv], x[:, nv:nv + nt]
    gate = cfg["tactile_gate"]
    mask = None
    if gate == "off":
        mask = np.zeros(B)
    elif gate == "input_column":
        mask = np.clip(x[:, nv + nt], 0.0, 1.0)
    # One token per scalar: x_i * w_i + e_i.
    tv = xv[:, :, None] * p["visual_tokens.weight"][None] + p["visual_tokens.bias"][None]
    tt = xt[:, :, None] * p["tactile_tokens.weight"][None] + p["tactile_tokens.bias"][None]
    for l in range(cfg["self_layers"]):
        tv = block(p, f"visual_self.{l}", tv, tv, cfg)
        tt = block(p, f"tactile_self.{l}", tt, tt, cfg)
    fv = block(p, "visual_cross", tv, tt, cfg, mask)  # visual queries, tactile keys/values
    ft = block(p, "tactile_cross", tt, tv, cfg)  # tactile queries, visual keys/values
    if mask is not None:
        ft = ft * mask[:, None, None]
    z = np.concatenate([fv.reshape(B, nv * d), ft.reshape(B, nt * d)], axis=1)
    dims = [(nv + nt) * d] + cfg["head_hidden"] + [cfg["act_dim"]]
    return mlp_forward(p, "head.", dims, z, cfg["activation"], "tanh")


def fusion_case(name, cfg, batch, gates):
    r = fusion_layout(cfg)
    theta = param_values(r.n)
    w = cfg["visual_dim"] + cfg["tactile_dim"] + (1 if cfg["tactile_gate"] == "input_column" else 0)
    x = input_values(batch * w).reshape(batch, w)
    if cfg["tactile_gate"] == "input_column":
        x[:, -1] = gates
    y = fusion_forward(cfg, r.bind(theta), x)
    return {"name": name, "network": "fusion_actor", "config": cfg, "layout": r.layout,
            "batch": batch, "inputs": x.reshape(-1).tolist(), "outputs": y.reshape(-1).tolist()}


def mlp_case(name, cfg, batch):
    r = Reader()
    dims = [cfg["in_dim"]] + cfg["hidden"] + [cfg["out_dim"]]
    mlp_layout(r, "", dims)
    theta = param_values(r.n)
    x = input_values(batch * cfg["in_dim"]).reshape(batch, cfg["in_dim"])
    y = mlp_forward(r.bind(theta), "", dims, x, cfg["activation"], cfg["output_activation"])
    return {"name": name, "network": "mlp", "config": cfg, "layout": r.layout,
            "batch": batch, "inputs": x.reshape(-1).tolist(), "outputs": y.reshape(-1).tolist()}


def main():
    small = {"visual_dim": 5, "tactile_dim": 3, "act_dim": 2, "d_model": 4, "heads": 2,
             "ffn_hidden": 6, "self_layers": 1, "head_hidden": [5], "activation": "relu",
             "tactile_gate": "input_column", "ln_eps": 1e-5, "output_init_bound": 0.003}
    default = {"visual_dim": 17, "tactile_dim": 4, "act_dim": 4, "d_model": 16, "heads": 2,
               "ffn_hidden": 32, "self_layers": 1, "head_hidden": [], "activation": "relu",
               "tactile_gate": "always", "ln_eps": 1e-5, "output_init_bound": 0.003}
    deep = dict(small, self_layers=2, ffn_hidden=0, head_hidden=[], tactile_gate="off")
    cases = [
        mlp_case("mlp_relu_tanh", {"in_dim": 6, "out_dim": 3, "hidden": [7, 5], "activation": "relu",
                                    "output_activation": "tanh", "output_init_bound": None}, 3),
        mlp_case("mlp_tanh_identity", {"in_dim": 4, "out_dim": 2, "hidden": [8], "activation": "tanh",
                                        "output_activation": "identity", "output_init_bound": None}, 2),
        fusion_case("fusion_small_gated", small, 3, [1.0, 0.0, 0.5]),
        fusion_case("fusion_default", default, 2, []),
        fusion_case("fusion_small_gated_batch9", small, 9, [1.0, 0.0, 0.5, 0.25, 1.0, 0.0, 0.75, 1.0, 0.1]),
        fusion_case("fusion_two_layers_no_ffn_off", deep, 2, []),
    ]
    out = {"generator": "tools/nets_golden/golden.py", "numpy": np.__version__, "cases": cases}
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden.json")
    with open(path + ".tmp", "w") as f:
        json.dump(out, f, indent=1)
    os.replace(path + ".tmp", path)
    print(f"wrote {path}: {len(cases)} cases")


if __name__ == "__main__":
    main()
