#!/usr/bin/python3
"""SIGKILL crash-safety harness: "hours of a person's merging must never be lost".

Builds nothing. Makes one project with the CLI (synth + new + track + embed + cluster), then runs
N trials on copies of it. Each trial starts one writer -- reef_edit_stream (random curation edits),
reef_gui_edit_stream (the merge workbench driven by QTest key clicks, offscreen; kind "gui")
or a CLI job (track of a second copy of the video, embed, cluster --clusters K) -- SIGKILLs it
after a random delay and checks that

  * the project opens (reefsearch info --json exits 0), PRAGMA integrity_check is "ok" and
    PRAGMA foreign_key_check is empty; every sequence is in exactly one cluster of each clustering;
  * edit and GUI streams: the last fully written log line's state is in the project (journal max id >= the
    logged one; with the same max id and done-count, the snapshot hash matches); otherwise the
    project is exactly the state of the one next step, which a fresh unkilled replay of the same
    seed gives (never half an edit);
  * track: the second source is complete (as many sequences and frames as a full run) or absent;
  * embed: the new embeddings are whole chunks (a multiple of 256) or all;
  * cluster: each clustering has members for every embedded sequence of its model, or is absent.
  * train (reefsearch train --mode clusters --trainable head): a finished run has its model, whose
    weights are whole; an unfinished run's checkpoint is whole (epoch > 0 has weights and optimizer
    state); no trained model without weights; and running the same command again (not killed)
    finishes, resuming the unfinished run: afterwards no run is left unfinished.

Usage: kill_harness.py (--build-dir BUILD | --reefsearch EXE --edit-stream EXE [--gui-stream EXE])
       [--trials N] [--seed S] [--max-delay SECONDS] [--kinds edit,gui,track,embed,cluster,train] [--keep]
Exit status 0 when every trial passed; the failures print the seed that reproduces them.
"""

import argparse
import json
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time

EMBED_CHUNK = 256  # EmbedOptions::commitEvery


def fnv1a(text):
    h = 1469598103934665603
    for b in text.encode("utf-8"):
        h ^= b
        h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h


def snapshot_text(con, clustering):
    """Same text as snapshotText() in edit_stream.cpp."""
    c = str(clustering)
    queries = [
        "SELECT id, name, coalesce(class_id, 0), reviewed, junk, label FROM clusters WHERE clustering_id = "
        + c + " ORDER BY id",
        "SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = " + c + " ORDER BY sequence_id",
        "SELECT id, name, color FROM classes ORDER BY id",
        "SELECT a, b, kind FROM cluster_links WHERE clustering_id = " + c + " ORDER BY a, b, kind",
    ]
    out = []
    for sql in queries:
        for row in con.execute(sql):
            out.append(",".join("" if v is None else str(v) for v in row) + "\n")
        out.append("--\n")
    return "".join(out)


def project_state(path):
    """(journal max id, done count, snapshot hash) of the current clustering."""
    con = sqlite3.connect("file:" + path + "?mode=ro", uri=True)
    try:
        clustering = con.execute("SELECT id FROM clusterings WHERE is_current = 1 ORDER BY id DESC LIMIT 1").fetchone()[0]
        max_id = con.execute("SELECT coalesce(max(id), 0) FROM journal").fetchone()[0]
        done = con.execute("SELECT count(*) FROM journal WHERE undone = 0").fetchone()[0]
        return (max_id, done, fnv1a(snapshot_text(con, clustering)))
    finally:
        con.close()


def read_log(path):
    """Fully written lines (ending in a newline) as (step, max_id, done, hash)."""
    try:
        with open(path, "rb") as f:
            data = f.read().decode("ascii", "replace")
    except FileNotFoundError:
        return []
    lines = data.split("\n")[:-1]  # the part after the last newline is not a full line
    out = []
    for line in lines:
        step, max_id, done, h = line.split()
        out.append((int(step), int(max_id), int(done), h))
    return out


