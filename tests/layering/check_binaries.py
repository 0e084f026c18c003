#!/usr/bin/python3
"""What the programs load (issue 15: LibTorch only where it is needed).

usage: check_binaries.py BUILD_DIR

Fails (exit 1, one line per problem) when:
  - `reefsearch` (the light CLI) links LibTorch, Qt, OpenCV's highgui, image codecs or video I/O;
  - `reefsearch-engine` or `reefsearch-studio` link LibTorch or highgui;
  - a command that needs no neural network loads LibTorch when it runs (new, info, synth, track,
    embed with the classic backend, cluster, synth-project, simulate, heatmap with the classic
    backend), or `new` /
    `info` load OpenCV's image codecs: seen with the dynamic loader's own trace (LD_DEBUG=files);
  - with the LibTorch plugin built: `describe --backend resnet18` does not load it, or gives other
    numbers than the engine does in process;
  - a file that is not the plugin, given as REEF_TORCH_PLUGIN, is not refused with a message (by
    describe and by train, which names the same reason).
"""
import os
import re
import subprocess
import sys
import tempfile

import numpy as np


def needed(path):
    out = subprocess.run(["readelf", "-d", path], stdout=subprocess.PIPE, text=True, check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)


def loaded(cmd, env=None):
    """(return code, stderr text, the shared objects the dynamic loader opened)."""
    e = dict(os.environ if env is None else env, LD_DEBUG="files")
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=e)
    libs = set(re.findall(r"file=(\S+?)\s+\[\d+\];\s+(?:needed|dynamically loaded)", p.stderr))
    text = "\n".join(l for l in p.stderr.splitlines() if "file=" not in l and not re.match(r"\s*\d+:", l))
    return p.returncode, text, {os.path.basename(l) for l in libs}


def main():
    build = os.path.abspath(sys.argv[1])
    R = os.path.join(build, "app", "reefsearch")
    E = os.path.join(build, "app", "reefsearch-engine")
    S = os.path.join(build, "app", "reefsearch-studio")
    plugin = os.path.join(build, "lib", "libreefsearch-torch.so")
    bad = []
    torch = re.compile(r"^lib(torch|c10)")
    heavy = re.compile(r"^lib(torch|c10|Qt5|opencv_highgui|opencv_imgcodecs|opencv_videoio)")
    for lib in needed(R):
        if heavy.match(lib):
            bad.append(f"reefsearch links {lib}")
    for exe in (E, S):
        if not os.path.exists(exe):
            continue
        for lib in needed(exe):
            if torch.match(lib) or lib.startswith("libopencv_highgui"):
                bad.append(f"{os.path.basename(exe)} links {lib}")

    work = tempfile.mkdtemp(prefix="check_binaries_")
    proj = os.path.join(work, "p.reef")
    video = os.path.join(work, "reef")
    img = os.path.join(work, "still.png")
    import cv2
    cv2.imwrite(img, (np.random.default_rng(1).random((96, 128, 3)) * 255).astype(np.uint8))
    steps = [
        ("new", [R, "new", proj], True),
        ("info", [R, "info", proj], True),
        ("synth", [R, "synth", video, "--frames", "12", "--size", "320x240"], False),
        ("track", [R, "track", proj, os.path.join(video, "reef.avi")], False),
        ("embed (classic)", [R, "embed", proj, "--backend", "classic"], False),
        ("cluster", [R, "cluster", proj, "--clusters", "3"], True),
        ("synth-project", [R, "synth-project", os.path.join(work, "s.reef"), "--sequences", "300", "--clusters", "20"], False),
        ("simulate", [R, "simulate", os.path.join(work, "s.reef"), "--labels", os.path.join(work, "s.reef.labels.csv")],
         False),
        ("heatmap (classic)", [R, "heatmap", "--image", img, "--backend", "classic", "--exemplar", img, "--out",
                               os.path.join(work, "h.png")], False),
    ]
    for name, cmd, light in steps:
        rc, err, libs = loaded(cmd)
        if rc != 0:
            bad.append(f"{name}: exit {rc}: {err.strip()[-400:]}")
            continue
        for lib in sorted(libs):
            if torch.match(lib):
                bad.append(f"{name} loaded {lib}")
            if light and lib.startswith("libopencv_imgcodecs"):
                bad.append(f"{name} (a light command) loaded {lib}")

    if os.path.exists(plugin):
        out1, out2 = os.path.join(work, "d1.npy"), os.path.join(work, "d2.npy")
        crop = os.path.join(work, "crop.png")
        cv2.imwrite(crop, cv2.imread(img)[:64, :64])
        rc, err, libs = loaded([R, "describe", crop, "--backend", "resnet18", "--out", out1])
        if rc != 0:
            bad.append(f"describe --backend resnet18: exit {rc}: {err.strip()[-400:]}")
        elif not any(torch.match(l) for l in libs) or "libreefsearch-torch.so" not in libs:
            bad.append("describe --backend resnet18 did not load the LibTorch plugin")
        else:
            subprocess.run([E, "describe", crop, "--backend", "resnet18", "--out", out2], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            a, b = np.load(out1), np.load(out2)
            if a.shape != (1, 512, 2, 2) or not np.array_equal(a, b):
                bad.append(f"resnet18 through the plugin: shape {a.shape}, equal to the engine's: {np.array_equal(a, b)}")
    sqlite = next((l for l in ("/usr/lib/x86_64-linux-gnu/libsqlite3.so.0", "/lib/x86_64-linux-gnu/libsqlite3.so.0")
                   if os.path.exists(l)), None)
    proj = os.path.join(work, "untrained.reef")
    subprocess.run([R, "new", proj], check=True, stdout=subprocess.DEVNULL)
    for foreign, want in ((img, "could not be loaded"), (sqlite, "is not a ReefSearch LibTorch plugin"),
                          (os.path.join(work, "absent.so"), "was not found")):
        if not foreign:
            continue
        env = dict(os.environ, REEF_TORCH_PLUGIN=foreign)
        p = subprocess.run([R, "describe", img, "--backend", "resnet18", "--out", os.path.join(work, "x.npy")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        if p.returncode != 1 or want not in p.stderr or os.path.exists(os.path.join(work, "x.npy")):
            bad.append(f"REEF_TORCH_PLUGIN={foreign}: exit {p.returncode}, {p.stderr.strip()[-300:]!r} (wanted '{want}')")
        # train says the same reason (not a generic "this build has none"), before any work.
        p = subprocess.run([R, "train", proj], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        if p.returncode != 1 or "training needs LibTorch: " not in p.stderr or want not in p.stderr:
            bad.append(f"train with REEF_TORCH_PLUGIN={foreign}: exit {p.returncode}, {p.stderr.strip()[-300:]!r} "
                       f"(wanted 'training needs LibTorch: ... {want}')")
    for b in bad:
        print(b)
    print(f"{len(bad)} problem(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
