#!/usr/bin/python3
"""fmloc's CLIP engine against its peers, side by side on this machine, in alternating rounds.

Each round runs, for every geometry (ViT-B/32, B/16, L/14 with random weights), `fmloc bench clip
--json`, PyTorch (../shared/bench/peers/clip_torch.py in its fastest configuration here: OpenMP
OpenBLAS, glibc malloc tuned to keep freed memory) and ONNX Runtime (ort_bench.js on the exported
image encoder), all with the same thread count; with --map-build it also times a whole map build
against the PyTorch pipeline (bench/map_build_peer.py); with --patchnetvlad it also times
`fmloc patchnetvlad extract` and `match` against the official Patch-NetVLAD code for every preset
(bench/patchnetvlad_peer.py), the two codes' order swapped from round to round. It prints the
per-round ratios, then one
table of their medians with the CPU model, the instruction set and the FMA peak measured in the
same run. Host load moves two-thread timings by 20-30% here, so only ratios measured in the same
round are compared, and no absolute time is quoted in the table.

Usage: bench/compare_peers.py [--rounds N] [--threads N] [--geometries b32,b16,l14] [--map-build]
       [--patchnetvlad] (--geometries "" --map-build: the map-build comparison only)
       [--sequence DIR] [--model DIR] [--patchnetvlad-work DIR] [--patchnetvlad-images N]
Needs: python3-torch, python3-onnx, libopenblas0-openmp, gcc, and npm's onnxruntime-node in
/tmp/peers/ort (see the peers' README); ONNX Runtime is skipped when it is not installed.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

import patchnetvlad_peer as pnv
from map_build_peer import LIB, TUNED_MALLOC, bench_env, run_fmloc_build, run_torch_build

ORT_MODULES = "/tmp/peers/ort/node_modules"

# fmloc bench clip's flags for the geometries the peers know (the text tower only matters for b32's
# prompt timing, but each follows the real model).
GEOMETRIES = {
    "b32": [],
    "b16": ["--patch-size", "16"],
    "l14": ["--patch-size", "14", "--vision-width", "1024", "--vision-layers", "24", "--vision-heads", "16",
            "--text-width", "768", "--text-heads", "12", "--embed-dim", "768"],
}
NAMES = {"b32": "ViT-B/32", "b16": "ViT-B/16", "l14": "ViT-L/14"}


def cpu_description():
    fields = {}
    for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    flags = fields.get("Flags", "").split()
    isa = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "no AVX2"
    if "avx512_bf16" in flags:
        isa += " (avx512_bf16)"
    model = f"{fields.get('Model name', '?')} (family {fields.get('CPU family', '?')} model {fields.get('Model', '?')})"
    return model, isa, "avx512f" in flags


def fma_peak(peers, threads, avx512):
    """The fp32 FMA peak of this machine at `threads` threads, GFLOP/s, from the peers' own programs."""
    exe = os.path.join(tempfile.gettempdir(), "fmloc-fma-peak" + ("" if avx512 else "-avx2"))
    if avx512:
        subprocess.run(["gcc", "-O2", "-mavx512f", "-mfma", "-pthread", os.path.join(peers, "fma_peak.c"), "-o", exe],
                       check=True)
        out = subprocess.run([exe, str(threads)], check=True, capture_output=True, text=True).stdout
        return float(re.findall(r"zmm=([0-9.]+)", out)[-1])
    subprocess.run(["gcc", "-O2", "-mavx2", "-mfma", "-fopenmp", os.path.join(peers, "fma_peak_avx2.c"), "-o", exe],
                   check=True)
    out = subprocess.run([exe], check=True, capture_output=True, text=True,
                         env=bench_env(OMP_NUM_THREADS=str(threads))).stdout
    return float(re.findall(r"peak ([0-9.]+)", out)[-1])


