#!/usr/bin/python3
"""SHA-256 of a file: ReefSearch's (core/embed/sha256.h, bench_sha256) against Python's hashlib
(OpenSSL) in the same run, best of --repeat, on a file of --mb random megabytes (page-cached: the
first read is not timed by either side's best).

    /usr/bin/python3 tests/bench/embed/bench_sha256.py --build build [--mb 256] [--repeat 5]
"""
import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--mb", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    sys.stdout.flush()
    # tests/core/embed adds this folder as tests/bench/embed-from-core (see its CMakeLists.txt).
    exe = next(p for p in (os.path.join(a.build, "tests", "bench", d, "bench_sha256") for d in ("embed", "embed-from-core"))
               if os.path.exists(p))
    with tempfile.NamedTemporaryFile(suffix=".bin", delete=False) as f:
        f.write(os.urandom(a.mb << 20))
        path = f.name
    try:
        ours = json.loads(subprocess.run([exe, path, "--repeat", str(a.repeat)], check=True, stdout=subprocess.PIPE,
                                         text=True).stdout)
        best, ref = 1e30, ""
        for _ in range(a.repeat):
            t = time.perf_counter()
            h = hashlib.sha256()
            with open(path, "rb") as g:
                for chunk in iter(lambda: g.read(1 << 16), b""):
                    h.update(chunk)
            ref = h.hexdigest()
            best = min(best, time.perf_counter() - t)
        size = os.path.getsize(path)
        print(f"| file | ours MB/s | hashlib MB/s | ours / hashlib | same digest |")
        print(f"|---|---|---|---|---|")
        print(f"| {a.mb} MB | {ours['mb_per_s']:.0f} | {size / 1e6 / best:.0f} | "
              f"{ours['mb_per_s'] / (size / 1e6 / best):.2f} | {ours['sha256'] == ref} |")
        return 0 if ours["sha256"] == ref else 1
    finally:
        os.remove(path)


if __name__ == "__main__":
    sys.exit(main())
