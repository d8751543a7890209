//! The obstacle shapes (boxes, cylinders, spheres, prisms) and their exact
//! tests: bounding box, distance, sphere overlap and ray entry.

use crate::env::water::{GeometryError, Polygon};
use crate::math::{Real, Vector3};

/// One obstacle. Heights are down-coordinates of the local NED frame
/// (metres): the top is the smaller (more negative) one.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// A box turned about the vertical.
    Box {
        /// Centre, NED metres.
        center_ned_m: Vector3,
        /// Half sizes along the box's own forward (heading `yaw_rad`),
        /// right and down axes, metres.
        half_size_m: Vector3,
        /// Heading of the box's forward axis, radians from north towards east.
        yaw_rad: Real,
    },
    /// A vertical cylinder.
    Cylinder {
        /// Axis position `[north, east]`, metres.
        center_ne_m: [Real; 2],
        /// Radius, metres.
        radius_m: Real,
        /// Down-coordinate of the top face, metres.
        top_down_m: Real,
        /// Down-coordinate of the bottom face, metres.
        bottom_down_m: Real,
    },
    /// A sphere.
    Sphere {
        /// Centre, NED metres.
        center_ned_m: Vector3,
        /// Radius, metres.
        radius_m: Real,
    },
    /// A polygon footprint (local north/east metres) extruded vertically.
    Prism {
        /// The footprint.
        footprint: Polygon,
        /// Down-coordinate of the roof, metres.
        top_down_m: Real,
        /// Down-coordinate of the floor, metres.
        bottom_down_m: Real,
    },
}

/// An axis-aligned box in NED metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest north, east, down.
    pub min_ned_m: Vector3,
    /// Largest north, east, down.
    pub max_ned_m: Vector3,
}

impl Aabb {
    /// Distance (metres) from `p_ned_m` to the box, 0 inside.
    pub fn distance_m(&self, p_ned_m: &Vector3) -> Real {
        let d = (self.min_ned_m - p_ned_m)
            .sup(&(p_ned_m - self.max_ned_m))
            .sup(&Vector3::zeros());
        norm3(&d)
    }

    /// Entry distance of a ray into the box within `[0, max_m]`.
    pub(super) fn ray_entry(&self, o: &Vector3, d: &Vector3, max_m: Real) -> Option<Real> {
        let (mut t0, mut t1) = (0.0, max_m);
        for k in 0..3 {
            if !slab(
                o[k],
                d[k],
                self.min_ned_m[k],
                self.max_ned_m[k],
                &mut t0,
                &mut t1,
            ) {
                return None;
            }
        }
        Some(t0)
    }
}

/// Narrows `[t0, t1]` to where `o + t d` lies in `[lo, hi]`; false when
/// empty.
pub(super) fn slab(o: Real, d: Real, lo: Real, hi: Real, t0: &mut Real, t1: &mut Real) -> bool {
    if d == 0.0 {
        return o >= lo && o <= hi && *t0 <= *t1;
    }
    let (a, b) = ((lo - o) / d, (hi - o) / d);
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    *t0 = t0.max(a);
    *t1 = t1.min(b);
    *t0 <= *t1
}

/// Narrows `[t0, t1]` to where `o + t d` (2-D) is within `r` of `c`.
fn disc(o: [Real; 2], d: [Real; 2], c: [Real; 2], r: Real, t0: &mut Real, t1: &mut Real) -> bool {
    let (px, py) = (o[0] - c[0], o[1] - c[1]);
    let a = d[0] * d[0] + d[1] * d[1];
    let cc = px * px + py * py - r * r;
    if a == 0.0 {
        return cc <= 0.0 && *t0 <= *t1;
    }
    let b = px * d[0] + py * d[1];
    let disc = b * b - a * cc;
    if disc < 0.0 {
        return false;
    }
    let s = disc.sqrt();
    // Stable roots of a t² + 2 b t + cc = 0.
    let q = -(b + b.signum() * s);
    let (mut ta, mut tb) = if q == 0.0 {
        (0.0, 0.0)
    } else {
        (q / a, cc / q)
    };
    if ta > tb {
        std::mem::swap(&mut ta, &mut tb);
    }
    *t0 = t0.max(ta);
    *t1 = t1.min(tb);
    *t0 <= *t1
}

