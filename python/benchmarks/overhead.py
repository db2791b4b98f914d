"""Cost of the Python bindings: `braidmesh.run(path)` against the library call it wraps.

python python/benchmarks/overhead.py [ROUNDS]   (default 101 rounds per case)

For each paper case, each round times one `braidmesh.run(path)` from Python
(time.perf_counter around the call: reading the file, the GIL release, the library run,
the numpy arrays and dicts of the result) and then one call of the library alone inside
the extension (`_braidmesh._library_run_seconds`: `Scene::from_file` + `braidmesh::run`,
timed in Rust, no Python object), alternating so that both see the same machine load.

Printed: the median and the fastest of each, their ratios, and the wrapper's own cost.
Both calls report the `total_seconds` the library measured inside them (the path and its
report); a call's time outside that is its fixed part (file, scene, problem set-up, and
for `braidmesh.run` the GIL and the conversion). The difference of the two medians of
that outside time is what the bindings add, and the machine's load disturbs it least.
"""
import statistics
import sys
import time
from pathlib import Path

import braidmesh
from braidmesh import _braidmesh

rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 101
cases = Path(__file__).resolve().parents[2] / "paper_cases"
med = statistics.median
print(f"braidmesh {braidmesh.__version__}, {rounds} rounds per case")
print(
    "| case | library call (median; fastest) | braidmesh.run (median; fastest) "
    "| ratio of medians | ratio of fastest | added by the bindings (median) |"
)
print("|---|---:|---:|---:|---:|---:|")
for name in ["paper-darboux-clamped", "paper-phifree-clamped"]:
    path = str(cases / f"{name}.toml")
    for _ in range(3):  # warm up
        braidmesh.run(path)
        _braidmesh._library_run_seconds(path, 1)
    py, py_out, lib, lib_out = [], [], [], []
    for _ in range(rounds):
        t = time.perf_counter()
        r = braidmesh.run(path)
        py.append(time.perf_counter() - t)
        py_out.append(py[-1] - r.total_seconds)
        wall, inside = _braidmesh._library_run_seconds(path, 1)[0]
        lib.append(wall)
        lib_out.append(wall - inside)
    ms = lambda xs: f"{1e3 * med(xs):.2f}; {1e3 * min(xs):.2f} ms"
    added = med(py_out) - med(lib_out)
    print(
        f"| {name} | {ms(lib)} | {ms(py)} | {med(py) / med(lib):.3f} | {min(py) / min(lib):.3f} "
        f"| {1e3 * added:.3f} ms ({added / med(lib):.1%} of the median, "
        f"{added / min(lib):.1%} of the fastest library call) |"
    )
