"""build_map and Localizer give what the fmloc command gives, byte for byte in its files: on the
synthetic office floor and on tiny-a with the test photos, in every mode."""
import http.server
import json
import threading

import numpy as np
import pytest

import fmloc
from conftest import run_cli


def localized_file(localizer, sequence, path, mode):
    """RESULTS.csv of the sequence as `fmloc localize` computes it: the joint rule normalizes over
    the whole trajectory, the other modes take each frame on its own."""
    queries = fmloc.read_queries(localizer.map, sequence)
    if mode == "joint":
        trajectory = fmloc.Trajectory(localizer)
        trajectory.localize_batch(queries)
        localized = trajectory.whole()
    else:
        localized = localizer.localize_batch(queries)
    fmloc.write_results_csv(path, dict(zip(queries.frames.names, localized)))
    return localized


@pytest.mark.parametrize("mode", ["semantic", "joint"])
def test_several_maps_localize_as_the_command_does(synthetic_world, tmp_path, mode):
    world = synthetic_world
    labels = fmloc.read_label_file(world / "labels.txt")
    rows = (world / "reference" / "poses.csv").read_text().splitlines(keepends=True)
    half = (len(rows) - 1) // 2
    for name, part in (("a", rows[1:half + 1]), ("b", rows[half + 1:])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "poses.csv").write_text(rows[0] + "".join(part))
        fmloc.build_map(tmp_path / name, tmp_path / f"{name}.fmloc", model="synthetic:office-floor", labels=labels)
    localizer = fmloc.Localizer([tmp_path / "a.fmloc", fmloc.Map(tmp_path / "b.fmloc")], mode=mode)
    assert [m.file for m in localizer.maps] == [str(tmp_path / "a.fmloc"), str(tmp_path / "b.fmloc")]
    localized = localized_file(localizer, world / "query", tmp_path / "python-results.csv", mode)
    assert {m.map for l in localized for m in l.matches} == {"a.fmloc", "b.fmloc"}
    run_cli("localize", "--map", tmp_path / "a.fmloc", "--map", tmp_path / "b.fmloc", "--sequence", world / "query",
            "--mode", mode, "--out", tmp_path / "cli-results.csv")
    assert (tmp_path / "python-results.csv").read_bytes() == (tmp_path / "cli-results.csv").read_bytes()


@pytest.mark.parametrize("mode", fmloc.MODES)
def test_the_synthetic_floor_localizes_as_the_command_does(synthetic_world, tmp_path, mode):
    world = synthetic_world
    labels = fmloc.read_label_file(world / "labels.txt")
    built = tmp_path / "map.fmloc"
    summary = fmloc.build_map(world / "reference", built, model="synthetic:office-floor", labels=labels)
    profile = summary.pop("profile")
    assert summary == {"frames": 200, "encoded": 200, "already_described": 0, "featured": 0}  # no image files
    assert profile["total_s"] >= profile["encode_s"] >= 0 and profile["steady_frames"] == 200
    fmloc.export_map(built, tmp_path / "python.csv")
    run_cli("map", "export", world / "map.sqlite", "--out", tmp_path / "cli.csv")
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()

    localizer = fmloc.Localizer(fmloc.Map(built), mode=mode)
    localized_file(localizer, world / "query", tmp_path / "python-results.csv", mode)
    run_cli("localize", "--map", built, "--sequence", world / "query", "--mode", mode, "--out", tmp_path / "cli-results.csv")
    assert (tmp_path / "python-results.csv").read_bytes() == (tmp_path / "cli-results.csv").read_bytes()


