"""Map.search and Localizer.search: the same results as `fmloc search --json`."""
import json

import pytest

import fmloc
from conftest import run_cli


def cli_search(map_file, *args):
    return json.loads(run_cli("search", "--map", map_file, "--json", *args).stdout)


@pytest.mark.parametrize("by", ["frame", "room"])
def test_synthetic_search_equals_the_command(synthetic_world, by):
    map_file = synthetic_world / "map.sqlite"
    texts = ["coffee machine", "whiteboard", "kitchen", "a thing nowhere"]
    expected = cli_search(map_file, "--by", by, "--top", "3", *texts)
    localizer = fmloc.Localizer(map_file)
    assert localizer.search(texts, by=by, top=3) == expected
    assert fmloc.Map(map_file).search(texts, by=by, top=3) == expected
    assert localizer.search("coffee machine", by=by, top=3) == expected[0]  # one text, one ranking
    assert [r["text"] for r in expected] == texts
    assert len(expected[0][by + "s"]) == 3


def test_photo_search_equals_the_command(photo_map):
    """Through the CLIP text encoder (tiny-a), with the map's prompt and another."""
    texts = ["a dog", "flowers"]
    for extra in ([], ["--prompt", "an image of {}"]):
        expected = cli_search(photo_map, *extra, *texts)
        keywords = {"prompt": extra[1]} if extra else {}
        assert fmloc.Localizer(photo_map).search(texts, **keywords) == expected
        frames = expected[0]["frames"]
        assert frames and all(set(f) == {"name", "pose", "room", "score"} for f in frames)
        assert [f["score"] for f in frames] == sorted((f["score"] for f in frames), reverse=True)


def test_search_options_are_checked(synthetic_world):
    localizer = fmloc.Localizer(synthetic_world / "map.sqlite")
    with pytest.raises(fmloc.Error, match="top"):
        localizer.search("cup", top=0)
    with pytest.raises(fmloc.Error, match="by"):
        localizer.search("cup", by="floor")
    with pytest.raises(TypeError, match="topn"):
        localizer.search("cup", topn=3)


def test_the_stubs_search_keywords_are_the_options_table():
    """The stub's hand-written search signature (a method, which stubgen.py does not write) keeps
    SearchOptions' keywords and defaults."""
    import ast
    import pathlib
    stub = ast.parse((pathlib.Path(__file__).parents[1] / "fmloc" / "__init__.pyi").read_text())
    mixin = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "_Search")
    for overload in mixin.body[1:]:
        args = overload.args
        stubbed = {a.arg: ast.literal_eval(d) for a, d in zip(args.kwonlyargs, args.kw_defaults)}
        assert stubbed == {row[0]: row[1] for row in fmloc._fmloc._options("SearchOptions")}
