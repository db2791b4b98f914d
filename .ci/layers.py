#!/usr/bin/env python3
"""The crate's layers, checked: each module of `src/` may name (`crate::…` in code, not in
comments) only modules of its own layer or of layers below it. The order is the one the
crate docs state (`src/lib.rs`, "Layout"); a name that goes up fails this check.

usage: .ci/layers.py [SRC]   (exit 1 and one line per upward import)
"""
import os
import re
import sys

# Bottom first. A layer is a top-level module of src/ (a folder or a file).
LAYERS = [
    ["error", "units"],
    ["linalg"],
    ["model"],
    ["discretization"],
    ["solver"],
    ["assembly"],
    ["path"],
    ["scene"],
    ["run"],
    ["output"],
    ["plot"],
    ["check"],
    ["apps"],
    ["cli"],
    ["lib", "main", "internals"],
]
RANK = {m: i for i, layer in enumerate(LAYERS) for m in layer}

def strip(text):
    """A Rust file without comments (line, doc and block) and string literals, with its
    line breaks kept so that offsets still give line numbers."""
    keep_lines = lambda m: "\n" * m.group(0).count("\n")
    text = re.sub(r"/\*.*?\*/", keep_lines, text, flags=re.S)
    text = re.sub(r'"(\\.|[^"\\])*"', lambda m: '""' + keep_lines(m), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def group_heads(body):
    """The first path segment of each item of a `use` group body `a::b, c, d::{e, f}`."""
    heads, depth, start = [], 0, 0
    for i, ch in enumerate(body + ","):
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif ch == "," and depth == 0:
            m = re.match(r"\s*([a-z_][a-z0-9_]*)", body[start:i])
            if m:
                heads.append(m.group(1))
            start = i + 1
    return heads


def crate_names(code):
    """(offset, module) for each `crate::module` and each head of a `crate::{…}` group."""
    for m in re.finditer(r"\bcrate::([a-z_][a-z0-9_]*)", code):
        yield m.start(), m.group(1)
    for m in re.finditer(r"\bcrate::\{", code):
        depth, i = 1, m.end()
        while depth and i < len(code):
            depth += {"{": 1, "}": -1}.get(code[i], 0)
            i += 1
        for head in group_heads(code[m.end() : i - 1]):
            yield m.start(), head


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
    bad = []
    for root, _, files in os.walk(src):
        for f in sorted(files):
            if not f.endswith(".rs"):
                continue
            path = os.path.join(root, f)
            rel = os.path.relpath(path, src)
            top = rel.split(os.sep)[0].removesuffix(".rs")
            if top not in RANK:
                bad.append(f"{rel}: module `{top}` has no layer in .ci/layers.py")
                continue
            code = strip(open(path, encoding="utf-8").read())
            for at, m in crate_names(code):
                if m in RANK and RANK[m] > RANK[top]:
                    n = code.count("\n", 0, at) + 1
                    bad.append(f"{rel}:{n}: `{top}` imports `crate::{m}`, a layer above it")
    for b in bad:
        print(b)
    if bad:
        print(f"{len(bad)} upward import(s); the layers, bottom first: "
              + " → ".join("/".join(l) for l in LAYERS))
        sys.exit(1)
    print("layers: no upward import (" + " → ".join("/".join(l) for l in LAYERS) + ")")

if __name__ == "__main__":
    main()
