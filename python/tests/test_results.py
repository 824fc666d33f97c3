"""The result dicts keep their keys and values: a few full dicts of the synthetic floor compared
with those the bindings gave before each result type had its table of keys (results.cpp), as
written by this file's capture() with that build into data/results_before.json."""
import json
import pathlib

import numpy as np

import fmloc

BEFORE = pathlib.Path(__file__).parent / "data" / "results_before.json"


def canonical(v):
    """A value with its Python types spelled out, so that 1 and 1.0, tuples and lists, int and str
    keys stay different through JSON."""
    if isinstance(v, dict):
        return {"dict": [[canonical(k), canonical(x)] for k, x in v.items()]}
    if isinstance(v, (list, tuple)):
        return {type(v).__name__: [canonical(x) for x in v]}
    if isinstance(v, np.ndarray):
        return {"ndarray": [str(v.dtype), [canonical(x) for x in v.tolist()]]}
    if isinstance(v, float):
        return {"float": repr(v)}
    if v is None or isinstance(v, (bool, int, str)):
        return {type(v).__name__: v}
    raise TypeError(type(v))


def capture(world, tmp):
    labels = fmloc.read_label_file(world / "labels.txt")
    summary = fmloc.build_map(world / "reference", tmp / "m.fmloc", model="synthetic:office-floor", labels=labels)
    profile = summary.pop("profile")  # seconds: only its keys stay the same
    summary["profile_keys"] = list(profile)
    info = fmloc.map_info(tmp / "m.fmloc")
    info["file"] = pathlib.Path(info["file"]).name
    localizer = fmloc.Localizer(world / "map.sqlite", landmark_rule="restrict")
    queries = fmloc.read_sequence(world / "query", require_image_files=False)
    evaluation = fmloc.evaluate(world / "map.sqlite", localizer.localize_batch(queries), queries)
    study = fmloc.learn_landmarks(localizer, world / "query", search="greedy", holdout=0.5)
    tested = fmloc.test_landmarks(localizer, world / "query", study["landmarks"])
    reference = fmloc.read_sequence(world / "reference", require_image_files=False)
    folder = tmp / "shifted"
    folder.mkdir()
    rows = ["image,tx,ty,tz,qx,qy,qz,qw"]
    for name, pose in list(zip(reference.frames.names, reference.frames.poses))[:6]:
        rows.append(",".join([name] + [str(pose[k] + [10, -4, 0][k]) for k in range(3)] + [str(v) for v in pose[3:]]))
    (folder / "poses.csv").write_text("\n".join(rows) + "\n")
    pairs = [(n, n, np.array([0, 0, 0, 0, 0, 0, 1.0])) for n in reference.frames.names[:6]]
    aligned = fmloc.align_trajectories(reference, folder, pairs)
    return dict(summary=summary, info=info, evaluation=evaluation, study=study, tested=tested, aligned=aligned)


def test_result_dicts_are_those_of_before(synthetic_world, tmp_path):
    before = json.loads(BEFORE.read_text())
    now = {name: canonical(value) for name, value in capture(synthetic_world, tmp_path).items()}
    assert list(now) == list(before)
    for name in before:
        assert now[name] == before[name], name
