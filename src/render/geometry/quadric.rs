//! Type 7: general quadric `A x² + B y² + C z² + D xy + E xz + F yz + G x +
//! H y + I z + J = 0`, interior where the left side is negative. Unbounded
//! quadrics (cylinders, cones, paraboloids, hyperboloids) are supported; they
//! live in the scene's list of unbounded objects.

use glam::DVec3;

/// Where the line `o + t d` is inside the quadric: the value along the line
/// is the polynomial `a t² + b t + c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inside {
    /// Nowhere.
    None,
    /// Everywhere (the line never crosses the surface).
    All,
    /// Between two crossings.
    Between(f64, f64),
    /// Before the first crossing and after the second (`a < 0`); with a
    /// linear polynomial (`a == 0`) only one side: `Before(t)` or `After(t)`.
    Outside(f64, f64),
    Before(f64),
    After(f64),
}

/// The polynomial along the ray. The sums are grouped as balanced trees
/// rather than left to right, so their additions do not wait on one
/// another in one long chain (the latency of this test was a measured
/// share of the showcase's time).
#[inline]
pub fn coefficients(q: &[f64; 10], o: DVec3, d: DVec3) -> (f64, f64, f64) {
    let [qa, qb, qc, qd, qe, qf, qg, qh, qi, _] = *q;
    let a = (qa * d.x * d.x + qb * d.y * d.y)
        + (qc * d.z * d.z + qd * d.x * d.y)
        + (qe * d.x * d.z + qf * d.y * d.z);
    let b = (2.0 * ((qa * o.x * d.x + qb * o.y * d.y) + qc * o.z * d.z) + qd * (o.x * d.y + o.y * d.x))
        + ((qe * (o.x * d.z + o.z * d.x) + qf * (o.y * d.z + o.z * d.y))
            + ((qg * d.x + qh * d.y) + qi * d.z));
    (a, b, value(q, o))
}

/// The left-hand side at a point (summed as a balanced tree, as above).
#[inline]
pub fn value(q: &[f64; 10], p: DVec3) -> f64 {
    let [qa, qb, qc, qd, qe, qf, qg, qh, qi, qj] = *q;
    ((qa * p.x * p.x + qb * p.y * p.y) + (qc * p.z * p.z + qd * p.x * p.y))
        + ((qe * p.x * p.z + qf * p.y * p.z) + ((qg * p.x + qh * p.y) + (qi * p.z + qj)))
}

/// The gradient (the outward normal, not normalised).
#[inline]
pub fn gradient(q: &[f64; 10], p: DVec3) -> DVec3 {
    let [qa, qb, qc, qd, qe, qf, qg, qh, qi, _] = *q;
    DVec3::new(
        2.0 * qa * p.x + qd * p.y + qe * p.z + qg,
        2.0 * qb * p.y + qd * p.x + qf * p.z + qh,
        2.0 * qc * p.z + qe * p.x + qf * p.y + qi,
    )
}

/// The box around the inside of a bounded quadric, as `(min, max)`: an
/// ellipsoid, i.e. a positive definite quadratic part and a non-empty
/// inside. `None` for every other quadric (cylinders, cones, paraboloids,
/// hyperboloids, the outside of an ellipsoid, an empty inside; a cylinder
/// still has an [`extent`]), which stays in the list of unbounded objects
/// tested by every ray. An ellipsoid left
/// there costs every ray a quadric test (the showcase's egg: 8% of its
/// instructions).
///
/// With `A` the symmetric matrix of the quadratic part and `g` the linear
/// part, the centre is `c = -A⁻¹ g / 2` and the inside is
/// `(x - c)ᵀ A (x - c) < k` with `k = -f(c)`; its half extent along axis `i`
/// is `sqrt(k (A⁻¹)ᵢᵢ)`. The box is widened by a millionth of its size, far
/// more than the rounding of these few operations.
pub fn bounds(q: &[f64; 10]) -> Option<(DVec3, DVec3)> {
    let [qa, qb, qc, qd, qe, qf, qg, qh, qi, _] = *q;
    let a = glam::DMat3::from_cols(
        DVec3::new(qa, 0.5 * qd, 0.5 * qe),
        DVec3::new(0.5 * qd, qb, 0.5 * qf),
        DVec3::new(0.5 * qe, 0.5 * qf, qc),
    );
    // Sylvester's criterion: every leading principal minor positive.
    let minor2 = qa * qb - 0.25 * qd * qd;
    let det = a.determinant();
    if !(qa > 0.0 && minor2 > 0.0 && det > 0.0) {
        return None;
    }
    let inv = a.inverse();
    let c = -0.5 * (inv * DVec3::new(qg, qh, qi));
    let k = -value(q, c);
    if k.is_nan() || k <= 0.0 {
        return None;
    }
    let half = DVec3::new(inv.x_axis.x, inv.y_axis.y, inv.z_axis.z) * k;
    if !half.is_finite() || half.min_element() <= 0.0 {
        return None;
    }
    let half = DVec3::new(half.x.sqrt(), half.y.sqrt(), half.z.sqrt());
    let pad = DVec3::splat(1e-6 * (half.max_element() + c.abs().max_element()));
    let (min, max) = (c - half - pad, c + half + pad);
    (min.is_finite() && max.is_finite()).then_some((min, max))
}

