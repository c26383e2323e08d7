//! The world's contact forces of one sub-step: spoon against food, plates and table, food
//! against plates and fork (the per-surface tests are the free functions at the end).

use super::*;

impl World {
    /// All contact forces of one sub-step: (slave load torque, force on food, on fork).
    pub(super) fn contact_forces(
        &self,
        f: &SpoonFrame,
        h: f64,
        contacts: &mut Contacts,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let s = &self.slave;
        let c = f.c0 + f.jc * (s.theta - f.theta0);
        let vc = f.jc * s.dtheta;
        let omega = s.dtheta[0] * f.w1 + s.dtheta[2] * f.w3;
        let spoon_v = |q: &Vector3<f64>| vc + omega.cross(&(q - c));
        let fp = &self.food_params;
        let r = fp.radius_m;
        let m = fp.mass_kg;
        let mu_s = fp.surface_friction();
        let mut load = SpoonLoad::default();
        let mut on_food = Vector3::zeros();
        let mut on_fork = Vector3::zeros();
        let mut food_total: f64 = 0.0;

        // Food in the spoon bowl.
        if let Some((n, depth, q)) = bowl_contact(&self.geo.bowl, f, &c, &self.food.p, r) {
            let rel = self.food.v - spoon_v(&q);
            let fnorm = self.food_law.force(depth, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let force = fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
            on_food += force;
            load.add(&(q - c), -force);
            contacts.food_spoon_n = contacts.food_spoon_n.max(fnorm);
            food_total += fnorm;
        }
        // Food on the fork (sphere–sphere).
        let d = self.food.p - self.fork.p;
        let dist = d.norm();
        if dist < r + FORK_RADIUS_M && dist > 1e-9 {
            let n = d / dist;
            let rel = self.food.v - self.fork.v;
            let fnorm = self.food_law.force(r + FORK_RADIUS_M - dist, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let mu = reduced(m, self.fork_mass_kg);
            let cap = mu * vt.norm() / h;
            let force =
                fnorm * n + friction_with_hold(fp.fork_friction, fnorm, fp.pierce_hold_n, &vt, cap);
            on_food += force;
            on_fork -= force;
            contacts.food_fork_n = contacts.food_fork_n.max(fnorm);
            food_total += fnorm;
        }
        // Food on the plates and the table.
        for (plate, slot) in [
            (&self.geo.plate_a, &mut contacts.food_plate_a_n),
            (&self.geo.plate_b, &mut contacts.food_plate_b_n),
        ] {
            if let Some((n, depth)) = plate_contact(plate, &self.food.p, r) {
                let fnorm = self.food_law.force(depth, -self.food.v.dot(&n));
                let vt = self.food.v - self.food.v.dot(&n) * n;
                on_food += fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
                *slot = slot.max(fnorm);
                food_total += fnorm;
            }
        }
        let depth = r - (self.food.p.y - self.geo.table_y_m);
        if depth > 0.0 {
            let n = Vector3::y();
            let fnorm = self.food_law.force(depth, -self.food.v.y);
            let vt = Vector3::new(self.food.v.x, 0.0, self.food.v.z);
            on_food += fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
            contacts.food_table_n = contacts.food_table_n.max(fnorm);
            food_total += fnorm;
        }
        contacts.food_total_n = contacts.food_total_n.max(food_total);

        // The fork on the spoon, the plates and the table (hard contacts).
        let hard = NormalLaw { k: HARD_K_N_M, c: HARD_C_N_S_M };
        let fm = self.fork_mass_kg;
        if let Some((n, depth, q)) =
            bowl_contact(&self.geo.bowl, f, &c, &self.fork.p, FORK_RADIUS_M)
        {
            let rel = self.fork.v - spoon_v(&q);
            let fnorm = hard.force(depth, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let force = fnorm * n + friction(HARD_MU, fnorm, &vt, fm * vt.norm() / h);
            on_fork += force;
            load.add(&(q - c), -force);
            contacts.fork_spoon_n = contacts.fork_spoon_n.max(fnorm);
        }
        let fork_fixed = self.fixed_contacts(&self.fork.p, || self.fork.v, FORK_RADIUS_M, fm, h);
        on_fork += fork_fixed.0;
        contacts.fork_plate_n = contacts.fork_plate_n.max(fork_fixed.1);

        // The spoon's underside (centre and four lip points) on the plates and the table.
        let lip = self.geo.bowl_lip_m;
        let (_, lip_h) = self.geo.bowl.last();
        let under = -SPOON_THICKNESS_M * f.up;
        let points = [
            under,
            lip * f.out + lip_h * f.up + under,
            -lip * f.out + lip_h * f.up + under,
            lip * f.lateral + lip_h * f.up + under,
            -lip * f.lateral + lip_h * f.up + under,
        ];
        let spoon_mass = f.spoon_mass_kg;
        let near_plates = c.y - self.geo.highest_surface_y() < 0.03;
        for rel in points.into_iter().filter(|_| near_plates) {
            let q = c + rel;
            let (force, fnorm) = self.fixed_contacts(&q, || spoon_v(&q), 0.0, spoon_mass, h);
            if fnorm > 0.0 {
                load.add(&rel, force);
                contacts.spoon_plate_n = contacts.spoon_plate_n.max(fnorm);
            }
        }

        // Spoon load → joint load torque: τext = −(J_cᵀ F + [ŵ1·M, 0, ŵ3·M]).
        let tau = -(f.jc.transpose() * load.force
            + Vector3::new(f.w1.dot(&load.moment), 0.0, f.w3.dot(&load.moment)));
        (tau, on_food, on_fork)
    }

    /// A rigid point/sphere against the plates and table: (force, largest normal force).
    /// `velocity` is asked for only when something touches.
    pub(super) fn fixed_contacts(
        &self,
        p: &Vector3<f64>,
        velocity: impl Fn() -> Vector3<f64>,
        radius_m: f64,
        mass_kg: f64,
        h: f64,
    ) -> (Vector3<f64>, f64) {
        let hard = NormalLaw { k: HARD_K_N_M, c: HARD_C_N_S_M };
        let mut total = Vector3::zeros();
        let mut largest: f64 = 0.0;
        let mut add = |n: Vector3<f64>, depth: f64| {
            let v = &velocity();
            let fnorm = hard.force(depth, -v.dot(&n));
            let vt = v - v.dot(&n) * n;
            total += fnorm * n + friction(HARD_MU, fnorm, &vt, mass_kg * vt.norm() / h);
            largest = largest.max(fnorm);
        };
        for plate in [&self.geo.plate_a, &self.geo.plate_b] {
            if let Some((n, depth)) = plate_contact(plate, p, radius_m) {
                add(n, depth);
            }
        }
        let depth = radius_m - (p.y - self.geo.table_y_m);
        if depth > 0.0 {
            add(Vector3::y(), depth);
        }
        (total, largest)
    }
}

fn reduced(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

/// Sphere (centre `p`, radius `r`) against the spoon bowl: (normal on the body, depth,
/// contact point).
fn bowl_contact(
    bowl: &Profile,
    f: &SpoonFrame,
    c: &Vector3<f64>,
    p: &Vector3<f64>,
    r: f64,
) -> Option<(Vector3<f64>, f64, Vector3<f64>)> {
    let d = p - c;
    let h = d.dot(&f.up);
    if h > bowl.last().1 + r + 1e-3 || h < -0.01 {
        return None;
    }
    let radial = d - h * f.up;
    let rho = radial.norm();
    if rho > 0.06 {
        return None;
    }
    let e_rho = if rho > 1e-12 { radial / rho } else { f.out };
    let hit = bowl.contact(rho, h, r)?;
    let n = hit.n_rho * e_rho + hit.n_h * f.up;
    let q = c + hit.at.0 * e_rho + hit.at.1 * f.up;
    Some((n, hit.depth_m, q))
}

/// Sphere against a plate: (normal, depth).
fn plate_contact(plate: &Plate, p: &Vector3<f64>, r: f64) -> Option<(Vector3<f64>, f64)> {
    // Cheap rejection first: well above the rim, or beyond the plate's edge.
    let d = p - plate.center;
    if d.y > plate.rim_m + r + 1e-3 {
        return None;
    }
    let reach = plate.radius_m + 0.02 + r;
    if d.x * d.x + d.z * d.z > reach * reach {
        return None;
    }
    let (rho, h, e_rho) = plate.local(p);
    let hit = plate.profile.contact(rho, h, r)?;
    Some((hit.n_rho * e_rho + hit.n_h * Vector3::y(), hit.depth_m))
}
