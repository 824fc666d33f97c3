"""fmloc patchnetvlad extract and match against the official Patch-NetVLAD code, for bench/compare_peers.py.

The official code is ../shared/bench/peers/patchnetvlad/official (pinned, unmodified), run by its
run_official.py on Debian's PyTorch, in the configuration the CLIP peers use (OpenMP OpenBLAS,
glibc malloc tuned to keep freed memory). Its checkpoints are make_checkpoint.py's random weights
at the official sizes (64 clusters; 4096, 512 and 128 PCA dimensions), made once into a work
folder. Each case is timed from start to exit under /usr/bin/time -v, which gives its peak memory;
the official runner's own time of main() (its imports left out) is kept too. Matching runs both
codes on the official code's features, every image a query against every image.
"""
import os
import re
import shutil
import subprocess
import time

from map_build_peer import LIB, TUNED_MALLOC, bench_env

PRESETS = {"performance": 4096, "speed": 512, "storage": 128}


def _run(command, env, cwd=None):
    """(seconds start to exit, max RSS in MiB, stderr) of one command under /usr/bin/time -v."""
    start = time.perf_counter()
    done = subprocess.run(["/usr/bin/time", "-v", *command], env=env, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
    rss_kib = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr).group(1))
    return seconds, rss_kib / 1024, done.stderr


def _official_env(threads):
    return bench_env(LD_LIBRARY_PATH=f"{LIB}/openblas-openmp", GLIBC_TUNABLES=TUNED_MALLOC,
                     FMLOC_PEER_THREADS=str(threads))


def setup(peers, work, images):
    """Checkpoints, one official .ini per preset and the image list in `work` (made where missing);
    returns the list's path."""
    peer = os.path.join(peers, "patchnetvlad")
    os.makedirs(os.path.join(work, "models"), exist_ok=True)
    for preset, pcs in PRESETS.items():
        checkpoint = os.path.join(work, "models", f"bench_WPCA{pcs}.pth.tar")
        if not os.path.exists(checkpoint):
            subprocess.run(["/usr/bin/python3", os.path.join(peer, "make_checkpoint.py"), checkpoint + ".part",
                            "--clusters", "64", "--pcs", str(pcs)], check=True, capture_output=True)
            os.replace(checkpoint + ".part", checkpoint)
        text = open(os.path.join(peer, "official", "patchnetvlad", "configs", f"{preset}.ini")).read()
        text = re.sub(r"(?m)^resumepath = .*$", f"resumepath = {os.path.join(work, 'models', 'bench_WPCA')}", text)
        with open(os.path.join(work, f"{preset}.ini"), "w") as f:
            f.write(text)
    listing = os.path.join(work, "images.txt")
    with open(listing, "w") as f:
        f.writelines(os.path.abspath(image) + "\n" for image in images)
    return listing


def checkpoint_path(work, preset):
    return os.path.join(work, "models", f"bench_WPCA{PRESETS[preset]}.pth.tar")


def official_extract(peers, work, preset, listing, out, threads):
    shutil.rmtree(out, ignore_errors=True)
    seconds, rss, err = _run(["/usr/bin/python3", os.path.join(peers, "patchnetvlad", "run_official.py"), "extract",
                              "--config_path", os.path.join(work, f"{preset}.ini"), "--dataset_file_path", listing,
                              "--output_features_dir", out, "--nocuda"], _official_env(threads), cwd=work)
    return seconds, rss, float(re.search(r"run_official extract: ([0-9.]+) s", err).group(1))


def fmloc_extract(exe, work, preset, listing, out, threads):
    shutil.rmtree(out, ignore_errors=True)
    seconds, rss, _ = _run([exe, "patchnetvlad", "extract", "--checkpoint", checkpoint_path(work, preset),
                            "--patchnetvlad-config", preset, "--images", listing, "--out", out, "--threads", str(threads)],
                           bench_env())
    return seconds, rss


def official_match(peers, work, preset, listing, features, out, threads):
    shutil.rmtree(out, ignore_errors=True)
    seconds, rss, err = _run(["/usr/bin/python3", os.path.join(peers, "patchnetvlad", "run_official.py"), "match",
                              "--config_path", os.path.join(work, f"{preset}.ini"), "--query_file_path", listing,
                              "--index_file_path", listing, "--query_input_features_dir", features,
                              "--index_input_features_dir", features, "--result_save_folder", out, "--nocuda"],
                             _official_env(threads), cwd=work)
    return seconds, rss, float(re.search(r"run_official match: ([0-9.]+) s", err).group(1))


def fmloc_match(exe, preset, listing, features, out, threads):
    shutil.rmtree(out, ignore_errors=True)
    seconds, rss, _ = _run([exe, "patchnetvlad", "match", "--patchnetvlad-config", preset, "--query-images", listing,
                            "--index-images", listing, "--query-features", features, "--index-features", features,
                            "--out", out, "--threads", str(threads)], bench_env())
    return seconds, rss


def feature_bytes_per_image(features, images):
    """Bytes of one image's features as the official code stores them: its patch files (with their
    .npy headers) and its row of globalfeats.npy."""
    total = os.path.getsize(os.path.join(features, "globalfeats.npy"))
    for name in os.listdir(features):
        if name.startswith("patchfeats_"):
            total += os.path.getsize(os.path.join(features, name))
    return total / images
