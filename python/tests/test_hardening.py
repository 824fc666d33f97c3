"""Defects of the bindings that Python code could hit: each test failed (or hung, or crashed)
before its fix."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fmloc


def run_python(code, timeout=120):
    """Runs code in a fresh interpreter with this one's fmloc; its exit status, stdout and stderr."""
    try:
        done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                              timeout=timeout, env=os.environ.copy())
    except subprocess.TimeoutExpired:
        pytest.fail(f"the interpreter hung (no exit after {timeout} s)")
    return done


@pytest.fixture(scope="module")
def clip(clip_data):
    return fmloc.Clip(str(clip_data / "tiny-a"))


def test_first_calls_from_two_threads_at_once_do_not_deadlock(clip_data):
    # pybind11 < 2.12 imported numpy on the first array check, under a static guard: the second
    # thread waited on the guard holding the GIL, the first one waited for the GIL in numpy's import.
    done = run_python(f"""
        import sys, threading
        import fmloc
        clip = fmloc.Clip({str(clip_data / "tiny-a")!r})
        start = threading.Barrier(2)
        def first_call():
            start.wait()
            try:
                clip.encode_images([3.5])  # an array check first, then fmloc.Error
            except fmloc.Error:
                pass
        threads = [threading.Thread(target=first_call) for _ in range(2)]
        for t in threads: t.start()
        for t in threads: t.join()
        print("done")
    """, timeout=60)
    assert done.returncode == 0 and "done" in done.stdout, done.stderr


def test_one_trajectory_and_one_localizer_from_four_threads(synthetic_world):
    # A Trajectory is for one thread at a time: its calls take turns; a Localizer runs them at once.
    done = run_python(f"""
        import threading
        import fmloc
        world = {str(synthetic_world)!r}
        localizer = fmloc.Localizer(world + "/map.sqlite", mode="joint")
        queries = fmloc.read_sequence(world + "/query", require_image_files=False)
        frames = [queries.frames.images[i] for i in range(20)]
        names = queries.frames.names[:20]
        expected = [[m.reference for m in l.matches] for l in localizer.localize_batch(frames, names=names)]
        trajectory = fmloc.Trajectory(localizer, filter="hmm")
        failures = []
        def work():
            try:
                for _ in range(30):
                    for frame, name in zip(frames, names):
                        trajectory.localize(frame, name=name)
                got = [[m.reference for m in l.matches] for l in localizer.localize_batch(frames, names=names)]
                assert got == expected
                trajectory.whole()
            except Exception as e:
                failures.append(repr(e))
        threads = [threading.Thread(target=work) for _ in range(4)]
        for t in threads: t.start()
        for t in threads: t.join()
        assert not failures, failures
        assert len(trajectory) == 4 * 30 * 20 == len(trajectory.whole()), len(trajectory)
        print("done")
    """)
    assert done.returncode == 0 and "done" in done.stdout, (done.returncode, done.stderr[-2000:])


@pytest.mark.parametrize("shape", [(10, 3), (1, 30), (3,)])
def test_local_scores_of_the_wrong_shape_are_refused(photo_map, shape):
    with pytest.raises(fmloc.Error, match=r"local_scores: a score array must have the shape \(queries, references\) "
                                          r"= \(queries, 10\), not \("):
        fmloc.Localizer(photo_map, mode="local", local_scores=np.zeros(shape, np.float32))
    with pytest.raises(fmloc.Error, match=r"= \(2, 10\), not \(3, 10\)"):
        fmloc.Localizer(photo_map, mode="local", local_scores=np.zeros((3, 10), np.float32),
                        local_score_queries=["a", "b"])


def test_bytearray_images_are_taken(clip, clip_data):
    data = (clip_data / "images" / "vpr_q1.jpg").read_bytes()
    assert np.array_equal(clip.encode_images(bytearray(data)), clip.encode_images(data))
    assert np.array_equal(clip.encode_images([bytearray(data)]), clip.encode_images([data]))


def test_a_side_beyond_int_is_refused_not_wrapped(clip, tmp_path):
    # A sparse file: 4 GiB of width that an int would have wrapped to 64 pixels.
    width = 2**32 + 64
    file = tmp_path / "wide.u8"
    with open(file, "wb") as f:
        f.truncate(width)
    wide = np.memmap(file, dtype=np.uint8, mode="r", shape=(1, width))
    with pytest.raises(fmloc.Error, match=f"shape 1x{width} has {width} pixels, more than max_image_pixels allows"):
        clip.encode_images(wide, format="GRAY")


def test_align_refuses_a_quaternion_that_is_not_a_unit_one(synthetic_world, tmp_path):
    reference = fmloc.read_sequence(synthetic_world / "reference", require_image_files=False)
    names = reference.frames.names[:4]
    for q in ([0, 0, 0, 0], [0, 0, 0, 2], [0.1, 0, 0, 1]):
        pairs = [(n, n, [0, 0, 0] + q) for n in names]
        with pytest.raises(fmloc.Error, match=r"pair 0: the relative pose's quaternion .* has norm [0-9.]+, not 1"):
            fmloc.align_trajectories(reference, reference, pairs)
    nearly = [0, 0, 0, 0, 0, 0, 1.0005]
    assert fmloc.align_trajectories(reference, reference, [(n, n, nearly) for n in names])["inliers"] == 4


def test_a_dtype_with_metadata_says_what_differs(clip):
    tagged = np.zeros((8, 8, 3), np.dtype(np.uint8, metadata={"unit": "lux"}))
    with pytest.raises(fmloc.Error, match=r"must have dtype uint8, not uint8 with metadata \{'unit': 'lux'\}"):
        clip.encode_images(tagged)
