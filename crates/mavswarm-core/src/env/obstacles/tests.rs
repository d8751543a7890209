//! The obstacle shapes, the grid and the edge index against brute force.

use super::*;
use crate::env::water::Polygon;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn one(o: Obstacle) -> Obstacles {
    Obstacles::new(vec![o]).expect("obstacle")
}

fn unit_box(yaw_rad: Real) -> Obstacle {
    Obstacle::Box {
        center_ned_m: Vector3::zeros(),
        half_size_m: Vector3::new(1.0, 1.0, 1.0),
        yaw_rad,
    }
}

#[test]
fn obstacles_ray_to_a_box_face_is_exact() {
    let o = one(Obstacle::Box {
        center_ned_m: Vector3::new(10.0, 0.0, -5.0),
        half_size_m: Vector3::new(1.0, 2.0, 3.0),
        yaw_rad: 0.0,
    });
    let north = Vector3::new(1.0, 0.0, 0.0);
    let t = o
        .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &north, 100.0)
        .expect("hit");
    assert!((t - 9.0).abs() < 1e-9, "{t}");
    // Slanted onto the same face: the 1 % rangefinder bound, and better.
    let d = Vector3::new(1.0, 0.1, -0.05).normalize();
    let t = o
        .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &d, 100.0)
        .expect("hit");
    assert!((t - 9.0 / d.x).abs() < 1e-9);
    assert!(
        o.ray_cast(&Vector3::new(0.0, 0.0, -5.0), &north, 8.9)
            .is_none()
    );
    assert!(
        o.ray_cast(&Vector3::new(0.0, 0.0, -9.0), &north, 100.0)
            .is_none()
    );
    assert_eq!(
        o.ray_cast(&Vector3::new(10.0, 0.0, -5.0), &north, 100.0),
        Some(0.0)
    );
    assert!(
        o.ray_cast(&Vector3::new(20.0, 0.0, -5.0), &north, 100.0)
            .is_none()
    );
}

#[test]
fn obstacles_ray_to_a_yawed_box() {
    let yaw = 30.0_f64.to_radians();
    let c = Vector3::new(40.0, -20.0, -3.0);
    let o = one(Obstacle::Box {
        center_ned_m: c,
        half_size_m: Vector3::new(4.0, 1.0, 3.0),
        yaw_rad: yaw,
    });
    let fwd = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let right = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
    let t = o
        .ray_cast(&(c - 20.0 * fwd), &fwd, 100.0)
        .expect("front face");
    assert!((t - 16.0).abs() < 1e-9, "{t}");
    let t = o
        .ray_cast(&(c + 10.0 * right + 3.5 * fwd), &-right, 100.0)
        .expect("side face");
    assert!((t - 9.0).abs() < 1e-9, "{t}");
    // The unit box turned 45°: its corner points north, at √2.
    let o = one(unit_box(std::f64::consts::FRAC_PI_4));
    let t = o
        .ray_cast(
            &Vector3::new(-10.0, 0.0, 0.0),
            &Vector3::new(1.0, 0.0, 0.0),
            100.0,
        )
        .expect("corner");
    assert!((t - (10.0 - 2.0_f64.sqrt())).abs() < 1e-9, "{t}");
}

#[test]
fn obstacles_ray_to_a_cylinder() {
    let cyl = one(Obstacle::Cylinder {
        center_ne_m: [0.0, 20.0],
        radius_m: 2.0,
        top_down_m: -10.0,
        bottom_down_m: 0.0,
    });
    let east = Vector3::new(0.0, 1.0, 0.0);
    let down = Vector3::new(0.0, 0.0, 1.0);
    let t = cyl
        .ray_cast(&Vector3::new(0.0, 0.0, -5.0), &east, 100.0)
        .expect("side");
    assert!((t - 18.0).abs() < 1e-9, "{t}");
    let t = cyl
        .ray_cast(&Vector3::new(1.0, 0.0, -5.0), &east, 100.0)
        .expect("off axis");
    assert!((t - (20.0 - 3.0_f64.sqrt())).abs() < 1e-9, "{t}");
    let t = cyl
        .ray_cast(&Vector3::new(0.0, 20.0, -30.0), &down, 100.0)
        .expect("top");
    assert!((t - 20.0).abs() < 1e-9);
    assert!(
        cyl.ray_cast(&Vector3::new(0.0, 0.0, -11.0), &east, 100.0)
            .is_none()
    );
    let d = Vector3::new(0.0, 1.0, 1.0).normalize();
    let t = cyl
        .ray_cast(&Vector3::new(0.0, 0.0, -30.0), &d, 100.0)
        .expect("top, slanted");
    assert!((t - 20.0 * 2.0_f64.sqrt()).abs() < 1e-9, "{t}");
}

