"""The package as a long-running program uses it: threads run while fmloc computes, memory stays
flat over many calls, Ctrl-C stops a map build cleanly and the build resumes."""
import shutil
import signal
import threading
import time

import numpy as np
import pytest

import fmloc
from conftest import run_cli


def resident_kib():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))


def test_other_python_threads_run_during_a_long_call(clip_data):
    clip = fmloc.Clip(str(clip_data / "wide-1"), threads=1)
    batch = np.random.default_rng(1).integers(0, 255, (48, 224, 224, 3), dtype=np.uint8)
    inside = threading.Event()
    counts = []

    def count():
        inside.wait()
        n = 0
        while inside.is_set():
            n += 1
        counts.append(n)

    counter = threading.Thread(target=count)
    counter.start()
    inside.set()
    clip.encode_images(batch)
    inside.clear()
    counter.join()
    # With the GIL held through the encode, the counter could run only in the interpreter's
    # switch intervals (5 ms), a handful of times at most.
    assert counts[0] > 10000, counts


def test_memory_stays_flat_over_thousands_of_calls(photo_map):
    localizer = fmloc.Localizer(photo_map)
    frame = np.random.default_rng(2).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    for _ in range(200):
        localizer.localize(frame)
    after_200 = resident_kib()
    for _ in range(1800):
        localizer.localize(frame)
    assert resident_kib() - after_200 < 20 * 1024


def photo_reference_run(clip_data, folder, copies):
    folder.mkdir()
    rows = ["image,tx,ty,tz,qx,qy,qz,qw,room"]
    for i in range(copies):
        for photo in ("vpr_q1.jpg", "pillow_flower.jpg", "vpr_q3_portrait.jpg"):
            shutil.copyfile(clip_data / "images" / photo, folder / f"{i}_{photo}")
            rows.append(f"{i}_{photo},{len(rows)},0,0,0,0,0,1,office")
    (folder / "poses.csv").write_text("\n".join(rows) + "\n")
    return folder


def test_ctrl_c_stops_a_build_that_then_resumes_to_the_same_map(clip_data, tmp_path):
    reference = photo_reference_run(clip_data, tmp_path / "ref", 40)
    model = str(clip_data / "tiny-a")
    interrupted = tmp_path / "interrupted.fmloc"
    main = threading.main_thread().ident
    ctrl_c = threading.Timer(0.5, lambda: signal.pthread_kill(main, signal.SIGINT))
    ctrl_c.start()
    with pytest.raises(KeyboardInterrupt):
        fmloc.build_map(reference, interrupted, model=model, batch_size=2)
    ctrl_c.join()
    info = fmloc.map_info(interrupted)
    assert 0 < info["described"] < info["frames"] == 120
    fmloc.build_map(reference, interrupted, model=model, batch_size=2)

    whole = tmp_path / "whole.fmloc"
    fmloc.build_map(reference, whole, model=model, batch_size=2)
    fmloc.export_map(interrupted, tmp_path / "interrupted.csv")
    fmloc.export_map(whole, tmp_path / "whole.csv")
    assert (tmp_path / "interrupted.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()


def test_progress_callables_see_the_build_and_can_stop_it(clip_data, tmp_path):
    reference = photo_reference_run(clip_data, tmp_path / "ref", 4)
    seen = []
    with pytest.raises(fmloc.Cancelled):
        fmloc.build_map(reference, tmp_path / "map.fmloc", model=str(clip_data / "tiny-a"), batch_size=3,
                        progress=lambda p: seen.append((p.step, p.done, p.total)) or len(seen) < 2)
    assert seen == [("build", 3, 12), ("build", 6, 12)]

    def failing(progress):
        raise ValueError("from the callable")

    with pytest.raises(ValueError, match="from the callable"):
        fmloc.build_map(reference, tmp_path / "map.fmloc", model=str(clip_data / "tiny-a"), batch_size=3,
                        progress=failing)
    summary = fmloc.build_map(reference, tmp_path / "map.fmloc", model=str(clip_data / "tiny-a"), progress=True)
    assert summary["frames"] == 12 and summary["already_described"] == 9  # the batch before the raise is kept
