#!/usr/bin/env python3
"""Fails on an #include that goes against fmloc's layers or forms a cycle (README, "Architecture").

The folders under src/ form one order, lowest first; a file may include headers of its own folder
and of lower ones. Public headers (include/fmloc/) belong to the layer that implements them and
include only public headers of their layer or lower. sim/ (library fmloc_sim) stands to the side:
it may include any layer below api, and only the command line includes it. The command line
includes public headers and its own (cli/) only; `fmloc bench`, a developer tool, may include
anything. Usage: scripts/check-layers.py [ROOT]
"""
import pathlib
import re
import sys

LAYERS = ["io", "image", "clip", "sequence", "features", "descriptor", "match", "llm", "map", "hub",
          "localize", "filter", "align", "landmarks", "eval", "report", "api", "cli"]
PUBLIC = {  # public header -> the layer it belongs to
    "error.hpp": "io", "pose.hpp": "io", "log.hpp": "io", "files.hpp": "io", "version.hpp": "io", "progress.hpp": "io",
    "image.hpp": "image", "clip_geometry.hpp": "clip", "clip.hpp": "clip", "sequence.hpp": "sequence",
    "prompts.hpp": "descriptor", "landmark_filter.hpp": "descriptor", "map_build_profile.hpp": "map",
    "results.hpp": "localize", "hub.hpp": "hub",
    "evaluation.hpp": "eval", "report.hpp": "report",
    "fmloc.hpp": "api", "eval.hpp": "api", "landmarks.hpp": "api",
    "align.hpp": "align",
    "synthetic.hpp": "sim",
}
SIDE = "sim"
DEVELOPER_TOOLS = {"src/cli/bench_command.cpp", "src/cli/bench_localize.cpp"}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def rank(layer):
    return LAYERS.index(layer)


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
    if target_layer == SIDE:
        return source_layer == SIDE
    if source_layer == SIDE:
        return rank(target_layer) < rank("api")
    return rank(target_layer) <= rank(source_layer)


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
            if source_layer not in LAYERS and source_layer != SIDE:
                problems.append(f"{rel}: folder src/{source_layer} is in no layer of scripts/check-layers.py")
                continue
        graph[name] = []
        for target in INCLUDE.findall(path.read_text()):
            try:
                target_layer = layer_of_header(target)
            except KeyError as e:
                problems.append(f"{rel}: {e.args[0]}")
                continue
            if target_layer not in LAYERS and target_layer != SIDE:
                continue  # a test or third-party header
            graph[name].append(target)
            if rel.startswith("include/") and not target.startswith("fmloc/"):
                problems.append(f"{rel}: a public header includes the internal header {target}")
            elif source_layer == "cli" and rel not in DEVELOPER_TOOLS and not (
                    target.startswith("fmloc/") or target.startswith("cli/")):
                problems.append(f"{rel}: the command line includes the internal header {target}; use the public API")
            elif source_layer != "cli" and not allowed(source_layer, target_layer):
                problems.append(f"{rel}: layer {source_layer} includes {target} of the higher layer {target_layer}")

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
