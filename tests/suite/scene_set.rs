//! `Scene::set` and `Scene::unset` in Rust (Python's `Scene.set` calls them): every section
//! settable by a dotted key with a value of its type, the errors naming the key for an
//! unknown key, a wrong type, a key under a value and a key that is not dotted, and a
//! failed set leaving the scene unchanged.

use braidmesh::{Control, Ends, PhiMode, Scene, PAPER_CASE};

fn paper() -> Scene {
    Scene::from_toml(PAPER_CASE, "paper case").unwrap()
}

#[test]
fn every_section_is_settable_with_a_value_of_its_type() {
    let mut s = paper();
    s.set("name", "renamed").unwrap();
    s.set("mesh.radius_mm", 5.5).unwrap();
    s.set("mesh.fibers", 96).unwrap();
    s.set("fiber.diameter_mm", 0.3).unwrap();
    s.set("model.phi", "free").unwrap();
    s.set("model.ends", "pinned").unwrap();
    s.set("discretization.coefficients", 21).unwrap();
    s.set("loading.control", "force").unwrap();
    s.set("loading.final_force_n", 2.5).unwrap();
    s.unset("loading.final_displacement_mm").unwrap();
    s.set("output.profiles_at_mm", vec![0.0, 12.5]).unwrap();
    s.set("solver.gradient_tolerance", 1e-8).unwrap();
    // A registered density's table is a scene key too (its name is checked on resolve).
    s.set("model.cosh.kappa_m", 2e-3).unwrap();
    assert_eq!(s.name, "renamed");
    assert_eq!((s.mesh.radius_mm, s.mesh.fibers), (5.5, 96));
    assert_eq!(s.fiber.diameter_mm, Some(0.3));
    assert_eq!((s.model.phi, s.model.ends), (PhiMode::Free, Ends::Pinned));
    assert_eq!(s.discretization.coefficients, 21);
    assert_eq!(s.loading.control, Control::Force);
    assert_eq!(
        (s.loading.final_force_n, s.loading.final_displacement_mm),
        (Some(2.5), None)
    );
    assert_eq!(s.output.profiles_at_mm, [0.0, 12.5]);
    assert_eq!(s.solver.gradient_tolerance, 1e-8);
    assert_eq!(
        s.model.tables.get("cosh").and_then(|t| t.get("kappa_m")),
        Some(&toml::Value::Float(2e-3))
    );
    // The edited scene is the scene file it reads as.
    let again = Scene::from_toml(&s.to_toml(), "again").unwrap();
    assert_eq!(again.to_toml(), s.to_toml());
    // An integer where a float is expected, as in a scene file.
    s.set("mesh.height_mm", 90).unwrap();
    assert_eq!(s.mesh.height_mm, 90.0);
    // Unsetting an optional key restores its default.
    s.set("mesh.theta_min_deg", 25.0).unwrap();
    s.unset("mesh.theta_min_deg").unwrap();
    assert_eq!(s.mesh.theta_min_deg, None);
}

#[test]
fn errors_name_the_key_and_the_reason_and_leave_the_scene_unchanged() {
    let mut s = paper();
    let before = s.to_toml();
    let err = |s: &mut Scene, key: &str, v: toml::Value| s.set(key, v).unwrap_err().to_string();
    let e = err(&mut s, "mesh.radius_m", 5.0.into());
    assert!(
        e.contains("mesh.radius_m") && e.contains("unknown field") && e.contains("radius_mm"),
        "{e}"
    );
    let e = err(&mut s, "meshes.radius_mm", 5.0.into());
    assert!(
        e.contains("meshes.radius_mm") && e.contains("unknown field"),
        "{e}"
    );
    let e = err(&mut s, "mesh.fibers", "many".into());
    assert!(
        e.contains("mesh.fibers") && e.contains("invalid type"),
        "{e}"
    );
    let e = err(&mut s, "mesh.fibers", 3.5.into());
    assert!(
        e.contains("mesh.fibers") && e.contains("invalid type"),
        "{e}"
    );
    let e = err(&mut s, "model.phi", "sometimes".into());
    assert!(e.contains("model.phi") && e.contains("sometimes"), "{e}");
    let e = err(&mut s, "mesh.radius_mm.x", 1.0.into());
    assert!(
        e.contains("mesh.radius_mm.x") && e.contains("`mesh.radius_mm` is a value"),
        "{e}"
    );
    for key in ["", "mesh.", ".radius_mm", "mesh..radius_mm"] {
        let e = err(&mut s, key, 1.0.into());
        assert!(e.contains("not a dotted scene key"), "{key:?}: {e}");
    }
    let e = s.unset("mesh.radius_mm").unwrap_err().to_string();
    assert!(
        e.contains("mesh.radius_mm") && e.contains("missing field"),
        "{e}"
    );
    assert_eq!(s.to_toml(), before, "a failed set or unset changes nothing");
}

/// Ranges are the business of `resolve`: `set` takes a value of the right type.
#[test]
fn ranges_are_checked_on_resolve() {
    let mut s = paper();
    s.set("fiber.diameter_mm", -1.0).unwrap();
    let e = s.resolve().unwrap_err().to_string();
    assert!(e.contains("fiber.diameter_mm"), "{e}");
}

/// An element of an array is a key of its own (`quartic_nm4[1]`, as `[output]
/// sensitivities`, sweep axes and design parameters name it): set in place, refused past
/// the array's end or where the array is absent, and not removable alone.
#[test]
fn an_array_element_is_a_key_by_its_index() {
    let mut s = paper();
    s.set("model.energy", "superquadratic").unwrap();
    s.set("model.superquadratic.quartic_nm4", vec![0.0, 1e-9, 0.0])
        .unwrap();
    s.set("model.superquadratic.quartic_nm4[1]", 3e-9).unwrap();
    s.set("model.superquadratic.quartic_nm4[2]", 4e-9).unwrap();
    let q = s.model.superquadratic.as_ref().unwrap().quartic_nm4;
    assert_eq!(q, [0.0, 3e-9, 4e-9]);
    let before = s.clone();
    for (key, reason) in [
        ("model.superquadratic.quartic_nm4[3]", "no element 3"),
        ("output.sensitivities[0]", "no element 0"),
        (
            "model.superquadratic.quartic_nm4[x]",
            "not a dotted scene key",
        ),
    ] {
        let e = s.set(key, 1.0).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(reason), "{key}: {e}");
    }
    let e = s
        .unset("model.superquadratic.quartic_nm4[1]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("whole array"), "{e}");
    assert_eq!(s, before);
}
