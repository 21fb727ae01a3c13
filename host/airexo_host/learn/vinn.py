"""VINN (Pari et al. 2021) baseline: image embeddings + k-nearest-neighbour action lookup.

The embedding is a ResNet-18 trunk (random init, a local weights file, or the backbone of a
trained ACT checkpoint), average-pooled to a 2 x 2 grid so where things are in the image still
counts, then L2-normalised. "Training" stores the embedding and the action chunk of every
training frame; a prediction is the average of the k nearest chunks weighted by
softmax(-distance / temperature). The paper's VINN trains its encoder with BYOL first; that
self-supervised stage is not implemented here.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from .act import IMAGENET_MEAN, IMAGENET_STD, ResNet18


@dataclass
class VINNConfig:
    action_dim: int = 8
    n_cameras: int = 1
    image_size: int = 64
    chunk: int = 10
    k: int = 20  # the paper's VINN used 20 neighbours
    temperature: float = 0.05
    backbone_width: int = 64
    grid: int = 2

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> VINNConfig:
        return cls(**{k: v for k, v in d.items() if k in cls.__dataclass_fields__})


class VINN(nn.Module):
    def __init__(self, cfg: VINNConfig, n_items: int = 0) -> None:
        super().__init__()
        self.cfg = cfg
        self.backbone = ResNet18(cfg.backbone_width)
        dim = cfg.n_cameras * self.backbone.out_channels * cfg.grid * cfg.grid
        self.register_buffer("keys", torch.zeros(n_items, dim))
        self.register_buffer("values", torch.zeros(n_items, cfg.chunk, cfg.action_dim))
        self.register_buffer("img_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("img_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    @torch.no_grad()
    def embed(self, images: torch.Tensor) -> torch.Tensor:
        """(B, n_cam, 3, H, W) in [0, 1] -> (B, dim) unit vectors."""
        b = images.shape[0]
        x = (images.flatten(0, 1) - self.img_mean) / self.img_std
        f = F.adaptive_avg_pool2d(self.backbone(x), self.cfg.grid).reshape(b, -1)
        return F.normalize(f, dim=-1)

    @torch.no_grad()
    def fit(self, images: torch.Tensor, actions: torch.Tensor, batch: int = 64) -> None:
        self.eval()
        keys = [self.embed(images[i : i + batch]) for i in range(0, len(images), batch)]
        self.keys = torch.cat(keys)
        self.values = actions.float().clone()

    @torch.no_grad()
    def predict(self, images: torch.Tensor, state: torch.Tensor | None = None) -> torch.Tensor:
        """(B, n_cam, 3, H, W) -> (B, chunk, A); ``state`` is unused (VINN is vision only)."""
        if not len(self.keys):
            raise RuntimeError("VINN has no stored demonstrations: fit it first")
        e = self.embed(images)
        d = torch.cdist(e, self.keys)
        k = min(self.cfg.k, len(self.keys))
        dist, idx = d.topk(k, largest=False)
        w = torch.softmax(-dist / self.cfg.temperature, -1)
        return (w[..., None, None] * self.values[idx]).sum(1)
