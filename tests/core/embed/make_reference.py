#!/usr/bin/python3
"""Reference data for the core/embed parity tests, from Debian's python3-torchvision.

usage: make_reference.py OUTDIR

Writes into OUTDIR (nothing is downloaded):
  resnet18_random.pth          torch.save (zip format) of a randomly initialised torchvision resnet18
                               state dict (torch.manual_seed(0)); BN affine parameters are randomised
                               and running statistics measured on random batches, so that parity
                               exercises them at a realistic activation scale
  resnet18_random_legacy.pth   the same with _use_new_zipfile_serialization=False
  resnet18_random.safetensors  the same weights as .safetensors (timm's layout: no num_batches_tracked)
  resnet34_random.pth          a torchvision resnet34 state dict (wrong architecture)
  small.pth                    a tiny dict: float, int64, a transposed view sharing a storage, half
  small_legacy.pth             the same in the legacy format (no CRC: the pickle fuzz target)
  checkpoint.pth               {"epoch": 3, "state_dict": <small tensors>}
  input_<name>.npy             uint8 images N x H x W x 3 in BGR order (what OpenCV gives the C++ side)
  layer4_<name>.npy            float32 N x 512 x H/32 x W/32: torchvision's layer4 output on them
for <name> in p128 (3 x 128 x 128), f512 (1 x 512 x 512), r96x160 (2 x 96 x 160).
"""
import json
import os
import struct
import sys

import numpy as np
import torch
import torchvision


def write_safetensors(path, tensors):
    header = {}
    offset = 0
    blobs = []
    for name, t in tensors.items():
        t = t.detach().contiguous()
        if t.dtype == torch.float32:
            dtype, data = "F32", t.numpy().astype("<f4").tobytes()
        elif t.dtype == torch.int64:
            dtype, data = "I64", t.numpy().astype("<i8").tobytes()
        else:
            raise ValueError(name)
        header[name] = {"dtype": dtype, "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        offset += len(data)
        blobs.append(data)
    header["__metadata__"] = {"format": "pt"}
    h = json.dumps(header).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def images(rng, n, h, w):
    # Smooth colour fields plus noise: more like photographs than uniform noise, still random.
    coarse = rng.uniform(0, 255, size=(n, h // 16 + 1, w // 16 + 1, 3))
    up = np.repeat(np.repeat(coarse, 16, axis=1), 16, axis=2)[:, :h, :w, :]
    noise = rng.normal(0, 40, size=(n, h, w, 3))
    return np.clip(up + noise, 0, 255).astype(np.uint8)


def layer4(model, bgr):
    mean = np.array([0.485, 0.456, 0.406], dtype=np.float32)
    std = np.array([0.229, 0.224, 0.225], dtype=np.float32)
    rgb = bgr[..., ::-1].astype(np.float32) / 255.0
    x = torch.from_numpy(((rgb - mean) / std).transpose(0, 3, 1, 2).copy())
    with torch.inference_mode():
        m = model
        x = m.maxpool(m.relu(m.bn1(m.conv1(x))))
        x = m.layer4(m.layer3(m.layer2(m.layer1(x))))
    return x.numpy().astype(np.float32)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    torch.set_num_threads(1)
    model = torchvision.models.resnet18()
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, torch.nn.BatchNorm2d):
                mod.weight.uniform_(0.5, 1.5)
                mod.bias.normal_(0, 0.1)
        # Running statistics from a few random batches (train-mode forward, cumulative average), so
        # that activations keep a realistic scale through the trunk, as in a trained network.
        for mod in model.modules():
            if isinstance(mod, torch.nn.BatchNorm2d):
                mod.momentum = None
        model.train()
        for _ in range(4):
            model(torch.randn(8, 3, 128, 128))
    model.eval()
    sd = model.state_dict()
    torch.save(sd, os.path.join(out, "resnet18_random.pth"))
    torch.save(sd, os.path.join(out, "resnet18_random_legacy.pth"), _use_new_zipfile_serialization=False)
    write_safetensors(os.path.join(out, "resnet18_random.safetensors"),
                      {k: v for k, v in sd.items() if not k.endswith("num_batches_tracked")})
    torch.save(torchvision.models.resnet34().state_dict(), os.path.join(out, "resnet34_random.pth"))

    a = torch.randn(3, 4)
    small = {"a": a, "b": torch.arange(5, dtype=torch.int64), "at": a.t(), "h": torch.randn(2, 2).half()}
    torch.save(small, os.path.join(out, "small.pth"))
    torch.save(small, os.path.join(out, "small_legacy.pth"), _use_new_zipfile_serialization=False)
    np.save(os.path.join(out, "small_a.npy"), a.numpy())
    np.save(os.path.join(out, "small_h.npy"), small["h"].float().numpy())
    torch.save({"epoch": 3, "state_dict": {"w": a}}, os.path.join(out, "checkpoint.pth"))

    rng = np.random.RandomState(1234)
    for name, (n, h, w) in {"p128": (3, 128, 128), "f512": (1, 512, 512), "r96x160": (2, 96, 160)}.items():
        img = images(rng, n, h, w)
        np.save(os.path.join(out, "input_%s.npy" % name), img)
        np.save(os.path.join(out, "layer4_%s.npy" % name), layer4(model, img))
    print("ok", torch.__version__, torchvision.__version__)


if __name__ == "__main__":
    main()
