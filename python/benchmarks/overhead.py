"""Cost of the Python bindings: `braidmesh.run(path)` against the library call it wraps.

python python/benchmarks/overhead.py [ROUNDS]   (default 41 rounds per case)

For each paper case, each round times (in this order, alternating so that both see the
same machine load) one `braidmesh.run(path)` from Python (time.perf_counter around the
call: reading the file, the GIL release, the library run, the numpy arrays and dicts of
the result) and one call of the library alone inside the extension
(`_braidmesh._library_run_seconds`: `Scene::from_file` + `braidmesh::run`, timed in Rust,
no Python object). Prints the median and the fastest of each and their ratios.
"""
import statistics
import sys
import time
from pathlib import Path

import braidmesh
from braidmesh import _braidmesh

rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 41
cases = Path(__file__).resolve().parents[2] / "paper_cases"
print(f"braidmesh {braidmesh.__version__}, {rounds} rounds per case")
print("| case | library call (median; fastest) | braidmesh.run (median; fastest) | ratio of medians | ratio of fastest |")
print("|---|---:|---:|---:|---:|")
for name in ["paper-darboux-clamped", "paper-phifree-clamped"]:
    path = str(cases / f"{name}.toml")
    for _ in range(3):  # warm up
        braidmesh.run(path)
        _braidmesh._library_run_seconds(path, 1)
    py, lib = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        braidmesh.run(path)
        py.append(time.perf_counter() - t)
        lib.append(_braidmesh._library_run_seconds(path, 1)[0])
    ms = lambda xs: f"{1e3 * statistics.median(xs):.2f}; {1e3 * min(xs):.2f} ms"
    print(
        f"| {name} | {ms(lib)} | {ms(py)} | {statistics.median(py) / statistics.median(lib):.3f} "
        f"| {min(py) / min(lib):.3f} |"
    )
