#!/usr/bin/env python3
"""The crate's layers, checked: each module of `src/` may name (`crate::…` in code, not in
comments) only modules of its own layer or of layers below it. The order is the one the
crate docs state (`src/lib.rs`, "Layout"); a name that goes up fails this check.

usage: .ci/layers.py [SRC]      (exit 1 and one line per upward import)
       .ci/layers.py --self-test  (the check finds upward imports in a made-up tree, and
                                   ignores names in comments and strings)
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


def upward(src):
    """One line per upward import under `src`."""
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
    return bad


def self_test():
    """The check on a made-up tree: three upward imports (a path, a group spread over
    lines, a nested group) are found; a downward one and names in comments and strings
    are not."""
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        os.makedirs(os.path.join(d, "model"))
        os.makedirs(os.path.join(d, "run"))
        with open(os.path.join(d, "model", "a.rs"), "w") as f:
            f.write(
                "//! [`crate::run`] in a doc link is fine\n"
                "use crate::units::Scales; // crate::cli in a comment\n"
                "const S: &str = \"crate::apps\";\n"
                "/* crate::plot\n crate::check */\n"
                "fn f() { crate::run::go(); }\n"
                "use crate::{\n    error::Error,\n    scene::Scene,\n};\n"
                "use crate::{linalg::{dot, norm}, output::write};\n"
            )
        with open(os.path.join(d, "run", "b.rs"), "w") as f:
            f.write("use crate::model::a;\n")
        found = upward(d)
        want = ["model/a.rs:6: `model` imports `crate::run`",
                "model/a.rs:7: `model` imports `crate::scene`",
                "model/a.rs:11: `model` imports `crate::output`"]
        for w in want:
            assert any(b.startswith(w) for b in found), (w, found)
        assert len(found) == len(want), found
    print("layers self-test: the three upward imports found, nothing else")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return
    src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
    bad = upward(src)
    for b in bad:
        print(b)
    if bad:
        print(f"{len(bad)} upward import(s); the layers, bottom first: "
              + " → ".join("/".join(l) for l in LAYERS))
        sys.exit(1)
    print("layers: no upward import (" + " → ".join("/".join(l) for l in LAYERS) + ")")

if __name__ == "__main__":
    main()
