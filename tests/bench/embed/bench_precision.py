#!/usr/bin/python3
"""bf16 against fp32 for resnet18 (issue 15's precision goals), every figure against a reference run
in the same run.

usage: /usr/bin/python3 tests/bench/embed/bench_precision.py [--build build] [--data ../shared/data]
           [--repeat 20] [--work DIR] [--skip-train]

ResNet18 with random weights throughout (no ImageNet weights here; speed does not depend on the
values, parity is measured on the same weights in both precisions). Two threads, the default.
  reference   PyTorch 1.13 (Debian's python3-torch) in this process: the trunk (torchvision
              resnet18 up to layer4) as a frozen, optimize_for_inference TorchScript module in fp32,
              and under torch.autocast('cpu', bfloat16) with channels_last; 512x512, batch 1.
  heatmap     `reefsearch heatmap --backend resnet18 --exemplar x10 --image 512x512 PNG --repeat N`
              (decode, fit, descriptor, sliding, fusion, upsample), median total, fp32 and bf16.
  runtime     DiveRuntime through `reefsearch steer PACK --images DIR` (a pack of the same 10
              exemplars, 48 frames of 512x512 PNG), wall time per frame (the reader thread decodes
              ahead), fp32 and bf16 packs.
  embed       `reefsearch embed` of the tracked Sea-thru stills (patches from the project file,
              rule mean-2), patches/s, fp32 then bf16 (another model: bf16 embeddings are kept apart).
  eval        `reefsearch eval classify` on seathru_d3/patches/test, 1/5/10 shots, 10 repeats: the
              accuracy difference bf16 - fp32 (the goal: <= 0.5 points).
  train       `reefsearch train --trainable last --weights random` on the same project, the same
              seed, fp32 then bf16: triplets/s and validation triplet accuracy.
Prints the CPU (model, flags) first; the ratios are what the goals compare.
"""
import argparse
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, remove_project, run, run_json  # noqa: E402


def median_ms(fn, x, repeat):
    for _ in range(3):
        fn(x)
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(x)
        t.append(time.perf_counter() - t0)
    return 1000 * statistics.median(t)


