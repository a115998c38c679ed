"""benchmarks/eval_throughput.py at tiny settings: its last line is the documented JSON."""

import json
import statistics
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "eval_throughput.py"


def test_eval_throughput_json_keys():
    argv = [sys.executable, str(BENCH), "--agents", "oracle", "--n-samples", "50,200"]
    argv += ["--episodes", "3", "--repeats", "2", "--warmup", "1", "--image-size", "16"]
    argv += ["--batch-size", "1,2"]
    out = subprocess.run(argv, capture_output=True, text=True, check=True, timeout=300).stdout
    res = json.loads(out.strip().splitlines()[-1])
    assert res["benchmark"] == "eval_throughput" and res["image_size"] == 16
    rows = res["results"]
    assert [(r["agent"], r["n_samples"], r["batch_size"]) for r in rows] == [
        (a, n, b) for b in (1, 2) for a, n in [("still", 1000), ("oracle", 50), ("oracle", 200)]
    ]
    assert res["batch_sizes"] == [1, 2] and res["batch_size"] == 2  # the largest (no default)
    for still in (rows[0], rows[3]):  # each batch size has its own env alone
        assert still["agent"] == "still" and still["ratio_per_repeat"] == [1.0, 1.0]
    for r in rows:
        assert {
            "agent",
            "n_samples",
            "batch_size",
            "steps_per_s",
            "ratio_to_env",
            "cpu_ratio_to_env",
            "startup_s",
        } <= set(r)
        assert r["steps"] > 0 and r["cpu_steps_per_s"] > 0 and len(r["ratio_per_repeat"]) == 2
        assert r["ratio_to_env"] == statistics.median(r["ratio_per_repeat"])
    assert res["torch_threads"] == 1  # the evaluate worker's one torch thread
    assert len(res["load_avg"]["before"]) == len(res["load_avg"]["after"]) == 3
    assert res["ours_full_1000_ratio"] is None and res["meets_target"] is None
