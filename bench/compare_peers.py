#!/usr/bin/python3
"""fmloc's CLIP engine against its peers, side by side on this machine, in alternating rounds.

Each round runs `fmloc bench clip --json`, PyTorch (../shared/bench/peers/clip_torch.py in its fastest
configuration here: OpenMP OpenBLAS with its AVX-512 kernels, glibc malloc tuned to keep freed
memory) and ONNX Runtime (ort_bench.js on the exported image encoder), all with the same thread
count, and prints the per-round ratios and their medians. Host load moves two-thread timings by
20-30% here, so only ratios measured in the same round are compared.

Usage: bench/compare_peers.py [--rounds N] [--threads N] [--fmloc build/fmloc] [--peers DIR]
Needs: python3-torch, python3-onnx, npm's onnxruntime-node in /tmp/peers/ort (see the peers' README);
ONNX Runtime is skipped when it is not installed.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

LIB = "/usr/lib/x86_64-linux-gnu"
TUNED_MALLOC = "glibc.malloc.mmap_threshold=4294967295:glibc.malloc.trim_threshold=17179869184"


def bench_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    env.update(extra)
    return env


def run_fmloc(exe, threads, runs):
    out = subprocess.run([exe, "bench", "clip", "--json", "--threads", str(threads), "--runs", str(runs)],
                         env=bench_env(), check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_torch(peers, threads, runs):
    with tempfile.NamedTemporaryFile(suffix=".jsonl") as f:
        subprocess.run(["/usr/bin/python3", os.path.join(peers, "clip_torch.py"), "--threads", str(threads),
                        "--cases", "img1,img8,txt80", "--runs", str(runs), "--json", f.name, "--label", "torch"],
                       env=bench_env(LD_LIBRARY_PATH=f"{LIB}/openblas-openmp", GLIBC_TUNABLES=TUNED_MALLOC),
                       check=True, capture_output=True)
        rows = {r["case"]: r for r in map(json.loads, open(f.name))}
    return {"image_ms_b1": rows["img1"]["median_s"] * 1e3, "images_per_s_b8": rows["img8"]["items_per_s"],
            "text_ms_80": rows["txt80"]["median_s"] * 1e3}


def run_ort(peers, model_dir, threads, runs):
    with tempfile.NamedTemporaryFile(suffix=".jsonl") as f:
        subprocess.run(["node", os.path.join(peers, "ort_bench.js"), model_dir, "--threads", str(threads),
                        "--batches", "1,8", "--runs", str(runs), "--json", f.name],
                       env=bench_env(ORT_NODE_MODULES="/tmp/peers/ort/node_modules"), check=True, capture_output=True)
        rows = {r["case"]: r for r in map(json.loads, open(f.name))}
    return {"image_ms_b1": rows["img1"]["median_s"] * 1e3, "images_per_s_b8": rows["img8"]["items_per_s"]}


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--fmloc", default=os.path.join(here, "..", "build", "fmloc"))
    ap.add_argument("--peers", default=os.path.join(here, "..", "..", "shared", "bench", "peers"))
    ap.add_argument("--onnx-dir", default="/tmp/peers/onnx")
    args = ap.parse_args()

    have_ort = os.path.exists("/tmp/peers/ort/node_modules/onnxruntime-node")
    if have_ort and not os.path.exists(os.path.join(args.onnx_dir, "clip_vit_b32_image.onnx")):
        subprocess.run(["/usr/bin/python3", os.path.join(args.peers, "export_onnx.py"), args.onnx_dir], check=True,
                       capture_output=True)
    ratios = {k: [] for k in ("b1_vs_torch", "b8_vs_torch", "text_vs_torch", "b1_vs_ort", "b8_vs_ort")}
    for r in range(args.rounds):
        f = run_fmloc(args.fmloc, args.threads, args.runs)
        t = run_torch(args.peers, args.threads, args.runs)
        o = run_ort(args.peers, args.onnx_dir, args.threads, args.runs) if have_ort else None
        ratios["b1_vs_torch"].append(t["image_ms_b1"] / f["image_ms_b1"])
        ratios["b8_vs_torch"].append(f["images_per_s_b8"] / t["images_per_s_b8"])
        ratios["text_vs_torch"].append(t["text_ms_80"] / f["text_ms_80"])
        line = (f"round {r + 1}: fmloc b1 {f['image_ms_b1']:.1f} ms, b8 {f['images_per_s_b8']:.1f} img/s, "
                f"80 prompts {f['text_ms_80']:.0f} ms | torch {t['image_ms_b1']:.1f} ms, {t['images_per_s_b8']:.1f} img/s, "
                f"{t['text_ms_80']:.0f} ms")
        if o:
            ratios["b1_vs_ort"].append(o["image_ms_b1"] / f["image_ms_b1"])
            ratios["b8_vs_ort"].append(f["images_per_s_b8"] / o["images_per_s_b8"])
            line += f" | ort {o['image_ms_b1']:.1f} ms, {o['images_per_s_b8']:.1f} img/s"
        print(line, flush=True)
    print(f"medians of per-round ratios ({args.threads} threads, {f['kernel_isa']} kernels; >1 means fmloc is faster):")
    for name, values in ratios.items():
        if values:
            print(f"  {name:14s} {statistics.median(values):.2f}x   (rounds: {', '.join(f'{v:.2f}' for v in values)})")


if __name__ == "__main__":
    sys.exit(main())
