"""benchmarks/train_throughput.py --quick: its last line is the documented JSON."""

import json
import os
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "train_throughput.py"


def test_train_throughput_quick_json_keys():
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    argv = [sys.executable, str(BENCH), "--quick"]
    out = subprocess.run(argv, capture_output=True, text=True, check=True, timeout=600, env=env)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["benchmark"] == "train_throughput" and res["repeats"] == 1
    f, s = res["forecaster"], res["sampler"]
    for v in ("old", "new"):
        assert {"it_per_s", "cpu_it_per_s", "data_ms", "step_ms"} <= set(f[v])
        assert f[v]["it_per_s"] > 0 and res["forecaster_it_per_s"][v] == f[v]["it_per_s"]
        assert s[v]["steps_per_s"] > 0 and s[v]["update_s"] > 0
        assert res["sampler_updates_per_s"][v] == s[v]["updates_per_s_derived"] > 0
    assert f["ratio_per_repeat"] == [f["ratio_new_old"]]
    assert f["ratio_new_old"] == f["new"]["it_per_s"] / f["old"]["it_per_s"]
    assert f["preset_minutes"]["old"] == 4000 / f["old"]["it_per_s"] / 60
    assert s["group"] == 2 and s["ratio_per_repeat"] == [s["ratio_new_old"]]
    assert len(res["load_avg"]["before"]) == 3
