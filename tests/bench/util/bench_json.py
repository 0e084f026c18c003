#!/usr/bin/python3
"""JSON parse and dump: ReefSearch's core/util/json (bench_json) against Python's json (its C
accelerator) in the same run, best of --repeat, on a generated document shaped like the project's
records and --json reports (objects of ints, doubles, strings, nested boxes), about --mb megabytes.

    /usr/bin/python3 tests/bench/util/bench_json.py --build build [--mb 16] [--repeat 5]
"""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu  # noqa: E402


def document(mb):
    rng = random.Random(7)
    rows = []
    size = 0
    while size < mb << 20:
        r = {"sequence_id": rng.randrange(1, 10**9), "source": f"reef/dive_{rng.randrange(100)}/GOPR{rng.randrange(10**4):04d}.MP4",
             "score": rng.random(), "similarity": rng.uniform(-1, 1) * 1e-3, "box": [rng.randrange(2000) for _ in range(4)],
             "label": rng.choice(["Coral", "NotCoral", "DVR", "Sand \"ripples\"", "éponge"]), "reviewed": rng.random() < 0.5,
             "parent": None}
        rows.append(r)
        size += 190
    return {"format": "reefsearch-bench", "version": 1, "rows": rows}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--mb", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    exe = os.path.join(a.build, "tests", "bench", "util", "bench_json")
    doc = document(a.mb)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(doc, f, ensure_ascii=False)
        path = f.name
    try:
        ours = json.loads(subprocess.run([exe, path, "--repeat", str(a.repeat)], check=True, stdout=subprocess.PIPE,
                                         text=True).stdout)
        text = open(path, encoding="utf-8").read()
        ref = {"parse_s": 1e30, "dump_s": 1e30, "dump_pretty_s": 1e30}
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            d = json.loads(text)
            t1 = time.perf_counter()
            json.dumps(d, ensure_ascii=False, separators=(",", ":"))
            t2 = time.perf_counter()
            json.dumps(d, ensure_ascii=False, indent=2)
            t3 = time.perf_counter()
            ref["parse_s"] = min(ref["parse_s"], t1 - t0)
            ref["dump_s"] = min(ref["dump_s"], t2 - t1)
            ref["dump_pretty_s"] = min(ref["dump_pretty_s"], t3 - t2)
    finally:
        os.unlink(path)
    print(f"document: {ours['bytes_in'] / 2**20:.1f} MiB, {len(doc['rows'])} rows; best of {a.repeat}")
    print("| step | ReefSearch | Python json | ratio (ours / Python) |")
    print("|---|---|---|---|")
    for k, name in (("parse_s", "parse"), ("dump_s", "dump (compact)"), ("dump_pretty_s", "dump (indent 2)")):
        print(f"| {name} | {ours[k] * 1e3:.1f} ms | {ref[k] * 1e3:.1f} ms | {ours[k] / ref[k]:.2f} |")
    print(f"\nnlohmann/json's own floor on this file (its SAX parser into a handler that keeps nothing): "
          f"{ours['nlohmann_floor_s'] * 1e3:.1f} ms, {ours['nlohmann_floor_s'] / ours['parse_s']:.2f} of ReefSearch's parse")


if __name__ == "__main__":
    main()