pub(super) fn cross(a: [Real; 2], b: [Real; 2]) -> Real {
    a[0] * b[1] - a[1] * b[0]
}

impl Obstacle {
    /// The axis-aligned bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let (s, co) = yaw_rad.sin_cos();
                let ext = Vector3::new(
                    co.abs() * h.x + s.abs() * h.y,
                    s.abs() * h.x + co.abs() * h.y,
                    h.z,
                );
                Aabb {
                    min_ned_m: c - ext,
                    max_ned_m: c + ext,
                }
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => Aabb {
                min_ned_m: Vector3::new(c[0] - r, c[1] - r, *top_down_m),
                max_ned_m: Vector3::new(c[0] + r, c[1] + r, *bottom_down_m),
            },
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => Aabb {
                min_ned_m: c.add_scalar(-r),
                max_ned_m: c.add_scalar(*r),
            },
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => {
                let (lo, hi) = footprint.bbox_ne_m();
                Aabb {
                    min_ned_m: Vector3::new(lo[0], lo[1], *top_down_m),
                    max_ned_m: Vector3::new(hi[0], hi[1], *bottom_down_m),
                }
            }
        }
    }

    /// Distance (metres) from `p_ned_m` to the obstacle, 0 inside.
    pub fn distance_m(&self, p_ned_m: &Vector3) -> Real {
        let vertical = |top: Real, bottom: Real| (top - p_ned_m.z).max(p_ned_m.z - bottom).max(0.0);
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let q = box_local(p_ned_m - c, *yaw_rad);
                norm3(&(q.abs() - h).sup(&Vector3::zeros()))
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => {
                let dh = ((p_ned_m.x - c[0]).hypot(p_ned_m.y - c[1]) - r).max(0.0);
                dh.hypot(vertical(*top_down_m, *bottom_down_m))
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => (norm3(&(p_ned_m - c)) - r).max(0.0),
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => footprint
                .distance_m(p_ned_m.x, p_ned_m.y)
                .hypot(vertical(*top_down_m, *bottom_down_m)),
        }
    }

    /// True when the sphere at `center_ned_m` of radius `radius_m`
    /// (metres) overlaps the obstacle: its centre is closer than the
    /// radius, or inside.
    pub fn overlaps_sphere(&self, center_ned_m: &Vector3, radius_m: Real) -> bool {
        let d = self.distance_m(center_ned_m);
        d < radius_m || d <= 0.0
    }

    /// Distance (metres) along the ray `origin_ned_m + t · dir_ned_unit`
    /// (`dir_ned_unit` a unit vector) to the obstacle's surface, if within
    /// `max_range_m`: the smallest `t ≥ 0` on the closed solid, so 0 when
    /// the origin is inside.
    pub fn ray_cast(
        &self,
        origin_ned_m: &Vector3,
        dir_ned_unit: &Vector3,
        max_range_m: Real,
    ) -> Option<Real> {
        let (o, d) = (origin_ned_m, dir_ned_unit);
        let (mut t0, mut t1) = (0.0, max_range_m);
        if t1.is_nan() || t1 < 0.0 {
            return None;
        }
        let hit = match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                let (lo, ld) = (box_local(o - c, *yaw_rad), box_local(*d, *yaw_rad));
                (0..3).all(|k| slab(lo[k], ld[k], -h[k], h[k], &mut t0, &mut t1))
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m: r,
                top_down_m,
                bottom_down_m,
            } => {
                slab(o.z, d.z, *top_down_m, *bottom_down_m, &mut t0, &mut t1)
                    && disc([o.x, o.y], [d.x, d.y], *c, *r, &mut t0, &mut t1)
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m: r,
            } => {
                let p = o - c;
                let a = d.norm_squared();
                let b = p.dot(d);
                let cc = p.norm_squared() - r * r;
                let disc = b * b - a * cc;
                if a == 0.0 || disc < 0.0 {
                    cc <= 0.0
                } else {
                    let s = disc.sqrt();
                    t0 = t0.max((-b - s) / a);
                    t1 = t1.min((-b + s) / a);
                    t0 <= t1
                }
            }
            Self::Prism {
                footprint,
                top_down_m,
                bottom_down_m,
            } => {
                if !slab(o.z, d.z, *top_down_m, *bottom_down_m, &mut t0, &mut t1) {
                    return None;
                }
                return prism_entry(footprint, o, d, t0, t1);
            }
        };
        hit.then_some(t0)
    }

    pub(super) fn validate(&self) -> Result<(), GeometryError> {
        let finite = |what: &'static str, v: Real| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what,
                    value: v,
                    expected: "a finite number",
                })
            }
        };
        let size = |what: &'static str, v: Real| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what,
                    value: v,
                    expected: "a finite number ≥ 0",
                })
            }
        };
        let heights = |top: Real, bottom: Real| {
            finite("top (down, m)", top)?;
            finite("bottom (down, m)", bottom)?;
            if top <= bottom {
                Ok(())
            } else {
                Err(GeometryError::BadValue {
                    what: "top (down, m)",
                    value: top,
                    expected: "at most the bottom's down-coordinate (the top is higher)",
                })
            }
        };
        match self {
            Self::Box {
                center_ned_m: c,
                half_size_m: h,
                yaw_rad,
            } => {
                for k in 0..3 {
                    finite("box centre (m)", c[k])?;
                    size("box half size (m)", h[k])?;
                }
                finite("box yaw (rad)", *yaw_rad)
            }
            Self::Cylinder {
                center_ne_m: c,
                radius_m,
                top_down_m,
                bottom_down_m,
            } => {
                finite("cylinder centre north (m)", c[0])?;
                finite("cylinder centre east (m)", c[1])?;
                size("cylinder radius (m)", *radius_m)?;
                heights(*top_down_m, *bottom_down_m)
            }
            Self::Sphere {
                center_ned_m: c,
                radius_m,
            } => {
                for k in 0..3 {
                    finite("sphere centre (m)", c[k])?;
                }
                size("sphere radius (m)", *radius_m)
            }
            Self::Prism {
                top_down_m,
                bottom_down_m,
                ..
            } => heights(*top_down_m, *bottom_down_m),
        }
    }
}

