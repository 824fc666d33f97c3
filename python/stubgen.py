#!/usr/bin/python3
"""Writes the option keywords into fmloc's type stubs (fmloc/__init__.pyi) from the module itself.

The stub file is its own template: in a signature, the lines between `# <options NAME>` and
`# </options>` are the keyword-only parameters of the options table that the bound callable NAME
takes (fmloc._fmloc._keywords[NAME]: the table and the keywords it skips), one per row with its
type and its default as the table has them; the rest of the file is written by hand. CMake runs
this after building the module, writing the build's copy of the stubs; after changing an options
table, regenerate the checked-in file:

    PYTHONPATH=build/python python3 python/stubgen.py python/fmloc/__init__.pyi

--check compares instead of writing (python/tests/test_stubs.py runs it): exit status 1 and a diff
when the file disagrees with the module.
"""
import argparse
import difflib
import importlib
import pathlib
import re
import sys

# Not the source folder's fmloc (it has no module) but the one on PYTHONPATH.
HERE = pathlib.Path(__file__).resolve().parent
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != HERE]

BEGIN = re.compile(r"^(\s*)# <options (\w+)>\s*$")
END = re.compile(r"^\s*# </options>\s*$")
WIDTH = 118


def python_literal(value):
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(python_literal(v) for v in value) + "]"
    return repr(value)


def annotation(row):
    keyword, default, help_, type_, choices, optional, default_help, value, unset_word = row
    literal = "Literal[" + ", ".join(python_literal(c) for c in choices) + "]" if choices else None
    text = {"bool": "bool", "int": "int", "float": "float", "choice": literal,
            "str": "PathLike" if value in ("FILE", "DIR") else "str",
            "list": f"List[{literal or 'str'}]"}[type_]
    if unset_word:
        text = f"Union[{text}, Literal[{python_literal(unset_word)}]]"
    return f"Optional[{text}]" if optional else text


def option_parameters(fmloc, name):
    """The keyword-only parameters `name` takes from its options table, as stub text."""
    table, skipped = fmloc._fmloc._keywords[name]
    explicit = {p.name for p in fmloc._explicit_parameters(getattr(fmloc._fmloc, name).__init__
                                                           if isinstance(getattr(fmloc._fmloc, name), type)
                                                           else getattr(fmloc._fmloc, name))}
    return [f"{row[0]}: {annotation(row)} = {python_literal(row[1])}"
            for row in fmloc._fmloc._options(table) if row[0] not in explicit and row[0] not in skipped]


def wrapped(parameters, indent):
    lines, line = [], ""
    for p in parameters:
        piece = p + ","
        if line and len(indent) + len(line) + 1 + len(piece) > WIDTH:
            lines.append(indent + line)
            line = piece
        else:
            line = f"{line} {piece}" if line else piece
    if line:
        lines.append(indent + line)
    return lines


def generate(fmloc, template):
    out, lines, i = [], template.splitlines(), 0
    while i < len(lines):
        out.append(lines[i])
        begin = BEGIN.match(lines[i])
        i += 1
        if not begin:
            continue
        while i < len(lines) and not END.match(lines[i]):
            i += 1
        if i == len(lines):
            sys.exit(f"stubgen: '# <options {begin.group(2)}>' without '# </options>'")
        out += wrapped(option_parameters(fmloc, begin.group(2)), begin.group(1))
        out.append(lines[i])
        i += 1
    return "\n".join(out) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stub", type=pathlib.Path, help="the stub file, template and output (fmloc/__init__.pyi)")
    parser.add_argument("--out", type=pathlib.Path, help="write here instead of over the stub file")
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args()
    fmloc = importlib.import_module("fmloc")
    template = args.stub.read_text()
    generated = generate(fmloc, template)
    if args.check:
        if generated != template:
            sys.stdout.writelines(difflib.unified_diff(template.splitlines(True), generated.splitlines(True),
                                                       str(args.stub), "from the module"))
            return 1
        return 0
    (args.out or args.stub).write_text(generated)
    return 0


if __name__ == "__main__":
    sys.exit(main())