@pytest.mark.parametrize("mode", fmloc.MODES)
def test_photos_localize_as_the_command_does(photo_sequences, photo_map, tmp_path, mode, clip_data):
    reference, query = photo_sequences
    built = tmp_path / "tiny.fmloc"
    fmloc.build_map(reference, built, model=str(clip_data / "tiny-a"), batch_size=3)
    fmloc.export_map(built, tmp_path / "python.csv")
    run_cli("map", "export", photo_map, "--out", tmp_path / "cli.csv")
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()

    localizer = fmloc.Localizer(built, mode=mode, top_n=4)
    localized = localized_file(localizer, query, tmp_path / "python-results.csv", mode)
    run_cli("localize", "--map", built, "--sequence", query, "--mode", mode, "--top-n", "4", "--out",
            tmp_path / "cli-results.csv")
    assert (tmp_path / "python-results.csv").read_bytes() == (tmp_path / "cli-results.csv").read_bytes()

    # One frame in memory is the same frame as its file.
    first = query / "pillow_hopper_gray.jpg"
    alone = localizer.localize(first.read_bytes(), name=first.name)
    assert [m.reference for m in alone.matches] == [m.reference for m in localizer.localize(first).matches]
    if mode != "joint":  # joint on its own normalizes by the frame's own best match
        assert [(m.reference, m.score) for m in alone.matches] == [(m.reference, m.score) for m in localized[0].matches]


def test_results_are_plain_python_values(photo_map, photo_sequences):
    localizer = fmloc.Localizer(fmloc.Map(photo_map))
    where = localizer.localize(photo_sequences[1] / "vpr_q3_portrait.jpg")
    assert where.known and isinstance(where.room, str)
    assert len(where.objects) == 5 and all(isinstance(l, str) and 0 < s <= 1 for l, s in where.objects)
    best = where.matches[0]
    assert best.pose.shape == (7,) and best.score == pytest.approx(best.s_obj + best.s_room)
    m = fmloc.Map(photo_map)
    assert len(m) == 10 and m.frames.poses.shape == (10, 7) and m.frames.rooms[0] == "kitchen"
    assert m.embeddings().shape == (10, 32)
    assert m.info()["frames"] == 10 and m.labels == fmloc.default_object_labels()


def test_scores_cover_every_reference_in_map_order(photo_map, photo_sequences):
    frame = photo_sequences[1] / "vpr_q3_portrait.jpg"
    semantic = fmloc.Localizer(photo_map, top_n=3)
    scores = semantic.scores(frame)
    assert scores.shape == (10,) and scores.dtype == np.float32
    names = fmloc.Map(photo_map).frames.names
    best = semantic.localize(frame).matches
    assert [names[i] for i in np.argsort(-scores, kind="stable")[:3]] == [m.reference for m in best]
    np.testing.assert_allclose(np.sort(scores)[::-1][:3], [m.score for m in best], rtol=1e-6)
    assert semantic.scores([frame, frame]).shape == (2, 10)
    glob = fmloc.Localizer(photo_map, mode="clip-global").scores(frame)
    embeddings = fmloc.Map(photo_map).embeddings()
    query = fmloc.Clip(str(fmloc.Map(photo_map).model)).encode_images(frame, normalize=True)[0]
    np.testing.assert_allclose(glob, embeddings @ query, atol=1e-5)


def test_local_scores_from_an_array(photo_map, photo_sequences):
    queries = fmloc.read_sequence(photo_sequences[1])
    given = np.zeros((3, 10), np.float32)
    given[:, 7] = 50  # every query's best local match is reference 7
    localizer = fmloc.Localizer(photo_map, mode="local", local_scores=given)
    names = fmloc.Map(photo_map).frames.names
    assert all(l.matches[0].reference == names[7] for l in localizer.localize_batch(queries))


def test_evaluate_gives_the_numbers_of_fmloc_eval(photo_map, photo_sequences, tmp_path):
    reference, query = photo_sequences
    results = tmp_path / "results.csv"
    run_cli("localize", "--map", photo_map, "--sequence", query, "--out", results)
    from_file = fmloc.evaluate(photo_map, results, query)
    localizer = fmloc.Localizer(photo_map)
    localized = localizer.localize_batch(fmloc.read_sequence(query))
    assert fmloc.evaluate(fmloc.Map(photo_map), localized, query) == from_file
    total = from_file["total"]
    assert total["queries"] == 3 and set(total["recall_pct"]) == {1, 5, 10}
    printed = run_cli("eval", "--map", photo_map, "--results", results, "--sequence", query).stdout
    assert fmloc.to_markdown(from_file, "fmloc eval: results.csv") in printed

    compared = fmloc.compare_modes(localizer, query)
    assert list(compared) == list(fmloc.MODES)
    assert "| semantic |" in fmloc.recall_comparison_markdown(compared)
    assert "semantic" in fmloc.comparison_markdown(compared)


