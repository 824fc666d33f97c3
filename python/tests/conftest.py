"""Shared fixtures: the reference test data, the fmloc command, sequences of real photos."""
import json
import os
import pathlib
import struct
import subprocess
import sys

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "examples" / "python"))
from office_of_test_photos import write_office  # noqa: E402

SHARED = pathlib.Path(os.environ.get("FMLOC_SHARED_DIR", REPO.parent / "shared"))
CLIP_DATA = SHARED / "testdata" / "clip"
CLI = pathlib.Path(os.environ.get("FMLOC_CLI", REPO / "build" / "fmloc"))

_DTYPES = {"F32": np.float32, "F16": np.float16, "I32": np.int32, "I64": np.int64, "U8": np.uint8}


def read_safetensors(path):
    """The tensors of a .safetensors file as numpy arrays (the format: a little-endian u64 header
    length, a JSON header, the raw tensors)."""
    data = pathlib.Path(path).read_bytes()
    (length,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + length])
    body = data[8 + length:]
    tensors = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        start, end = info["data_offsets"]
        tensors[name] = np.frombuffer(body[start:end], dtype=_DTYPES[info["dtype"]]).reshape(info["shape"])
    return tensors


def run_cli(*args):
    """Runs the fmloc command; fails the test with its stderr when it fails."""
    done = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="session")
def clip_data():
    if not (CLIP_DATA / "tiny-a").is_dir():
        pytest.fail(f"the CLIP reference data is not at {CLIP_DATA} (set FMLOC_SHARED_DIR)")
    return CLIP_DATA


@pytest.fixture(scope="session")
def photo_sequences(tmp_path_factory, clip_data):
    """The office of examples/python/office_of_test_photos.py: a reference run of the test photos
    (twice, at poses along x, rooms alternating) and a query run of three other photos."""
    return write_office(clip_data / "images", tmp_path_factory.mktemp("photos"))


@pytest.fixture(scope="session")
def photo_map(tmp_path_factory, photo_sequences, clip_data):
    """The reference photos built into a map with tiny-a, by the fmloc command."""
    out = tmp_path_factory.mktemp("photo-map") / "tiny.fmloc"
    run_cli("map", "build", "--model", clip_data / "tiny-a", "--sequence", photo_sequences[0], "--out", out,
            "--batch-size", "3")
    return out


@pytest.fixture(scope="session")
def synthetic_world(tmp_path_factory):
    """The synthetic office floor of `fmloc demo`: its sequences, label list and map."""
    out = tmp_path_factory.mktemp("demo")
    run_cli("demo", "--out-dir", out)
    return out
