#!/usr/bin/env python3
"""The survey recipes of docs/survey.md, run for real: shards tracked and embedded in parallel, then
combined and clustered.

    survey_test.py BUILD_DIR [--sources S...] [--slurm] [--runs sequential,parallel,slurm] [--json OUT]

Without --sources two small synthetic reefs are written (reefsearch synth). Each run makes its
own shards and combined project from the same sources:
  sequential  make_shard.sh for each source, one after the other, then combine_shards.sh
  parallel    track_shards.sh (GNU parallel, -j = cores)
  slurm       slurm_submit.sh --wait on a single-node SLURM (munge + slurmctld + slurmd) that this
              script starts as root in a temporary folder and stops afterwards
Checked for every run: the combined project holds exactly the sum of its shards' sources, tracked
frames, sequences and patches, one embedding per sequence (nothing re-embedded: the shards' model is
recognised) and a clustering; and every run gives the same counts. Wall times are printed (and
written with --json) with the ratio to the sequential run of the same invocation.

Exit 0 when every requested run passed, 1 on a failed check, 77 (ctest's skip) when GNU parallel is
missing, or, for --slurm, when SLURM or munge is missing, this is not root, or the daemons do not
come up.
"""
import json
import os
import pathlib
import shutil
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time

SKIP = 77
HERE = pathlib.Path(__file__).resolve().parent
SURVEY = HERE.parent.parent / "packaging" / "survey"


def counts(path):
    db = sqlite3.connect(str(path))
    q = lambda sql: db.execute(sql).fetchone()[0] or 0
    c = {
        "sources": q("SELECT COUNT(*) FROM sources"),
        "frames": q("SELECT SUM(frames_sampled) FROM sources"),
        "sequences": q("SELECT COUNT(*) FROM sequences"),
        "patches": q("SELECT COUNT(*) FROM patches"),
        "embeddings": q("SELECT COUNT(*) FROM embeddings"),
        "models": q("SELECT COUNT(*) FROM models"),
        "clusterings": q("SELECT COUNT(*) FROM clusterings"),
    }
    db.close()
    return c


def check_run(name, out, shards, failures):
    total = counts(out)
    parts = [counts(s) for s in shards]
    for k in ("sources", "frames", "sequences", "patches"):
        want = sum(p[k] for p in parts)
        if total[k] != want:
            failures.append("%s: %s %d, the shards hold %d" % (name, k, total[k], want))
    if total["embeddings"] != total["sequences"]:
        failures.append("%s: %d embeddings for %d sequences" % (name, total["embeddings"], total["sequences"]))
    if total["models"] != 1:
        failures.append("%s: %d models, the shards' classic model should be one" % (name, total["models"]))
    if total["clusterings"] != 1:
        failures.append("%s: no clustering" % name)
    return total


