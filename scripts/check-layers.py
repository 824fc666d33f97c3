#!/usr/bin/env python3
"""Fails on an #include that goes against fmloc's layers or forms a cycle (docs/architecture.md).

Each folder under src/ is a layer, and USES names the layers each one may use: a file may include
headers of its own folder and of the layers its layer names, no others (the graph has no cycles).
Public headers (include/fmloc/) belong to the layer that implements them and include only public
headers of their layer or of those it uses. sim/ (library fmloc_sim) stands to the side: only the
command line and the tests include it. The command line includes public headers, its own (cli/),
the simulator's (fmloc demo) and the server through serve/server.hpp only; serve/ includes public
headers and its own only. `fmloc bench`, a developer tool, may include anything.
Usage: scripts/check-layers.py [ROOT]
"""
import pathlib
import re
import sys

USES = {
    "io": [],
    "image": ["io"],
    "clip": ["io", "image"],
    "sequence": ["io", "image"],
    "features": ["io", "image"],
    "descriptor": ["io", "image", "clip", "sequence", "features"],
    "match": ["io", "features", "descriptor"],
    "llm": ["io", "descriptor"],
    "map": ["io", "image", "clip", "sequence", "features", "descriptor", "llm"],
    "hub": ["io"],
    "index": ["io"],
    "localize": ["io", "image", "features", "descriptor", "match", "map", "index", "patchnetvlad"],
    "filter": ["io", "localize"],
    "align": ["io", "image", "sequence", "features"],
    "patchnetvlad": ["io", "image", "features"],
    "landmarks": ["io", "descriptor", "match"],
    "eval": ["io", "sequence", "map", "localize"],
    "report": ["io", "image", "sequence", "localize", "eval"],
    "api": ["io", "image", "clip", "sequence", "features", "descriptor", "match", "llm", "map", "hub", "index", "localize",
            "filter", "align", "patchnetvlad", "landmarks", "eval", "report"],
    "serve": [],  # public headers and serve/ only, like the command line (below)
    "cli": [],  # public headers, cli/ and serve/server.hpp only (below)
    "sim": ["io", "image", "clip", "sequence", "features", "descriptor"],
}
LAYERS = list(USES)
PUBLIC = {  # public header -> the layer it belongs to
    "export.hpp": "io", "core.hpp": "io", "version.hpp": "io",
    "image.hpp": "image", "clip.hpp": "clip", "sequence.hpp": "sequence",
    "descriptor.hpp": "descriptor",
    "results.hpp": "localize", "hub.hpp": "hub",
    "metrics.hpp": "eval", "report.hpp": "report",
    "fmloc.hpp": "api", "evaluation.hpp": "api", "landmarks.hpp": "api", "options.hpp": "api",
    "align.hpp": "align", "patchnetvlad.hpp": "patchnetvlad",
}
SIDE = "sim"
DEVELOPER_TOOLS = {"src/cli/bench_command.cpp", "src/cli/bench_localize.cpp"}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def layer_of_header(name):
    """The layer of an included header named as in the sources ("map/map_store.hpp", "fmloc/clip.hpp")."""
    folder, _, file = name.partition("/")
    if folder == "fmloc":
        if file not in PUBLIC:
            raise KeyError(f"public header {name} has no layer in scripts/check-layers.py")
        return PUBLIC[file]
    return folder


def allowed(source_layer, target_layer):
    """Whether a file of source_layer (not the command line's) may include a header of target_layer."""
    return target_layer == source_layer or target_layer in USES[source_layer]


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    files = sorted(p for p in (root / "src").rglob("*") if p.suffix in (".cpp", ".hpp"))
    files += sorted((root / "include" / "fmloc").glob("*.hpp"))
    problems = []
    graph = {}  # header-level include graph, for cycles
    for path in files:
        rel = path.relative_to(root).as_posix()
        if rel.startswith("include/"):
            name = "fmloc/" + path.name
            source_layer = PUBLIC.get(path.name)
            if source_layer is None:
                problems.append(f"{rel}: a public header without a layer in scripts/check-layers.py")
                continue
        else:
            name = path.relative_to(root / "src").as_posix()
            source_layer = name.partition("/")[0]
            if source_layer not in LAYERS:
                problems.append(f"{rel}: folder src/{source_layer} is in no layer of scripts/check-layers.py")
                continue
        graph[name] = []
        for target in INCLUDE.findall(path.read_text()):
            try:
                target_layer = layer_of_header(target)
            except KeyError as e:
                problems.append(f"{rel}: {e.args[0]}")
                continue
            if target_layer not in LAYERS:
                continue  # a test or third-party header
            graph[name].append(target)
            if rel.startswith("include/") and not target.startswith("fmloc/"):
                problems.append(f"{rel}: a public header includes the internal header {target}")
            elif source_layer == "cli" and rel not in DEVELOPER_TOOLS and not (
                    target.startswith("fmloc/") or target.startswith("cli/") or target.startswith(SIDE + "/")
                    or target == "serve/server.hpp"):
                problems.append(f"{rel}: the command line includes the internal header {target}; use the public API")
            elif source_layer == "serve" and not (target.startswith("fmloc/") or target.startswith("serve/")):
                problems.append(f"{rel}: the server includes the internal header {target}; use the public API")
            elif source_layer not in ("cli", "serve") and not allowed(source_layer, target_layer):
                problems.append(f"{rel}: layer {source_layer} includes {target} of layer {target_layer}, which it does not "
                                f"use (scripts/check-layers.py USES)")

    # Cycles among files: an include of a header that (indirectly) includes the file again.
    state = {}

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for target in graph.get(node, []):
            if state.get(target) == "open":
                problems.append("include cycle: " + " -> ".join(stack[stack.index(target):] + [target]))
            elif target not in state:
                visit(target, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    for p in problems:
        print(p)
    print(f"check-layers: {len(files)} files, {len(problems)} problems", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
