"""Learning benchmarks (CPU, one torch thread, the small config that the tests train):

- act_infer_ms_median: one ACT forward pass (one 64x64 camera, z = 0) as deployment calls it,
  median of 200 after a warm-up; target <= 20 ms.
- act_infer_ms_p99
- train_steps_per_s: ACT optimiser steps per second, batch 32, the small config.
- vinn_infer_ms_median: VINN embedding + k-NN over 1000 stored frames.
"""

from __future__ import annotations

import time

import numpy as np


def run() -> dict[str, float | int]:
    import torch
    from airexo_host.learn.act import ACT, small_config
    from airexo_host.learn.policy import set_threads
    from airexo_host.learn.vinn import VINN, VINNConfig

    set_threads(1)
    torch.manual_seed(0)
    cfg = small_config()
    m = ACT(cfg).eval()
    im = torch.rand(1, 1, 3, cfg.image_size, cfg.image_size)
    s = torch.randn(1, cfg.state_dim)
    ts = []
    with torch.inference_mode():
        for _ in range(20):
            m.predict(im, s)
        for _ in range(200):
            t0 = time.perf_counter()
            m.predict(im, s)
            ts.append(time.perf_counter() - t0)
    out: dict[str, float | int] = {
        "act_infer_ms_median": round(float(np.median(ts)) * 1e3, 3),
        "act_infer_ms_p99": round(float(np.percentile(ts, 99)) * 1e3, 3),
    }
    m.train()
    opt = torch.optim.AdamW(m.parameters(), 1e-3)
    b = 32
    imb = torch.rand(b, 1, 3, cfg.image_size, cfg.image_size)
    sb, ab = torch.randn(b, cfg.state_dim), torch.randn(b, cfg.chunk, cfg.action_dim)
    pad = torch.zeros(b, cfg.chunk, dtype=torch.bool)

    def step() -> None:
        loss, _ = m.loss(imb, sb, ab, pad)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for _ in range(3):
        step()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 10.0:
        step()
        n += 1
    out["train_steps_per_s"] = round(n / (time.perf_counter() - t0), 3)
    out["train_batch"] = b
    v = VINN(VINNConfig(chunk=cfg.chunk, backbone_width=cfg.backbone_width))
    v.fit(torch.rand(1000, 1, 3, 64, 64), torch.randn(1000, cfg.chunk, 8))
    ts = []
    for _ in range(50):
        t0 = time.perf_counter()
        v.predict(im)
        ts.append(time.perf_counter() - t0)
    out["vinn_infer_ms_median"] = round(float(np.median(ts)) * 1e3, 3)
    return out


if __name__ == "__main__":
    print(run())
