"""Writes the scenes of the revision comparison: the paper case with one load each.

Every control and held condition the path runner carries, on the paper mesh: the four paper
variants (φ ≡ 0 / φ free × fitted fronts / coefficient bounds), pinned ends with φ free,
force by levels and by arclength, pressure by levels and by arclength (free ends), a
pressure held under displacement control, volume control with a free axial force, a
displacement path under a held pressure, and a displacement path with four exact
sensitivity columns.
"""
import pathlib
import re
import sys

HERE = pathlib.Path(__file__).resolve().parent
BASE = (HERE / "../../paper_cases/paper-darboux-clamped.toml").read_text()


def scene(name, loading, phi="zero", ends="clamped", front="fitted", output=""):
    text = re.sub(r'name = ".*"', f'name = "{name}"', BASE)
    text = text.replace('phi = "zero"', f'phi = "{phi}"').replace('ends = "clamped"', f'ends = "{ends}"')
    text = text.replace("quadrature_points = 3", f'quadrature_points = 3\nlock_front = "{front}"')
    text = re.sub(r"\[loading\].*?\n\n", "[loading]\n" + loading.strip() + "\n\n", text, flags=re.S)
    if output:
        text = text.replace("[output]", "[output]\n" + output.strip())
    return text


SCENES = {
    "p0-fitted": scene("p0-fitted", 'control = "displacement"\nfinal_displacement_mm = 50.0\nlevels = 41'),
    "p0-bounds": scene("p0-bounds", 'control = "displacement"\nfinal_displacement_mm = 50.0\nlevels = 41', front="coefficient_bounds"),
    "pf-fitted": scene("pf-fitted", 'control = "displacement"\nfinal_displacement_mm = 50.0\nlevels = 41', phi="free"),
    "pf-bounds": scene("pf-bounds", 'control = "displacement"\nfinal_displacement_mm = 50.0\nlevels = 41', phi="free", front="coefficient_bounds"),
    "pinned-phifree": scene("pinned-phifree", 'control = "displacement"\nfinal_displacement_mm = 40.0\nlevels = 21', phi="free", ends="pinned"),
    "force-levels": scene("force-levels", 'control = "force"\nfinal_force_n = 1.0\nlevels = 11\ncontinuation = "levels"'),
    "force-arclength": scene("force-arclength", 'control = "force"\nfinal_force_n = 2.0\nlevels = 11\ncontinuation = "arclength"'),
    "pressure-levels": scene("pressure-levels", 'control = "pressure"\nfinal_pressure_kpa = 20.0\nlevels = 6\naxial = "force"\nforce_n = 0.0\ncontinuation = "levels"'),
    "pressure-arclength": scene("pressure-arclength", 'control = "pressure"\nfinal_pressure_kpa = 20.0\nlevels = 6\naxial = "force"\nforce_n = 0.0'),
    "pressure-held": scene("pressure-held", 'control = "pressure"\nfinal_pressure_kpa = 20.0\nlevels = 6\naxial = "height"\ndisplacement_mm = 5.0'),
    "volume-force": scene("volume-force", 'control = "volume"\nfinal_volume_change_ml = 0.05\nlevels = 6\naxial = "force"\nforce_n = 0.0'),
    "held-pressure-disp": scene("held-pressure-disp", 'control = "displacement"\nfinal_displacement_mm = 30.0\nlevels = 16\npressure_kpa = 10.0'),
    "sens-disp": scene("sens-disp", 'control = "displacement"\nfinal_displacement_mm = 50.0\nlevels = 41',
                       output='sensitivities = ["fiber.diameter_mm", "mesh.height_mm", "mesh.radius_mm", "fiber.young_modulus_gpa"]'),
}

if __name__ == "__main__":
    out = pathlib.Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for name, text in SCENES.items():
        (out / f"{name}.toml").write_text(text)
    print("\n".join(SCENES))