/// The box around the inside of a quadric that may be infinite along some
/// axes, as `(min, max)`: [`bounds`] for an ellipsoid; for an elliptic
/// cylinder (one variable absent from the polynomial: no square, cross or
/// linear term in it) the box of its cross-section, infinite along the
/// axis; everything (all infinite) otherwise. A ray that misses the finite
/// slabs of this box misses the quadric, so an unbounded object tests it
/// before the quadric (the showcase's column), and CSG intersections with
/// other extents can become bounded (a cylinder capped by two planes).
///
/// The cross-section's box is that of the ellipsoid `f(x) + x_j² = 0`: for
/// every other axis the largest extent of its inside lies at `x_j = 0`,
/// where it is the cylinder's.
pub fn extent(q: &[f64; 10]) -> (DVec3, DVec3) {
    let everything = (DVec3::NEG_INFINITY, DVec3::INFINITY);
    if let Some(b) = bounds(q) {
        return b;
    }
    // The terms of each variable: its square, its two cross terms, its
    // linear term (coefficient order A B C D E F G H I J of
    // A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J).
    const TERMS: [[usize; 4]; 3] = [[0, 3, 4, 6], [1, 3, 5, 7], [2, 4, 5, 8]];
    let Some(axis) = (0..3).find(|&j| TERMS[j].iter().all(|&k| q[k] == 0.0)) else {
        return everything;
    };
    let mut closed = *q;
    closed[axis] = 1.0;
    let Some((mut min, mut max)) = bounds(&closed) else {
        return everything;
    };
    min[axis] = f64::NEG_INFINITY;
    max[axis] = f64::INFINITY;
    (min, max)
}

/// Solves along the whole line. Roots come from
/// `q = -(b + sign(b) sqrt(b² - 4ac)) / 2`, `t = q / a` and `t = c / q`, so
/// neither loses digits to cancellation; `a == 0` (a ray parallel to a
/// cylinder's axis, a plane-like direction of a paraboloid) is the linear
/// case, solved as such.
pub fn line(q: &[f64; 10], o: DVec3, d: DVec3) -> Inside {
    let (a, b, c) = coefficients(q, o, d);
    if a == 0.0 {
        if b == 0.0 {
            return if c < 0.0 { Inside::All } else { Inside::None };
        }
        let t = -c / b;
        return if b > 0.0 { Inside::Before(t) } else { Inside::After(t) };
    }
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 {
        return if a < 0.0 { Inside::All } else { Inside::None };
    }
    let qq = -0.5 * (b + disc.sqrt().copysign(b));
    let (mut t0, mut t1) = if qq == 0.0 { (0.0, 0.0) } else { (qq / a, c / qq) };
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if a > 0.0 { Inside::Between(t0, t1) } else { Inside::Outside(t0, t1) }
}

