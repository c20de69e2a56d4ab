//! The one list of kinds: every declared force and collider can be made
//! from its declaration, its defaults lie within its limits, and the limits
//! it declares are the ones its constructor enforces.

use motes_core::kinds::{
    COLLIDERS, Category, FORCES, ParamDefault, ParamKind, Params, Spec, Value,
};
use motes_core::prelude::*;

fn specs() -> Vec<&'static Spec> {
    FORCES
        .iter()
        .map(|k| k.spec)
        .chain(COLLIDERS.iter().map(|k| k.spec))
        .collect()
}

/// A valid value for each required parameter of a 3-D kind.
fn required(spec: &Spec) -> Vec<(String, Value)> {
    spec.params
        .iter()
        .filter(|p| p.default == ParamDefault::Required)
        .map(|p| {
            let v = match (p.kind, p.name) {
                (ParamKind::Vector, "normal") => Value::Numbers(vec![0.0, 1.0, 0.0]),
                // a capsule's or a cylinder's axis has two different ends
                (ParamKind::Vector, "b") => Value::Numbers(vec![0.5, 1.0, 0.0]),
                (ParamKind::Vector, "half_extents") => Value::Numbers(vec![0.5, 0.5, 0.5]),
                (ParamKind::Vector, _) => Value::Numbers(vec![0.5, 0.0, 0.0]),
                (ParamKind::Pairs, _) => Value::Pairs(vec![[0, 1]]),
                (ParamKind::Index, _) => Value::Index(1),
                (ParamKind::Points, _) => {
                    Value::Points(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
                }
                (ParamKind::Triangles, _) => Value::Triangles(vec![[0, 1, 2]]),
                (ParamKind::Number, _) => Value::Number(1.0),
                (kind, name) => panic!("{} {name}: no sample for {kind:?}", spec.name),
            };
            (p.name.to_owned(), v)
        })
        .collect()
}

#[test]
fn names_and_scene_types_are_unique() {
    let s = specs();
    for (i, a) in s.iter().enumerate() {
        for b in &s[i + 1..] {
            assert_ne!(a.name, b.name);
            assert_ne!(a.scene_type, b.scene_type);
        }
        for (j, p) in a.params.iter().enumerate() {
            assert!(
                a.params[j + 1..].iter().all(|q| q.name != p.name),
                "{}",
                a.name
            );
        }
    }
    assert!(FORCES.iter().all(|k| k.spec.category == Category::Force));
    assert!(
        COLLIDERS
            .iter()
            .all(|k| k.spec.category == Category::Collider)
    );
}

#[test]
fn every_kind_is_made_from_its_declaration_and_steps() {
    for kind in FORCES {
        let p = Params::new(kind.spec, required(kind.spec)).unwrap();
        let mut ps = ParticleSystem::<f64>::new(3).unwrap();
        ps.add_particles(&[0.0, 1.0, 0.0, 1.0, 1.0, 0.0], None, Masses::Uniform(1.0))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force((kind.f64)(&p, 3).unwrap()).unwrap();
        w.step(1e-3, IntegratorKind::Rk4, 3).unwrap();
        // the same in f32
        let mut ps = ParticleSystem::<f32>::new(3).unwrap();
        ps.add_particles(&[0.0, 1.0, 0.0, 1.0, 1.0, 0.0], None, Masses::Uniform(1.0))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force((kind.f32)(&p, 3).unwrap()).unwrap();
        w.step(1e-3, IntegratorKind::SymplecticEuler, 3).unwrap();
    }
    for kind in COLLIDERS {
        let p = Params::new(kind.spec, required(kind.spec)).unwrap();
        let mut ps = ParticleSystem::<f64>::new(3).unwrap();
        ps.add_particles(
            &[0.0, -1.0, 0.0],
            Some(&[0.0, -1.0, 0.0]),
            Masses::Uniform(1.0),
        )
        .unwrap();
        let mut w = World::new(ps);
        w.add_collider((kind.f64)(&p, 3).unwrap()).unwrap();
        w.step(1e-3, IntegratorKind::SymplecticEuler, 1).unwrap();
        if kind.spec.name == "Plane" {
            // below the plane y = 0: put back on it
            assert!(w.particles().positions()[1] >= 0.0);
        }
        // the same in f32
        let mut ps = ParticleSystem::<f32>::new(3).unwrap();
        ps.add_particles(&[0.0, 1.0, 0.0], None, Masses::Uniform(1.0))
            .unwrap();
        let mut w = World::new(ps);
        w.add_collider((kind.f32)(&p, 3).unwrap()).unwrap();
        w.step(1e-3, IntegratorKind::SymplecticEuler, 3).unwrap();
    }
}

#[test]
fn defaults_lie_within_the_declared_limits() {
    for spec in specs() {
        for p in spec.params {
            if let ParamDefault::Number(x) = p.default {
                assert!(p.min.is_none_or(|m| x >= m), "{} {}", spec.name, p.name);
                assert!(p.max.is_none_or(|m| x <= m), "{} {}", spec.name, p.name);
            }
            if let (ParamDefault::Choice(c), ParamKind::Choice(all)) = (p.default, p.kind) {
                assert!(all.contains(&c));
            }
        }
    }
}

#[test]
fn the_declared_limits_are_enforced() {
    for spec in specs() {
        for p in spec.params {
            let mut bad = Vec::new();
            if let Some(m) = p.min {
                bad.push(m - 1.0);
            }
            if let Some(m) = p.max {
                bad.push(m + 1.0);
            }
            bad.push(f64::NAN);
            if !matches!(p.kind, ParamKind::Number | ParamKind::PerItem) {
                continue;
            }
            for x in bad {
                if x.is_nan() && p.min.is_none() && p.max.is_none() {
                    continue; // checked by the constructor (below)
                }
                let mut given = required(spec);
                given.retain(|(n, _)| n != p.name);
                given.push((p.name.to_owned(), Value::Number(x)));
                let e = Params::new(spec, given).unwrap_err().to_string();
                assert!(e.starts_with(&format!("{} {}", spec.name, p.name)), "{e}");
            }
        }
    }
}

#[test]
fn unknown_and_missing_parameters_are_named() {
    let plane = COLLIDERS[0].spec;
    let e = Params::new(plane, vec![("nromal".into(), Value::Number(1.0))]).unwrap_err();
    assert!(
        e.to_string()
            .contains("Plane nromal is not a parameter (valid: point, normal")
    );
    let e = Params::new(plane, vec![]).unwrap_err();
    assert!(e.to_string().contains("Plane point is required"), "{e}");
}