/// The length of `v`, without overflow for huge components.
fn norm3(v: &Vector3) -> Real {
    v.x.hypot(v.y).hypot(v.z)
}

/// A NED vector in a box's own axes (forward, right, down).
fn box_local(v: Vector3, yaw_rad: Real) -> Vector3 {
    let (s, c) = yaw_rad.sin_cos();
    Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// The first `t` in `[t0, t1]` where the ray's north/east lies in the
/// closed footprint.
fn prism_entry(footprint: &Polygon, o: &Vector3, d: &Vector3, t0: Real, t1: Real) -> Option<Real> {
    if footprint.contains(o.x + t0 * d.x, o.y + t0 * d.y) {
        return Some(t0);
    }
    let (o2, d2) = ([o.x, o.y], [d.x, d.y]);
    let v = footprint.vertices_ne_m();
    let mut best: Option<Real> = None;
    let mut j = v.len() - 1;
    for i in 0..v.len() {
        let (a, b) = (v[j], v[i]);
        j = i;
        let e = [b[0] - a[0], b[1] - a[1]];
        let den = cross(d2, e);
        if den == 0.0 {
            continue;
        }
        let ao = [a[0] - o2[0], a[1] - o2[1]];
        let t = cross(ao, e) / den;
        let s = cross(ao, d2) / den;
        if (0.0..=1.0).contains(&s) && t >= t0 && t <= t1 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}
