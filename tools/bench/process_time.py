#!/usr/bin/python3
"""Wall time of whole `rcgain` processes (start-up, reading, the run, output): runs a command
REPEAT times and writes {"command", "runs", "min_seconds", "median_seconds"} as JSON.
Usage: process_time.py OUT.json REPEAT -- command args..."""
import json
import os
import statistics
import subprocess
import sys
import time


def main():
    out, repeat, sep = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    if sep != "--":
        raise SystemExit(__doc__)
    cmd = sys.argv[4:]
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    doc = {"command": " ".join(os.path.relpath(c) if os.path.exists(c) else c for c in cmd), "runs": repeat,
           "min_seconds": min(times), "median_seconds": statistics.median(times)}
    with open(out + ".tmp", "w") as f:
        json.dump(doc, f, indent=2)
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
