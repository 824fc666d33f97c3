#!/usr/bin/env python3
"""Writes a tiny office to try fmloc on: OUT/reference (five test photos, twice, with camera
poses one metre apart along x and rooms alternating kitchen/office) and OUT/query (three other
photos with their true poses), each a folder with poses.csv as `fmloc map build` reads it.

    python3 examples/python/office_of_test_photos.py office   # from ../shared/testdata/clip/images
"""
import pathlib
import shutil
import sys

REFERENCE_PHOTOS = ["pillow_flower.jpg", "pillow_hopper.jpg", "pillow_dogs_progressive.jpg", "vpr_q1.jpg",
                    "pillow_transparent_rgba.png"]
QUERY_PHOTOS = [("pillow_hopper_gray.jpg", 1.2, "office"), ("derived_crop_235x224.png", 0.5, "kitchen"),
                ("vpr_q3_portrait.jpg", 3.1, "office")]
HEADER = "image,tx,ty,tz,qx,qy,qz,qw,room"


def write_office(photos, out):
    """OUT/reference and OUT/query from the folder of test photos; returns both folders."""
    out = pathlib.Path(out)
    reference, query = out / "reference", out / "query"
    reference.mkdir(parents=True, exist_ok=True)
    query.mkdir(parents=True, exist_ok=True)
    rows = [HEADER]
    for copy in range(2):
        for photo in REFERENCE_PHOTOS:
            x = len(rows) - 1
            shutil.copyfile(photos / photo, reference / f"{copy}_{photo}")
            rows.append(f"{copy}_{photo},{x},0,0,0,0,0,1,{'kitchen' if x % 2 == 0 else 'office'}")
    (reference / "poses.csv").write_text("\n".join(rows) + "\n")
    rows = [HEADER]
    for photo, x, room in QUERY_PHOTOS:
        shutil.copyfile(photos / photo, query / photo)
        rows.append(f"{photo},{x},0,0,0,0,0,1,{room}")
    (query / "poses.csv").write_text("\n".join(rows) + "\n")
    return reference, query


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(f"usage: {sys.argv[0]} OUT")
    shared = pathlib.Path(__file__).resolve().parents[2].parent / "shared"
    write_office(shared / "testdata" / "clip" / "images", sys.argv[1])
