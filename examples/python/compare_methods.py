#!/usr/bin/env python3
"""Runs fmloc's four matching modes on a query sequence against a map and prints the comparison:
the paper's table (mean translation error and room detection rate per room, one column pair per
mode) and one line per mode with Recall@N.

    python3 examples/python/compare_methods.py MAP QUERY_SEQUENCE [--recall-distance M]

semantic is FM-Loc's descriptor (CLIP objects and the room), local the ORB + RANSAC inliers of the
map's local features, joint the paper's rule that adds both, clip-global the cosine of the CLIP
image embeddings. The same as `fmloc eval --compare`.
"""
import argparse

import fmloc


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map", help="a map file from fmloc map build / fmloc.build_map")
    parser.add_argument("queries", help="a query sequence folder with poses")
    parser.add_argument("--recall-distance", type=float, help="metres within which a match counts for Recall@N")
    args = parser.parse_args()

    localizer = fmloc.Localizer(fmloc.Map(args.map), progress=True)
    methods = fmloc.compare_modes(localizer, args.queries, recall_distance=args.recall_distance)
    print(fmloc.comparison_markdown(methods))
    print(fmloc.recall_comparison_markdown(methods))


if __name__ == "__main__":
    try:
        main()
    except fmloc.Error as error:
        raise SystemExit(f"compare_methods: {error}")
