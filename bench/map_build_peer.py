#!/usr/bin/python3
"""fmloc map build against the map build a PyTorch user would write, in alternating rounds.

One round times, from start to exit, `fmloc map build` of a sequence into a fresh map and
../shared/bench/peers/map_build_torch.py on the same images with the same label and room lists
(PyTorch in its fastest configuration here: OpenMP OpenBLAS with its AVX-512 kernels, glibc malloc
tuned to keep freed memory), the order of the two swapped from round to round, and prints the
per-round ratios and their median. --against-fmloc OLD compares two fmloc builds instead (before
and after a change). bench/compare_peers.py calls run_fmloc_build and run_torch_build.

Usage: bench/map_build_peer.py SEQUENCE MODEL [--rounds N] [--threads N] [--no-local-features]
       [--fmloc build/fmloc] [--against-fmloc OLD_FMLOC] [--peers DIR]
Needs python3-torch (and python3-torchvision, python3-pil) for the PyTorch side.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
LIB = "/usr/lib/x86_64-linux-gnu"
TUNED_MALLOC = "glibc.malloc.mmap_threshold=4294967295:glibc.malloc.trim_threshold=17179869184"
# What fmloc map build uses by default, given to the PyTorch pipeline too.
LABEL_FILES = [os.path.join(ROOT, "data", "coco_labels.txt"), os.path.join(ROOT, "data", "indoor_labels.txt")]
ROOM_FILE = os.path.join(ROOT, "data", "room_labels.txt")


def bench_env(**extra):
    """The environment without the OpenBLAS settings the tests pin (benchmarks only)."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    env.update(extra)
    return env


def timed(command, env):
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
    return seconds, done.stdout


def run_fmloc_build(exe, sequence, model, threads=2, local_features=False, profile=False, map_file=None):
    """Seconds of one `fmloc map build` into a fresh map (map_file, else a temporary one), start to
    exit; with profile, also its --profile report (stdout)."""
    with tempfile.TemporaryDirectory() as tmp:
        map_file = map_file or os.path.join(tmp, "map.fmloc")
        if os.path.exists(map_file):
            os.remove(map_file)
        command = [exe, "map", "build", "--model", model, "--sequence", sequence, "--out", map_file,
                   "--threads", str(threads)]
        command += [] if local_features else ["--no-local-features"]
        command += ["--profile"] if profile else []
        seconds, out = timed(command, bench_env())
    return (seconds, out) if profile else seconds


def run_torch_build(peers, sequence, threads=2):
    """Seconds of one map_build_torch.py run on the sequence, start to exit."""
    with tempfile.TemporaryDirectory() as tmp:
        command = ["/usr/bin/python3", os.path.join(peers, "map_build_torch.py"), sequence, "--labels", *LABEL_FILES,
                   "--rooms", ROOM_FILE, "--threads", str(threads), "--out", os.path.join(tmp, "map.npz")]
        seconds, _ = timed(command, bench_env(LD_LIBRARY_PATH=f"{LIB}/openblas-openmp", GLIBC_TUNABLES=TUNED_MALLOC))
    return seconds


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequence")
    ap.add_argument("model")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--no-local-features", action="store_true")
    ap.add_argument("--fmloc", default=os.path.join(ROOT, "build", "fmloc"))
    ap.add_argument("--against-fmloc", help="another fmloc executable to compare with, instead of PyTorch")
    ap.add_argument("--peers", default=os.path.join(ROOT, "..", "shared", "bench", "peers"))
    a = ap.parse_args()

    fmloc = lambda exe: run_fmloc_build(exe, a.sequence, a.model, a.threads, not a.no_local_features)
    if a.against_fmloc:
        name, peer = "fmloc " + a.against_fmloc, lambda: fmloc(a.against_fmloc)
    else:
        name, peer = "pytorch", lambda: run_torch_build(a.peers, a.sequence, a.threads)
    ratios = []
    for r in range(a.rounds):
        if r % 2 == 0:
            ours, theirs = fmloc(a.fmloc), peer()
        else:
            theirs, ours = peer(), fmloc(a.fmloc)
        ratios.append(ours / theirs)
        print(f"round {r + 1}: fmloc {ours:.2f} s, {name} {theirs:.2f} s, ratio {ratios[-1]:.3f}", flush=True)
    print(f"median of per-round time ratios fmloc / {name} ({a.threads} threads, "
          f"{'no ' if a.no_local_features else ''}local features): {statistics.median(ratios):.3f} "
          f"(rounds: {', '.join(f'{v:.3f}' for v in ratios)})")


if __name__ == "__main__":
    sys.exit(main())
