//! Contact laws: spring-damper normal force (damping from the restitution), regularised
//! Coulomb friction capped so that it can stop but never reverse a sliding contact within
//! one sub-step, and closest points on revolved profiles (spoon bowl, plates).

use dynamics::{Vector3, math};

/// Normal contact: `F = max(0, k δ + c δ̇)` with δ the penetration and δ̇ its rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalLaw {
    /// Stiffness [N/m].
    pub k: f64,
    /// Damping [N s/m].
    pub c: f64,
}

impl NormalLaw {
    /// Normal force magnitude [N] for penetration `depth_m` closing at `closing_m_s`.
    pub fn force(&self, depth_m: f64, closing_m_s: f64) -> f64 {
        (self.k * depth_m + self.c * closing_m_s).max(0.0)
    }
}

/// Speed below which friction is proportional to slip (regularisation) [m/s].
pub const FRICTION_EPS_M_S: f64 = 2e-3;

/// Friction force on body A for tangential slip velocity `v_t` (A relative to B), normal
/// force `normal_n` and coefficient `mu`; `cap_n` bounds it (reduced mass × |v_t| / h, the
/// force that stops the slip in one sub-step).
pub fn friction(mu: f64, normal_n: f64, v_t: &Vector3<f64>, cap_n: f64) -> Vector3<f64> {
    friction_with_hold(mu, normal_n, 0.0, v_t, cap_n)
}

/// Friction with an extra holding force `hold_n` while in contact (tines in the food).
pub fn friction_with_hold(
    mu: f64,
    normal_n: f64,
    hold_n: f64,
    v_t: &Vector3<f64>,
    cap_n: f64,
) -> Vector3<f64> {
    let speed = v_t.norm();
    if speed == 0.0 || normal_n <= 0.0 {
        return Vector3::zeros();
    }
    let reg = speed / (speed * speed + FRICTION_EPS_M_S * FRICTION_EPS_M_S).sqrt();
    let magnitude = ((mu * normal_n + hold_n) * reg).min(cap_n);
    -magnitude / speed * v_t
}

/// Deepest penetration from behind a surface still resolved as contact [m].
const MAX_BEHIND_M: f64 = 0.006;

/// A surface of revolution given by a polyline in (ρ, h): ρ the distance from the axis,
/// h the height along the axis. Segments go outwards; their left normal points to the
/// side where bodies are (inside the bowl, above the plate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    points: [(f64, f64); MAX_POINTS],
    len: usize,
    /// Per segment, fixed at construction: (start, direction, squared length, unit left
    /// normal) — what every contact test would otherwise recompute.
    segments: [Segment; MAX_POINTS - 1],
}

/// Most points of a [`Profile`].
const MAX_POINTS: usize = 7;

/// Chords approximating a dish bottom (see [`Profile::bowl`]).
const DISH_CHORDS: usize = 4;

/// One segment of a [`Profile`], with the quantities its contact test uses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Segment {
    a: (f64, f64),
    d: (f64, f64),
    l2: f64,
    /// Unit left normal (towards the body side).
    n: (f64, f64),
}

impl Segment {
    fn new(a: (f64, f64), b: (f64, f64)) -> Self {
        let (dx, dh) = (b.0 - a.0, b.1 - a.1);
        let left = (-dh, dx);
        let ln = (left.0 * left.0 + left.1 * left.1).sqrt();
        Self { a, d: (dx, dh), l2: dx * dx + dh * dh, n: (left.0 / ln, left.1 / ln) }
    }
}

/// Where a sphere touches a profile: penetration and normal in (ρ, h) components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileContact {
    /// Penetration [m].
    pub depth_m: f64,
    /// Normal's radial component (away from the axis positive).
    pub n_rho: f64,
    /// Normal's axial component.
    pub n_h: f64,
    /// Closest surface point (ρ, h).
    pub at: (f64, f64),
}

impl Profile {
    /// A profile through 2–7 points.
    pub fn new(points: &[(f64, f64)]) -> Self {
        assert!((2..=MAX_POINTS).contains(&points.len()), "a profile has 2 to 7 points");
        let mut p = [(0.0, 0.0); MAX_POINTS];
        p[..points.len()].copy_from_slice(points);
        let mut segments = [Segment::default(); MAX_POINTS - 1];
        for (seg, w) in segments.iter_mut().zip(points.windows(2)) {
            *seg = Segment::new(w[0], w[1]);
        }
        Self { points: p, len: points.len(), segments }
    }

    /// A bowl: its bottom out to `bottom_m`, then a lip sloping up at `slope_rad` to
    /// `lip_m`. The bottom is flat when `curvature_m` is 0, otherwise a spherical dish of
    /// that radius of curvature (lowest at the centre), drawn as 4 equal-width chords.
    pub fn bowl(bottom_m: f64, lip_m: f64, slope_rad: f64, curvature_m: f64) -> Self {
        if curvature_m <= 0.0 {
            let rise = (lip_m - bottom_m) * math::tan(slope_rad);
            return Self::new(&[(0.0, 0.0), (bottom_m, 0.0), (lip_m, rise)]);
        }
        let dish = |rho: f64| curvature_m - (curvature_m * curvature_m - rho * rho).sqrt();
        let mut points = [(0.0, 0.0); DISH_CHORDS + 2];
        for (k, p) in points.iter_mut().enumerate().take(DISH_CHORDS + 1) {
            let rho = bottom_m * k as f64 / DISH_CHORDS as f64;
            *p = (rho, dish(rho));
        }
        let bottom_h = dish(bottom_m);
        points[DISH_CHORDS + 1] = (lip_m, bottom_h + (lip_m - bottom_m) * math::tan(slope_rad));
        Self::new(&points)
    }

