"""Keywords come from the options tables: their names and defaults, their signatures and docs, and
the errors for an unknown keyword or a bad value. The stubs agree with the module."""
import ast
import inspect
import pathlib
import subprocess
import sys

import pytest

import fmloc

PYTHON = pathlib.Path(__file__).resolve().parents[1]
STUBS = PYTHON / "fmloc" / "__init__.pyi"

# The keywords and defaults the bindings had before they came from the tables (a None default
# still works: it is the table's default).
BEFORE = {
    "build_map": dict(labels=None, prompt="a photo of a {}", top_k=5, room_labels=None, room_candidates=5,
                      theta=0.75, llm_url="", llm_model="", llm_api="completions", llm_samples=5,
                      llm_temperature=0.7, embedding_url="", embedding_model="", server_deadline_s=300.0,
                      rebuild=False, local_features=True, threads=0, batch_size=16, layout="auto",
                      max_image_pixels=89478485, precision="fp32", progress=None),
    "Localizer": dict(mode="semantic", top_n=5, min_score=None, theta=None, top_k=None, landmarks=None,
                      landmark_rule="intersect", landmark_empty="fallback", local_candidates=20, local_scores=None,
                      local_score_queries=None, local_scores_are_distances=False, model=None, llm_url=None,
                      embedding_url=None, server_deadline_s=300.0, answer_cache=None, threads=0, batch_size=16,
                      layout="auto", max_image_pixels=89478485, precision="fp32", allow_precision_mismatch=False,
                      progress=None),
    "Trajectory": dict(filter="none", filter_motion_m=1.0, filter_temperature=None),
    "compare_modes": dict(online=False, top_n=None, recall_distance=None, recall_ns=None, filters=[],
                          filter_motion_m=1.0),
    "learn_landmarks": dict(search="leave-one-out", min_gain=0.1, holdout=0.0),
    "learn_landmarks_from_map": dict(search="leave-one-out", min_gain=0.1, holdout=0.0, exclude_radius=2.0),
    "align_trajectories": dict(pairs=None, inlier_distance_m=0.3, inlier_angle_deg=5.0, intrinsics=None,
                               similarity=False, min_inliers=30, query_stride=1),
    "add_labels": dict(model=None, threads=0, batch_size=16, layout="auto", max_image_pixels=89478485,
                       labels_source="the added labels", precision="fp32", allow_precision_mismatch=False),
    "suggest_labels": dict(llm_api="completions", llm_samples=5, llm_temperature=0.7, rooms=[], per_room=10,
                           known_labels=[], answer_cache=None, server_deadline_s=300.0),
    "Clip": dict(threads=0, batch_size=16, layout="auto", max_image_pixels=89478485, precision="fp32"),
    "read_sequence": dict(require_poses=False, require_image_files=True, skip_unmatched_tum_frames=False),
}
EMPTY = (None, "", [])


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_every_keyword_keeps_its_name_and_default(name):
    parameters = inspect.signature(getattr(fmloc, name)).parameters
    for keyword, default in BEFORE[name].items():
        assert keyword in parameters, keyword
        now = parameters[keyword].default
        assert now == default or (default in EMPTY and now in EMPTY), (keyword, now, default)


def test_signatures_and_docs_come_from_the_tables():
    rows = {row[0]: row for row in fmloc._fmloc._options("LocalizerOptions")}
    signature = inspect.signature(fmloc.Localizer)
    assert signature.parameters["top_n"].default == rows["top_n"][1] == 5
    assert signature.parameters["top_n"].kind == inspect.Parameter.KEYWORD_ONLY
    assert list(signature.parameters)[0] == "map"
    assert "top_n (5): references per query" in fmloc.Localizer.__doc__
    assert "min_score (never): below this best score" in fmloc.Localizer.__doc__
    assert "exclude_radius" not in inspect.signature(fmloc.learn_landmarks).parameters
    assert "model" not in [p.name for p in inspect.signature(fmloc.build_map).parameters.values()
                           if p.default is not inspect.Parameter.empty]  # still required
    assert "threads" in inspect.signature(fmloc.Clip).parameters and "Options (ClipOptions)" in fmloc.Clip.__doc__


def test_an_unknown_keyword_is_a_type_error_naming_it(synthetic_world):
    with pytest.raises(TypeError, match="Localizer\\(\\) got an unexpected keyword argument 'top_m'"):
        fmloc.Localizer(synthetic_world / "map.sqlite", top_m=3)
    with pytest.raises(TypeError, match="unexpected keyword argument 'exclude_radius'"):
        fmloc.learn_landmarks(fmloc.Localizer(synthetic_world / "map.sqlite"), synthetic_world / "query",
                              exclude_radius=1.0)


@pytest.mark.parametrize("keyword,value,message", [
    ("top_n", "5", "top_n: expects an integer, not str"),
    ("top_n", 2.5, "top_n: expects an integer, not float"),
    ("theta", "x", "theta: expects a number, not str"),
    ("local_scores_are_distances", 1, "local_scores_are_distances: expects True or False, not int"),
    ("landmarks", "chair", "landmarks: expects a list, not str"),
    ("mode", "nearest", "mode must be 'semantic', 'local', 'joint', 'clip-global', 'netvlad' or 'patchnetvlad', not 'nearest'"),
    ("answer_cache", 3, "answer_cache: expects a str or os.PathLike, not int"),
    ("top_n", 0, "LocalizerOptions::top_n must be at least 1, not 0"),
])
def test_a_bad_value_is_an_error_naming_the_keyword(synthetic_world, keyword, value, message):
    with pytest.raises(fmloc.Error) as raised:
        fmloc.Localizer(synthetic_world / "map.sqlite", **{keyword: value})
    assert message in str(raised.value)


def test_none_is_the_default(synthetic_world, tmp_path):
    localizer = fmloc.Localizer(synthetic_world / "map.sqlite", landmarks=None, answer_cache=None, top_k=None,
                                llm_url=None)
    assert fmloc.Trajectory(localizer, filter=None).filter == "none"
    pathlike = fmloc.Localizer(synthetic_world / "map.sqlite", answer_cache=tmp_path / "answers.sqlite")
    assert len(pathlike.localize_batch(fmloc.read_sequence(synthetic_world / "query", require_image_files=False))) == 100


def stub_parameters(tree, name):
    """The parameter names and defaults of `name` in the stubs (a class: its __init__)."""
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == name:
            function = next(f for f in node.body if isinstance(f, ast.FunctionDef) and f.name == "__init__")
        elif isinstance(node, ast.FunctionDef) and node.name == name:
            function = node
        else:
            continue
        args = function.args
        positional = args.posonlyargs + args.args
        defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
        pairs = list(zip(positional, defaults)) + list(zip(args.kwonlyargs, args.kw_defaults))
        return {a.arg: inspect.Parameter.empty if d is None else ast.literal_eval(d) for a, d in pairs if a.arg != "self"}
    raise AssertionError(f"{name} is not in {STUBS}")


def test_the_stubs_are_those_stubgen_writes():
    done = subprocess.run([sys.executable, str(PYTHON / "stubgen.py"), "--check", str(STUBS)], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.parametrize("name", sorted(fmloc._fmloc._keywords))
def test_the_stubs_have_the_module_s_keywords_and_defaults(name):
    stub = stub_parameters(ast.parse(STUBS.read_text()), name)
    module = {p.name: p.default for p in inspect.signature(getattr(fmloc, name)).parameters.values()}
    assert stub == module
