#!/usr/bin/env python3
"""Runs `keypose demo ... --json` and checks its summary against its own numbers: each set's
beats_baseline_on[m] is true exactly when the model's m is below the baseline's, each set's
beats_baseline is the AND of its three, and the top-level beats_baseline is true only when both
held-out sets beat the baseline (it once reflected the held-out texture alone); with a recipe that
has the finder's head (loss_find), both held-out sets and the real frames report the crops the
finder placed (frames searched, a share found in 0..1, object-free frames on the held-out sets,
where the corpus renders them). The tiny demo's
model does not beat the baseline (4 steps of a 4-channel network); demo.beats_the_baseline
requires true of the real recipe.

    check_demo_summary.py KEYPOSE DEMO_ARGS..."""
import json, subprocess, sys

r = subprocess.run(sys.argv[1:], capture_output=True, text=True)
if r.returncode != 0:
    sys.exit(f"keypose demo exited with {r.returncode}:\n{r.stderr[-2000:]}")
s = json.loads(r.stdout)
problems = []
sets = ("heldout_texture", "heldout_instance")
for name in sets:
    h = s[name]
    for m in ("mae_mm", "uv_px", "disparity_px"):
        wins = h["model"][m] < h["baseline"][m]
        if h["beats_baseline_on"][m] is not wins:
            problems.append(f"{name}.beats_baseline_on.{m} is {h['beats_baseline_on'][m]}, the numbers say {wins}")
    if h["beats_baseline"] is not all(h["beats_baseline_on"].values()):
        problems.append(f"{name}.beats_baseline is {h['beats_baseline']}, its metrics say otherwise")
if "--config" in sys.argv and "find" in sys.argv[sys.argv.index("--config") + 1]:
    for name in sets + ("real_frames",):
        f = s[name].get("found_crops")
        if f is None:
            problems.append(f"{name} has no found_crops (the recipe has the finder's head)")
            continue
        if not (f["frames"] > 0 and 0 <= f["found_share"] <= 1 and 0 <= f["false_find_share"] <= 1):
            problems.append(f"{name}.found_crops is not a finder's report: {f}")
        if name != "real_frames" and f["object_free_frames"] == 0:
            problems.append(f"{name}: no object-free frames searched (the corpus renders them for the finder)")
both = all(s[n]["beats_baseline"] for n in sets)
if s["beats_baseline"] is not both:
    problems.append(f"beats_baseline is {s['beats_baseline']}, both held-out sets together say {both}")
if problems:
    sys.exit("\n".join(problems))
print(f"the demo summary's verdicts follow its numbers (beats_baseline: {s['beats_baseline']}; texture "
      f"{s['heldout_texture']['beats_baseline']}, instance {s['heldout_instance']['beats_baseline']})")
