"""fmloc: vision-based robot localization with foundation models.

The C++ engine of fmloc (CLIP objects, a room from a language model, FM-Loc's semantic
similarity, local features and the paper's joint rule) with numpy arrays in and out::

    import fmloc
    fmloc.build_map("office/reference", "office.fmloc", model="clip-vit-base-patch32", progress=True)
    localizer = fmloc.Localizer(fmloc.Map("office.fmloc"))
    where = localizer.localize(frame_rgb)          # a path, JPEG/PNG bytes or an HxWx3 uint8 array
    print(where.room, where.matches[0].reference, where.matches[0].pose)

Errors are fmloc.Error (a RuntimeError) with the engine's one-line message. Every computation
releases the GIL, so Python threads localize in parallel.
"""

import sys
import time

from ._fmloc import (
    Cancelled,
    Clip,
    Error,
    Frames,
    Localization,
    Localizer,
    Map,
    Match,
    Progress,
    Sequence,
    Trajectory,
    __version__,
    add_labels,
    align_trajectories,
    build_map,
    compare_modes,
    comparison_markdown,
    default_object_labels,
    default_room_labels,
    evaluate,
    export_map,
    learn_landmarks,
    learn_landmarks_from_map,
    map_info,
    read_label_file,
    read_landmark_file,
    read_sequence,
    recall_comparison_markdown,
    suggest_labels,
    test_landmarks,
    time_order,
    to_markdown,
    write_results_csv,
)

MODES = ("semantic", "local", "joint", "clip-global")


class ProgressBar:
    """A progress= callable that draws one line on stderr, at most 10 times a second."""

    def __init__(self, stream=None, interval=0.1):
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self._last = 0.0
        self._step = None

    def __call__(self, progress):
        now = time.monotonic()
        finished = progress.done == progress.total
        if progress.step == self._step and not finished and now - self._last < self.interval:
            return None
        self._step, self._last = progress.step, now
        rate = progress.processed / progress.seconds if progress.seconds > 0 else 0.0
        width = 24
        filled = width * progress.done // max(progress.total, 1)
        self.stream.write(f"\r{progress.step:<15} [{'#' * filled}{'-' * (width - filled)}] "
                          f"{progress.done}/{progress.total} frames, {rate:.1f}/s")
        if finished:
            self.stream.write("\n")
        self.stream.flush()
        return None


__all__ = [name for name in dir() if not name.startswith("_") and name not in ("sys", "time")]