def test_evaluate_reads_hloc_poses_as_6dof_estimates(photo_map, photo_sequences, tmp_path):
    query = photo_sequences[1]
    frames = fmloc.read_sequence(query).frames
    # hloc's utils/io.py write_poses: name qw qx qy qz tx ty tz, camera-from-world; here the ground
    # truth turned around: R^T (the conjugate) and -R^T t.
    lines = []
    for name, pose in zip(frames.names, frames.poses):
        t, (x, y, z, w) = pose[:3], pose[3:]
        v = np.array([-x, -y, -z])
        r_t = t + 2 * np.cross(v, np.cross(v, t) + w * t)
        lines.append(f"{name} {w} {-x} {-y} {-z} {-r_t[0]} {-r_t[1]} {-r_t[2]}\n")
    (tmp_path / "results.txt").write_text("".join(lines))
    result = fmloc.evaluate(photo_map, tmp_path / "results.txt", query, results_format="hloc-poses")
    assert result["total"]["pose_estimated"] == 3
    assert result["total"]["pose_translation_error_m"]["mean"] < 1e-9
    assert result["total"]["pose_recall_pct"] == [100.0, 100.0, 100.0]
    assert "#### Error of the 6-DoF pose estimates" in fmloc.to_markdown(result)
    assert fmloc.evaluate(photo_map, tmp_path / "results.txt", query) == result  # auto


def test_landmarks_are_those_of_fmloc_landmarks_learn(synthetic_world, tmp_path):
    world = synthetic_world
    localizer = fmloc.Localizer(world / "map.sqlite", landmark_rule="restrict")
    study = fmloc.learn_landmarks(localizer, world / "query", search="greedy", holdout=0.5)
    run_cli("landmarks", "learn", "--map", world / "map.sqlite", "--sequence", world / "query", "--search", "greedy",
            "--holdout", "0.5", "--landmark-rule", "restrict", "--out", tmp_path / "landmarks.txt")
    assert fmloc.read_landmark_file(tmp_path / "landmarks.txt") == (study["landmarks"], "restrict")
    assert study["rule"] == "restrict" and study["search"] == "greedy" and study["held_out"]["queries"] > 0
    assert len(study["steps"]) == len(study["labels"]) - len(study["landmarks"])
    tested = fmloc.test_landmarks(localizer, world / "query", study["landmarks"])
    assert tested["queries"] == study["learning"]["queries"] + study["held_out"]["queries"]
    with pytest.raises(fmloc.Error, match="rule"):
        fmloc.Localizer(world / "map.sqlite", landmark_rule="sometimes")


class _CompletionsServer(http.server.ThreadingHTTPServer):
    """A stand-in OpenAI-compatible server on 127.0.0.1: /v1/completions answers every prompt with
    n choices that name objects of the room the prompt asks about."""

    def __init__(self):
        super().__init__(("127.0.0.1", 0), _CompletionsHandler)
        self.requests = 0


class _CompletionsHandler(http.server.BaseHTTPRequestHandler):
    OBJECTS = {"kitchen": "1. Stove\n2. a refrigerator\n3. Chair", "bedroom": "wardrobe, the bed, nightstand"}

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        self.server.requests += 1
        room = next(r for r in self.OBJECTS if r in body["prompt"])
        answer = {"object": "text_completion", "model": body["model"],
                  "choices": [{"index": i, "text": self.OBJECTS[room], "finish_reason": "stop"}
                              for i in range(body.get("n", 1))]}
        data = json.dumps(answer).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args):
        pass


def test_label_suggestions_are_those_of_fmloc_labels_suggest(tmp_path):
    server = _CompletionsServer()
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}"
        (tmp_path / "rooms.txt").write_text("kitchen\nbedroom\n")
        found = fmloc.suggest_labels(llm_url=url, llm_model="m", rooms=["kitchen", "bedroom"], per_room=3)
        assert found["labels"] == ["stove", "wardrobe", "nightstand"]  # refrigerator, chair, bed: COCO's
        assert [r["known"] for r in found["rooms"]] == [["refrigerator", "chair"], ["bed"]]
        run_cli("labels", "suggest", "--llm-url", url, "--llm-model", "m", "--rooms", tmp_path / "rooms.txt",
                "--per-room", "3", "--answer-cache", tmp_path / "answers.sqlite", "--out", tmp_path / "labels.txt")
        assert (tmp_path / "labels.txt").read_text() == found["text"]
        with pytest.raises(fmloc.Error, match="127.0.0.1:1"):
            fmloc.suggest_labels(llm_url="http://127.0.0.1:1", llm_model="m", rooms=["kitchen"], server_deadline_s=2)
    finally:
        server.shutdown()


