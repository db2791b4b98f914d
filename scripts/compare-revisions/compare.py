"""Compares two folders of `braidmesh run` results, scene by scene.

For every scene folder in both A and B, and each of `path.csv` and `profiles.csv`, prints
the worst difference of the numeric columns, each relative to the largest magnitude of its
column (timing and iteration columns are not compared: they are reported as totals of the
Newton iterations (column `iterations`), with the levels where they differ). Exit status 1 when a difference
exceeds TOL or a file or column is missing on one side.

    python3 compare.py A B [TOL]
"""
import csv
import math
import pathlib
import sys

SKIP = ("solve_ms", "iterations", "corrector_steps", "attempts", "time")
ITERS = "iterations"  # the Newton iterations of a level in path.csv


def table(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def compare(a_path, b_path):
    a, b = table(a_path), table(b_path)
    if len(a) != len(b):
        return math.inf, f"{len(a)} against {len(b)} rows", None
    worst, where = 0.0, ""
    for col in a[0].keys():
        if any(s in col for s in SKIP):
            continue
        if col not in b[0]:
            return math.inf, f"column {col} missing in B", None
        va = [number(r[col]) for r in a]
        vb = [number(r[col]) for r in b]
        if any(x is None for x in va) or any(x is None for x in vb):
            if [r[col] for r in a] != [r[col] for r in b]:
                return math.inf, f"text column {col} differs", None
            continue
        scale = max(max(abs(x) for x in va), max(abs(x) for x in vb))
        if scale == 0.0:
            continue
        d = max(abs(x - y) for x, y in zip(va, vb)) / scale
        if not math.isfinite(d):
            d = 0.0 if [str(x) for x in va] == [str(x) for x in vb] else math.inf
        if d > worst:
            worst, where = d, col
    iters = None
    if ITERS in a[0] and ITERS in b[0]:
        ia = [int(float(r[ITERS])) for r in a]
        ib = [int(float(r[ITERS])) for r in b]
        diff = [(i, x, y) for i, (x, y) in enumerate(zip(ia, ib)) if x != y]
        iters = (sum(ia), sum(ib), diff)
    return worst, where, iters


def main():
    a_dir, b_dir = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    tol = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-9
    failed, overall = False, 0.0
    for scene in sorted(p.name for p in a_dir.iterdir() if p.is_dir()):
        for name in ("path.csv", "profiles.csv"):
            fa, fb = a_dir / scene / name, b_dir / scene / name
            if not fa.exists() and not fb.exists():
                continue
            if not (fa.exists() and fb.exists()):
                print(f"{scene}/{name}: only on one side")
                failed = True
                continue
            worst, where, iters = compare(fa, fb)
            overall = max(overall, worst)
            line = f"{scene}/{name}: worst {worst:.1e} ({where})"
            if iters is not None:
                ta, tb, diff = iters
                line += f"; newton iterations {ta} -> {tb}"
                if diff:
                    line += " (levels " + ", ".join(f"{i}: {x}->{y}" for i, x, y in diff[:6]) + ")"
            print(line)
            failed |= worst > tol
    print(f"worst over all scenes: {overall:.1e} (tolerance {tol:.0e})")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
