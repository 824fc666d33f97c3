"""fmloc.match_patchnetvlad and fmloc.score_patchnetvlad_candidates against the official
feature_match.py run of the shared Patch-NetVLAD test data."""
import pathlib

import numpy as np
import pytest

import fmloc
from conftest import SHARED

DATA = SHARED / "testdata" / "patchnetvlad"


def lines(name):
    return (DATA / name).read_text().splitlines()


@pytest.mark.parametrize("case", ["performance", "storage"])
def test_match_is_the_official_run(case, tmp_path):
    ref = DATA / "reference" / case
    queries = lines("query_images.txt")
    index = lines("index_images.txt")
    matches = fmloc.match_patchnetvlad(str(DATA / "configs" / f"{case}.ini"), queries, index, ref / "query",
                                       ref / "index", out=tmp_path, threads=1)
    assert [m["netvlad"] for m in matches] == np.load(ref / "netvlad_candidates.npy").tolist()
    assert [m["reranked"] for m in matches] == np.load(ref / "patchnetvlad_ranking.npy").tolist()
    mutuals = np.load(ref / "mutual_nn_counts.npy")
    assert [[s["mutuals"] for s in m["scores"]] for m in matches] == mutuals.tolist()
    normalized = np.array([[s["normalized"] for s in m["scores"]] for m in matches])
    np.testing.assert_allclose(normalized, np.load(ref / "scores_normalized.npy"), rtol=0, atol=1e-12)
    for name in ("NetVLAD_predictions.txt", "PatchNetVLAD_predictions.txt"):
        assert (tmp_path / name).read_bytes() == (ref / "results" / name).read_bytes()


def test_scores_from_arrays():
    ref = DATA / "reference" / "speed"
    candidates = np.load(ref / "netvlad_candidates.npy")[0]
    stems = [pathlib.Path(p).stem for p in lines("index_images.txt")]
    query = [np.load(ref / "query" / "patchfeats_psize5_q_tokyo_crop.npy")]
    cands = [[np.load(ref / "index" / f"patchfeats_psize5_{stems[c]}.npy")] for c in candidates]
    out = fmloc.score_patchnetvlad_candidates(str(DATA / "configs" / "speed.ini"), query, cands)
    raw = np.array([s["raw"] for s in out["scores"]])
    np.testing.assert_array_equal(raw, np.load(ref / "scores_raw.npy")[0])
    assert candidates[out["order"]].tolist() == np.load(ref / "patchnetvlad_ranking.npy")[0].tolist()


def test_wrong_arrays_are_an_error():
    with pytest.raises(fmloc.Error, match=r"one \[dim, patches\] array per patch size"):
        fmloc.score_patchnetvlad_candidates("speed", [np.zeros(5, np.float32)], [])


def test_extractor_gives_the_official_features(tmp_path):
    config = str(DATA / "configs" / "speed.ini")
    extractor = fmloc.PatchNetVladExtractor(DATA / "models" / "pnv_random_k16_WPCA128.pth.tar", config, threads=2)
    ref = DATA / "reference" / "speed" / "query"
    f = extractor.extract(DATA / "images" / "q_tokyo_crop.png")
    want = np.load(ref / "patchfeats_psize5_q_tokyo_crop.npy")
    assert f["global"].shape == (128,) and [p.shape for p in f["patches"]] == [want.shape]
    np.testing.assert_allclose(f["global"], np.load(ref / "globalfeats.npy")[0], rtol=0, atol=1e-5)
    np.testing.assert_allclose(f["patches"][0], want, rtol=0, atol=1e-4 * np.abs(want).max())
    extractor.write_features([DATA / "images" / "q_tokyo_crop.png"], tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["globalfeats.npy",
                                                                   "patchfeats_psize5_q_tokyo_crop.npy"]
    with pytest.raises(fmloc.Error, match="threads"):
        fmloc.PatchNetVladExtractor(DATA / "models" / "pnv_random_k16_WPCA128.pth.tar", config, threads=-1)


def test_maps_with_netvlad_descriptors_localize_as_the_official_run(tmp_path):
    """map build netvlad=CHECKPOINT, then the netvlad and patchnetvlad modes rank each query as the
    official feature_match.py did (speed.ini, the random-weight checkpoint)."""
    from conftest import CLIP_DATA
    index = [DATA / p for p in lines("index_images.txt")]
    ref = tmp_path / "ref"
    ref.mkdir()
    rows = ["image,tx,ty,tz,qx,qy,qz,qw"]
    for x, image in enumerate(index):
        (ref / image.name).write_bytes(image.read_bytes())
        rows.append(f"{image.name},{x},0,0,0,0,0,1")
    (ref / "poses.csv").write_text("\n".join(rows) + "\n")
    config = str(DATA / "configs" / "speed.ini")
    fmloc.build_map(ref, tmp_path / "m.fmloc", model=str(CLIP_DATA / "tiny-a"),
                    netvlad=str(DATA / "models" / "pnv_random_k16_WPCA128.pth.tar"), patchnetvlad_config=config)
    info = fmloc.map_info(tmp_path / "m.fmloc")
    assert info["with_netvlad"] == len(index) and info["patchnetvlad_config"] == config
    assert info["netvlad_identity"].startswith("patchnetvlad sha256:") and info["patch_descriptor_bytes"] > 0
    official = DATA / "reference" / "speed"
    for mode, expected in (("netvlad", "netvlad_candidates.npy"), ("patchnetvlad", "patchnetvlad_ranking.npy")):
        localizer = fmloc.Localizer(fmloc.Map(tmp_path / "m.fmloc"), mode=mode, top_n=4)
        got = [[m.reference for m in localizer.localize(str(DATA / q)).matches] for q in lines("query_images.txt")]
        assert got == [[index[r].name for r in row] for row in np.load(official / expected).tolist()], mode
    with pytest.raises(fmloc.Error, match="local_source: file needs LocalizerOptions::local_scores"):
        fmloc.Localizer(fmloc.Map(tmp_path / "m.fmloc"), mode="joint", local_source="file")
    assert fmloc.NETVLAD_MODES == ("netvlad", "patchnetvlad")