#[test]
fn obstacles_ray_to_a_sphere() {
    let down = Vector3::new(0.0, 0.0, 1.0);
    let sph = one(Obstacle::Sphere {
        center_ned_m: Vector3::new(0.0, 0.0, -50.0),
        radius_m: 5.0,
    });
    let t = sph
        .ray_cast(&Vector3::zeros(), &-down, 100.0)
        .expect("sphere");
    assert!((t - 45.0).abs() < 1e-9);
    let d = Vector3::new(3.0, 0.0, -50.0).normalize();
    let t = sph.ray_cast(&Vector3::zeros(), &d, 100.0).expect("slanted");
    let p = d * t;
    assert!(((p - Vector3::new(0.0, 0.0, -50.0)).norm() - 5.0).abs() < 1e-9);
    assert!(
        sph.ray_cast(&Vector3::new(6.0, 0.0, 0.0), &-down, 100.0)
            .is_none()
    );
}

#[test]
fn obstacles_ray_to_a_prism() {
    let east = Vector3::new(0.0, 1.0, 0.0);
    let down = Vector3::new(0.0, 0.0, 1.0);
    // The U footprint (notch north 5…10, east 3…7), 20 m tall.
    let u = Polygon::new(vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 3.0],
        [5.0, 3.0],
        [5.0, 7.0],
        [10.0, 7.0],
        [10.0, 10.0],
        [0.0, 10.0],
    ])
    .expect("u");
    let prism = one(Obstacle::Prism {
        footprint: u,
        top_down_m: -20.0,
        bottom_down_m: 0.0,
    });
    let south = Vector3::new(-1.0, 0.0, 0.0);
    let t = prism
        .ray_cast(&Vector3::new(20.0, 5.0, -5.0), &south, 100.0)
        .expect("notch");
    assert!((t - 15.0).abs() < 1e-9, "{t}");
    let t = prism
        .ray_cast(&Vector3::new(20.0, 1.0, -5.0), &south, 100.0)
        .expect("arm");
    assert!((t - 10.0).abs() < 1e-9, "{t}");
    let t = prism
        .ray_cast(&Vector3::new(2.0, 5.0, -50.0), &down, 100.0)
        .expect("roof");
    assert!((t - 30.0).abs() < 1e-9);
    assert!(
        prism
            .ray_cast(&Vector3::new(8.0, 5.0, -50.0), &down, 100.0)
            .is_none()
    );
    assert!(
        prism
            .ray_cast(&Vector3::new(20.0, 5.0, -25.0), &south, 100.0)
            .is_none()
    );
    assert_eq!(
        prism.ray_cast(&Vector3::new(2.0, 2.0, -1.0), &east, 100.0),
        Some(0.0)
    );
}

#[test]
fn obstacles_sphere_overlaps_at_the_corners() {
    for yaw in [0.0, 0.7] {
        let o = one(unit_box(yaw));
        let (s, c) = Real::sin_cos(yaw);
        // The corner (1, 1, 1) in the box's axes.
        let corner = Vector3::new(c - s, s + c, 1.0);
        let out = corner + 0.5 * corner.normalize();
        assert_eq!(o.hit_sphere(&out, 0.51), Some(0), "yaw {yaw}");
        assert_eq!(o.hit_sphere(&out, 0.49), None, "yaw {yaw}");
        assert!((o.distance(&out) - 0.5).abs() < 1e-9);
    }
    let cyl = one(Obstacle::Cylinder {
        center_ne_m: [0.0, 0.0],
        radius_m: 2.0,
        top_down_m: -10.0,
        bottom_down_m: 0.0,
    });
    // Off the top rim, diagonally: 0.3 out and 0.4 up is 0.5 away.
    let p = Vector3::new(2.3, 0.0, -10.4);
    assert_eq!(cyl.hit_sphere(&p, 0.51), Some(0));
    assert_eq!(cyl.hit_sphere(&p, 0.49), None);
    let u = Obstacle::Prism {
        footprint: Polygon::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
            .expect("square"),
        top_down_m: -20.0,
        bottom_down_m: 0.0,
    };
    let prism = one(u);
    let p = Vector3::new(-0.3, -0.4, -20.0);
    assert_eq!(prism.hit_sphere(&p, 0.51), Some(0));
    assert_eq!(prism.hit_sphere(&p, 0.49), None);
    assert_eq!(
        prism.hit_sphere(&Vector3::new(5.0, 5.0, -5.0), 0.0),
        Some(0)
    );
    // The first obstacle listed is the one reported.
    let two = Obstacles::new(vec![unit_box(0.0), unit_box(0.3)]).expect("two");
    assert_eq!(two.hit_sphere(&Vector3::zeros(), 0.1), Some(0));
    assert_eq!(
        Obstacles::default().hit_sphere(&Vector3::zeros(), 1.0),
        None
    );
    assert_eq!(
        Obstacles::default().distance(&Vector3::zeros()),
        Real::INFINITY
    );
}

