"""The paper's Fig. 4 from Python: axial force against displacement, φ ≡ 0 and φ free.

python python/examples/fig4.py [OUT.png]   (default results/fig4-python.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import braidmesh

cases = Path(__file__).resolve().parents[2] / "paper_cases"
fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
for name, label in [("darboux", r"$\varphi \equiv 0$ (Darboux)"), ("phifree", r"$\varphi$ free")]:
    r = braidmesh.run(cases / f"paper-{name}-clamped.toml")
    d, f = r.path["displacement_mm"], r.path["force_N"]
    line, = ax.plot(d, f, "o-", ms=3, label=label)
    onset = r.metrics["lock_onset_mm"]
    ax.plot(onset, np.interp(onset, d, f), "x", ms=9, mew=2, color=line.get_color())
ax.plot([], [], "kx", label="lock onset")
ax.set(xlabel=r"displacement $\delta$ (mm)", ylabel=r"axial force $F$ (N)", xlim=(0, 50), ylim=(0, None))
ax.grid(alpha=0.3)
ax.legend(title="clamped ends, 144 fibers")
out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/fig4-python.png")
out.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(out, dpi=150)
print(f"wrote {out}")