def run(cmd, **kw):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(cmd), r.returncode, r.stderr[-2000:]))
    return r.stdout


def copy_project(src, dst):
    for suffix in ("", "-wal", "-shm"):
        if os.path.exists(src + suffix):
            shutil.copyfile(src + suffix, dst + suffix)


class Harness:
    def __init__(self, args, work):
        self.a = args
        self.work = work
        self.exe = args.reefsearch
        self.streams = {"edit": args.edit_stream, "gui": args.gui_stream}

    def setup(self):
        w = self.work
        run([self.exe, "synth", w + "/synth", "--frames", "60", "--size", "320x240"])
        os.makedirs(w + "/second", exist_ok=True)
        shutil.copyfile(w + "/synth/reef.avi", w + "/second/reef.avi")  # the track job's new source
        self.base = w + "/base.reef"
        run([self.exe, "new", self.base])
        run([self.exe, "track", self.base, w + "/synth/reef.avi"])
        run([self.exe, "embed", self.base])
        run([self.exe, "cluster", self.base, "--clusters", "20"])
        # What a full track of the second copy gives: the reference for "complete".
        ref = w + "/ref_track.reef"
        copy_project(self.base, ref)
        run([self.exe, "track", ref, w + "/second/reef.avi"])
        con = sqlite3.connect(ref)
        sid = con.execute("SELECT id FROM sources WHERE path LIKE '%second/reef.avi'").fetchone()[0]
        self.full_track = con.execute(
            "SELECT count(*), (SELECT count(*) FROM patches p JOIN sequences s ON s.id = p.sequence_id WHERE s.source_id = ?), "
            "(SELECT frames_read FROM sources WHERE id = ?) FROM sequences WHERE source_id = ?", (sid, sid, sid)).fetchone()
        con.close()
        # The embed job needs sequences without embeddings: the project plus the second source.
        self.embed_base = ref
        con = sqlite3.connect(self.base)
        self.base_embeddings = con.execute("SELECT count(*) FROM embeddings").fetchone()[0]
        self.base_clusterings = con.execute("SELECT coalesce(max(id), 0) FROM clusterings").fetchone()[0]
        con.close()
        self.train_ok = True
        if "train" in self.a.kinds.split(","):
            probe = w + "/probe_train.reef"
            copy_project(self.base, probe)
            r = subprocess.run(self.train_cmd(probe, 1), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if r.returncode != 0 and "LibTorch" in r.stderr:
                self.train_ok = False
                print("setup: this build cannot train (%s); the train trials are left out" % r.stderr.strip()[-200:])
            elif r.returncode != 0:
                raise SystemExit("setup: reefsearch train failed on the base project: " + r.stderr[-500:])
        print("setup: base project %d sequences; a full track of the second source gives %d sequences, "
              "%d patches, %d frames" % (self.base_embeddings, *self.full_track))

    # --- one trial -----------------------------------------------------------------------------
    def trial(self, i, kind, seed):
        rng = random.Random(seed)
        d = tempfile.mkdtemp(prefix="t%03d_" % i, dir=self.work)
        proj = d + "/p.reef"
        copy_project(self.embed_base if kind == "embed" else self.base, proj)
        log = d + "/edits.log"
        if kind in ("edit", "gui"):
            cmd = [self.streams[kind], proj, log, str(seed), "1000000"]
        elif kind == "track":
            cmd = [self.exe, "track", proj, self.work + "/second/reef.avi"]
        elif kind == "embed":
            cmd = [self.exe, "embed", proj]
        elif kind == "train":
            cmd = self.train_cmd(proj, seed)
        else:
            cmd = [self.exe, "cluster", proj, "--clusters", str(rng.randint(5, 60))]
        delay = rng.uniform(0, self.a.max_delay)
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            p.wait(timeout=delay)
            killed = False
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            p.wait()
            killed = True
        stderr = p.stderr.read().decode("utf-8", "replace")
        p.stderr.close()
        problems = []
        if not killed and p.returncode != 0:
            problems.append("exited %d before the kill: %s" % (p.returncode, stderr[-500:]))
        problems += self.check(kind, proj, log, seed, d)
        if not problems and not self.a.keep:
            shutil.rmtree(d, ignore_errors=True)
        return killed, delay, problems, d

    def train_cmd(self, proj, seed):
        return [self.exe, "train", proj, "--mode", "clusters", "--trainable", "head", "--epochs", "4",
                "--triplets-per-epoch", "240", "--threads", "1", "--seed", str(seed % 1000)]

    def check_train(self, con, proj, seed):
        problems = []
        for (rid, state, epoch, w, opt, model) in con.execute(
                "SELECT id, state, epoch, length(weights), length(optimizer), model_id FROM train_runs"):
            if state == "done" and (model is None or not con.execute(
                    "SELECT length(weights) > 0 FROM models WHERE id = ?", (model,)).fetchone()):
                problems.append("train: run %d is done without its model" % rid)
            if state == "unfinished" and epoch > 0 and not (w and opt):
                problems.append("train: run %d is at epoch %d without weights or optimizer state" % (rid, epoch))
        # Trained: the run in its params (a head trained on imported labels alone has no parent row).
        bad = con.execute("SELECT count(*) FROM models WHERE json_extract(params, '$.training') IS NOT NULL AND "
                          "(weights IS NULL OR length(weights) = 0)").fetchone()[0]
        if bad:
            problems.append("train: %d trained models without weights" % bad)
        return problems

    def check_train_resumes(self, proj, seed):
        r = subprocess.run(self.train_cmd(proj, seed), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            return ["train: running the command again after the kill failed: " + r.stderr.strip()[-400:]]
        con = sqlite3.connect(proj)
        try:
            left = con.execute("SELECT count(*) FROM train_runs WHERE state = 'unfinished'").fetchone()[0]
            done = con.execute("SELECT count(*) FROM train_runs WHERE state = 'done'").fetchone()[0]
        finally:
            con.close()
        if left or done < 1:
            return ["train: after the second run %d runs are unfinished and %d done" % (left, done)]
        return []

    def check(self, kind, proj, log, seed, d):
        problems = []
        info = subprocess.run([self.exe, "info", proj, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if info.returncode != 0:
            return ["reefsearch info failed: " + info.stderr.strip()]
        con = sqlite3.connect(proj)
        try:
            ic = [r[0] for r in con.execute("PRAGMA integrity_check")]
            if ic != ["ok"]:
                problems.append("integrity_check: %s" % ic[:5])
            fk = con.execute("PRAGMA foreign_key_check").fetchall()
            if fk:
                problems.append("foreign_key_check: %s" % fk[:5])
            nseq = con.execute("SELECT count(*) FROM sequences").fetchone()[0]
            for (cid, model) in con.execute("SELECT id, model_id FROM clusterings").fetchall():
                embedded = con.execute("SELECT count(*) FROM embeddings WHERE model_id = ?", (model,)).fetchone()[0]
                members, distinct = con.execute(
                    "SELECT count(*), count(DISTINCT sequence_id) FROM cluster_members WHERE clustering_id = ?", (cid,)).fetchone()
                unembedded = con.execute(
                    "SELECT count(*) FROM cluster_members m WHERE m.clustering_id = ? AND NOT EXISTS "
                    "(SELECT 1 FROM embeddings e WHERE e.sequence_id = m.sequence_id AND e.model_id = ?)",
                    (cid, model)).fetchone()[0]
                # The clustering a cluster job makes (any above the base's) covers every embedded
                # sequence; earlier ones cover what was embedded when they were made.
                complete = members == embedded if cid > self.base_clusterings else members == self.base_embeddings
                if members != distinct or unembedded or not complete:
                    problems.append("clustering %d: %d members (%d distinct, %d without an embedding) for %d embedded "
                                    "sequences" % (cid, members, distinct, unembedded, embedded))
                bad = con.execute("SELECT count(*) FROM cluster_members m JOIN clusters c ON c.id = m.cluster_id "
                                  "WHERE c.clustering_id != m.clustering_id", ()).fetchone()[0]
                empty = con.execute("SELECT count(*) FROM clusters c WHERE c.clustering_id = ? AND NOT EXISTS "
                                    "(SELECT 1 FROM cluster_members m WHERE m.cluster_id = c.id)", (cid,)).fetchone()[0]
                if bad or empty:
                    problems.append("clustering %d: %d members in another clustering's cluster, %d empty clusters"
                                    % (cid, bad, empty))
            if kind == "track":
                row = con.execute("SELECT id, frames_read FROM sources WHERE path LIKE '%second/reef.avi'").fetchone()
                if row:
                    seqs = con.execute("SELECT count(*) FROM sequences WHERE source_id = ?", (row[0],)).fetchone()[0]
                    patches = con.execute("SELECT count(*) FROM patches p JOIN sequences s ON s.id = p.sequence_id "
                                          "WHERE s.source_id = ?", (row[0],)).fetchone()[0]
                    if (seqs, patches, row[1]) != tuple(self.full_track):
                        problems.append("track: source present but partial: %d sequences, %d patches, %d frames (full: %s)"
                                        % (seqs, patches, row[1], self.full_track))
            elif kind == "embed":
                count = con.execute("SELECT count(*) FROM embeddings").fetchone()[0]
                new = count - self.base_embeddings
                if new != nseq - self.base_embeddings and new % EMBED_CHUNK != 0:
                    problems.append("embed: %d new embeddings: neither whole chunks of %d nor all %d"
                                    % (new, EMBED_CHUNK, nseq - self.base_embeddings))
                bad = con.execute("SELECT count(*) FROM embeddings WHERE length(data) != rows * cols * 4").fetchone()[0]
                if bad:
                    problems.append("embed: %d embeddings with a blob of the wrong size" % bad)
            elif kind == "train":
                problems += self.check_train(con, proj, seed)
        finally:
            con.close()
        if kind == "train" and not problems:
            problems += self.check_train_resumes(proj, seed)
        if kind in ("edit", "gui") and not problems:
            problems += self.check_edits(self.streams[kind], proj, log, seed, d)
        return problems

    def check_edits(self, stream, proj, log, seed, d):
        lines = read_log(log)
        if not lines:
            return []  # killed before the first line: nothing was promised
        step, max_id, done, h = lines[-1]
        now = project_state(proj)
        if now[0] < max_id:
            return ["edit: journal max id %d < logged %d at step %d (an edit that returned is lost)" % (now[0], max_id, step)]
        if now == (max_id, done, h):
            return []
        # Not the logged state: it must be exactly the state after the next step (which committed
        # before the kill, ahead of its log line). Replay the same seed on a fresh copy to know it.
        ref = d + "/replay.reef"
        copy_project(self.base, ref)
        replay_log = d + "/replay.log"
        r = subprocess.run([stream, ref, replay_log, str(seed), str(step + 1)], stderr=subprocess.PIPE, text=True)
        replay = read_log(replay_log)
        n = len(lines)  # lines are positional: the replay's line n is the call after the last logged one
        if r.returncode != 0 or len(replay) < n + 1:
            return ["edit: the replay of seed %d failed: %s" % (seed, r.stderr[-500:])]
        if replay[n - 1] != lines[-1]:
            return ["edit: the replay disagrees with the log at step %d (not deterministic?)" % step]
        if now != replay[n][1:]:
            return ["edit: the project (max id %d, done %d, hash %s) is neither the logged state at step %d %s nor the "
                    "next one %s (half an edit, or an edit lost)" % (now + (step, (max_id, done, h), replay[n][1:]))]
        self.ahead += 1
        return []


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", help="the build folder (finds app/reefsearch and tests/reliability/reef_edit_stream)")
    ap.add_argument("--reefsearch")
    ap.add_argument("--edit-stream")
    ap.add_argument("--gui-stream", help="reef_gui_edit_stream (adds the kind 'gui' to the default kinds)")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=None, help="seeds the whole run (default: time)")
    ap.add_argument("--max-delay", type=float, default=3.0, help="kill after a uniform 0..D seconds")
    ap.add_argument("--kinds", default=None, help="default edit,gui,track,embed,cluster,train (gui when a GUI stream is known)")
    ap.add_argument("--keep", action="store_true", help="keep the work folder")
    a = ap.parse_args()
    if a.build_dir:
        a.reefsearch = a.reefsearch or os.path.join(a.build_dir, "app", "reefsearch")
        a.edit_stream = a.edit_stream or os.path.join(a.build_dir, "tests", "reliability", "reef_edit_stream")
        gui = os.path.join(a.build_dir, "tests", "reliability", "reef_gui_edit_stream")
        if not a.gui_stream and os.access(gui, os.X_OK):
            a.gui_stream = gui
    if a.kinds is None:
        a.kinds = "edit,gui,track,embed,cluster,train" if a.gui_stream else "edit,track,embed,cluster,train"
    if "gui" in a.kinds.split(",") and not a.gui_stream:
        ap.error("--kinds gui needs --gui-stream (or a build dir with reef_gui_edit_stream)")
    if not a.reefsearch or not a.edit_stream:
        ap.error("give --build-dir or both --reefsearch and --edit-stream")
    for exe in [a.reefsearch, a.edit_stream] + ([a.gui_stream] if a.gui_stream else []):
        if not os.access(exe, os.X_OK):
            ap.error("%s: not an executable (build it first)" % exe)
    run_seed = a.seed if a.seed is not None else int(time.time())
    rng = random.Random(run_seed)
    kinds = a.kinds.split(",")
    work = tempfile.mkdtemp(prefix="reef_kill_")
    h = Harness(a, work)
    h.ahead = 0
    t0 = time.time()
    stats = {k: {"trials": 0, "killed": 0, "finished": 0, "failures": 0} for k in kinds}
    failures = []
    try:
        h.setup()
        if not h.train_ok:
            kinds = [k for k in kinds if k != "train"]
        for i in range(a.trials):
            kind = kinds[i % len(kinds)] if i < len(kinds) else rng.choice(kinds)
            seed = rng.randrange(1, 2**31)
            killed, delay, problems, d = h.trial(i, kind, seed)
            s = stats[kind]
            s["trials"] += 1
            s["killed" if killed else "finished"] += 1
            if problems:
                s["failures"] += 1
                failures.append((i, kind, seed, delay, problems, d))
                print("FAIL trial %d %s seed %d delay %.2f s (%s): %s" % (i, kind, seed, delay, d, "; ".join(problems)))
    finally:
        if not a.keep and not failures:
            shutil.rmtree(work, ignore_errors=True)
    print("run seed %d, %d trials in %.0f s (kill after 0..%.1f s)" % (run_seed, a.trials, time.time() - t0, a.max_delay))
    print("%-8s %7s %7s %9s %9s" % ("kind", "trials", "killed", "finished", "failures"))
    for k in kinds:
        s = stats[k]
        print("%-8s %7d %7d %9d %9d" % (k, s["trials"], s["killed"], s["finished"], s["failures"]))
    print("edit streams killed between an edit's commit and its log line (project one step ahead, verified by replay): %d" % h.ahead)
    if failures:
        print("FAILED: %d trials; work folder kept: %s" % (len(failures), work))
        for i, kind, seed, delay, problems, d in failures:
            print("  trial %d kind %s seed %d delay %.2f: %s" % (i, kind, seed, delay, problems[0]))
        return 1
    print("all trials passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