#[test]
fn obstacles_grid_matches_brute_force_over_thousands() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let items = random_city(&mut rng);
    let obs = Obstacles::new(items.clone()).expect("obstacles");
    assert_eq!(obs.grid.large.len(), 1);
    let mut hits = 0;
    for _ in 0..3000 {
        hits += usize::from(random_ray_and_sphere_agree(&mut rng, &items, &obs));
    }
    assert!(hits > 300, "{hits} rays hit");
    // Vertical rays and a far-away origin.
    let down = Vector3::new(0.0, 0.0, 1.0);
    let o = Vector3::new(items_first_north(&items), 0.0, -100.0);
    let want = items
        .iter()
        .filter_map(|it| it.ray_cast(&o, &down, 1e9))
        .reduce(Real::min);
    assert_eq!(obs.ray_cast(&o, &down, Real::INFINITY), want);
    // Huge values: no panic, the same answer as the plain scan.
    for (c, r) in [
        (Vector3::new(1e300, -1e300, 0.0), 1e300),
        (Vector3::new(0.0, 0.0, 0.0), 1e300),
        (Vector3::new(Real::MAX, 0.0, 0.0), Real::INFINITY),
    ] {
        let want = items.iter().position(|it| it.overlaps_sphere(&c, r));
        assert_eq!(obs.hit_sphere(&c, r), want);
    }
    assert!(
        obs.ray_cast(
            &Vector3::new(1e7, 0.0, -10.0),
            &Vector3::new(1.0, 0.0, 0.0),
            1e9
        )
        .is_none()
    );
}

/// 3000 random boxes, cylinders, spheres and prisms over 4 km, and one
/// huge sphere (for the always-tested list).
fn random_city(rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let mut items = Vec::new();
    for i in 0..3000 {
        let n = rng.random_range(-2000.0..2000.0);
        let e = rng.random_range(-2000.0..2000.0);
        let s = rng.random_range(2.0..30.0);
        items.push(match i % 4 {
            0 => Obstacle::Box {
                center_ned_m: Vector3::new(n, e, -s),
                half_size_m: Vector3::new(s, 0.5 * s, s),
                yaw_rad: rng.random_range(-3.0..3.0),
            },
            1 => Obstacle::Cylinder {
                center_ne_m: [n, e],
                radius_m: 0.5 * s,
                top_down_m: -3.0 * s,
                bottom_down_m: 0.0,
            },
            2 => Obstacle::Sphere {
                center_ned_m: Vector3::new(n, e, -2.0 * s),
                radius_m: s,
            },
            _ => Obstacle::Prism {
                footprint: Polygon::new(vec![[n, e], [n + s, e], [n + 0.5 * s, e + s]])
                    .expect("triangle"),
                top_down_m: -2.0 * s,
                bottom_down_m: 0.0,
            },
        });
    }
    // One huge obstacle goes on the always-tested list.
    items.push(Obstacle::Sphere {
        center_ned_m: Vector3::new(0.0, 0.0, -5000.0),
        radius_m: 2500.0,
    });
    items
}

