#!/usr/bin/python3
"""A PyTorch prototype of the classic head's training, to measure candidate changes before building
them (core/train/README.md, "Candidates measured"). Not the product: `reefsearch train` is.

On the sets of bench_learning.py (the classic descriptors of `reefsearch describe`, its default
seed 1 for SUIM's points), a per-cell MLP 48 -> W0 -> ReLU -> W1 that starts as the identity as
core/train's head does (x and -x passed through, their biases 0, every other weight and bias the
default initialisation x 0.1) is trained on the training
side, split by import group (an image for the point sets, a patch for Sea-thru) 80/20, the best
epoch chosen by validation few-shot accuracy (5 shots, else 1); the test side is scored with the
paper's rule (bench_common.fewshot: 10 repeats, no query shares a group with an exemplar).

Variants (--variants, comma-separated):
  triplet      cosine triplet loss, margin 0.5, FaceNet semi-hard negatives in a class-balanced batch
               (8 per class), Adam 6e-4: what `train --mode weak` does;
  proto        a prototypical-network episode per step instead (5 support + 5 query per class,
               softmax over 10 x the cosine to the class means): the loss of the few-shot rule itself;
  rich         triplet on the classic values plus the 89 candidate values of
               tests/bench/embed/bench_descriptor_candidates.py (finer colour, multi-scale texture);
  wide         triplet with widths 512,256.

Usage: /usr/bin/python3 tests/bench/train/proto_head_variants.py [--build build] [--data ../shared/data]
           [--sets seathru,points,suim] [--variants triplet,proto,rich,wide] [--out DIR] [--seeds 0,1]
Prints the CPU and per set and variant: the test accuracy (1/5/10 shots) at the chosen epoch, and
the untrained, standardised-start and scikit-learn LDA references of the same run.
"""
import argparse
import os
import re
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "..", "embed"))
sys.path.insert(0, HERE)
from bench_common import cpu, fewshot  # noqa: E402
import bench_learning as bl  # noqa: E402


def rich_blocks(paths):
    import cv2
    import bench_descriptor_candidates as bdc
    out = []
    for p in paths:
        im = cv2.imread(p)
        if im.shape[:2] != (128, 128):
            im = cv2.resize(im, (128, 128), interpolation=cv2.INTER_LINEAR)
        b = bdc.extra_blocks(im)
        out.append(np.concatenate([b[k] for k in sorted(b)], 0))
    return np.stack(out).reshape(len(paths), -1)