def test_filtered_trajectories_give_what_fmloc_localize_filter_gives(synthetic_world, tmp_path):
    world = synthetic_world
    localizer = fmloc.Localizer(world / "map.sqlite")
    queries = fmloc.read_sequence(world / "query", require_image_files=False)
    order = fmloc.time_order(queries)
    assert sorted(order) == list(range(len(queries)))
    for kind in ("hmm", "hmm-smooth"):
        trajectory = fmloc.Trajectory(localizer, filter=kind, filter_motion_m=1.5)
        assert trajectory.filter == kind
        names = [queries.frames.names[i] for i in order]
        localized = trajectory.localize_batch([queries.frames.images[i] for i in order], names=names)
        if kind == "hmm-smooth":
            localized = trajectory.whole()
        fmloc.write_results_csv(tmp_path / f"python-{kind}.csv", dict(zip(names, localized)))
        run_cli("localize", "--map", world / "map.sqlite", "--sequence", world / "query", "--filter", kind,
                "--filter-motion", "1.5", "--out", tmp_path / f"cli-{kind}.csv")
        assert (tmp_path / f"python-{kind}.csv").read_bytes() == (tmp_path / f"cli-{kind}.csv").read_bytes()
    compared = fmloc.compare_modes(localizer, world / "query", filters=["hmm"], filter_motion_m=1.5)
    assert list(compared) == list(fmloc.MODES) + [m + "+hmm" for m in fmloc.MODES]
    with pytest.raises(fmloc.Error, match="filter"):
        fmloc.Trajectory(localizer, filter="kalman")


def test_filter_motion_auto_is_the_maps_median_step_as_the_cli_gives_it(synthetic_world, tmp_path):
    world = synthetic_world
    localizer = fmloc.Localizer(world / "map.sqlite")
    queries = fmloc.read_sequence(world / "query", require_image_files=False)
    positions = fmloc.Map(world / "map.sqlite").frames.poses[:, :3]
    step = float(np.median(np.linalg.norm(np.diff(positions, axis=0), axis=1)))
    assert fmloc.Trajectory(localizer).filter_motion == 0  # unfiltered
    assert fmloc.Trajectory(localizer, filter="hmm").filter_motion == 1.0
    assert fmloc.Trajectory(localizer, filter="hmm", filter_motion_m=None).filter_motion == 1.0  # the default
    trajectory = fmloc.Trajectory(localizer, filter="hmm", filter_motion_m="auto")
    assert trajectory.filter_motion == pytest.approx(step)
    order = fmloc.time_order(queries)
    names = [queries.frames.names[i] for i in order]
    localized = trajectory.localize_batch([queries.frames.images[i] for i in order], names=names)
    fmloc.write_results_csv(tmp_path / "python.csv", dict(zip(names, trajectory.whole())))
    run_cli("localize", "--map", world / "map.sqlite", "--sequence", world / "query", "--filter", "hmm",
            "--filter-motion", "auto", "--out", tmp_path / "cli.csv")
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    assert len(localized) == len(queries)


def moved_recording(synthetic_world, folder, scale, shift):
    """The first 20 reference frames at scale * position + shift (rotations kept), as a poses.csv
    sequence in folder, and their pairs with the reference frames (identity relative poses)."""
    reference = fmloc.read_sequence(synthetic_world / "reference", require_image_files=False)
    folder.mkdir()
    rows = ["image,tx,ty,tz,qx,qy,qz,qw"]
    for name, pose in list(zip(reference.frames.names, reference.frames.poses))[:20]:
        rows.append(",".join([name] + [str(pose[k] * scale + shift[k]) for k in range(3)] + [str(v) for v in pose[3:]]))
    (folder / "poses.csv").write_text("\n".join(rows) + "\n")
    identity = np.array([0, 0, 0, 0, 0, 0, 1.0])
    return reference, [(name, name, identity) for name in reference.frames.names[:20]]


