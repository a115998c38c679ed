"""How long `vreact --help` and `vreact --version` take to start (the top level imports no
job, so no torch): median of 7 runs of each, in a fresh interpreter. Prints one JSON line."""

import json
import statistics
import subprocess
import sys
import time

RUNS = 7


def timed(args: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "vreact.cli", *args], capture_output=True, check=True)
    return time.perf_counter() - t


if __name__ == "__main__":
    out = {}
    for name, args in (("help_s", ["--help"]), ("version_s", ["--version"])):
        out[name] = round(statistics.median(timed(args) for _ in range(RUNS)), 3)
    out["python_s"] = round(
        statistics.median(
            (
                lambda t: (subprocess.run([sys.executable, "-c", "pass"]), time.perf_counter() - t)[
                    1
                ]
            )(time.perf_counter())
            for _ in range(RUNS)
        ),
        3,
    )
    print(json.dumps({"benchmark": "cli_start", "runs": RUNS, **out}))