def run_fmloc(exe, geometry, threads, runs):
    out = subprocess.run([exe, "bench", "clip", "--json", "--threads", str(threads), "--runs", str(runs), "--batch", "8"]
                         + GEOMETRIES[geometry], env=bench_env(), check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_torch(peers, geometry, threads, runs):
    cases = "img1,img8,txt80" if geometry == "b32" else "img1,img8"
    with tempfile.NamedTemporaryFile(suffix=".jsonl") as f:
        subprocess.run(["/usr/bin/python3", os.path.join(peers, "clip_torch.py"), "--threads", str(threads),
                        "--geometry", geometry, "--cases", cases, "--runs", str(runs), "--json", f.name,
                        "--label", "torch"],
                       env=bench_env(LD_LIBRARY_PATH=f"{LIB}/openblas-openmp", GLIBC_TUNABLES=TUNED_MALLOC),
                       check=True, capture_output=True)
        rows = {r["case"]: r for r in map(json.loads, open(f.name))}
    result = {"image_ms_b1": rows["img1"]["median_s"] * 1e3, "images_per_s_b8": rows["img8"]["items_per_s"]}
    if "txt80" in rows:
        result["text_ms_80"] = rows["txt80"]["median_s"] * 1e3
    return result


def run_ort(peers, model_dir, threads, runs):
    with tempfile.NamedTemporaryFile(suffix=".jsonl") as f:
        subprocess.run(["node", os.path.join(peers, "ort_bench.js"), model_dir, "--threads", str(threads),
                        "--batches", "1,8", "--runs", str(runs), "--json", f.name],
                       env=bench_env(ORT_NODE_MODULES=ORT_MODULES), check=True, capture_output=True)
        rows = {r["case"]: r for r in map(json.loads, open(f.name))}
    return {"image_ms_b1": rows["img1"]["median_s"] * 1e3, "images_per_s_b8": rows["img8"]["items_per_s"]}


def onnx_model(peers, base, geometry):
    directory = f"{base}-{geometry}"
    name = "clip_vit_b32_image.onnx" if geometry == "b32" else f"clip_vit_{geometry}_image.onnx"
    if not os.path.exists(os.path.join(directory, name)):
        subprocess.run(["/usr/bin/python3", os.path.join(peers, "export_onnx.py"), directory, "--geometry", geometry],
                       check=True, capture_output=True)
    return directory


def median(values):
    return statistics.median(values) if values else None


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=10, help="timed runs per case (L/14 uses half)")
    ap.add_argument("--geometries", default="b32,b16,l14")
    ap.add_argument("--map-build", action="store_true", help="also time map build against the PyTorch pipeline")
    ap.add_argument("--fmloc", default=os.path.join(here, "..", "build", "fmloc"))
    ap.add_argument("--peers", default=os.path.join(here, "..", "..", "shared", "bench", "peers"))
    ap.add_argument("--onnx-dir", default="/tmp/peers/onnx", help="exported models go to DIR-<geometry>")
    ap.add_argument("--sequence", default="/tmp/peers/seq200", help="map build: made by make_sequence.py if missing")
    ap.add_argument("--model", default="/tmp/peers/hfclip", help="map build: made by make_hf_clip.py if missing")
    ap.add_argument("--patchnetvlad", action="store_true",
                    help="also time Patch-NetVLAD extraction and matching against the official code")
    ap.add_argument("--patchnetvlad-work", default="/tmp/peers/patchnetvlad",
                    help="Patch-NetVLAD: random-weight checkpoints (made if missing), configurations and outputs")
    ap.add_argument("--patchnetvlad-images", type=int, default=3, help="Patch-NetVLAD: how many test photos")
    args = ap.parse_args()
    geometries = [g for g in args.geometries.split(",") if g]  # --geometries "": the map build only
    for g in geometries:
        if g not in GEOMETRIES:
            sys.exit(f"compare_peers.py: unknown geometry '{g}' (b32, b16 or l14)")

    model, isa, avx512 = cpu_description()
    peak = fma_peak(args.peers, args.threads, avx512)
    print(f"CPU: {model}, {isa}; fp32 FMA peak {peak:.0f} GFLOP/s at {args.threads} threads", flush=True)
    have_ort = os.path.exists(os.path.join(ORT_MODULES, "onnxruntime-node"))
    onnx_dirs = {g: onnx_model(args.peers, args.onnx_dir, g) for g in geometries} if have_ort else {}
    if args.map_build:
        for script, path in (("make_sequence.py", args.sequence), ("make_hf_clip.py", args.model)):
            if not os.path.exists(path):
                subprocess.run(["/usr/bin/python3", os.path.join(args.peers, script), path], check=True,
                               capture_output=True)
        images = sum(1 for f in os.listdir(args.sequence) if f.endswith(".jpg"))
    if args.patchnetvlad:
        photos = os.path.join(args.peers, "..", "..", "testdata", "patchnetvlad", "images")
        photos = sorted(os.path.join(photos, f) for f in os.listdir(photos) if f.endswith(".jpg"))[:args.patchnetvlad_images]
        listing = pnv.setup(args.peers, args.patchnetvlad_work, photos)
        pnv_ratios = {(p, case, against): [] for p in pnv.PRESETS for case in ("extract", "match")
                      for against in ("wall", "main")}
        pnv_rss = {}
        pnv_bytes = {}

    ratios = {g: {k: [] for k in ("b1_vs_ort", "b8_vs_ort", "b1_vs_torch", "b8_vs_torch", "text_vs_torch",
                                  "b8_peak_share")} for g in geometries}
    map_ratios = []
    kernels = "?"
    for r in range(args.rounds):
        for g in geometries:
            runs = max(3, args.runs // 2) if g == "l14" else args.runs
            f = run_fmloc(args.fmloc, g, args.threads, runs)
            t = run_torch(args.peers, g, args.threads, runs)
            o = run_ort(args.peers, onnx_dirs[g], args.threads, runs) if have_ort else None
            kernels = f["kernel_isa"]
            q = ratios[g]
            q["b1_vs_torch"].append(t["image_ms_b1"] / f["image_ms_b1"])
            q["b8_vs_torch"].append(f["images_per_s_b8"] / t["images_per_s_b8"])
            q["b8_peak_share"].append(f["gflops_b8"] / peak)
            line = (f"round {r + 1} {NAMES[g]}: fmloc b1 {f['image_ms_b1']:.1f} ms, b8 {f['images_per_s_b8']:.1f} img/s"
                    f" ({f['gflops_b8']:.0f} GFLOP/s) | torch {t['image_ms_b1']:.1f} ms, {t['images_per_s_b8']:.1f} img/s")
            if "text_ms_80" in t:
                q["text_vs_torch"].append(t["text_ms_80"] / f["text_ms_80"])
                line += f" | 80 prompts fmloc {f['text_ms_80']:.0f} ms, torch {t['text_ms_80']:.0f} ms"
            if o:
                q["b1_vs_ort"].append(o["image_ms_b1"] / f["image_ms_b1"])
                q["b8_vs_ort"].append(f["images_per_s_b8"] / o["images_per_s_b8"])
                line += f" | ort {o['image_ms_b1']:.1f} ms, {o['images_per_s_b8']:.1f} img/s"
            print(line, flush=True)
        if args.map_build:
            fmloc_s = run_fmloc_build(args.fmloc, args.sequence, args.model, args.threads)
            torch_s = run_torch_build(args.peers, args.sequence, args.threads)
            map_ratios.append(fmloc_s / torch_s)
            print(f"round {r + 1} map build --no-local-features of {images} images: fmloc {fmloc_s:.1f} s, "
                  f"PyTorch {torch_s:.1f} s", flush=True)
        if args.patchnetvlad:
            work = args.patchnetvlad_work
            for preset in pnv.PRESETS:
                features = os.path.join(work, f"official-{preset}")
                cases = {
                    ("extract", "fmloc"): lambda: pnv.fmloc_extract(args.fmloc, work, preset, listing,
                                                                    os.path.join(work, f"fmloc-{preset}"), args.threads),
                    ("extract", "official"): lambda: pnv.official_extract(args.peers, work, preset, listing, features,
                                                                          args.threads),
                    ("match", "fmloc"): lambda: pnv.fmloc_match(args.fmloc, preset, listing, features,
                                                                os.path.join(work, f"fmloc-match-{preset}"), args.threads),
                    ("match", "official"): lambda: pnv.official_match(args.peers, work, preset, listing, features,
                                                                      os.path.join(work, f"official-match-{preset}"),
                                                                      args.threads),
                }
                for case in ("extract", "match"):
                    order = ("fmloc", "official") if r % 2 == 0 else ("official", "fmloc")
                    got = {who: cases[(case, who)]() for who in order}
                    (f_s, f_rss), (o_s, o_rss, o_main) = got["fmloc"], got["official"]
                    pnv_ratios[(preset, case, "wall")].append(o_s / f_s)
                    pnv_ratios[(preset, case, "main")].append(o_main / f_s)
                    for who, rss in (("fmloc", f_rss), ("official", o_rss)):
                        pnv_rss[(preset, case, who)] = max(pnv_rss.get((preset, case, who), 0), rss)
                    print(f"round {r + 1} Patch-NetVLAD {preset} {case} of {len(photos)} images: fmloc {f_s:.1f} s "
                          f"({f_rss:.0f} MiB) | official {o_s:.1f} s, main() {o_main:.1f} s ({o_rss:.0f} MiB)", flush=True)
                pnv_bytes[preset] = pnv.feature_bytes_per_image(os.path.join(work, f"fmloc-{preset}"), len(photos))

    def cell(values, fmt="{:.2f}x"):
        return fmt.format(median(values)) if values else "-"

    print()
    kernel_note = f"oneDNN kernels {kernels}, " if geometries else ""
    print(f"Medians of per-round ratios over {args.rounds} rounds; {model}, {isa}, {args.threads} threads, fp32, "
          f"{kernel_note}FMA peak {peak:.0f} GFLOP/s. >1 means fmloc is faster.")
    if geometries:
        print()
        print("| geometry | batch 1 vs ONNX Runtime | batch 8 vs ONNX Runtime | batch 1 vs PyTorch | batch 8 vs PyTorch "
              "| batch 8, share of FMA peak | 80 prompts vs PyTorch |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
    for g in geometries:
        q = ratios[g]
        print(f"| {NAMES[g]} | {cell(q['b1_vs_ort'])} | {cell(q['b8_vs_ort'])} | {cell(q['b1_vs_torch'])} | "
              f"{cell(q['b8_vs_torch'])} | {cell([100 * v for v in q['b8_peak_share']], '{:.0f} %')} | "
              f"{cell(q['text_vs_torch'])} |")
    if map_ratios:
        print()
        print(f"map build --no-local-features of {images} images, start to exit: fmloc takes "
              f"{median(map_ratios):.2f}x the PyTorch pipeline's time (rounds: "
              f"{', '.join(f'{v:.2f}' for v in map_ratios)})")
    if args.patchnetvlad:
        print()
        print(f"Patch-NetVLAD, {len(photos)} photos resized to 640x480, every one a query against all; matching on the "
              "official features. Speed-up = official time / fmloc time (start to exit; 'main()': the official "
              "runner's main() only, its imports left out). Peak memory: max RSS.")
        print()
        print("| preset | extract speed-up | extract vs main() | match speed-up | match vs main() | "
              "extract peak memory fmloc / official | match peak memory fmloc / official | features per image |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for p in pnv.PRESETS:
            memory = {case: f"{pnv_rss[(p, case, 'fmloc')]:.0f} / {pnv_rss[(p, case, 'official')]:.0f} MiB"
                      for case in ("extract", "match")}
            print(f"| {p} | {cell(pnv_ratios[(p, 'extract', 'wall')])} | {cell(pnv_ratios[(p, 'extract', 'main')])} | "
                  f"{cell(pnv_ratios[(p, 'match', 'wall')])} | {cell(pnv_ratios[(p, 'match', 'main')])} | "
                  f"{memory['extract']} | {memory['match']} | {pnv_bytes[p] / 1e6:.2f} MB |")


if __name__ == "__main__":
    sys.exit(main())