def torch_reference(repeat):
    import torch
    import torchvision
    torch.set_num_threads(2)
    m = torchvision.models.resnet18().eval()
    trunk = torch.nn.Sequential(*list(m.children())[:-2]).eval()
    x = torch.randn(1, 3, 512, 512)
    out = {}
    with torch.inference_mode():
        ts = torch.jit.optimize_for_inference(torch.jit.freeze(torch.jit.script(trunk)))
        out["fp32 TorchScript"] = median_ms(ts, x, repeat)
        cl = trunk.to(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out["bf16 autocast channels_last"] = median_ms(cl, x.to(memory_format=torch.channels_last), repeat)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--work", default="")
    ap.add_argument("--skip-train", action="store_true")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    data = os.path.abspath(a.data)
    work = a.work or tempfile.mkdtemp(prefix="bench_precision_")
    os.makedirs(work, exist_ok=True)
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    import cv2
    import numpy as np
    rng = np.random.default_rng(1)

    ref = torch_reference(a.repeat)
    print("\n| PyTorch 1.13 reference, trunk 512x512, batch 1 | median ms |\n|---|---|")
    for k, v in ref.items():
        print(f"| {k} | {v:.1f} |")

    # Frames and exemplars (a blurred random seabed: real texture is not needed for speed).
    frames = os.path.join(work, "frames")
    os.makedirs(frames, exist_ok=True)
    for i in range(48):
        img = cv2.GaussianBlur((rng.random((512, 512, 3)) * 255).astype(np.uint8), (0, 0), 2 + i % 3)
        cv2.imwrite(os.path.join(frames, f"f{i:02d}.png"), img)
    frame0 = os.path.join(frames, "f00.png")
    exemplars = []
    img = cv2.imread(frame0)
    for k in range(10):
        p = os.path.join(work, f"ex{k}.png")
        cv2.imwrite(p, img[(k * 37) % 384:(k * 37) % 384 + 128, (k * 53) % 384:(k * 53) % 384 + 128])
        exemplars.append(p)
    proj = os.path.join(work, "search.reef")
    remove_project(proj)
    run([R, "new", proj])
    rows = []
    for prec in ("fp32", "bf16"):
        j = run_json([R, "heatmap", "--backend", "resnet18", "--weights", "random", "--precision", prec, "--image", frame0,
                      "--exemplar", *exemplars, "--repeat", str(a.repeat), "--json"])
        rows.append((f"heatmap CLI, {prec}", j["median_ms"]["total_ms"], j["median_ms"]["descriptor_ms"]))
    print("\n| end to end, 10 exemplars, 512x512 | total ms | descriptor ms | PyTorch fp32 forward / total |")
    print("|---|---|---|---|")
    for name, tot, desc in rows:
        print(f"| {name} | {tot:.1f} | {desc:.1f} | {ref['fp32 TorchScript'] / tot:.2f}x |")

    # DiveRuntime: a resnet18 search in a project, packed in each precision, replayed over the frames.
    tracked = os.path.join(work, "sea.reef")
    seq = os.path.join(data, "seathru_d3", "sequence")
    have_sea = os.path.isdir(seq)
    if have_sea:
        remove_project(tracked)
        run([R, "new", tracked])
        run([R, "track", tracked, seq])
    print("\n| DiveRuntime (steer over 48 PNG frames of 512x512, decode overlapped) | ms per frame (wall / frames) | "
          "descriptor ms | PyTorch fp32 forward / period |")
    print("|---|---|---|---|")
    if have_sea:
        r18 = run_json([R, "embed", tracked, "--backend", "resnet18", "--weights", "random", "--precision", "fp32",
                        "--json"])["model"]
        for k in range(10):
            run([R, "exemplar", "add", tracked, "--search", "r18", "--file", frame0, "--box",
                 f"{(k * 53) % 384},{(k * 37) % 384},128,128"])
        for prec in ("fp32", "bf16"):
            pack = os.path.join(work, f"r18_{prec}.pack")
            run([R, "pack", tracked, "--search", "r18", "--model", r18, "--precision", prec, "--out", pack])
            j = run_json([R, "steer", pack, "--images", frames, "--hold", "0.001", "--json"])
            period = 1000 * j["seconds"] / j["frames"]
            print(f"| {prec} pack (ran {j['precision']}) | {period:.1f} | {j['mean_ms']['descriptor_ms']:.1f} | "
                  f"{ref['fp32 TorchScript'] / period:.2f}x |")
    else:
        print(f"| {seq} absent: skipped | | |")

    if have_sea:
        print("\n| embed from the project file (Sea-thru stills, mean-2) | patches | patches/s | ratio to fp32 |")
        print("|---|---|---|---|")
        base = None
        for prec in ("fp32", "bf16"):
            j = run_json([R, "embed", tracked, "--backend", "resnet18", "--weights", "random", "--precision", prec,
                          "--seed", "1", "--json"])
            pps = j["patches_per_second"]
            base = base or pps
            print(f"| {prec} ({j['model']}) | {j['patches']} | {pps:.1f} | {pps / base:.2f}x |")

    test_dir = os.path.join(data, "seathru_d3", "patches", "test")
    if os.path.isdir(test_dir):
        accs = {}
        for prec in ("fp32", "bf16"):
            j = run_json([R, "eval", "classify", "--patches", test_dir, "--backend", "resnet18", "--weights", "random",
                          "--precision", prec, "--json"])
            accs[prec] = j
        print("\n| eval classify, Sea-thru patches/test, resnet18 random | fp32 | bf16 | difference (points) |")
        print("|---|---|---|---|")
        for rf, rb in zip(accs["fp32"]["results"], accs["bf16"]["results"]):
            mf, mb = rf["accuracy"]["mean"], rb["accuracy"]["mean"]
            print(f"| {rf['shots']}-shot (mean of {rf['repeats']} repeats; std {rf['accuracy'].get('std', 0):.3f} / "
                  f"{rb['accuracy'].get('std', 0):.3f}) | {mf:.4f} | {mb:.4f} | {100 * (mb - mf):+.2f} |")

    if have_sea and not a.skip_train:
        print("\n| train --trainable last, weights random, 2 epochs x 320 triplets | triplets/s | val triplet acc. before -> after | ratio |")
        print("|---|---|---|---|")
        base = None
        for prec in ("fp32", "bf16"):
            j = run_json([R, "train", tracked, "--mode", "sequences", "--trainable", "last", "--weights", "random",
                          "--epochs", "2", "--triplets-per-epoch", "320", "--val-triplets", "200", "--seed", "1",
                          "--precision", prec, "--name", f"bench-{prec}-{int(time.time())}", "--json"])
            tps = j["triplets_per_second"]
            base = base or tps
            print(f"| {prec} | {tps:.1f} | {j['val_triplet_accuracy_before']:.3f} -> {j['val_triplet_accuracy_after']:.3f} | {tps / base:.2f}x |")


if __name__ == "__main__":
    main()
