#!/usr/bin/python3
"""Python threads against one after the other: does fmloc release the GIL so that two Python
threads localize in parallel?

Each round localizes the same frames twice with two Localizers of threads=1 each: once in two
Python threads at the same time, once one after the other, in alternating order. It prints the
per-round ratio (sequential time / parallel time; 2.0 is perfect on two free cores, 1.0 is no
parallelism) and their median. Run it on an otherwise quiet machine, without the test
environment's OpenBLAS settings:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE PYTHONPATH=build/python bench/python_threads.py [--rounds N]

Default model and frames: tiny-a and the test photos of ../shared/testdata/clip; --model and
--map take others (a map of the same model).
"""
import argparse
import pathlib
import statistics
import sys
import tempfile
import threading
import time

import fmloc

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "examples" / "python"))
from office_of_test_photos import write_office  # noqa: E402


def timed(work):
    start = time.perf_counter()
    work()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--repeat", type=int, default=20, help="passes over the query frames per thread and round")
    parser.add_argument("--model", default=str(REPO.parent / "shared" / "testdata" / "clip" / "tiny-a"))
    parser.add_argument("--mode", default="joint", choices=fmloc.MODES)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        reference, query = write_office(REPO.parent / "shared" / "testdata" / "clip" / "images", tmp)
        fmloc.build_map(reference, pathlib.Path(tmp) / "map.fmloc", model=args.model)
        the_map = fmloc.Map(pathlib.Path(tmp) / "map.fmloc")
        frames = [p.read_bytes() for p in sorted(query.glob("*.*")) if p.suffix != ".csv"] * args.repeat
        localizers = [fmloc.Localizer(the_map, mode=args.mode, threads=1) for _ in range(2)]
        for localizer in localizers:
            localizer.localize_batch(frames[:2])  # load the model and touch the buffers first

        def one_after_the_other():
            for localizer in localizers:
                localizer.localize_batch(frames)

        def in_two_threads():
            threads = [threading.Thread(target=localizer.localize_batch, args=(frames,)) for localizer in localizers]
            for t in threads:
                t.start()
            for t in threads:
                t.join()

        ratios = []
        for r in range(args.rounds):
            if r % 2 == 0:
                sequential, parallel = timed(one_after_the_other), timed(in_two_threads)
            else:
                parallel, sequential = timed(in_two_threads), timed(one_after_the_other)
            ratios.append(sequential / parallel)
            print(f"round {r + 1}: sequential {sequential:.3f} s, two threads {parallel:.3f} s, "
                  f"ratio {ratios[-1]:.2f}", flush=True)
        print(f"median ratio (sequential / two threads) over {args.rounds} rounds: {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
