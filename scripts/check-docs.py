#!/usr/bin/env python3
"""Rerun the commands that README.md and docs/ quote, and compare the numbers they print.

Markup (in README.md, docs/*.md and docs/guide/*.md): an HTML comment right before a
fenced block,

    <!-- check: braidmesh run paper_cases/paper-phifree-clamped.toml --out {tmp}/a -->
    ```text
    ... lines the command prints ...
    ```

says that the block quotes the output of the command. `<!-- check cheap: ... -->` marks a
command cheap enough for every CI run (`.ci/run` runs `--cheap`); the others run without
`--cheap`, before a stop. In the command, `braidmesh` is the release binary (`--bin`),
`cargo run --release` (with or without `-- ARGS`) is that binary too, `{tmp}` a fresh
temporary folder. Commands run in a scratch folder where `paper_cases/`, `sweeps/`,
`designs/` and `examples/` of the repository are visible, so that relative paths work and
nothing is written into the repository.

Each non-empty line of the block must match a line of the command's output (stdout and
stderr) word for word, with every number in it equal to the output's within the precision
the document prints: `35.00` stands for [34.995, 35.005]. `…` in a block line matches any
text. A line that matches none, or a number outside its precision, is reported with the
file and line, and the script exits with 1.

    python3 scripts/check-docs.py [--cheap] [--bin target/release/braidmesh] [FILE ...]
    python3 scripts/check-docs.py --self-test
"""

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARK = re.compile(r"<!--\s*check(\s+cheap)?:\s*(.*?)\s*-->")
NUM = re.compile(r"[-−+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
LINKED = ["paper_cases", "sweeps", "designs", "examples", "tests"]


def checks_in(path):
    """The (line number, cheap, command, block lines) of the marked blocks of `path`."""
    lines = path.read_text(encoding="utf-8").splitlines()
    found = []
    fenced = False
    for i, line in enumerate(lines):
        if line.startswith("```"):
            fenced = not fenced
        # A mark starts a line; one inside a code block or indented (quoted) is text.
        m = MARK.match(line)
        if fenced or not m:
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        if j >= len(lines) or not lines[j].startswith("```"):
            found.append((i + 1, bool(m.group(1)), m.group(2), None))
            continue
        k = j + 1
        while k < len(lines) and not lines[k].startswith("```"):
            k += 1
        found.append((i + 1, bool(m.group(1)), m.group(2), lines[j + 1 : k]))
    return found


def number(text):
    return float(text.replace("−", "-"))


def decimals(text):
    """The precision of a printed number: half a unit of its last digit."""
    t = text.replace("−", "-").lstrip("+-")
    mant, _, exp = t.partition("e") if "e" in t else t.partition("E")
    frac = mant.split(".")[1] if "." in mant else ""
    return 0.5 * 10 ** (-len(frac) + (int(exp) if exp else 0))


def pattern(doc_line):
    """A regex for the output line that `doc_line` quotes (numbers as groups)."""
    parts, nums, pos = [], [], 0
    for m in NUM.finditer(doc_line):
        parts.append(literal(doc_line[pos : m.start()]))
        parts.append(r"([-−+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)")
        nums.append(m.group(0))
        pos = m.end()
    parts.append(literal(doc_line[pos:]))
    return re.compile("".join(parts)), nums


def literal(text):
    return re.escape(text).replace("…", ".*?").replace(r"\ ", r"\s+")


def compare(block, output):
    """The problems of `block` against `output`: one message per line that fails."""
    problems = []
    out_lines = output.splitlines()
    for line in block:
        if not line.strip():
            continue
        rx, nums = pattern(line.strip())
        best = None
        for o in out_lines:
            m = rx.search(o)
            if not m:
                continue
            bad = [
                (d, g)
                for d, g in zip(nums, m.groups())
                if abs(number(d) - number(g)) > decimals(d) * (1 + 1e-9) + 1e-300
            ]
            if not bad:
                best = None
                break
            best = best or (o, bad)
        else:
            if best is None:
                problems.append(f"no output line matches: {line.strip()}")
            else:
                o, bad = best
                diffs = ", ".join(f"{d} (prints {g})" for d, g in bad)
                problems.append(f"numbers differ: {diffs}\n      doc:    {line.strip()}\n      output: {o.strip()}")
            continue
    return problems


def run(command, binary, scratch):
    """The output (stdout + stderr) of `command`, run in `scratch`."""
    tmp = tempfile.mkdtemp(dir=scratch)
    command = command.replace("{tmp}", tmp)
    args = shlex.split(command)
    if args[:3] == ["cargo", "run", "--release"] and "--example" not in args:
        args = [binary] + args[4:] if args[3:4] == ["--"] else [binary]
    elif args[:1] == ["braidmesh"]:
        args = [binary] + args[1:]
    elif args[:2] == ["cargo", "run"] and "--manifest-path" not in args:
        args = args[:2] + ["--manifest-path", str(ROOT / "Cargo.toml")] + args[2:]
    p = subprocess.run(args, cwd=scratch, capture_output=True, text=True)
    return p.stdout + p.stderr, p.returncode


def check(files, binary, cheap_only):
    failures, count = 0, 0
    with tempfile.TemporaryDirectory() as scratch:
        for name in LINKED:
            if (ROOT / name).exists():
                os.symlink(ROOT / name, Path(scratch) / name)
        for f in files:
            for line, cheap, command, block in checks_in(f):
                if cheap_only and not cheap:
                    continue
                where = f"{f.relative_to(ROOT) if f.is_relative_to(ROOT) else f}:{line}"
                if block is None:
                    print(f"{where}: a check mark without a fenced block after it")
                    failures += 1
                    continue
                count += 1
                output, code = run(command, binary, scratch)
                problems = compare(block, output)
                if code not in (0, 1):
                    problems.insert(0, f"the command exited with {code}")
                if problems:
                    failures += 1
                    print(f"{where}: `{command}`")
                    for p in problems:
                        print(f"    {p}")
                else:
                    print(f"{where}: ok ({len([b for b in block if b.strip()])} lines)")
    print(f"{count} checks, {failures} failing")
    return failures == 0


def self_test():
    """The checker passes a true quote, fails a changed number, a missing line and a
    number quoted more precisely than printed."""
    with tempfile.TemporaryDirectory() as d:
        doc = Path(d) / "doc.md"
        say = "printf 'lock onset 35.004 mm; final force 4.27871 N at 50.00 mm\\nlevels 41\\n'"

        def verdict(text):
            doc.write_text(text)
            with open(os.devnull, "w") as null:
                old, sys.stdout = sys.stdout, null
                try:
                    return check([doc], "/bin/false", False)
                finally:
                    sys.stdout = old

        block = lambda body: f"<!-- check: {say} -->\n```text\n{body}\n```\n"
        cases = [
            ("lock onset 35.00 mm; final force 4.2787 N at 50.00 mm", True),
            ("lock onset 35.0 mm; final force … at 50 mm", True),
            ("levels 41", True),
            ("lock onset 35.2 mm; final force 4.2787 N at 50.00 mm", False),
            ("lock onset 35.00 mm; final force 4.2788 N at 50.00 mm", False),
            ("levels 42", False),
            ("lock onset 35.004 mm; final force 4.278710 N at 50.00 mm", True),
            ("lock onset 35.0040 mm; final force 4.27871 N at 50.00 mm", True),
            ("lock onset 35.00 mm; final stiffness 4.2787 N at 50.00 mm", False),
        ]
        ok = True
        for body, want in cases:
            got = verdict(block(body))
            if got != want:
                print(f"self-test: {body!r}: checker says {'pass' if got else 'fail'}, should {'pass' if want else 'fail'}")
                ok = False
        if verdict("<!-- check: true -->\nno block\n"):
            print("self-test: a mark without a block passes")
            ok = False
        doc.write_text("    <!-- check: false -->\n```text\nx 1\n```\n")
        if checks_in(doc):
            print("self-test: an indented (quoted) mark is taken as a mark")
            ok = False
        if any(c[1] for c in checks_in(doc)):
            ok = False
    print("self-test", "ok" if ok else "FAILED")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="*", type=Path)
    ap.add_argument("--cheap", action="store_true", help="only the checks marked cheap")
    ap.add_argument("--bin", default=str(ROOT / "target/release/braidmesh"))
    ap.add_argument("--self-test", action="store_true")
    a = ap.parse_args()
    if a.self_test:
        sys.exit(0 if self_test() else 1)
    files = [f.resolve() for f in a.files] or sorted(
        [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "docs/guide").glob("*.md")]
    )
    if not Path(a.bin).exists():
        sys.exit(f"no binary {a.bin}: cargo build --release --bin braidmesh (or --bin PATH)")
    sys.exit(0 if check(files, str(Path(a.bin).resolve()), a.cheap) else 1)


if __name__ == "__main__":
    main()
