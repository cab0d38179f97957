"""The ViT's shapes, stride, attention and the loading of official-layout DINO weights."""

from dataclasses import asdict

import pytest
import torch

from robossl.checkpoints import write_checkpoint
from robossl.errors import ConfigError
from robossl_photobot.vit import (
    build_vit,
    load_checkpoint,
    load_dino_weights,
    official_to_ours,
)

_OURS_TO_OFFICIAL = [
    ("layers.{i}.norm_attn.", "blocks.{i}.norm1."),
    ("layers.{i}.qkv.", "blocks.{i}.attn.qkv."),
    ("layers.{i}.out.", "blocks.{i}.attn.proj."),
    ("layers.{i}.norm_mlp.", "blocks.{i}.norm2."),
    ("layers.{i}.hidden.", "blocks.{i}.mlp.fc1."),
    ("layers.{i}.project.", "blocks.{i}.mlp.fc2."),
]


def _official_layout(model) -> dict[str, torch.Tensor]:
    """The state dict renamed as facebookresearch/dino's backbone file names its keys."""
    out = {}
    for key, value in model.state_dict().items():
        name = {"cls": "cls_token", "position": "pos_embed"}.get(key, key)
        name = name.replace("embed.", "patch_embed.proj.", 1) if key.startswith("embed.") else name
        for i in range(model.config.depth):
            for ours, official in _OURS_TO_OFFICIAL:
                ours, official = ours.format(i=i), official.format(i=i)
                if name.startswith(ours):
                    name = official + name[len(ours) :]
        out[name] = value.clone()
    return out


def test_vit_s8_stride_4_gives_a_55_grid_at_224_px():
    model = build_vit("vit_s8", stride=4)
    assert model.grid(224, 224) == (55, 55)
    assert sum(p.numel() for p in model.parameters()) == pytest.approx(21.67e6, rel=0.01)


def test_features_shapes_and_cls_attention_is_a_distribution():
    torch.manual_seed(0)
    model = build_vit("tiny", stride=4).eval()
    with torch.no_grad():
        out = model.features(torch.randn(2, 3, 64, 96), layer=1)
    assert out.grid == (15, 23)
    assert out.keys.shape == (2, 15 * 23, 96)
    assert out.cls_attention.shape == (2, 3, 15 * 23)
    # the CLS row over patches plus CLS itself sums to one: patches alone slightly below
    total = out.cls_attention.sum(-1)
    assert bool(((total > 0.5) & (total < 1.0)).all())
    with pytest.raises(ConfigError, match="layer 4"):
        model.features(torch.randn(1, 3, 64, 64), layer=4)
    with pytest.raises(ConfigError, match="divide"):
        model.set_stride(3)


def test_layer_index_is_zero_based_and_batches_are_independent():
    """Keys of layer 0 are the first block's keys of the embedded tokens, computed by hand;
    an image's features do not depend on the others in its batch."""
    torch.manual_seed(0)
    model = build_vit("tiny").eval()
    images = torch.randn(2, 3, 64, 64)
    with torch.no_grad():
        both = model.features(images, layer=0)
        one = model.features(images[1:], layer=0)
        tokens = model.embed(images).flatten(2).transpose(1, 2)
        tokens = torch.cat([model.cls.expand(2, -1, -1), tokens], 1) + model.position
        block = model.layers[0]
        keys = block.qkv(block.norm_attn(tokens))[:, 1:, 96:192]
    assert torch.allclose(both.keys, keys, atol=1e-5)
    assert torch.allclose(both.keys[1:], one.keys, atol=1e-5)
    assert model(images).shape == (2, 96)


def test_official_layout_state_dict_loads_exactly(tmp_path):
    torch.manual_seed(0)
    source = build_vit("vit_s8")
    path = tmp_path / "dino_deitsmall8_pretrain.pth"
    official = _official_layout(source)
    assert "blocks.11.attn.qkv.weight" in official and "pos_embed" in official
    official["head.last_layer.weight"] = torch.zeros(3, 3)  # dropped on load
    torch.save(official, path)
    target = load_dino_weights(build_vit("vit_s8"), path)
    for key, value in source.state_dict().items():
        assert torch.equal(target.state_dict()[key], value), key
    # the full training checkpoint layout (teacher, module./backbone. prefixes) too
    full = {"teacher": {f"module.backbone.{k}": v for k, v in official.items()}}
    assert set(official_to_ours(full)) == set(source.state_dict())


def test_wrong_or_missing_weights_name_the_config_key(tmp_path):
    model = build_vit("vit_s8")
    with pytest.raises(
        ConfigError,
        match=r"`dino_weights=.*no such file.*study\.dino_weights.*"
        r"evaluators\.photobot\.correspondences\.dino_weights.*fbaipublicfiles.*224 px",
    ) as missing:
        load_dino_weights(model, tmp_path / "absent.pth")
    garbage = tmp_path / "garbage.pth"
    garbage.write_bytes(b"not a checkpoint")
    assert "photobot.dino_weights" not in str(missing.value)  # a key that does not exist
    assert "own DINO-trained" not in str(missing.value)  # nothing of the kind is shipped
    with pytest.raises(ConfigError, match=r"`dino_weights=.*`: the file is not a state dict"):
        load_dino_weights(model, garbage)
    tiny = tmp_path / "tiny.pth"
    torch.save(_official_layout(build_vit("tiny")), tiny)
    with pytest.raises(ConfigError, match=r"`dino_weights=.*mis-shaped"):
        load_dino_weights(model, tiny)


def test_a_train_dino_file_still_loads(tmp_path):
    """The ``{"config", "state_dict"}`` files the retired ``train-dino`` command wrote: they
    load once their checksum is recorded, and until then are refused with that fix."""
    torch.manual_seed(1)
    model = build_vit("tiny")
    path = tmp_path / "vit.pt"
    torch.save({"config": asdict(model.config), "state_dict": model.state_dict()}, path)
    with pytest.raises(ConfigError, match="sha256sum"):
        load_checkpoint(path)
    write_checkpoint({"config": asdict(model.config), "state_dict": model.state_dict()}, path)
    loaded = load_checkpoint(path)
    assert loaded.config == model.config
    images = torch.randn(1, 3, 64, 64)
    with torch.no_grad():
        assert torch.equal(loaded.eval()(images), model.eval()(images))
    with pytest.raises(ConfigError, match=r"not a ViT checkpoint.*experiment=photobot/dino"):
        write_checkpoint({"state_dict": {}}, path)
        load_checkpoint(path)
