//! SI results of solved levels: the columns of `path.csv` and `profiles.csv`.

use crate::assembly::BraidProblem;
use crate::discretization::quadrature::gauss_legendre;
use crate::model::energy::EnergyDensity;
use crate::path::continuation::PathPoint;
use crate::units::Scales;

/// Tolerance for "locked": θ within this of θmin (rad).
pub const LOCK_TOL: f64 = 1e-3;

/// One row of `path.csv` (SI units as named).
#[derive(Clone, Debug, PartialEq)]
pub struct LevelReport {
    pub level: usize,
    pub displacement_mm: f64,
    pub height_mm: f64,
    pub force_n: f64,
    pub energy_j: f64,
    pub energy_bend1_j: f64,
    pub energy_bend2_j: f64,
    pub energy_twist_j: f64,
    pub theta_probe_deg: f64,
    pub min_theta_deg: f64,
    pub max_abs_phi_deg: f64,
    pub locked_length_mm: f64,
    pub iterations: u64,
    pub solve_ms: f64,
    /// Tangent stiffness dF/dδ in N/mm (exact, [`crate::path::sensitivity`]; NaN if singular).
    pub stiffness_n_per_mm: f64,
}

/// Column names of `path.csv`, in order.
pub const PATH_COLUMNS: &str = "level,displacement_mm,height_mm,force_N,energy_J,energy_bend1_J,energy_bend2_J,energy_twist_J,theta_probe_deg,min_theta_deg,max_abs_phi_deg,locked_length_mm,iterations,solve_ms,stiffness_N_per_mm";

impl LevelReport {
    /// The CSV row (same order as [`PATH_COLUMNS`]).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{},{:.4},{:.10e}",
            self.level,
            self.displacement_mm,
            self.height_mm,
            self.force_n,
            self.energy_j,
            self.energy_bend1_j,
            self.energy_bend2_j,
            self.energy_twist_j,
            self.theta_probe_deg,
            self.min_theta_deg,
            self.max_abs_phi_deg,
            self.locked_length_mm,
            self.iterations,
            self.solve_ms,
            self.stiffness_n_per_mm
        )
    }
}

/// Number of samples used for min θ, max |φ| and the locked length.
const SAMPLES: usize = 4001;

/// The SI report of a solved level.
pub fn level_report<W: EnergyDensity>(
    p: &BraidProblem<W>,
    sc: &Scales,
    probe_v_fraction: f64,
    pt: &PathPoint,
) -> LevelReport {
    let h0 = p.disc.basis.length();
    let parts = p.energy_parts(&pt.x).unwrap_or([f64::NAN; 3]);
    let theta_min = p.theta_bounds.0;
    let mut min_theta = f64::INFINITY;
    let mut max_phi = 0.0f64;
    let mut locked = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    let ev = p.evaluator(&pt.x);
    for k in 0..SAMPLES {
        let v = h0 * k as f64 / (SAMPLES - 1) as f64;
        let f = ev.at(v);
        min_theta = min_theta.min(f[0]);
        max_phi = max_phi.max(f[3].abs());
        let e = f[0] - theta_min - LOCK_TOL; // ≤ 0 where locked
        if let Some((v0, e0)) = prev {
            locked += locked_part(v0, e0, v, e);
        }
        prev = Some((v, e));
    }
    let probe = ev.at(probe_v_fraction * h0)[0];
    let mm = sc.length * 1e3;
    LevelReport {
        level: pt.level,
        displacement_mm: pt.displacement * mm,
        height_mm: pt.height * mm,
        force_n: pt.force * sc.force(),
        energy_j: pt.energy * sc.energy(),
        energy_bend1_j: parts[0] * sc.energy(),
        energy_bend2_j: parts[1] * sc.energy(),
        energy_twist_j: parts[2] * sc.energy(),
        theta_probe_deg: probe.to_degrees(),
        min_theta_deg: min_theta.to_degrees(),
        max_abs_phi_deg: max_phi.to_degrees(),
        locked_length_mm: locked * mm,
        iterations: pt.newton_iterations,
        solve_ms: pt.seconds * 1e3,
        stiffness_n_per_mm: crate::path::sensitivity::tangent_stiffness(p, &pt.x, -pt.force)
            .map_or(f64::NAN, |k| k * sc.force() / sc.length * 1e-3),
    }
}

/// Length of [v0, v1] where the linear interpolant of e is ≤ 0.
fn locked_part(v0: f64, e0: f64, v1: f64, e1: f64) -> f64 {
    match (e0 <= 0.0, e1 <= 0.0) {
        (true, true) => v1 - v0,
        (false, false) => 0.0,
        (true, false) => (v1 - v0) * e0 / (e0 - e1),
        (false, true) => (v1 - v0) * e1 / (e1 - e0),
    }
}

/// One row of `profiles.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfilePoint {
    pub displacement_mm: f64,
    pub v_mm: f64,
    pub theta_deg: f64,
    pub phi_deg: f64,
    pub r_mm: f64,
    pub z_mm: f64,
}

/// Column names of `profiles.csv`.
pub const PROFILE_COLUMNS: &str = "displacement_mm,v_mm,theta_deg,phi_deg,r_mm,z_mm";

impl ProfilePoint {
    pub fn csv_row(&self) -> String {
        format!(
            "{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
            self.displacement_mm, self.v_mm, self.theta_deg, self.phi_deg, self.r_mm, self.z_mm
        )
    }
}

/// θ, φ, r and z at `points` equally spaced v; z(v) = ∫₀^v z_v by 8-point Gauss rules.
pub fn profile<W: EnergyDensity>(
    p: &BraidProblem<W>,
    sc: &Scales,
    pt: &PathPoint,
    points: usize,
) -> Vec<ProfilePoint> {
    let h0 = p.disc.basis.length();
    let (gx, gw) = gauss_legendre(8);
    let mm = sc.length * 1e3;
    let mut z = 0.0;
    let mut out = Vec::with_capacity(points);
    let ev = p.evaluator(&pt.x);
    for k in 0..points {
        let v = h0 * k as f64 / (points - 1) as f64;
        if k > 0 {
            let v0 = h0 * (k - 1) as f64 / (points - 1) as f64;
            for (x, w) in gx.iter().zip(&gw) {
                let s = v0 + 0.5 * (x + 1.0) * (v - v0);
                let f = ev.at(s);
                z += 0.5 * (v - v0) * w * p.reference.z_v(f[0], f[1]).unwrap_or(0.0);
            }
        }
        let f = ev.at(v);
        out.push(ProfilePoint {
            displacement_mm: pt.displacement * mm,
            v_mm: v * mm,
            theta_deg: f[0].to_degrees(),
            phi_deg: f[3].to_degrees(),
            r_mm: p.reference.radius(f[0]) * mm,
            z_mm: z * mm,
        });
    }
    out
}

/// Indices of the levels nearest to each requested displacement (deduplicated, in order).
pub fn nearest_levels(points: &[PathPoint], targets: &[f64]) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for t in targets {
        if let Some((i, _)) = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (p.displacement - t).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        {
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
    out
}
