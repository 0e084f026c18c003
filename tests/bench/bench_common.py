"""Shared helpers of the Python benchmarks (tests/bench/*/*.py): the CPU line every figure carries,
running the CLI, removing a project file, and the paper's few-shot rule with eval classify's
exclusions."""
import json
import os
import subprocess
import sys

import numpy as np


def cpu():
    """(model name, the avx/amx/fma flags, core count) from /proc/cpuinfo."""
    model, flags = "", []
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
            if line.startswith("flags"):
                flags = line.split(":", 1)[1].split()
                break
    except OSError:
        pass
    return model, " ".join(f for f in flags if f.startswith(("avx", "amx", "fma"))), os.cpu_count()


def run(cmd, env=None):
    """stdout of a command; exits the benchmark with its stderr when it fails."""
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-3000:]}")
    return p.stdout


def run_json(cmd, env=None):
    """The JSON object a `--json` command prints (text around it ignored)."""
    t = run(cmd, env)
    return json.loads(t[t.index("{"):t.rindex("}") + 1])


def remove_project(path):
    """A project file and its WAL/SHM companions, where they exist."""
    for suffix in ("", "-wal", "-shm"):
        if os.path.exists(path + suffix):
            os.remove(path + suffix)


def fewshot(E, y, groups, shots, repeats=10, seed=0):
    """The paper's rule: mean cosine to `shots` random exemplars per class; queries never share a
    group with an exemplar; classes with too few members or one group are left out. (mean, std)."""
    accs = fewshot_runs(E, y, groups, shots, repeats, seed)
    return float(np.mean(accs)), float(np.std(accs))


def fewshot_runs(E, y, groups, shots, repeats=10, seed=0):
    """fewshot's accuracy of every repeat. The draws depend only on (y, groups, shots, repeats,
    seed), not on E: two descriptors scored with the same arguments meet the same exemplars and
    queries, so their per-repeat differences are paired."""
    n = np.linalg.norm(E, axis=1, keepdims=True)
    n[n == 0] = 1
    E = E / n
    rng = np.random.default_rng(seed)
    accs = []
    for _ in range(repeats):
        kept, ex = [], []
        for c in np.unique(y):
            idx = np.where(y == c)[0]
            if len(idx) < shots + 1 or len(np.unique(groups[idx])) < 2:
                continue
            kept.append(c)
            ex.append(rng.choice(idx, shots, replace=False))
        exg = set(groups[np.concatenate(ex)])
        q = np.isin(y, kept) & ~np.isin(groups, list(exg))
        P = np.stack([E[s].mean(0) for s in ex])
        pred = np.array(kept)[np.argmax(E[q] @ P.T, 1)]
        accs.append((pred == y[q]).mean())
    return np.array(accs)


def timed(cmd):
    """Runs cmd under /usr/bin/time -v; returns (the JSON object its stdout ends with, peak RSS MB, wall s)."""
    import re
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-800:]}")
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1)) / 1024.0
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)", p.stderr)
    wall = (int(m.group(1) or 0) * 3600 + int(m.group(2)) * 60 + float(m.group(3))) if m else float("nan")
    out = p.stdout.strip()
    if "{" in out and out.rstrip().endswith("}"):
        start = out.rfind("\n{") + 1 if out.rfind("\n{") >= 0 else out.index("{")
        return json.loads(out[start:]), rss, wall
    return {}, rss, wall


def exemplar_project(reefsearch, proj, video, count, frame_of, scale=1.0, search="crab"):
    """A new project `proj` with `count` exemplar boxes cut from `video` into `search`: box k at
    ((200 + 150 k), (300 + 40 (k mod 5))) x scale, side 128 x scale (at least 64), on frame_of(k)
    (the boxes of the Brackish benchmarks)."""
    remove_project(proj)
    subprocess.run([reefsearch, "new", proj], check=True, stdout=subprocess.DEVNULL)
    for k in range(count):
        x, y = int((200 + 150 * k) * scale), int((300 + 40 * (k % 5)) * scale)
        side = max(64, int(128 * scale))
        subprocess.run([reefsearch, "exemplar", "add", proj, "--search", search, "--file", video, "--frame",
                        str(frame_of(k)), "--box", f"{x},{y},{side},{side}"], check=True, stdout=subprocess.DEVNULL)
