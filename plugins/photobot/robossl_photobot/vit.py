"""A Vision Transformer with DINO's layout, as the semantic-correspondence backbone (6.3.3).

The correspondences of Amir et al. read two things out of a DINO ViT: the *keys* of an
intermediate layer as dense descriptors (a good trade-off between semantics and position)
and the CLS token's attention in the last layer as saliency. This module is the network
alone, in our own code, with what that method needs and nothing more:

- a patch embedding whose stride can be made smaller than the patch (stride 4 with 8-pixel
  patches turns a 224 px image into a 55 x 55 grid of overlapping patches, a denser
  descriptor field from the same weights);
- a CLS token and a learned position embedding, interpolated bicubically to any grid, so
  images of any size and stride use weights trained at one size;
- pre-norm blocks (LayerNorm -> attention -> residual, LayerNorm -> MLP -> residual);
- :meth:`VisionTransformer.features`: the keys of layer ``L`` and the CLS attention of the
  last layer in one pass.

Weights come from :func:`load_dino_weights` (the official DINO ViT-S/8 file, see there for
how to obtain it) or from :func:`load_checkpoint` (a ViT DINO-trained by a run of
``photobot.dino``, :mod:`.dino_model`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from robossl.checkpoints import read_checkpoint
from robossl.errors import ConfigError

__all__ = [
    "VARIANTS",
    "ViTConfig",
    "ViTFeatures",
    "VisionTransformer",
    "build_vit",
    "load_checkpoint",
    "load_dino_weights",
    "is_checkpoint",
    "official_to_ours",
]


@dataclass(frozen=True)
class ViTConfig:
    """Sizes of a ViT; ``train_size`` is the image side its position embedding was made for."""

    patch_size: int = 8
    embed_dim: int = 384
    depth: int = 12
    num_heads: int = 6
    mlp_ratio: float = 4.0
    train_size: int = 224


#: ``vit_s8`` is DINO's ViT-S/8 (21.7 M parameters); ``tiny`` is a CPU-sized ViT/8 for
#: training with DINO on the project's renders and for tests (0.45 M parameters).
VARIANTS: dict[str, ViTConfig] = {
    "vit_s8": ViTConfig(),
    "tiny": ViTConfig(patch_size=8, embed_dim=96, depth=4, num_heads=3, train_size=64),
}


@dataclass(frozen=True)
class ViTFeatures:
    """What one pass gives for a batch: per-patch keys and the CLS saliency.

    ``keys`` is ``(B, T, embed_dim)`` (the heads' keys concatenated, CLS removed),
    ``cls_attention`` ``(B, heads, T)`` (the last layer's CLS row over the patches) and
    ``grid`` the ``(rows, cols)`` of the ``T = rows * cols`` patches.
    """

    keys: Tensor
    cls_attention: Tensor
    grid: tuple[int, int]


class _Block(nn.Module):
    """One pre-norm transformer block; ``attend`` exposes its keys and CLS attention."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.heads = heads
        self.norm_attn = nn.LayerNorm(dim, eps=1e-6)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)
        self.norm_mlp = nn.LayerNorm(dim, eps=1e-6)
        hidden = int(dim * mlp_ratio)
        self.hidden = nn.Linear(dim, hidden)
        self.project = nn.Linear(hidden, dim)

    def _qkv(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        b, t, d = x.shape
        qkv = self.qkv(self.norm_attn(x)).reshape(b, t, 3, self.heads, d // self.heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)  # each (B, heads, T, d_head)
        return q, k, v

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """The block's output and its keys ``(B, heads, T, d_head)``."""
        q, k, v = self._qkv(x)
        attended = F.scaled_dot_product_attention(q, k, v)
        x = x + self.out(attended.transpose(1, 2).flatten(2))
        x = x + self.project(F.gelu(self.hidden(self.norm_mlp(x))))
        return x, k

    def cls_attention(self, x: Tensor) -> Tensor:
        """Softmax attention of the CLS query over all tokens, ``(B, heads, T)``."""
        q, k, _ = self._qkv(x)
        logits = q[:, :, :1] @ k.transpose(-1, -2) / math.sqrt(q.shape[-1])
        return logits.softmax(-1)[:, :, 0]


class VisionTransformer(nn.Module):
    """ViT with DINO's layout; ``forward`` gives the normalised CLS embedding ``(B, D)``."""

    def __init__(self, config: ViTConfig = VARIANTS["vit_s8"]):
        super().__init__()
        c = config
        if c.embed_dim % c.num_heads:
            raise ConfigError(f"embed_dim {c.embed_dim} is not a multiple of {c.num_heads} heads")
        self.config = c
        self.embed = nn.Conv2d(3, c.embed_dim, kernel_size=c.patch_size, stride=c.patch_size)
        self.cls = nn.Parameter(torch.zeros(1, 1, c.embed_dim))
        side = c.train_size // c.patch_size
        self.position = nn.Parameter(torch.zeros(1, 1 + side * side, c.embed_dim))
        self.layers = nn.ModuleList(
            _Block(c.embed_dim, c.num_heads, c.mlp_ratio) for _ in range(c.depth)
        )
        self.norm = nn.LayerNorm(c.embed_dim, eps=1e-6)
        nn.init.trunc_normal_(self.position, std=0.02)
        nn.init.trunc_normal_(self.cls, std=0.02)
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.trunc_normal_(module.weight, std=0.02)
                nn.init.zeros_(module.bias)

    @property
    def stride(self) -> int:
        """The patch embedding's stride in pixels (the patch size unless changed)."""
        return int(self.embed.stride[0])

    def set_stride(self, stride: int) -> None:
        """Overlap the patches: a stride below the patch size gives a denser grid.

        The patch size must be a multiple of the stride, as in Amir et al., so the grid
        stays aligned with the one the weights were trained on.
        """
        if stride < 1 or self.config.patch_size % stride:
            raise ConfigError(
                f"stride {stride} must divide the patch size {self.config.patch_size}"
            )
        self.embed.stride = (stride, stride)

    def grid(self, height: int, width: int) -> tuple[int, int]:
        """The ``(rows, cols)`` of patches for an image of this size at the current stride."""
        p, s = self.config.patch_size, self.stride
        if height < p or width < p:
            raise ConfigError(f"an image of {height} x {width} px is smaller than one patch ({p})")
        return (height - p) // s + 1, (width - p) // s + 1

    def _position(self, rows: int, cols: int) -> Tensor:
        """The position embedding resized to ``rows x cols`` (bicubic, as DINO does)."""
        side = self.config.train_size // self.config.patch_size
        cls_pos, patch_pos = self.position[:, :1], self.position[:, 1:]
        if (rows, cols) != (side, side):
            grid = patch_pos.reshape(1, side, side, -1).permute(0, 3, 1, 2)
            grid = F.interpolate(grid, size=(rows, cols), mode="bicubic", align_corners=False)
            patch_pos = grid.permute(0, 2, 3, 1).reshape(1, rows * cols, -1)
        return torch.cat([cls_pos, patch_pos], dim=1)

    def _tokens(self, images: Tensor) -> tuple[Tensor, tuple[int, int]]:
        rows, cols = self.grid(images.shape[-2], images.shape[-1])
        x = self.embed(images).flatten(2).transpose(1, 2)  # (B, T, D)
        x = torch.cat([self.cls.expand(x.shape[0], -1, -1), x], dim=1)
        return x + self._position(rows, cols), (rows, cols)

    def forward(self, images: Tensor) -> Tensor:
        """The final-norm CLS embedding of ImageNet-normalised images ``(B, 3, H, W)``."""
        x, _ = self._tokens(images)
        for layer in self.layers:
            x, _ = layer(x)
        return self.norm(x)[:, 0]

    def features(self, images: Tensor, layer: int) -> ViTFeatures:
        """Keys of block ``layer`` (0-based) and the last block's CLS attention, one pass.

        The last block is run only as far as its attention: its output is not needed.
        """
        if not 0 <= layer < self.config.depth:
            raise ConfigError(f"layer {layer} is outside 0..{self.config.depth - 1}")
        x, grid = self._tokens(images)
        keys = None
        for index, block in enumerate(self.layers[:-1]):
            x, k = block(x)
            if index == layer:
                keys = k
        last = self.layers[-1]
        if keys is None:  # layer is the last block
            _, keys, _ = last._qkv(x)
        attention = last.cls_attention(x)[:, :, 1:]
        keys = keys[:, :, 1:].transpose(1, 2).flatten(2)  # (B, T, heads * d_head)
        return ViTFeatures(keys=keys, cls_attention=attention, grid=grid)


def build_vit(variant: str = "vit_s8", stride: int | None = None) -> VisionTransformer:
    """A randomly initialised ViT of a named variant (:data:`VARIANTS`), stride optional."""
    if variant not in VARIANTS:
        raise ConfigError(f"unknown ViT variant {variant!r}; choose one of {sorted(VARIANTS)}")
    model = VisionTransformer(VARIANTS[variant])
    if stride is not None:
        model.set_stride(stride)
    return model


# The official DINO key names (facebookresearch/dino, vision_transformer.py) -> ours.
_OFFICIAL = [
    (r"^cls_token$", "cls"),
    (r"^pos_embed$", "position"),
    (r"^patch_embed\.proj\.", "embed."),
    (r"^blocks\.(\d+)\.norm1\.", r"layers.\1.norm_attn."),
    (r"^blocks\.(\d+)\.attn\.qkv\.", r"layers.\1.qkv."),
    (r"^blocks\.(\d+)\.attn\.proj\.", r"layers.\1.out."),
    (r"^blocks\.(\d+)\.norm2\.", r"layers.\1.norm_mlp."),
    (r"^blocks\.(\d+)\.mlp\.fc1\.", r"layers.\1.hidden."),
    (r"^blocks\.(\d+)\.mlp\.fc2\.", r"layers.\1.project."),
    (r"^norm\.", "norm."),
]
#: where a run sets the weights file: the adjustment evaluators' study, or the correspondences'
_WEIGHTS_KEY = (
    "`evaluators.photobot.<ransac|keypoints|view_match|reference_styles>.study.dino_weights` (or "
    "`evaluators.photobot.correspondences.dino_weights`)"
)
_WEIGHTS_HELP = (
    f"Set {_WEIGHTS_KEY} to the official DINO ViT-S/8 backbone file "
    "`dino_deitsmall8_pretrain.pth`, downloaded on a machine with internet access from "
    "https://dl.fbaipublicfiles.com/dino/dino_deitsmall8_pretrain/dino_deitsmall8_pretrain.pth "
    "(linked from github.com/facebookresearch/dino, 'Pretrained models'), and render at "
    "224 px or more for it (`image_size=224`: the dissertation's setup); or set it to "
    "`random` for a seeded random-weight tiny ViT (a baseline), or to the "
    "checkpoints/last.ckpt of a `robossl experiment=photobot/dino` run."
)


def official_to_ours(state: dict[str, Tensor]) -> dict[str, Tensor]:
    """Rename an official DINO state dict to this module's names.

    Accepts the backbone file as published and the full training checkpoint (its
    ``teacher`` entry, with ``module.``/``backbone.`` prefixes); the projection head
    (``head.*``) is dropped. Unknown keys are kept under their name, so the strict load
    that follows names them.
    """
    if "teacher" in state and isinstance(state["teacher"], dict):
        state = state["teacher"]
    renamed = {}
    for key, value in state.items():
        key = re.sub(r"^(module\.)?(backbone\.)?", "", key)
        if key.startswith("head."):
            continue
        for pattern, replacement in _OFFICIAL:
            if re.match(pattern, key):
                key = re.sub(pattern, replacement, key)
                break
        renamed[key] = value
    return renamed


def load_dino_weights(model: VisionTransformer, path: str | Path) -> VisionTransformer:
    """Load the official DINO ViT-S/8 weights from a local file into ``model`` (in place).

    Raises:
        ConfigError: naming ``dino_weights`` and the keys that set it when the file is
            missing, is not a state dict, or does not fit the model (missing, unexpected or
            mis-shaped keys).
    """
    path = Path(path).expanduser()
    what = f"`dino_weights={path}`"
    if not path.is_file():
        raise ConfigError(f"{what}: no such file. {_WEIGHTS_HELP}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # any unreadable file is the same user error
        raise ConfigError(
            f"{what}: the file is not a state dict (a PyTorch file of named weights) that torch "
            f"can read ({type(exc).__name__}). {_WEIGHTS_HELP}"
        ) from exc
    if not isinstance(state, dict):
        raise ConfigError(
            f"{what}: the file holds a {type(state).__name__}, not a state dict of named "
            f"weights. {_WEIGHTS_HELP}"
        )
    _load_strict(model, official_to_ours(state), what, _WEIGHTS_HELP)
    return model


def _load_strict(model: nn.Module, state: dict[str, Tensor], what: str, hint: str = "") -> None:
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    shapes = [
        f"{k} {tuple(state[k].shape)} != {tuple(own[k].shape)}"
        for k in own
        if k in state and state[k].shape != own[k].shape
    ]
    if missing or unexpected or shapes:
        problems = [
            f"missing {missing[:4]}" if missing else "",
            f"unexpected {unexpected[:4]}" if unexpected else "",
            f"mis-shaped {shapes[:3]}" if shapes else "",
        ]
        raise ConfigError(
            f"{what} does not fit a {model.config}: "
            + "; ".join(p for p in problems if p)
            + f". {hint}"
        )
    model.load_state_dict(state)


def load_checkpoint(path: str | Path) -> VisionTransformer:
    """The ViT of a checkpoint of ours (sizes from the file, stride = patch), its checksum
    verified first.

    Either a run of ``photobot.dino`` (``<run dir>/checkpoints/last.ckpt``: the teacher's
    backbone, DINO's evaluated network) or a ``{"config", "state_dict"}`` file as the
    retired ``robossl photobot train-dino`` wrote.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"ViT checkpoint {path} does not exist")
    data = read_checkpoint(path)
    try:
        config, state = _vit_of(data)
        model = VisionTransformer(config)
    except Exception as exc:
        raise ConfigError(
            f"{path} is not a ViT checkpoint of robossl_photobot ({exc}); give the "
            "checkpoints/last.ckpt of a `robossl experiment=photobot/dino` run"
        ) from exc
    _load_strict(model, state, f"ViT checkpoint {path}")
    return model


def is_checkpoint(data: object) -> bool:
    """Whether ``torch.load`` of a file gave a checkpoint :func:`load_checkpoint` reads."""
    if not isinstance(data, dict) or not isinstance(data.get("state_dict"), dict):
        return False
    return "config" in data or any(key.startswith(_TEACHER) for key in data["state_dict"])


#: where a ``photobot.dino`` run's state dict keeps the teacher's ViT
_TEACHER = "teacher.backbone."


def _vit_of(data: dict) -> tuple[ViTConfig, dict[str, Tensor]]:
    """The ViT sizes and weights held by a checkpoint of ours (see :func:`load_checkpoint`)."""
    if "config" in data:
        return ViTConfig(**data["config"]), data["state_dict"]
    variant = data["hyper_parameters"]["variant"]
    state = {k[len(_TEACHER) :]: v for k, v in data["state_dict"].items() if k.startswith(_TEACHER)}
    return VARIANTS[variant], state
