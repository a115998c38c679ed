"""Median time of one forecaster forward (the shipped forecaster, 64 px, one thread) in its
training form and in the inference form every agent runs (:mod:`vreact.forecast.inference`:
batch norms folded, channels-last convolutions): one row, B rows one at a time, B rows as
the lockstep batch runs them (:func:`vreact.forecast.batch_exact.batch_exact`: each row bit
for bit as a one-row call), and a plain batched call (faster, but not row-exact); and the
``invariant`` form (:func:`vreact.forecast.batch_invariant.batch_invariant` of the inference
form: one arithmetic at every batch size, so that its batched rows are its one-row calls'
bits), alone and batched. Target (issue 35, item 2): a row-exact batched forward <= 1.1x
the plain batched one per row (``invariant_over_plain`` in the JSON line).

Usage: python benchmarks/forecaster_forward.py [--repeats 200] [--batch-size 8]
Prints a table, then one JSON line (last line). The forms alternate call by call, so a load
change hits both alike; compare within one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from vreact.agents import DEFAULT_RUNS
from vreact.forecast.batch_exact import batch_exact
from vreact.forecast.batch_invariant import batch_invariant
from vreact.forecast.checkpoint import load_forecaster
from vreact.forecast.inference import inference_form

TARGET_OVER_PLAIN = 1.1  # issue 35: a row-exact batched forward per row, over the plain one


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=200, help="timed calls per case")
    ap.add_argument("--batch-size", type=int, default=8, help="rows of the batched cases")
    args = ap.parse_args()
    torch.set_num_threads(1)
    net = load_forecaster(DEFAULT_RUNS["forecaster"]).eval()
    forms = {"training": net, "inference": inference_form(net)}
    b, size = args.batch_size, net.cfg.image_size
    g = torch.Generator().manual_seed(0)
    frames = (torch.rand(b, 9, size, size, generator=g) * 255).to(torch.uint8)
    state = torch.randn(b, 11, generator=g)
    one = (frames[:1], state[:1])
    cases = {}
    for name, m in forms.items():
        view = batch_exact(m)
        cases[(name, "one_row")] = lambda m=m: m(*one)
        cases[(name, "rows_one_at_a_time")] = lambda m=m: [
            m(frames[i : i + 1], state[i : i + 1]) for i in range(b)
        ]
        cases[(name, "batch_exact")] = lambda v=view: v(frames, state)
        cases[(name, "plain_batch")] = lambda m=m: m(frames, state)
    inv = batch_invariant(forms["inference"])  # the inference form, one arithmetic at every B
    cases[("invariant", "one_row")] = lambda: inv(*one)
    cases[("invariant", "batch")] = lambda: inv(frames, state)
    times: dict[tuple, list[float]] = {k: [] for k in cases}
    with torch.inference_mode():
        for f in cases.values():  # warm-up (and batch_exact's probes)
            for _ in range(3):
                f()
        for _ in range(args.repeats):
            for k, f in cases.items():
                t0 = time.perf_counter()
                f()
                times[k].append(time.perf_counter() - t0)
    results = []
    print(f"{'form':>10} {'case':>20} {'ms/call':>9} {'ms/row':>8}")
    for (form, case), ts in times.items():
        ms = statistics.median(ts) * 1e3
        rows = 1 if case == "one_row" else b
        results.append(
            {"form": form, "case": case, "rows": rows, "ms": ms, "ms_per_row": ms / rows}
        )
        print(f"{form:>10} {case:>20} {ms:9.3f} {ms / rows:8.3f}")
    by = {(r["form"], r["case"]): r["ms"] for r in results}
    print(
        json.dumps(
            {
                "benchmark": "forecaster_forward",
                "image_size": size,
                "batch_size": b,
                "torch_threads": 1,
                "results": results,
                "one_row_ratio": by[("inference", "one_row")] / by[("training", "one_row")],
                "batch_exact_ratio": by[("inference", "batch_exact")]
                / by[("training", "batch_exact")],
                # issue 35, item 2: a row-exact batched forward <= 1.1x the plain one per row
                "exact_over_plain": by[("inference", "batch_exact")]
                / by[("inference", "plain_batch")],
                "invariant_over_plain": by[("invariant", "batch")]
                / by[("inference", "plain_batch")],
                "invariant_one_row_over_torch_one_row": by[("invariant", "one_row")]
                / by[("inference", "one_row")],
                "target_over_plain": TARGET_OVER_PLAIN,
                "meets_target": by[("invariant", "batch")] / by[("inference", "plain_batch")]
                <= TARGET_OVER_PLAIN,
            }
        )
    )


if __name__ == "__main__":
    main()
