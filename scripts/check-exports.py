#!/usr/bin/env python3
"""Fails when libfmloc exports a name in fmloc:: that no public header declares.

The library is built with -fvisibility=hidden and exports what public headers mark FMLOC_API
(include/fmloc/export.hpp). This lists the library's dynamic symbols in namespace fmloc (functions,
variables, vtables and type information), and checks that the class or function each one belongs
to, the first name after fmloc::, is declared in include/fmloc/ (synthetic.hpp, the simulator's,
is not part of the installed API). Usage: scripts/check-exports.py LIBFMLOC.so [ROOT]
"""
import pathlib
import re
import subprocess
import sys

# "fmloc::Map::open(...)", "typeinfo for fmloc::Error", "vtable for fmloc::Cancelled"
NAME = re.compile(r"^(?:(?:typeinfo|typeinfo name|vtable|VTT|guard variable) for )?fmloc::(\w+)")
DECLARED = r"\b(?:class|struct|enum class|using)\s+(?:FMLOC_API\s+)?{0}\b|\b{0}\s*\(|\b{0}\s*[;=]|\b{0}\s*<"


def main():
    library = pathlib.Path(sys.argv[1])
    root = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else ".").resolve()
    headers = "\n".join(p.read_text() for p in sorted((root / "include" / "fmloc").glob("*.hpp"))
                        if p.name != "synthetic.hpp")
    headers = re.sub(r"//.*", "", headers)  # a name in a comment is not a declaration
    symbols = subprocess.run(["nm", "-D", "--defined-only", "-C", "-j", str(library)], check=True,
                             capture_output=True, text=True).stdout.splitlines()
    names = {}
    for symbol in symbols:
        match = NAME.match(symbol)
        if match:
            names.setdefault(match.group(1), symbol)
    undeclared = sorted(name for name in names if not re.search(DECLARED.format(re.escape(name)), headers))
    for name in undeclared:
        print(f"{library.name} exports fmloc::{name}, which no public header declares: {names[name]}")
    print(f"check-exports: {len(names)} exported names in fmloc::, {len(undeclared)} undeclared")
    return 1 if undeclared else 0


if __name__ == "__main__":
    sys.exit(main())