    /// A plate: flat to `radius_m`, a rim rising `rim_m` over `rim_width_m`, then its outer
    /// edge falling to the table `height_m` below the surface.
    pub fn plate(radius_m: f64, rim_width_m: f64, rim_m: f64, height_m: f64) -> Self {
        let edge = radius_m + rim_width_m;
        Self::new(&[(0.0, 0.0), (radius_m, 0.0), (edge, rim_m), (edge + 0.003, -height_m)])
    }

    /// The highest point (a plate's rim).
    pub fn peak(&self) -> (f64, f64) {
        let mut best = self.points[0];
        for p in &self.points[1..self.len] {
            if p.1 > best.1 {
                best = *p;
            }
        }
        best
    }

    /// Height of the last point (a bowl's lip height).
    pub fn last(&self) -> (f64, f64) {
        self.points[self.len - 1]
    }

    /// Contact of a sphere of `radius_m` centred at (ρ, h), if it penetrates from the
    /// body side.
    pub fn contact(&self, rho: f64, h: f64, radius_m: f64) -> Option<ProfileContact> {
        // (squared distance, closest point, segment's unit left normal)
        type Closest = (f64, (f64, f64), (f64, f64));
        let mut best: Option<Closest> = None;
        for seg in &self.segments[..self.len - 1] {
            let (a, (dx, dh)) = (seg.a, seg.d);
            let t = (((rho - a.0) * dx + (h - a.1) * dh) / seg.l2).clamp(0.0, 1.0);
            let q = (a.0 + t * dx, a.1 + t * dh);
            let d2 = (rho - q.0).powi(2) + (h - q.1).powi(2);
            if best.is_none_or(|(bd, _, _)| d2 < bd) {
                best = Some((d2, q, seg.n));
            }
        }
        let (d2, q, (lx, lh)) = best?;
        let (vx, vh) = (rho - q.0, h - q.1);
        let d = d2.sqrt();
        if vx * lx + vh * lh < 0.0 {
            // Behind the surface: a shallow penetration (a point body, or a fast one that got
            // through within a sub-step) is pushed back out along the surface normal; deeper
            // means the body is on the other side (under the spoon, below the plate).
            if d > MAX_BEHIND_M {
                return None;
            }
            return Some(ProfileContact { depth_m: radius_m + d, n_rho: lx, n_h: lh, at: q });
        }
        if d >= radius_m {
            return None;
        }
        let (n_rho, n_h) = if d > 1e-12 { (vx / d, vh / d) } else { (lx, lh) };
        Some(ProfileContact { depth_m: radius_m - d, n_rho, n_h, at: q })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_resting_in_a_bowl_touches_the_bottom_and_is_pushed_in_by_the_lip() {
        let bowl = Profile::bowl(0.016, 0.030, 0.52, 0.0);
        let c = bowl.contact(0.0, 0.009, 0.010).unwrap();
        assert!((c.depth_m - 0.001).abs() < 1e-12 && c.n_h == 1.0);
        let lip = bowl.contact(0.024, 0.008, 0.010).unwrap();
        assert!(lip.n_rho < 0.0 && lip.n_h > 0.0, "the lip pushes inwards and up");
        assert!(bowl.contact(0.0, -0.015, 0.010).is_none(), "under the spoon: no contact");
        let point = bowl.contact(0.0, -0.002, 0.0).unwrap();
        assert!((point.depth_m - 0.002).abs() < 1e-12 && point.n_h == 1.0, "a point is pushed out");
    }

    #[test]
    fn a_dish_bottom_pushes_a_resting_sphere_towards_its_centre_with_the_slope_of_the_dish() {
        // Dish of 70 mm radius of curvature: at ρ the surface slopes by asin(ρ / R).
        let bowl = Profile::bowl(0.016, 0.030, 0.23, 0.070);
        let r = 0.010;
        let rho = 0.010;
        let h_surface = 0.070 - (0.070f64.powi(2) - rho * rho).sqrt();
        let c = bowl.contact(rho, h_surface + r * 0.999, r).unwrap();
        assert!(c.n_rho < 0.0, "the dish pushes inwards");
        let slope = math::atan2(-c.n_rho, c.n_h);
        let expected = math::atan2(rho, (0.070f64.powi(2) - rho * rho).sqrt()); // asin(ρ / R)
        assert!((slope - expected).abs() < 0.03, "normal tilted {slope} rad, dish {expected} rad");
        let centre = bowl.contact(0.0, r * 0.999, r).unwrap();
        assert!(centre.n_h > 0.9995, "level at the centre: n_h {}", centre.n_h);
        let (lip_rho, lip_h) = bowl.last();
        let bottom_h = 0.070 - (0.070f64.powi(2) - 0.016f64.powi(2)).sqrt();
        assert!(lip_rho == 0.030 && (lip_h - bottom_h - 0.014 * math::tan(0.23)).abs() < 1e-12);
    }

    #[test]
    fn friction_opposes_slip_and_never_exceeds_its_cap() {
        let f = friction(0.5, 2.0, &Vector3::new(0.1, 0.0, 0.0), 10.0);
        assert!((f.x + 1.0).abs() < 1e-3 && f.y == 0.0);
        let capped = friction(0.5, 2.0, &Vector3::new(0.1, 0.0, 0.0), 0.2);
        assert!((capped.norm() - 0.2).abs() < 1e-12);
    }
}
