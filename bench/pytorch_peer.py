#!/usr/bin/python3
"""The KeyPose network in PyTorch, timed beside `keypose bench model` on the same machine.

Issue 19's peer benchmark: it builds the network that `keypose model --config C --json` describes
(the trunk's dilations and channels, the head, the crop, the fusion) in PyTorch's eager CPU mode
and times what `keypose bench model` times, with the same shapes:

- inference: a forward in eval mode without autograd, ms per sample (median of --reps);
- training (--train): forward in training mode, loss = sum of squared outputs plus the weight
  decay 1e-5 * sum w^2 on the convolution kernels, backward, the gradient clipped to norm 5 per
  tensor, Adam (0.9, 0.999, 1e-8): ms per step and samples/s (median).

With --keypose BIN (the default: build/apps/keypose when it exists) both run, alternating which goes
first for --rounds rounds, and a side-by-side table shows the medians and the ratio: the VM's speed
drifts by 20 % within minutes, so only ratios measured in one alternating session mean anything.

Optional: needs python3-torch (Debian: apt-get install python3-torch). Nothing in the build or the
tests uses it.

    bench/pytorch_peer.py --config configs/small_cpu.yaml --train          # the CPU recipe
    bench/pytorch_peer.py --channels 48 --batch 1                          # the paper's model
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def fail(msg):
    sys.exit(f"pytorch_peer: {msg}")


try:
    import torch
    import torch.nn as nn
except ImportError:
    fail(f"PyTorch is not installed for {sys.executable} (Debian: apt-get install python3-torch, then run "
         "this script with /usr/bin/python3); it is an optional peer, nothing else needs it")


def run_json(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        fail(f"`{' '.join(cmd)}` failed ({p.returncode}): {p.stderr.strip()}")
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError as e:
        fail(f"`{' '.join(cmd)}` printed no JSON ({e})")


class ConvBn(nn.Module):
    """3x3 (or 1x1) convolution without bias, batch norm, leaky ReLU 0.1, as the keypose trunk."""

    def __init__(self, cin, cout, k, d, spec):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, k, padding=d * (k // 2), dilation=d, bias=False)
        # keypose's momentum m keeps m of the running statistic; PyTorch's momentum is the new share.
        self.bn = nn.BatchNorm2d(cout, eps=spec["bn_eps"], momentum=1 - spec["bn_momentum"])
        if not spec["bn_scale"]:
            self.bn.weight.requires_grad_(False)  # no gamma: fixed at 1, only beta trains
        self.act = nn.LeakyReLU(0.1)

    def forward(self, x):
        return self.act(self.bn(self.conv(x)))


class KeyPose(nn.Module):
    def __init__(self, spec):
        super().__init__()
        self.spec = spec
        c, k = spec["channels"], spec["num_kp"]
        cin = 6 if spec["fusion"] == "early" else 3
        layers = []
        for d in spec["dilations"]:
            layers.append(ConvBn(cin, c, 3, d, spec))
            cin = c
        self.trunk = nn.Sequential(*layers)
        self.regression = spec["head"] == "regression"
        per = 2 if spec["fusion"] == "late" else 3
        if self.regression:
            hc = spec["head_channels"]
            self.head = nn.Sequential(ConvBn(c, hc, 1, 1, spec), ConvBn(hc, hc, 1, 1, spec), nn.Conv2d(hc, per * k, 1))
        else:
            self.prob = nn.Conv2d(c, k, 3, padding=1)
            self.disp = nn.Conv2d(c, k, 3, padding=1) if per == 3 else None
        h, w = spec["crop_height"], spec["crop_width"]
        self.register_buffer("gx", torch.arange(w, dtype=torch.float32).repeat(h) * (2.0 / w) - 1)
        self.register_buffer("gy", torch.arange(h, dtype=torch.float32).repeat_interleave(w) * (2.0 / h) - 1)

    def head_out(self, f):
        n, k = f.shape[0], self.spec["num_kp"]
        if self.regression:
            return self.head(f).mean(dim=(2, 3)).view(n, k, -1)
        p = torch.softmax(self.prob(f).flatten(2), dim=2)  # [n, k, h*w]
        uv = torch.stack([(p * self.gx).sum(2), (p * self.gy).sum(2)], dim=2)
        if self.disp is None:
            return uv
        d = (p * self.disp(f).flatten(2)).sum(2, keepdim=True)
        return torch.cat([uv, d], dim=2)

    def forward(self, x):
        fusion = self.spec["fusion"]
        if fusion == "late":
            left, right = self.head_out(self.trunk(x[:, :3])), self.head_out(self.trunk(x[:, 3:]))
            d = (left[:, :, :1] - right[:, :, :1]) * 0.5 + self.spec["crop_offset"] / self.spec["crop_width"]
            return torch.cat([left, d], dim=2)
        return self.head_out(self.trunk(x if fusion == "early" else x[:, :3]))


def time_ms(fn, reps):
    fn()  # warm-up: allocations, oneDNN primitive creation
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(out)


def torch_run(spec, batch, train, reps):
    torch.manual_seed(3)
    model = KeyPose(spec)
    x = torch.randn(batch, 6, spec["crop_height"], spec["crop_width"])
    model.eval()

    def infer():
        with torch.no_grad():
            model(x)

    r = {"inference_ms_per_sample": time_ms(infer, reps) / batch}
    if train:
        model.train()
        params = [p for p in model.parameters() if p.requires_grad]
        kernels = [m.weight for m in model.modules() if isinstance(m, nn.Conv2d) and m.bias is None]
        adam = torch.optim.Adam(params, lr=1e-4, betas=(0.9, 0.999), eps=1e-8)

        def step():
            adam.zero_grad(set_to_none=True)
            loss = model(x).square().sum() + 1e-5 * sum(w.square().sum() for w in kernels)
            loss.backward()
            for p in params:
                nn.utils.clip_grad_norm_(p, 5.0)
            adam.step()

        ms = time_ms(step, max(2, reps // 2))
        r.update({"train_ms_per_step": ms, "train_samples_per_s": batch / (ms * 1e-3)})
    return r


def keypose_spec(bin_, config):
    j = run_json([bin_, "model", "--config", config, "--json"])
    missing = [k for k in ("channels", "dilations", "fusion", "head", "crop_width", "crop_height", "crop_offset",
                           "num_kp", "head_channels", "bn_momentum", "bn_eps", "bn_scale", "batch_size") if k not in j]
    if missing:
        fail(f"`keypose model --json` lacks {', '.join(missing)} (an older build?)")
    return j


def keypose_run(bin_, config, batch, train, reps):
    cmd = [bin_, "bench", "model", "--config", config, "--batch", str(batch), "--reps", str(reps), "--json"]
    if train:
        cmd.append("--train")
    j = run_json(cmd)
    keep = ("inference_ms_per_sample", "train_ms_per_step", "train_samples_per_s", "device", "fma_peak_gflops")
    return {k: j[k] for k in keep if k in j}


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    default_bin = os.path.join(here, "..", "build", "apps", "keypose")
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--config", help="training config whose model (and batch) to time")
    src.add_argument("--channels", type=int, help="the reference model (14 dilated layers, 180x120) at C channels")
    ap.add_argument("--integral", action="store_true", help="with --channels: the integral head")
    ap.add_argument("--batch", type=int, help="batch (default: the config's, or 1 with --channels)")
    ap.add_argument("--train", action="store_true", help="also time training steps")
    ap.add_argument("--reps", type=int, default=5, help="timed repetitions per run (median; training: half)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds of keypose and PyTorch")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="PyTorch's threads (default: all cores)")
    ap.add_argument("--keypose", default=default_bin if os.path.exists(default_bin) else None,
                    help="the keypose binary (default build/apps/keypose); it describes the network")
    ap.add_argument("--peer-only", action="store_true", help="time PyTorch only (keypose still describes the model)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    a = ap.parse_args()
    if not a.keypose or not os.path.exists(a.keypose):
        fail("needs the keypose binary (--keypose BIN, or build it: scripts/setup.sh)")
    if a.reps < 1 or a.rounds < 1 or a.threads < 1 or (a.batch is not None and a.batch < 1):
        fail("--reps, --rounds, --threads and --batch must be positive")
    torch.set_num_threads(a.threads)

    with tempfile.TemporaryDirectory() as tmp:
        config = a.config
        if config is None:  # the reference model at --channels (default 48), as `bench model --channels`
            config = os.path.join(tmp, "model.yaml")
            with open(config, "w") as f:
                f.write(f"model_params:\n  num_filters: {a.channels or 48}\n"
                        f"  use_regress: {'false' if a.integral else 'true'}\n")
        elif not os.path.exists(config):
            fail(f"{config}: no such config")
        spec = keypose_spec(a.keypose, config)
        batch = a.batch or (spec["batch_size"] if a.config else 1)
        rows = []
        for r in range(a.rounds):
            row = {}
            order = ("torch", "keypose") if r % 2 else ("keypose", "torch")
            for who in order:
                if who == "torch":
                    row["torch"] = torch_run(spec, batch, a.train, a.reps)
                elif not a.peer_only:
                    row["keypose"] = keypose_run(a.keypose, config, batch, a.train, a.reps)
            rows.append(row)

    who = ["torch"] + ([] if a.peer_only else ["keypose"])
    keys = ["inference_ms_per_sample"] + (["train_ms_per_step", "train_samples_per_s"] if a.train else [])
    med = {w: {k: statistics.median(row[w][k] for row in rows) for k in keys} for w in who}
    result = {"model": {k: spec[k] for k in ("channels", "dilations", "fusion", "head", "crop_width", "crop_height")},
              "batch": batch, "threads": a.threads, "torch_version": torch.__version__, "rounds": rows,
              "median": med}
    if not a.peer_only:
        result["keypose_device"] = rows[0]["keypose"].get("device")
    if a.json:
        print(json.dumps(result, indent=2))
        return
    print(f"KeyPose {spec['channels']} channels, {len(spec['dilations'])} trunk layers, {spec['head']} head, "
          f"{spec['crop_width']}x{spec['crop_height']} crops, batch {batch}; PyTorch {torch.__version__} on "
          f"{a.threads} thread(s)" + ("" if a.peer_only else f", keypose on {result['keypose_device']}"))
    names = {"inference_ms_per_sample": "inference ms/sample", "train_ms_per_step": "training ms/step",
             "train_samples_per_s": "training samples/s"}
    label = {"torch": "PyTorch", "keypose": "keypose"}
    print(f"\n{'':<22}" + "".join(f"{label[w] + ' (each round)':>26}{'median':>9}" for w in who) +
          ("" if a.peer_only else f"{'keypose/PyTorch':>17}"))
    for k in keys:
        line = f"{names[k]:<22}"
        for w in who:
            line += f"{' '.join(f'{row[w][k]:.1f}' for row in rows):>26}{med[w][k]:>9.1f}"
        if not a.peer_only:
            line += f"{med['keypose'][k] / med['torch'][k]:>17.2f}"
        print(line)

if __name__ == "__main__":
    main()
