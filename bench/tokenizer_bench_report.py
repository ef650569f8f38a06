#!/usr/bin/python3
"""Writes results/tokenizer_bench.md from the runs of scripts/bench-tokenizer.sh.

    tokenizer_bench_report.py RUNS.jsonl GEMM.txt PROFILE.md META.json OUT.md

RUNS.jsonl holds one JSON line per run: the C++ bench ("impl": "anyrig-cpp", and
"anyrig-cpp-bmm" for the runs without the fused attention kernel) and the Python peer
("peer": "python-pytorch"), each tagged by the script with "repeat". The ratio per width
is anyrig's median over the repeats divided by the peer's median.
"""
import json
import statistics
import sys


def impl_of(run):
    return run.get("impl") or run.get("peer") or "?"


def median_of(runs, width, impl, key):
    values = [r[key] for r in runs if r["width"] == width and impl_of(r) == impl]
    return statistics.median(values) if values else float("nan")


def fmt(v):
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 100 else f"{v:.1f}"
    return str(v)


def main():
    runs_path, gemm_path, profile_path, meta_path, out_path = sys.argv[1:6]
    runs = [json.loads(line) for line in open(runs_path) if line.strip().startswith("{")]
    meta = json.load(open(meta_path))
    gemm = open(gemm_path).read().strip()
    try:
        profile = open(profile_path).read().strip()
    except OSError:
        profile = "(no profile was written)"

    out = ["# Tokenizer benchmark: anyrig (C++ LibTorch) vs the Python peer", ""]
    if meta.get("preliminary"):
        out += [f"**PRELIMINARY: {meta['preliminary']}**", ""]
    out += [
        f"Measured {meta['date']} on {meta['machine']} ({meta['cores']} cores), commit "
        f"{meta['commit']}, {meta['build_type']} build. 1-minute load average before the run: "
        f"{meta['load_before']}. OPENBLAS_CORETYPE={meta['openblas_coretype']}, "
        f"OPENBLAS_L2_SIZE={meta['openblas_l2_size']} (left as the environment set them).",
        "",
        f"Command: `{meta['command']}`",
        "",
        "Same batch shape for both: one binary-tree rig (parents[i] = (i - 1) / 2), "
        "random features, one warm-up step, then the timed steps; the runs alternate "
        "anyrig / peer. Work per training step is not identical: anyrig's step is a real "
        "training step (FK losses, commitment, gradient clipping, Adam, codebook EMA), the "
        "peer's is an MSE on the output with Adam. Tokenization is encoder + quantizer on "
        "both. `params` of the peer include its 786k codebook values (an nn.Parameter "
        "there, buffers in anyrig); FLOP counts are each side's own estimate.",
        "",
    ]
    widths = sorted({r["width"] for r in runs})
    out += ["| width | impl | repeat | train windows/s | tokenize frames/s | train step ms | "
            "params | fwd GFLOP/window | train GFLOP/s (est.) |",
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for w in widths:
        for r in runs:
            if r["width"] != w:
                continue
            step_ms = r.get("train_step_ms", 1e3 * r["batch"] / r["train_windows_per_s"])
            gflops = r.get("train_gflop_per_s",
                           3 * r["fwd_gflop_per_window"] * r["train_windows_per_s"])
            out.append(f"| {w} | {impl_of(r)} | {r.get('repeat', '')} | "
                       f"{r['train_windows_per_s']:.3f} | {r['tokenize_frames_per_s']:.1f} | "
                       f"{step_ms:.1f} | {r['params']} | {r['fwd_gflop_per_window']:.3f} | "
                       f"{gflops:.2f} |")
    out += ["", "Ratio anyrig / peer (median over the repeats; above 1 means anyrig is faster):",
            "", "| width | train_windows_per_s | tokenize_frames_per_s |", "|---:|---:|---:|"]
    for w in widths:
        row = [median_of(runs, w, "anyrig-cpp", k) / median_of(runs, w, "python-pytorch", k)
               for k in ("train_windows_per_s", "tokenize_frames_per_s")]
        out.append(f"| {w} | {row[0]:.2f} | {row[1]:.2f} |")
    if any(impl_of(r) == "anyrig-cpp-bmm" for r in runs):
        out += ["", "anyrig's fused AVX2 attention kernel (tokenizer/attention_kernel.h) against "
                "LibTorch's bmm attention (`anyrig-cpp-bmm`, ANYRIG_FUSED_ATTENTION=0), median "
                "over the repeats:", "",
                "| width | train_windows_per_s | tokenize_frames_per_s |", "|---:|---:|---:|"]
        for w in widths:
            row = [median_of(runs, w, "anyrig-cpp", k) / median_of(runs, w, "anyrig-cpp-bmm", k)
                   for k in ("train_windows_per_s", "tokenize_frames_per_s")]
            out.append(f"| {w} | {row[0]:.2f} | {row[1]:.2f} |")
    out += ["", "Every JSON line, in run order:", "", "```"]
    out += [json.dumps(r) for r in runs]
    out += ["```", "", "## LibTorch float GEMM on this machine (`build/bench/bench_gemm_torch`)",
            "", gemm, "", "## Where the C++ training step's time goes", "",
            f"`{meta['profile_command']}`", "", profile, ""]
    with open(out_path, "w") as f:
        f.write("\n".join(out))


if __name__ == "__main__":
    main()