def test_align_recovers_a_shifted_recording(synthetic_world, tmp_path):
    shifted = tmp_path / "shifted"
    reference, pairs = moved_recording(synthetic_world, shifted, 1, [10, -4, 0])
    aligned = fmloc.align_trajectories(reference, shifted, pairs)
    assert aligned["inliers"] == 20
    np.testing.assert_allclose(aligned["transform"][:3], [-10, 4, 0], atol=1e-6)
    np.testing.assert_allclose(np.abs(aligned["transform"][6]), 1, atol=1e-9)
    with pytest.raises(fmloc.Error):
        fmloc.align_trajectories(reference, shifted, [("no such image", pairs[0][1], pairs[0][2])] * 2)


def test_align_estimates_a_scale_and_wants_intrinsics_for_image_pairs(synthetic_world, tmp_path):
    scaled = tmp_path / "scaled"
    reference, pairs = moved_recording(synthetic_world, scaled, 0.5, [3, 0, 0])
    aligned = fmloc.align_trajectories(reference, scaled, pairs, similarity=True)
    assert aligned["inliers"] == 20
    assert aligned["scale"] == pytest.approx(2, abs=1e-9)
    np.testing.assert_allclose(aligned["transform"][:3], [-6, 0, 0], atol=1e-6)
    assert aligned["pairs"][0]["matches"] is None
    assert fmloc.align_trajectories(reference, scaled, pairs)["scale"] == 1
    with pytest.raises(fmloc.Error, match="intrinsics"):
        fmloc.align_trajectories(reference, scaled, [(query, ref) for query, ref, _ in pairs[:2]])


def test_merged_shards_export_as_the_photo_map(photo_map, photo_sequences, clip_data, tmp_path):
    """build_map(shard="K/N") parts merged by merge_maps export the bytes of one build."""
    parts = [tmp_path / f"part{k}.fmloc" for k in range(3)]
    for k, part in enumerate(parts):
        fmloc.build_map(photo_sequences[0], part, model=str(clip_data / "tiny-a"), batch_size=3, shard=f"{k}/3")
    merged = fmloc.merge_maps(parts, tmp_path / "merged.fmloc")
    assert merged == {"parts": 3, "shards": 3, "frames": len(fmloc.Map(photo_map)), "missing_shards": []}
    fmloc.export_map(tmp_path / "merged.fmloc", tmp_path / "merged.csv")
    fmloc.export_map(photo_map, tmp_path / "whole.csv")
    assert (tmp_path / "merged.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    with pytest.raises(fmloc.Error, match="1 of the 3 shards is missing: 1/3"):
        fmloc.merge_maps([parts[0], parts[2]], tmp_path / "partial.fmloc")
    partial = fmloc.merge_maps([parts[0], parts[2]], tmp_path / "partial.fmloc", allow_missing=True)
    assert partial["missing_shards"] == [1]


def test_an_indexed_map_localizes_through_its_index_as_the_command_does(synthetic_world, tmp_path):
    """index_map stores the global index; index_kind="ivf" then uses it, as fmloc localize --index ivf."""
    world = synthetic_world
    indexed = tmp_path / "indexed.fmloc"
    indexed.write_bytes((world / "map.sqlite").read_bytes())
    summary = fmloc.index_map(indexed, nlist=4)
    assert summary["references"] == len(fmloc.Map(indexed)) and summary["lists"] == 4 and summary["bytes"] > 0
    queries = fmloc.read_sequence(world / "query", require_image_files=False)
    localizer = fmloc.Localizer(indexed, mode="clip-global", index_kind="ivf", index_nprobe=4)
    fmloc.write_results_csv(tmp_path / "python.csv", dict(zip(queries.frames.names, localizer.localize_batch(queries))))
    run_cli("localize", "--map", indexed, "--sequence", world / "query", "--mode", "clip-global", "--index", "ivf",
            "--index-nprobe", "4", "--out", tmp_path / "cli.csv")
    assert (tmp_path / "python.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    with pytest.raises(TypeError, match="nprobe"):
        fmloc.index_map(indexed, nprobe=2)
