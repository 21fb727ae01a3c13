"""Training: ACT (pretrain on in-the-wild episodes, fine-tune on teleoperated ones) and VINN (fit).

Defaults are the paper's ACT hyper-parameters (FACTS.md): hidden 1024, feedforward 6400, KL
weight 10, chunk 20, batch 64; pretrain lr 2e-5 for 10 epochs, fine-tune lr 1e-5 for 1000 epochs
from the pretrained weights with a fresh optimiser. ``--small`` is a configuration that trains
on the CPU in about a minute. An epoch is every frame of every training episode once.

Checkpoints (``last.pt`` after each epoch, ``best.pt`` at the lowest validation loss) hold the
model, its dataset normalisation, the optimiser and the progress so far, so ``--resume`` goes on
where a stopped run left off.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .act import ACT, ACTConfig, small_config
from .data import Arrays, load_arrays, split_episodes
from .policy import (
    CKPT_FORMAT,
    CKPT_VERSION,
    CheckpointError,
    images_to_tensor,
    load_checkpoint,
    set_threads,
)
from .tasks import Task
from .vinn import VINN, VINNConfig

PAPER = {
    "pretrain": {"lr": 2e-5, "epochs": 10, "batch_size": 64},
    "finetune": {"lr": 1e-5, "epochs": 1000, "batch_size": 64},
}
SMALL = {
    "pretrain": {"lr": 1e-3, "epochs": 8, "batch_size": 32},
    "finetune": {"lr": 5e-4, "epochs": 8, "batch_size": 32},
}


class TrainError(ValueError):
    """Training cannot start or go on; one line saying why and what to do."""


@dataclass
class TrainConfig:
    stage: str = "pretrain"  # pretrain | finetune
    task: str = "gather_balls"
    fps: float = 10.0  # the paper's action rate for Gather Balls
    lr: float = 2e-5
    lr_backbone: float | None = None  # default: lr
    weight_decay: float = 1e-4
    epochs: int = 10
    batch_size: int = 64
    max_steps: int | None = None
    val_fraction: float = 0.1
    val_every: int = 0  # steps; 0: once per epoch
    seed: int = 0
    cameras: list[str] | None = None
    grad_clip: float = 10.0
    threads: int | None = None  # torch CPU threads (policy.set_threads)
    extra: dict[str, Any] = field(default_factory=dict)


def _stats(arr: Arrays) -> dict[str, list[float]]:
    a = arr.action[~arr.is_pad]
    return {
        "state_mean": arr.state.mean(0).tolist(),
        "state_std": np.maximum(arr.state.std(0), 1e-2).tolist(),
        "action_mean": a.mean(0).tolist(),
        "action_std": np.maximum(a.std(0), 1e-2).tolist(),
    }


def _batch(arr: Arrays, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
    return (
        images_to_tensor(arr.images[idx]),
        torch.from_numpy(arr.state[idx]),
        torch.from_numpy(arr.action[idx]),
        torch.from_numpy(arr.is_pad[idx]),
    )


@torch.no_grad()
def evaluate(model: ACT | VINN, arr: Arrays, idx: np.ndarray, batch: int = 64) -> dict[str, float]:
    """Mean L1 (rad) of the z = 0 prediction over unpadded steps, and the same for copying the
    current state into every step (the baseline a policy has to beat)."""
    model.eval()
    if not len(idx):
        return {"l1": math.nan, "copy_l1": math.nan}
    err = base = n = 0.0
    for i in range(0, len(idx), batch):
        im, s, a, pad = _batch(arr, idx[i : i + batch])
        pred = model.predict(im, s)
        m = (~pad).float()[..., None]
        err += float((torch.abs(pred - a) * m).sum())
        if s.shape[-1] == a.shape[-1]:
            base += float((torch.abs(s[:, None] - a) * m).sum())
        n += float(m.sum()) * a.shape[-1]
    return {"l1": err / n, "copy_l1": base / n if base else math.nan}


def _checkpoint(
    kind: str,
    model: torch.nn.Module,
    model_cfg: dict[str, Any],
    tcfg: TrainConfig,
    task: Task,
    cameras: list[str],
    **extra: Any,
) -> dict[str, Any]:
    return {
        "format": CKPT_FORMAT,
        "version": CKPT_VERSION,
        "kind": kind,
        "model_config": model_cfg,
        "train_config": {k: v for k, v in asdict(tcfg).items() if k != "extra"},
        "task": {"name": task.name, "state": list(task.state), "action": list(task.action)},
        "fps": tcfg.fps,
        "cameras": cameras,
        "model": model.state_dict(),
        **extra,
    }


def _save(ck: dict[str, Any], path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(ck, tmp)
    tmp.replace(path)  # a run killed while saving keeps the previous checkpoint


def train_act(
    paths: list[str | Path],
    out: str | Path,
    task: Task,
    tcfg: TrainConfig,
    model_cfg: ACTConfig | None = None,
    init: str | Path | None = None,
    resume: bool = False,
    backbone_weights: str | None = None,
    progress: bool = True,
    log: Any = print,
) -> dict[str, Any]:
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    set_threads(tcfg.threads)
    torch.manual_seed(tcfg.seed)
    last = out / "last.pt"
    state: dict[str, Any] | None = None
    init_ck = None
    if resume:
        if not last.is_file():
            raise TrainError(f"--resume: no {last} to resume from; start without --resume")
        state = load_checkpoint(last)
        model_cfg = ACTConfig.from_dict(state["model_config"])
    elif init is not None:
        init_ck = load_checkpoint(init)
        if init_ck["kind"] != "act":
            raise TrainError(f"--init {init} is a {init_ck['kind']} checkpoint; fine-tuning needs an ACT one")
        if init_ck["task"]["state"] != list(task.state) or init_ck["task"]["action"] != list(task.action):
            raise TrainError(
                f"--init {init} was trained for task {init_ck['task']['name']!r}, not {task.name!r}: "
                f"pass --task {init_ck['task']['name']}"
            )
        model_cfg = ACTConfig.from_dict(init_ck["model_config"])  # the architecture comes with the weights
    elif tcfg.stage == "finetune":
        raise TrainError("--stage finetune needs --init CKPT (a pretrained checkpoint)")
    assert model_cfg is not None
    mode = "wild" if tcfg.stage == "pretrain" else "teleop"
    arr = load_arrays(paths, task, model_cfg.chunk, tcfg.fps, model_cfg.image_size, tcfg.cameras, mode)
    cameras = tcfg.cameras or _camera_names(arr)
    model_cfg.state_dim, model_cfg.action_dim = arr.state.shape[1], arr.action.shape[2]
    model_cfg.n_cameras = arr.images.shape[1]
    if len(arr) < 2:
        raise TrainError(f"only {len(arr)} usable frames in {paths}: record longer episodes")
    tr, va = split_episodes(arr, tcfg.val_fraction, tcfg.seed)
    model = ACT(model_cfg)
    if state is not None:
        model.load_state_dict(state["model"])
    elif init_ck is not None:
        model.load_state_dict(init_ck["model"])  # its normalisation too: both stages share joint space
    else:
        model.set_normalization(_stats(arr.subset(tr)))
        if backbone_weights:
            missing = model.backbone.load_local_weights(backbone_weights)
            if missing:
                log(f"train: {len(missing)} backbone weights not in {backbone_weights}, left random")
    lr_bb = tcfg.lr_backbone if tcfg.lr_backbone is not None else tcfg.lr
    bb = [p for n, p in model.named_parameters() if n.startswith("backbone.")]
    rest = [p for n, p in model.named_parameters() if not n.startswith("backbone.")]
    opt = torch.optim.AdamW(
        [{"params": rest, "lr": tcfg.lr}, {"params": bb, "lr": lr_bb}], weight_decay=tcfg.weight_decay
    )
    epoch0, step, history, best = 0, 0, [], math.inf
    if state is not None:
        opt.load_state_dict(state["optimizer"])
        epoch0, step = int(state["epoch"]), int(state["step"])
        history, best = list(state["history"]), float(state["best_val"])
    steps_per_epoch = max(1, math.ceil(len(tr) / tcfg.batch_size))
    # a step budget wins over the epoch count: as many epochs as it takes
    total = tcfg.max_steps if tcfg.max_steps is not None else tcfg.epochs * steps_per_epoch
    rng = np.random.default_rng(tcfg.seed + epoch0)
    bar = tqdm(total=total, initial=min(step, total), disable=not progress, desc=f"{tcfg.stage}", unit="step")
    t_start = time.monotonic()
    steps_done = 0
    val: dict[str, float] = {}

    def save(epoch: int) -> None:
        nonlocal best
        ck = _checkpoint(
            "act",
            model,
            model_cfg.to_dict(),
            tcfg,
            task,
            cameras,
            stage=tcfg.stage,
            optimizer=opt.state_dict(),
            epoch=epoch,
            step=step,
            history=history,
            best_val=min(best, val.get("l1", math.inf)),
            init=str(init) if init else "",
            episodes=arr.paths,
        )
        _save(ck, last)
        if val.get("l1", math.inf) < best or not (out / "best.pt").exists():
            best = min(best, val.get("l1", math.inf))
            _save(ck, out / "best.pt")

    try:
        for epoch in itertools.count(epoch0):
            if step >= total:
                break
            model.train()
            perm = rng.permutation(tr)
            for b in range(steps_per_epoch):
                if step >= total:
                    break
                idx = perm[b * tcfg.batch_size : (b + 1) * tcfg.batch_size]
                im, s, a, pad = _batch(arr, idx)
                loss, parts = model.loss(im, s, a, pad)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip)
                opt.step()
                step += 1
                steps_done += 1
                bar.update(1)
                bar.set_postfix(
                    loss=f"{parts['loss']:.3f}", l1=f"{parts['l1']:.3f}", val=f"{val.get('l1', math.nan):.3f}"
                )
                if tcfg.val_every and step % tcfg.val_every == 0:
                    val = evaluate(model, arr, va)
                    history.append(
                        {"step": step, "epoch": epoch, **parts, **{f"val_{k}": v for k, v in val.items()}}
                    )
                    model.train()
            val = evaluate(model, arr, va)
            history.append(
                {"step": step, "epoch": epoch + 1, **parts, **{f"val_{k}": v for k, v in val.items()}}
            )
            save(epoch + 1)
    finally:
        bar.close()
    elapsed = time.monotonic() - t_start
    return {
        "checkpoint": str(last),
        "best": str(out / "best.pt"),
        "frames": len(arr),
        "train_frames": len(tr),
        "val_frames": len(va),
        "steps": step,
        "steps_per_s": steps_done / elapsed if elapsed > 0 else math.nan,
        "val": val,
        "history": history,
    }


def _camera_names(arr: Arrays) -> list[str]:
    from ..episode import Episode

    return list(Episode.load(arr.paths[0]).cameras)


def fit_vinn(
    paths: list[str | Path],
    out: str | Path,
    task: Task,
    tcfg: TrainConfig,
    vcfg: VINNConfig,
    init: str | Path | None = None,
    backbone_weights: str | None = None,
) -> dict[str, Any]:
    """VINN's database from every frame of the episodes (validation frames held out and scored)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    set_threads(tcfg.threads)
    torch.manual_seed(tcfg.seed)
    mode = None if tcfg.stage == "any" else ("wild" if tcfg.stage == "pretrain" else "teleop")
    arr = load_arrays(paths, task, vcfg.chunk, tcfg.fps, vcfg.image_size, tcfg.cameras, mode)
    vcfg.action_dim, vcfg.n_cameras = arr.action.shape[2], arr.images.shape[1]
    model = VINN(vcfg)
    if init is not None:
        ck = load_checkpoint(init)
        if ck["kind"] != "act":
            raise CheckpointError(f"--init {init}: VINN takes its encoder from an ACT checkpoint")
        bb = {k[len("backbone.") :]: v for k, v in ck["model"].items() if k.startswith("backbone.")}
        if ck["model_config"]["backbone_width"] != vcfg.backbone_width:
            vcfg.backbone_width = int(ck["model_config"]["backbone_width"])
            model = VINN(vcfg)
        model.backbone.load_state_dict(bb)
    elif backbone_weights:
        model.backbone.load_local_weights(backbone_weights)
    tr, va = split_episodes(arr, tcfg.val_fraction, tcfg.seed)
    a = torch.from_numpy(arr.action[tr])
    # padded steps repeat the last value: that is what the arm would do after the episode ends
    model.fit(images_to_tensor(arr.images[tr]), a)
    val = evaluate(model, arr, va)
    cameras = tcfg.cameras or _camera_names(arr)
    ck = _checkpoint("vinn", model, vcfg.to_dict(), tcfg, task, cameras, stage="fit", episodes=arr.paths)
    _save(ck, out / "last.pt")
    _save(ck, out / "best.pt")
    return {"checkpoint": str(out / "last.pt"), "frames": len(arr), "val": val}


def default_configs(stage: str, small: bool) -> tuple[ACTConfig, dict[str, Any]]:
    return (small_config() if small else ACTConfig()), dict((SMALL if small else PAPER)[stage])