class Slurm:
    """A single-node SLURM in a temporary folder (root only)."""

    def __init__(self, work):
        self.work = work
        self.procs = []
        self.conf = work / "slurm.conf"

    def start(self):
        host = socket.gethostname().split(".")[0]
        for d in ("state", "spool"):
            (self.work / d).mkdir(parents=True, exist_ok=True)
        self.conf.write_text("\n".join([
            "ClusterName=reefsurvey", "SlurmctldHost=%s" % host, "SlurmUser=root", "SlurmdUser=root",
            "AuthType=auth/munge", "StateSaveLocation=%s/state" % self.work, "SlurmdSpoolDir=%s/spool" % self.work,
            "SlurmctldPidFile=%s/slurmctld.pid" % self.work, "SlurmdPidFile=%s/slurmd.pid" % self.work,
            "SlurmctldLogFile=%s/slurmctld.log" % self.work, "SlurmdLogFile=%s/slurmd.log" % self.work,
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none", "SchedulerType=sched/backfill",
            "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core", "ReturnToService=2", "MpiDefault=none",
            "JobAcctGatherType=jobacct_gather/none", "AccountingStorageType=accounting_storage/none",
            "SlurmctldPort=26817", "SlurmdPort=26818",
            "NodeName=%s CPUs=%d RealMemory=2000 State=UNKNOWN" % (host, os.cpu_count() or 1),
            "PartitionName=survey Nodes=%s Default=YES MaxTime=INFINITE State=UP" % host, ""]))
        self.env = dict(os.environ, SLURM_CONF=str(self.conf))
        # munge: its own key and socket folder unless a munged already answers.
        if subprocess.run(["munge", "-n"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode != 0:
            for d in ("/run/munge", "/var/lib/munge", "/var/log/munge"):
                os.makedirs(d, exist_ok=True)
            if not pathlib.Path("/etc/munge/munge.key").exists():
                subprocess.run(["mungekey", "--create"], check=False)
            subprocess.run(["chown", "-R", "munge:munge", "/run/munge", "/var/lib/munge", "/var/log/munge", "/etc/munge"],
                           check=False)
            subprocess.run(["runuser", "-u", "munge", "--", "munged"], check=False)
            time.sleep(1.0)
        if subprocess.run(["munge", "-n"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode != 0:
            return "munged does not answer"
        for daemon in ("slurmctld", "slurmd"):
            r = subprocess.run([daemon, "-f", str(self.conf)], env=self.env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
            if r.returncode != 0:
                return "%s did not start: %s" % (daemon, r.stdout.strip()[-300:])
            time.sleep(1.0)
        end = time.time() + 30
        while time.time() < end:
            r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=self.env, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
            if r.returncode == 0 and "idle" in r.stdout:
                return None
            time.sleep(1.0)
        return "the node did not become idle in 30 s"

    def stop(self):
        for pid in ("slurmd.pid", "slurmctld.pid"):
            p = self.work / pid
            if p.exists():
                try:
                    os.kill(int(p.read_text().strip()), 15)
                except (OSError, ValueError):
                    pass
        time.sleep(1.0)


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        print(__doc__)
        return 2
    build = pathlib.Path(args[0]).resolve()
    sources, runs, out_json = [], None, None
    i = 1
    while i < len(args):
        if args[i] == "--sources":
            i += 1
            while i < len(args) and not args[i].startswith("--"):
                sources.append(str(pathlib.Path(args[i]).resolve()))
                i += 1
            continue
        if args[i] == "--slurm":
            runs = (runs or ["sequential", "parallel"]) + ["slurm"]
        elif args[i] == "--runs":
            runs = args[i + 1].split(",")
            i += 1
        elif args[i] == "--json":
            out_json = args[i + 1]
            i += 1
        i += 1
    runs = runs or ["sequential", "parallel"]
    if shutil.which("parallel") is None and "parallel" in runs:
        print("survey_test: skipped, GNU parallel is not installed")
        return SKIP
    if "slurm" in runs:
        missing = [t for t in ("slurmctld", "slurmd", "sbatch", "munged", "munge") if shutil.which(t) is None]
        if missing or os.geteuid() != 0:
            print("survey_test: skipped, %s" % ("missing " + ", ".join(missing) if missing else "SLURM's daemons need root"))
            return SKIP
    work = pathlib.Path(tempfile.mkdtemp(prefix="reef-survey-"))
    env = dict(os.environ, PATH="%s:%s" % (build / "app", os.environ.get("PATH", "")), CLUSTER_ARGS="--clusters 20")
    slurm = None
    failures, report = [], {"cpu": cpu_model(), "runs": {}}
    try:
        if not sources:
            for seed in (1, 2):
                d = work / ("reef%d" % seed)
                subprocess.run([str(build / "app" / "reefsearch"), "synth", str(d), "--seed", str(seed), "--frames", "40",
                                "--size", "320x240"], env=env, check=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
                video = work / ("reef%d.avi" % seed)
                (d / "reef.avi").rename(video)
                sources.append(str(video))
        report["sources"] = sources
        if "slurm" in runs:
            slurm = Slurm(work / "slurm-daemons")
            why = slurm.start()
            if why:
                print("survey_test: skipped, the single-node SLURM did not come up: " + why)
                return SKIP
            env["SLURM_CONF"] = str(slurm.conf)
        totals = {}
        for run in runs:
            d = work / run
            d.mkdir()
            out, shard_dir = d / "survey.reef", d / "shards"
            shards = [shard_dir / (pathlib.Path(s).stem + ".reef") for s in sources]
            t0 = time.time()
            if run == "sequential":
                for s in sources:
                    subprocess.run([str(SURVEY / "make_shard.sh"), s, str(shard_dir)], env=env, check=True,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                subprocess.run([str(SURVEY / "combine_shards.sh"), str(out)] + [str(s) for s in shards], env=env,
                               check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            elif run == "parallel":
                subprocess.run([str(SURVEY / "track_shards.sh"), str(out), str(shard_dir)] + sources +
                               ["--", "-j", str(os.cpu_count() or 1)], env=env, check=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
            else:
                listing = d / "sources.txt"
                listing.write_text("\n".join(sources) + "\n")
                r = subprocess.run([str(SURVEY / "slurm_submit.sh"), str(out), str(shard_dir), str(listing), "--wait"],
                                   env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=1200)
                if r.returncode != 0:
                    logs = "".join(p.read_text(errors="replace")[-400:] for p in shard_dir.glob("slurm-*.out"))
                    failures.append("slurm: slurm_submit.sh failed (%d): %s %s" % (r.returncode, r.stdout[-400:], logs))
                    continue
            seconds = time.time() - t0
            totals[run] = check_run(run, out, shards, failures)
            report["runs"][run] = {"seconds": round(seconds, 2), "counts": totals[run]}
            print("%-10s %6.1f s  %s" % (run, seconds, totals[run]))
        base = report["runs"].get("sequential", {}).get("seconds")
        for run, r in report["runs"].items():
            if base:
                r["ratio_to_sequential"] = round(r["seconds"] / base, 3)
        keys = ("sources", "frames", "sequences", "patches")
        seen = {tuple(t[k] for k in keys) for t in totals.values()}
        if len(seen) > 1:
            failures.append("the runs disagree: %s" % totals)
        if out_json:
            pathlib.Path(out_json).write_text(json.dumps(report, indent=2) + "\n")
        for f in failures:
            print("FAIL: " + f)
        print("survey_test: %s (%s)" % ("failed" if failures else "passed", report["cpu"]))
        return 1 if failures else 0
    finally:
        if slurm:
            slurm.stop()
        shutil.rmtree(work, ignore_errors=True)


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return "%s, %d cores" % (line.split(":", 1)[1].strip(), os.cpu_count() or 1)
    except OSError:
        pass
    return "unknown CPU"


if __name__ == "__main__":
    sys.exit(main())
