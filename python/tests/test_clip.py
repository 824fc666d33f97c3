"""fmloc.Clip against the references of the original implementations (the test data's README:
2e-4 of max|ref| per tensor), and bit for bit against `fmloc embed`."""
import json

import numpy as np
import pytest

import fmloc
from conftest import read_safetensors, run_cli

TOLERANCE = 2e-4
MODELS = [("tiny-a", "hf"), ("tiny-a", "open_clip"), ("tiny-b", "hf"), ("tiny-b", "open_clip"), ("tiny-d", "hf"),
          ("tiny-d", "open_clip"), ("wide-1", "hf")]


def relative_difference(actual, expected):
    return float(np.max(np.abs(actual.astype(np.float64) - expected)) / np.max(np.abs(expected)))


@pytest.mark.parametrize("model,layout", MODELS)
def test_encodings_match_the_reference(clip_data, model, layout):
    folder = clip_data / model
    reference = json.loads((folder / "reference.json").read_text())
    expected = read_safetensors(folder / "reference.safetensors")
    clip = fmloc.Clip(str(folder), layout=layout)
    texts = [t["text"] for t in reference["texts"]]
    images = [str(folder / i["file"]) for i in reference["images"]]

    assert clip.tokenize(texts)[:4] == [t["input_ids_unpadded"] for t in reference["texts"]][:4]
    pixels = np.stack([clip.preprocess(image) for image in images])
    assert pixels.dtype == np.float32 and pixels.shape == expected["image.pixel_values"].shape
    np.testing.assert_allclose(pixels, expected["image.pixel_values"], rtol=0, atol=1e-6)

    text = clip.encode_texts(texts)
    assert relative_difference(text, expected["text.embeds"]) < TOLERANCE
    assert relative_difference(clip.encode_texts(texts, normalize=True), expected["text.embeds_norm"]) < TOLERANCE
    image = clip.encode_images(images)
    assert image.dtype == np.float32 and image.shape == expected["image.embeds"].shape
    assert relative_difference(image, expected["image.embeds"]) < TOLERANCE
    image_norm = clip.encode_images(images, normalize=True)
    assert relative_difference(image_norm, expected["image.embeds_norm"]) < TOLERANCE
    logits = clip.logit_scale_exp * image_norm @ clip.encode_texts(texts, normalize=True).T
    assert relative_difference(logits, expected["logits_per_image"]) < TOLERANCE
    assert clip.logit_scale == pytest.approx(float(expected["logit_scale"]), rel=1e-7)


def test_token_ids_match_the_reference_tokenizer(clip_data):
    cases = json.loads((clip_data / "tokenizer_reference.json").read_text())["cases"]
    clip = fmloc.Clip(str(clip_data / "tiny-a"))
    assert clip.tokenize([c["text"] for c in cases]) == [c["ids"] for c in cases]
    assert clip.tokenize("a photo of a chair") == [[49406, 320, 1125, 539, 320, 4269, 49407]]


def test_embeddings_are_bit_identical_to_fmloc_embed(clip_data, tmp_path):
    folder = clip_data / "tiny-b"
    photos = [clip_data / "images" / name for name in ("vpr_q1.jpg", "pillow_transparent_rgba.png", "pillow_hopper_gray.jpg")]
    texts = ["a photo of a chair", "a kitchen"]
    out = tmp_path / "embed.safetensors"
    run_cli("embed", "--model", folder, *[a for p in photos for a in ("--image", p)],
            *[a for t in texts for a in ("--text", t)], "--out", out)
    written = read_safetensors(out)
    clip = fmloc.Clip(str(folder))
    assert np.array_equal(clip.encode_images([str(p) for p in photos]), written["image.embeds"])
    assert np.array_equal(clip.encode_images([str(p) for p in photos], normalize=True), written["image.embeds_norm"])
    assert np.array_equal(clip.encode_texts(texts), written["text.embeds"])
    # The same bytes in memory, and the decoded pixels as arrays, give the same numbers.
    assert np.array_equal(clip.encode_images([p.read_bytes() for p in photos]), written["image.embeds"])


def test_arrays_in_every_format_encode_as_the_same_pixels_in_a_png(clip_data):
    clip = fmloc.Clip(str(clip_data / "tiny-a"))
    pixels = read_safetensors(clip_data / "preprocess_reference.safetensors")
    rgb = np.ascontiguousarray(pixels["derived_crop_235x224.decoded_rgb"])
    png = str(clip_data / "images" / "derived_crop_235x224.png")
    from_file = clip.encode_images(png)
    assert np.array_equal(clip.encode_images(rgb), from_file)
    assert np.array_equal(clip.encode_images(np.ascontiguousarray(rgb[:, :, ::-1]), format="BGR"), from_file)
    assert np.array_equal(clip.encode_images(np.stack([rgb, rgb])), np.vstack([from_file, from_file]))
    assert np.array_equal(clip.encode_images([rgb, png]), np.vstack([from_file, from_file]))
    rgba = np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2)
    assert np.array_equal(clip.encode_images(rgba, format="RGBA"), from_file)
    # A crop of a larger array is read in place (rows may be apart, pixels must be packed).
    padded = np.zeros((rgb.shape[0] + 4, rgb.shape[1] + 6, 3), np.uint8)
    padded[2:-2, 3:-3] = rgb
    assert np.array_equal(clip.encode_images(padded[2:-2, 3:-3]), from_file)
    gray = np.ascontiguousarray(pixels["pillow_hopper_gray.decoded_native"][:, :, 0])
    assert np.array_equal(clip.encode_images(gray), clip.encode_images(str(clip_data / "images" / "pillow_hopper_gray.jpg")))
    assert clip.preprocess(rgb).shape == (3, 64, 64)


def test_bf16_precision_stays_close_to_fp32_or_is_refused_with_the_reason(clip_data):
    folder = clip_data / "tiny-a"
    images = sorted(str(p) for p in (clip_data / "images").glob("*.jpg"))[:3]
    fp32 = fmloc.Clip(str(folder)).encode_images(images, normalize=True)
    try:
        bf16 = fmloc.Clip(str(folder), precision="bf16").encode_images(images, normalize=True)
    except fmloc.Error as e:  # a CPU without avx512_bf16 or AMX
        assert "avx512_bf16" in str(e)
        return
    assert np.min(np.sum(fp32 * bf16, axis=1)) > 0.999


def test_an_unknown_precision_is_refused(clip_data):
    with pytest.raises(fmloc.Error, match="precision must be 'fp32' or 'bf16'"):
        fmloc.Clip(str(clip_data / "tiny-a"), precision="fp16")
