"""benchmarks/eval_throughput.py at tiny settings: its last line is the documented JSON."""

import json
import statistics
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "eval_throughput.py"


def test_eval_throughput_json_keys():
    argv = [sys.executable, str(BENCH), "--agents", "oracle", "--n-samples", "50,200"]
    argv += ["--episodes", "1", "--repeats", "2", "--warmup", "1", "--image-size", "16"]
    out = subprocess.run(argv, capture_output=True, text=True, check=True, timeout=300).stdout
    res = json.loads(out.strip().splitlines()[-1])
    assert res["benchmark"] == "eval_throughput" and res["image_size"] == 16
    rows = res["results"]
    assert [(r["agent"], r["n_samples"]) for r in rows[1:]] == [("oracle", 50), ("oracle", 200)]
    assert rows[0]["agent"] == "still" and rows[0]["ratio_per_repeat"] == [1.0, 1.0]
    for r in rows:
        assert {
            "agent",
            "n_samples",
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
