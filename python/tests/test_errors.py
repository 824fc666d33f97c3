"""Bad input raises fmloc.Error with the engine's message; the process never crashes."""
import numpy as np
import pytest

import fmloc


@pytest.fixture(scope="module")
def clip(clip_data):
    return fmloc.Clip(str(clip_data / "tiny-a"))


def test_error_is_a_runtime_error():
    assert issubclass(fmloc.Error, RuntimeError)
    assert issubclass(fmloc.Cancelled, fmloc.Error)


@pytest.mark.parametrize("image,message", [
    (np.zeros((8, 8, 3), np.float64), "dtype uint8, not float64"),
    (np.zeros((8, 8, 4), np.uint8), "does not hold 3-channel pixels (format RGB)"),
    (np.zeros((8, 16, 3), np.uint8)[:, ::2], "not contiguous along its rows"),
    (np.zeros((8,), np.uint8), "must be HxW or HxWxC"),
    (np.zeros((0, 8, 3), np.uint8), "has no pixels"),
    (b"not an image", "frame"),
    (3.5, "paths, bytes or uint8 arrays), an NxHxWxC uint8 array or an fmloc.Sequence, not float"),
])
def test_bad_images(clip, image, message):
    with pytest.raises(fmloc.Error, match=None) as raised:
        clip.encode_images(image)
    assert message in str(raised.value)


def test_bad_format_and_missing_file(clip, tmp_path):
    with pytest.raises(fmloc.Error, match="format must be 'RGB', 'BGR', 'RGBA' or 'GRAY', not 'rgb'"):
        clip.encode_images(np.zeros((8, 8, 3), np.uint8), format="rgb")
    missing = tmp_path / "missing.jpg"
    with pytest.raises(fmloc.Error, match=str(missing)):
        clip.encode_images(missing)


def test_missing_model_and_corrupt_map(tmp_path):
    with pytest.raises(fmloc.Error, match=str(tmp_path / "no-model")):
        fmloc.Clip(str(tmp_path / "no-model"))
    with pytest.raises(fmloc.Error, match="no such map file"):
        fmloc.Map(tmp_path / "missing.fmloc")
    corrupt = tmp_path / "corrupt.fmloc"
    corrupt.write_bytes(b"SQLite format 3\0" + bytes(range(256)) * 8)
    with pytest.raises(fmloc.Error, match=str(corrupt)):
        fmloc.Map(corrupt)


def test_bad_options(photo_map, photo_sequences):
    with pytest.raises(fmloc.Error, match="LocalizerOptions::top_n must be at least 1"):
        fmloc.Localizer(fmloc.Map(photo_map), top_n=0)
    with pytest.raises(fmloc.Error, match="not a match mode"):
        fmloc.Localizer(fmloc.Map(photo_map), mode="nearest")
    with pytest.raises(fmloc.Error, match="a list of 1 localizations for a sequence of 3 frames"):
        fmloc.evaluate(photo_map, [None], photo_sequences[1])
