#!/usr/bin/env python3
"""Marks what the public headers declare FMLOC_API (include/fmloc/export.hpp), or checks that they do.

At namespace fmloc's scope of each public header (include/fmloc/*.hpp but synthetic.hpp, the
simulator's), every class and struct definition and every function or variable declaration that
has no body in the header is marked FMLOC_API: libfmloc is built with -fvisibility=hidden, so a
declaration without the mark would not be exported. Templates and inline definitions are left
alone. Usage: scripts/annotate-exports.py [--check] [ROOT]; --check changes nothing and fails
listing the headers that lack a mark (CI's layers stage runs it).
"""
import pathlib
import re
import sys

# Statements that are not a declaration to mark.
SKIP_START = ('"', 'inline', 'constexpr', 'using', 'enum', 'namespace', '//', '#', 'friend', 'static_assert', '}', 'typedef', 'public:', 'private:')


def annotate(text):
    """The header's text with its declarations marked; idempotent."""
    out = []
    depth = 0
    ns_depth = None
    stmt = None       # index in out where the current statement started
    added = False     # whether we added FMLOC_API to it
    after_template = False
    for line in text.split('\n'):
        s = line.strip()
        code = re.sub(r'//.*', '', line)
        code = re.sub(r'"([^"\\]|\\.)*"', '""', code)
        code = code.replace('{}', '')
        newline = line
        if ns_depth is not None and depth == ns_depth and stmt is None and s and not s.startswith(('//', '#')):
            indent = line[:len(line) - len(line.lstrip())]
            if re.match(r'template\s*<\s*\w', s):
                after_template = True
            elif after_template:
                after_template = False
                stmt, added = len(out), False
            elif s.startswith('template <> '):
                if 'FMLOC_API' not in s:
                    newline = line.replace('template <> ', 'template <> FMLOC_API ', 1)
                stmt, added = len(out), False
            elif re.match(r'(struct|class)\s+\w+;', s):
                pass
            elif re.match(r'(class|struct)\s', s):
                m = re.match(r'^(\s*)(class|struct)\s+(\w+)(\s+final)?\s*(\{|:|$)', line)
                if m and m.group(3) != 'FMLOC_API':
                    newline = line[:m.end(2)] + ' FMLOC_API' + line[m.end(2):]
            elif 'FMLOC_API' in s.split('(')[0]:
                stmt, added = len(out), False
            elif not s.startswith(SKIP_START):
                body = line.lstrip()
                if body.startswith('[[noreturn]] '):
                    newline = indent + '[[noreturn]] FMLOC_API ' + body[len('[[noreturn]] '):]
                elif body.startswith('extern '):
                    newline = indent + 'extern FMLOC_API ' + body[len('extern '):]
                else:
                    newline = indent + 'FMLOC_API ' + body
                stmt, added = len(out), True
        out.append(newline)
        for ch in code:
            if ch == '{':
                if stmt is not None and depth == ns_depth:
                    if added:
                        out[stmt] = out[stmt].replace('FMLOC_API ', '', 1)
                    stmt = None
                depth += 1
            elif ch == '}':
                depth -= 1
            elif ch == ';' and stmt is not None and depth == ns_depth:
                stmt = None
        if re.match(r'^\s*namespace fmloc\s*\{', line):
            ns_depth = depth
        if ns_depth is not None and depth < ns_depth:
            ns_depth = None
    return '\n'.join(out)


def main():
    args = sys.argv[1:]
    check = "--check" in args
    args = [a for a in args if a != "--check"]
    root = pathlib.Path(args[0] if args else ".")
    unmarked = []
    for path in sorted((root / "include" / "fmloc").glob("*.hpp")):
        if path.name in ("synthetic.hpp", "export.hpp"):
            continue
        text = path.read_text()
        marked = annotate(text)
        if marked == text:
            continue
        if check:
            unmarked += [f"{path}: {line.strip()}" for old, line in zip(text.split("\n"), marked.split("\n"))
                         if old != line]
        else:
            path.write_text(marked)
    for line in unmarked:
        print(f"not FMLOC_API: {line}")
    return 1 if unmarked else 0


if __name__ == "__main__":
    sys.exit(main())