/// The nearest crossing in `(t_min, t_max)`.
pub fn first(q: &[f64; 10], o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
    let (t0, t1) = match line(q, o, d) {
        Inside::None | Inside::All => return None,
        Inside::Between(t0, t1) | Inside::Outside(t0, t1) => (t0, t1),
        Inside::Before(t) | Inside::After(t) => (t, t),
    };
    super::first_within([t0, t1], |t| t, t_min, t_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    // x² + y² - 1: an infinite cylinder along z.
    const CYLINDER: [f64; 10] = [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

    #[test]
    fn only_ellipsoids_are_bounded_and_their_box_holds_the_inside() {
        // (x - 1)²/4 + y² + (z + 2)²/9 < 1, written out, with an xy term
        // that tilts it: every sampled inside point is in the box, and the
        // box is tight (inside points come within 6% of each face, two grid steps).
        let q = [0.25, 1.0, 1.0 / 9.0, 0.3, 0.0, 0.0, -0.5, 0.0, 4.0 / 9.0, 0.25 + 4.0 / 9.0 - 1.0];
        let (min, max) = bounds(&q).unwrap();
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let n = 60;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let f = |v: usize, a: f64, b: f64| a + (b - a) * v as f64 / n as f64;
                    let p = DVec3::new(f(i, -4.0, 6.0), f(j, -3.0, 3.0), f(k, -6.0, 2.0));
                    if value(&q, p) < 0.0 {
                        assert!(p.cmpge(min).all() && p.cmple(max).all(), "{p} outside {min} {max}");
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                }
            }
        }
        let size = max - min;
        assert!(((lo - min) / size).max_element() < 0.06 && ((max - hi) / size).max_element() < 0.06);
        // Cylinder, cone, the outside of a sphere, an empty inside: unbounded.
        assert_eq!(bounds(&CYLINDER), None);
        assert_eq!(bounds(&[1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), None);
        assert_eq!(bounds(&[-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), None);
        assert_eq!(bounds(&[1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), None);
    }

    #[test]
    fn extents_of_cylinders_are_infinite_along_their_axis_only() {
        // x² + y² < 1 (along z), moved to x = 3 and scaled in y by 2.
        let q = [1.0, 0.25, 0.0, 0.0, 0.0, 0.0, -6.0, 0.0, 0.0, 8.0];
        let (min, max) = extent(&q);
        for (got, want) in [(min.x, 2.0), (max.x, 4.0), (min.y, -2.0), (max.y, 2.0)] {
            assert!((got - want).abs() < 1e-5, "{got} against {want}");
        }
        assert_eq!((min.z, max.z), (f64::NEG_INFINITY, f64::INFINITY));
        // Every sampled inside point is in the box.
        for i in 0..=40 {
            for j in 0..=40 {
                let p = DVec3::new(1.5 + 3.0 * i as f64 / 40.0, -2.5 + 5.0 * j as f64 / 40.0, 1e9);
                if value(&q, p) < 0.0 {
                    assert!(p.cmpge(min).all() && p.cmple(max).all(), "{p}");
                }
            }
        }
        // An ellipsoid keeps its box.
        let sphere = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
        assert_eq!(Some(extent(&sphere)), bounds(&sphere));
        // Unbounded across the axis too: the cylinder's outside, a
        // hyperbolic cylinder, a paraboloid (linear in z), a cone, a tilted
        // cylinder (every variable present).
        let everything = (DVec3::NEG_INFINITY, DVec3::INFINITY);
        for q in [
            [-1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            [1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
            [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0],
            [1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 0.5, 0.5, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
        ] {
            assert_eq!(extent(&q), everything, "{q:?}");
        }
    }

    #[test]
    fn cylinder_across_and_along() {
        assert_eq!(line(&CYLINDER, DVec3::new(-3.0, 0.0, 0.0), DVec3::X), Inside::Between(2.0, 4.0));
        // Along the axis, inside: never crosses.
        assert_eq!(line(&CYLINDER, DVec3::ZERO, DVec3::Z), Inside::All);
        assert_eq!(line(&CYLINDER, DVec3::new(5.0, 0.0, 0.0), DVec3::Z), Inside::None);
        assert_eq!(first(&CYLINDER, DVec3::ZERO, DVec3::X, 0.0, f64::INFINITY), Some(1.0));
    }

    #[test]
    fn cone_and_hyperboloid_have_two_outside_parts() {
        // x² + y² - z² = 0 is a double cone; a ray along x at z = 1 crosses
        // at x = -1 and 1 and is inside (value < 0) between.
        let cone = [1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(line(&cone, DVec3::new(-2.0, 0.0, 1.0), DVec3::X), Inside::Between(1.0, 3.0));
        // Along z through x = 0.5: inside outside |z| <= 0.5 (a < 0).
        assert_eq!(line(&cone, DVec3::new(0.5, 0.0, -2.0), DVec3::Z), Inside::Outside(1.5, 2.5));
    }

    #[test]
    fn linear_case_of_a_paraboloid() {
        // z - x² - y²: negative below the bowl's surface. Along the axis the
        // value is just z, linear in t: inside before the one crossing.
        let bowl = [-1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert_eq!(line(&bowl, DVec3::new(0.0, 0.0, -1.0), DVec3::Z), Inside::Before(1.0));
        assert_eq!(line(&bowl, DVec3::new(0.0, 0.0, 1.0), -DVec3::Z), Inside::After(1.0));
    }

    #[test]
    fn far_root_keeps_its_digits() {
        // A sphere of radius 1 seen from 1e6: the near root must be exact
        // (it is c / q, not the cancelling (-b + sqrt(disc)) / 2a).
        let sphere = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
        let t = first(&sphere, DVec3::new(0.0, 0.0, -1e6), DVec3::Z, 0.0, f64::INFINITY).unwrap();
        assert_eq!(t, 1e6 - 1.0);
    }
}