def cells(X):  # N x (C*16) in describe's C x 4 x 4 order -> N x 16 x C
    return X.reshape(len(X), X.shape[1] // 16, 16).transpose(0, 2, 1)


def train_head(Str, ytr, gtr, vgroups, Ste, variant, seed, epochs=20, steps=60):
    import torch
    torch.set_num_threads(os.cpu_count() or 1)
    F = torch.nn.functional
    D = Str.shape[2]
    w0, w1 = (512, 256) if variant == "wide" else (2 * D + 32, max(64, D))
    torch.manual_seed(seed)
    l0, l1 = torch.nn.Linear(D, w0), torch.nn.Linear(w0, w1)
    with torch.no_grad():  # the identity start of core/train's head (triplet_net_torch.cpp)
        for t in (l0.weight, l0.bias, l1.weight, l1.bias):
            t *= 0.1
        for k in range(D):
            l0.weight[k, k], l0.weight[D + k, k] = 1.0, -1.0
            l1.weight[k, k], l1.weight[k, D + k] = 1.0, -1.0
        l0.bias[:2 * D] = 0
        l1.bias[:D] = 0

    def embed(x):
        return F.normalize(l1(torch.relu(l0(x))).reshape(len(x), -1), dim=1)

    groups = np.unique(gtr)
    rng = np.random.default_rng(seed)
    rng.shuffle(groups)
    val_groups = set(groups[: max(1, int(round(0.2 * len(groups))))])
    val = np.array([g in val_groups for g in gtr])
    fit = ~val
    Xf, yf = torch.tensor(Str[fit], dtype=torch.float32), ytr[fit]
    Xv = torch.tensor(Str[val], dtype=torch.float32)
    gval = vgroups[val]  # validation few-shot groups (the test side's kind)

    def score():
        with torch.no_grad():
            E = embed(Xv).numpy()
        for shots in (5, 1):
            try:
                v = fewshot(E, ytr[val], gval, shots)[0]
            except ValueError:  # no class with enough members and groups
                continue
            if not np.isnan(v):
                return v
        return 0.0

    params = list(l0.parameters()) + list(l1.parameters())
    opt = torch.optim.Adam(params, lr=6e-4)
    byc = [np.where(yf == c)[0] for c in np.unique(yf)]
    byc = [b for b in byc if len(b) >= 2]
    if len(byc) < 2:
        sys.exit("the training side needs two classes with two patches each")
    best = (score(), 0, [p.detach().clone() for p in params])
    for ep in range(1, epochs + 1):
        for _ in range(steps):
            if variant == "proto":
                idx = np.concatenate([rng.choice(b, 10, replace=len(b) < 10) for b in byc])
                e = embed(Xf[idx]).reshape(len(byc), 10, -1)
                P = F.normalize(e[:, :5].mean(1), dim=1)
                q = e[:, 5:].reshape(-1, e.shape[2])
                loss = F.cross_entropy(10 * q @ P.T, torch.arange(len(byc)).repeat_interleave(5))
            else:
                idx = np.concatenate([rng.choice(b, 8, replace=len(b) < 8) for b in byc])
                e = embed(Xf[idx])
                y = torch.tensor(yf[idx])
                Dm = 1 - e @ e.T
                same = y[:, None] == y[None]
                terms = []
                for i in range(len(y)):
                    pos = np.where(same[i].numpy())[0]
                    pos = pos[pos != i]
                    p = rng.choice(pos)
                    dn = Dm[i][~same[i]]
                    semi = dn[(dn > Dm[i, p]) & (dn < Dm[i, p] + 0.5)]
                    terms.append(torch.relu(Dm[i, p] - (semi.min() if len(semi) else dn.min()) + 0.5))
                loss = torch.stack(terms).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        s = score()
        if s > best[0]:
            best = (s, ep, [p.detach().clone() for p in params])
    with torch.no_grad():
        for p, b in zip(params, best[2]):
            p.copy_(b)
        return best[1], embed(torch.tensor(Ste, dtype=torch.float32)).numpy()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--sets", default="seathru,points,suim")
    ap.add_argument("--variants", default="triplet,proto,rich,wide")
    ap.add_argument("--out", default="")
    ap.add_argument("--seeds", default="0,1")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    data = os.path.abspath(a.data)
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    root = a.out or tempfile.mkdtemp(prefix="proto_head_")
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.preprocessing import StandardScaler
    for name in a.sets.split(","):
        tmp = os.path.join(root, name)
        os.makedirs(tmp, exist_ok=True)
        made = bl.make_set(name, data, tmp)
        if made is None:
            continue
        train_dir, test_dir, _, _, groups = made
        ptr, ytr, ctr = bl.list_folder(train_dir)
        pte, yte, cte = bl.list_folder(test_dir)
        yte = np.array([ctr.index(cte[k]) for k in yte])
        group = groups or (lambda p: p)
        # The training split by import group, as `reefsearch import` groups: a point's image (SUIM's
        # file names add the 160 px tile that its test side is grouped by), an ImageFolder patch itself.
        image = (lambda p: re.sub(r"_t\d+x\d+$", "", group(p))) if groups else group
        gtr = np.array([image(p) for p in ptr])
        gte = np.array([group(p) for p in pte])
        vtr = np.array([group(p) for p in ptr])
        Xtr, Xte = bl.describe(R, ptr, tmp), bl.describe(R, pte, tmp)
        rich = None
        shots = (1, 5, 10)

        def show(label, E):
            print(f"  {label:34s} " + "  ".join(f"{s}: {fewshot(E, yte, gte, s)[0]:.3f}" for s in shots), flush=True)

        print(f"\n## {name}: {len(ptr)} training patches ({len(set(gtr))} groups), {len(pte)} test patches")
        sc = StandardScaler().fit(Xtr)
        lda = LinearDiscriminantAnalysis(solver="eigen", shrinkage="auto").fit(sc.transform(Xtr), ytr)
        show("untrained (raw classic)", Xte)
        show("LDA reference", lda.transform(sc.transform(Xte)))
        for variant in a.variants.split(","):
            A, B = Xtr, Xte
            if variant == "rich":
                if rich is None:
                    rich = rich_blocks(ptr), rich_blocks(pte)
                A = np.concatenate([Xtr.reshape(len(Xtr), 48, 16), rich[0].reshape(len(Xtr), -1, 16)], 1).reshape(len(Xtr), -1)
                B = np.concatenate([Xte.reshape(len(Xte), 48, 16), rich[1].reshape(len(Xte), -1, 16)], 1).reshape(len(Xte), -1)
                sr = StandardScaler().fit(A)
                lr = LinearDiscriminantAnalysis(solver="eigen", shrinkage="auto").fit(sr.transform(A), ytr)
                show("LDA reference on the rich values", lr.transform(sr.transform(B)))
            Ctr, Cte = cells(A), cells(B)
            mu = Ctr.reshape(-1, Ctr.shape[2]).mean(0)
            sd = Ctr.reshape(-1, Ctr.shape[2]).std(0) + 1e-6
            Str, Ste = (Ctr - mu) / sd, (Cte - mu) / sd
            if variant == "triplet":
                show("standardised start (epoch 0)", Ste.reshape(len(Ste), -1))
            for seed in (int(s) for s in a.seeds.split(",")):
                epoch, E = train_head(Str, ytr, gtr, vtr, Ste, variant, seed)
                show(f"{variant}, seed {seed} (best epoch {epoch})", E)


if __name__ == "__main__":
    main()
