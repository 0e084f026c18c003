#!/usr/bin/python3
"""The .debs (packaging/CMakeLists.txt): reefsearch without LibTorch works, reefsearch-torch adds it.

usage: check_package.py BUILD_DIR

Runs CPack into a temporary folder, then checks: the main package holds the CLI, its engine, the
studio and no LibTorch, and does not depend on libtorch; the torch package holds only the plugin
and depends on the main one and on libtorch. Extracted (dpkg-deb -x) into a fresh root, the main
package's programs run from there: new, info, synth, track, embed (classic); resnet18 is refused
with a message naming the reefsearch-torch package; with the torch package extracted on top,
resnet18 describes (a build without the LibTorch plugin checks the main package only). Exit 1 with
one line per problem; 77 (skipped) without cpack or dpkg-deb.
"""
import os
import shutil
import subprocess
import sys
import tempfile


def main():
    build = os.path.abspath(sys.argv[1])
    if not shutil.which("cpack") or not shutil.which("dpkg-deb"):
        print("cpack or dpkg-deb missing: skipped")
        return 77
    work = tempfile.mkdtemp(prefix="check_package_")
    out = os.path.join(work, "debs")
    p = subprocess.run(["cpack", "-G", "DEB", "-B", out], cwd=build, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    if p.returncode != 0:
        print("cpack failed:\n" + p.stdout[-3000:])
        return 1
    debs = {f.split("_")[0]: os.path.join(out, f) for f in os.listdir(out) if f.endswith(".deb")}
    bad = []
    if "reefsearch" not in debs:
        print(f"no reefsearch package among {sorted(debs)}")
        return 1

    def contents(deb):
        t = subprocess.run(["dpkg-deb", "-c", deb], stdout=subprocess.PIPE, text=True, check=True).stdout
        return {l.split()[-1].lstrip(".") for l in t.splitlines() if not l.endswith("/")}

    def depends(deb):
        return subprocess.run(["dpkg-deb", "-f", deb, "Depends"], stdout=subprocess.PIPE, text=True).stdout

    main_files = contents(debs["reefsearch"])
    for want in ("/usr/bin/reefsearch", "/usr/bin/reefsearch-studio", "/usr/lib/reefsearch/reefsearch-engine",
                 "/usr/share/reefsearch/survey/track_shards.sh", "/usr/share/reefsearch/survey/make_shard.sh",
                 "/usr/share/reefsearch/survey/slurm_submit.sh"):
        if want not in main_files:
            bad.append(f"reefsearch package lacks {want}")
    if any("torch" in f for f in main_files):
        bad.append("reefsearch package holds a LibTorch file")
    if "torch" in depends(debs["reefsearch"]):
        bad.append(f"reefsearch package depends on LibTorch: {depends(debs['reefsearch'])}")

    root = os.path.join(work, "root")
    subprocess.run(["dpkg-deb", "-x", debs["reefsearch"], root], check=True)
    R = os.path.join(root, "usr", "bin", "reefsearch")
    proj = os.path.join(work, "p.reef")
    video = os.path.join(work, "v")
    img = os.path.join(work, "i.png")
    import cv2
    import numpy as np
    cv2.imwrite(img, (np.random.default_rng(2).random((64, 64, 3)) * 255).astype(np.uint8))
    for name, cmd in (("new", [R, "new", proj]), ("info", [R, "info", proj]),
                      ("synth", [R, "synth", video, "--frames", "10", "--size", "320x240"]),
                      ("track", [R, "track", proj, os.path.join(video, "reef.avi")]),
                      ("embed", [R, "embed", proj, "--backend", "classic"])):
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            bad.append(f"packaged {name}: exit {r.returncode}: {r.stderr.strip()[-300:]}")
    r = subprocess.run([R, "describe", img, "--backend", "resnet18", "--out", os.path.join(work, "d.npy")],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 1 or "reefsearch-torch" not in r.stderr:
        bad.append(f"packaged resnet18 without the torch package: exit {r.returncode}, {r.stderr.strip()[-300:]!r}")
    code = 0
    if "reefsearch-torch" in debs:
        torch_files = contents(debs["reefsearch-torch"])
        if torch_files != {"/usr/lib/reefsearch/libreefsearch-torch.so"}:
            bad.append(f"reefsearch-torch holds {sorted(torch_files)}")
        dep = depends(debs["reefsearch-torch"])
        if "reefsearch (=" not in dep or "libtorch" not in dep:
            bad.append(f"reefsearch-torch depends on: {dep.strip()}")
        subprocess.run(["dpkg-deb", "-x", debs["reefsearch-torch"], root], check=True)
        r = subprocess.run([R, "describe", img, "--backend", "resnet18", "--out", os.path.join(work, "d.npy")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0 or not os.path.exists(os.path.join(work, "d.npy")):
            bad.append(f"packaged resnet18 with the torch package: exit {r.returncode}, {r.stderr.strip()[-300:]!r}")
    else:
        print("this build has no LibTorch plugin: the torch package was not checked")
    shutil.rmtree(work, ignore_errors=True)
    for b in bad:
        print(b)
    print(f"{len(bad)} problem(s)")
    return 1 if bad else code


if __name__ == "__main__":
    sys.exit(main())
