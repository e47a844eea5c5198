#!/usr/bin/env python3
"""Compares two training runs: the float32 tensors of their model.safetensors and the loss
curves of their train_log.jsonl. Prints the largest differences; exits 1 when a tolerance fails.

  compare_runs.py RUN_A RUN_B --weights-atol X --loss-rtol Y [--stats-rtol Z]

Trained tensors are compared absolutely (an Adam step moves a weight by about the learning rate,
whatever its size); batch-norm running statistics (names with "running_") relative to
max(|value|, 1) with --stats-rtol when given: they are averages of the batch statistics, and the
variances are of order 1.
"""
import argparse
import json
import struct
import sys
from array import array
from pathlib import Path


def read_safetensors(path):
    data = path.read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    body = data[8 + n :]
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        if info["dtype"] != "F32":
            sys.exit(f"compare_runs: {path}: tensor {name} is {info['dtype']}, expected F32")
        begin, end = info["data_offsets"]
        values = array("f")
        values.frombytes(body[begin:end])
        out[name] = values
    return out


def read_losses(path):
    losses = {}
    for line in path.read_text().splitlines():
        j = json.loads(line)
        if "loss" in j:
            losses[j["step"]] = j["loss"]
    return losses


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--weights-atol", type=float, required=True)
    ap.add_argument("--loss-rtol", type=float, required=True)
    ap.add_argument("--stats-rtol", type=float, help="running statistics: relative tolerance (default: as weights)")
    ap.add_argument("--skip", default="", help="comma-separated name parts not compared (running statistics)")
    args = ap.parse_args()
    skip = [s for s in args.skip.split(",") if s]

    wa, wb = read_safetensors(args.a / "model.safetensors"), read_safetensors(args.b / "model.safetensors")
    if sorted(wa) != sorted(wb):
        sys.exit(f"compare_runs: the runs have different tensors: {sorted(set(wa) ^ set(wb))}")
    worst, worst_name = 0.0, ""
    stats_worst, stats_name = 0.0, ""
    for name in wa:
        if any(s in name for s in skip):
            continue
        if len(wa[name]) != len(wb[name]):
            sys.exit(f"compare_runs: {name} has {len(wa[name])} values in {args.a}, {len(wb[name])} in {args.b}")
        stats = args.stats_rtol is not None and "running_" in name
        for x, y in zip(wa[name], wb[name]):
            d = abs(x - y) / (max(abs(x), 1.0) if stats else 1.0)
            if stats and (d > stats_worst or d != d):
                stats_worst, stats_name = d, name
            elif not stats and (d > worst or d != d):
                worst, worst_name = d, name
    la, lb = read_losses(args.a / "train_log.jsonl"), read_losses(args.b / "train_log.jsonl")
    if sorted(la) != sorted(lb) or not la:
        sys.exit(f"compare_runs: the logs have different steps: {sorted(la)} and {sorted(lb)}")
    loss_worst, loss_step = 0.0, 0
    for step in la:
        r = abs(la[step] - lb[step]) / max(abs(la[step]), 1e-12)
        if r > loss_worst or r != r:
            loss_worst, loss_step = r, step
    stats_note = "" if args.stats_rtol is None else f"; running statistics max relative {stats_worst:.3g} ({stats_name})"
    print(f"compare_runs: weights max |a - b| {worst:.3g} ({worst_name}){stats_note}; "
          f"loss max relative difference {loss_worst:.3g} (step {loss_step}) over {len(la)} steps")
    ok = worst <= args.weights_atol and loss_worst <= args.loss_rtol
    ok = ok and (args.stats_rtol is None or stats_worst <= args.stats_rtol)
    if not ok:
        print(f"compare_runs: FAILED (weights tolerance {args.weights_atol}, running statistics "
              f"{args.stats_rtol if args.stats_rtol is not None else args.weights_atol}, loss tolerance {args.loss_rtol})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