/// A random ray and a random sphere: the grid answers as the plain scan
/// over `items`; true when the ray hits.
fn random_ray_and_sphere_agree(rng: &mut ChaCha8Rng, items: &[Obstacle], obs: &Obstacles) -> bool {
    let o = Vector3::new(
        rng.random_range(-2500.0..2500.0),
        rng.random_range(-2500.0..2500.0),
        rng.random_range(-80.0..0.0),
    );
    let d = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.3..0.3),
    )
    .normalize();
    let range = rng.random_range(10.0..3000.0);
    let want = items
        .iter()
        .filter_map(|it| it.ray_cast(&o, &d, range))
        .fold(None, |a: Option<Real>, t| Some(a.map_or(t, |a| a.min(t))));
    assert_eq!(obs.ray_cast(&o, &d, range), want, "{o} {d} {range}");
    let hit = want.is_some();
    let r = rng.random_range(0.0..40.0);
    let want = items.iter().position(|it| it.overlaps_sphere(&o, r));
    assert_eq!(obs.hit_sphere(&o, r), want);
    hit
}

fn items_first_north(items: &[Obstacle]) -> Real {
    match &items[0] {
        Obstacle::Box { center_ned_m, .. } => center_ned_m.x,
        _ => 0.0,
    }
}

#[test]
fn obstacles_refuse_bad_shapes() {
    assert!(matches!(
        Obstacles::new(vec![Obstacle::Sphere {
            center_ned_m: Vector3::zeros(),
            radius_m: -1.0
        }]),
        Err(ObstacleError::Shape { index: 0, .. })
    ));
    assert!(matches!(
        Obstacles::new(vec![
            unit_box(0.0),
            Obstacle::Cylinder {
                center_ne_m: [0.0, 0.0],
                radius_m: 1.0,
                top_down_m: 0.0,
                bottom_down_m: -10.0
            }
        ]),
        Err(ObstacleError::Shape { index: 1, .. })
    ));
}

#[test]
fn obstacles_edge_index_matches_every_edge_on_big_footprints() {
    let mut rng = ChaCha8Rng::seed_from_u64(28);
    // Star-shaped footprints of 500 to 5000 vertices (concave, with
    // long and short edges), plus one long thin one.
    let mut items = Vec::new();
    for b in 0..4 {
        let n = [500usize, 1200, 5000, 800][b];
        let c = [b as Real * 300.0 - 450.0, 40.0 * b as Real];
        let v: Vec<[Real; 2]> = (0..n)
            .map(|k| {
                let a = k as Real / n as Real * std::f64::consts::TAU;
                let r = if k % 2 == 0 {
                    100.0
                } else {
                    rng.random_range(30.0..95.0)
                };
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect();
        items.push(Obstacle::Prism {
            footprint: Polygon::new(v).expect("star"),
            top_down_m: -30.0,
            bottom_down_m: 0.0,
        });
    }
    let obs = Obstacles::new(items.clone()).expect("obstacles");
    assert!(obs.edges.iter().all(Option::is_some));
    for _ in 0..4000 {
        let o = Vector3::new(
            rng.random_range(-700.0..500.0),
            rng.random_range(-200.0..300.0),
            rng.random_range(-40.0..1.0),
        );
        let a: Real = rng.random_range(0.0..std::f64::consts::TAU);
        let el: Real = rng.random_range(-0.3..0.3);
        let d = Vector3::new(a.cos() * el.cos(), a.sin() * el.cos(), el.sin());
        let max = rng.random_range(1.0..400.0);
        for (i, item) in items.iter().enumerate() {
            let brute = item.ray_cast(&o, &d, max);
            let fast = obs.ray_cast_one(i, &o, &d, max, &mut 0);
            match (brute, fast) {
                (None, None) => {}
                (Some(x), Some(y)) => assert!((x - y).abs() < 1e-6, "{x} vs {y}"),
                other => panic!("obstacle {i} from {o:?} along {d:?}: {other:?}"),
            }
            let r = rng.random_range(0.1..5.0);
            assert_eq!(
                item.overlaps_sphere(&o, r),
                obs.overlaps_sphere(i, &o, r),
                "sphere {o:?} r {r} on obstacle {i}"
            );
        }
    }
    // The bound for one ray of 40 m is finite and no worse than every
    // registered edge of every footprint a few times over.
    let worst = obs.worst_ray_cost(40.0);
    assert!(worst > 0 && worst < 200_000, "{worst}");
}
