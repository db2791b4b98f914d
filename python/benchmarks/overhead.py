"""Cost of the Python bindings: `braidmesh.run(path)` against the library call it wraps.

python python/benchmarks/overhead.py [ROUNDS]   (default 41 rounds per case)

For each paper case, each round times (in this order, alternating so that both see the
same machine load) one `braidmesh.run(path)` from Python (time.perf_counter around the
call: reading the file, the GIL release, the library run, the numpy arrays and dicts of
the result) and one call of the library alone inside the extension
(`_braidmesh._library_run_seconds`: `Scene::from_file` + `braidmesh::run`, timed in Rust,
no Python object). Prints the median and the fastest of each and their ratios, and the
median time of a `braidmesh.run` call outside the library's own run (its wall time less
the `total_seconds` the library measured inside the same call: reading and parsing the
file, releasing and taking the GIL, converting the result), which the machine's load
disturbs least.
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
print(
    "| case | library call (median; fastest) | braidmesh.run (median; fastest) "
    "| ratio of medians | ratio of fastest | outside the library run (median) |"
)
print("|---|---:|---:|---:|---:|---:|")
for name in ["paper-darboux-clamped", "paper-phifree-clamped"]:
    path = str(cases / f"{name}.toml")
    for _ in range(3):  # warm up
        braidmesh.run(path)
        _braidmesh._library_run_seconds(path, 1)
    py, lib, outside = [], [], []
    for _ in range(rounds):
        t = time.perf_counter()
        r = braidmesh.run(path)
        py.append(time.perf_counter() - t)
        outside.append(py[-1] - r.total_seconds)
        lib.append(_braidmesh._library_run_seconds(path, 1)[0])
    ms = lambda xs: f"{1e3 * statistics.median(xs):.2f}; {1e3 * min(xs):.2f} ms"
    print(
        f"| {name} | {ms(lib)} | {ms(py)} | {statistics.median(py) / statistics.median(lib):.3f} "
        f"| {min(py) / min(lib):.3f} | {1e3 * statistics.median(outside):.3f} ms "
        f"({statistics.median(outside) / statistics.median(lib):.1%}) |"
    )
