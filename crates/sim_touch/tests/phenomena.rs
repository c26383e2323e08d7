//! Phenomena of DESIGN §4 produced by physics, each with the world and controller:
//! a fork moving the food relative to a spoon that does not follow shears it off; a
//! push-back against a stiff position-controlled slave crushes a fragile food while a
//! force-controlled slave yields and keeps it.

use bilateral::Mode;
use sim_touch::observe::min_jerk;

mod world_harness;
use world_harness::{rig, yielding};

#[test]
fn a_fork_leading_a_spoon_that_stays_shears_the_food_off() {
    // The partner leads a transport (0.35 rad in 0.8 s) while pressing on the food.
    let mut stiff = rig("salad1", Mode::Hold);
    let mut left_spoon = false;
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let target = stiff.fork_on_food(-0.35 * min_jerk(t / 0.8), 0.002);
        let r = stiff.step(target);
        let (bowl, _) = stiff.world.spoon();
        left_spoon |= r.contacts.food_spoon_n == 0.0 && stiff.world.food.p.y < bowl.y - 0.01;
    }
    assert!(left_spoon, "the food must be dragged off a spoon that stays, and fall");
}

#[test]
fn a_food_on_a_following_spoon_stays_on_it() {
    // Same fork motion, but the slave yields to the force it feels (4ch law, τcmd = 0).
    let mut follow = rig("salad1", yielding());
    let (mut on_table, mut moved) = (false, 0.0f64);
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let target = follow.fork_on_food(-0.12 * min_jerk(t / 1.0), 0.002);
        let r = follow.step(target);
        on_table |= r.contacts.food_table_n > 0.0;
        moved = moved.max(follow.world.slave.theta[0].abs());
    }
    assert!(!on_table, "the food fell");
    assert!(moved > 0.05, "the yielding slave was led along ({moved} rad)");
}

/// A push-back: the fork, pressing on the sponge cake, pushes against the transport
/// direction and back. Returns (peak food force, crushed).
fn push_back(mode: Mode) -> (f64, bool) {
    let mut r = rig("spongecake", mode);
    let mut peak = 0.0f64;
    for k in 0..1200 {
        let t = k as f64 * 1e-3;
        let s = ((t - 0.2) / 0.5).clamp(0.0, 1.0);
        let bump = 0.12 * dynamics::math::sin(std::f64::consts::PI * s).powi(2);
        // Back by 0.12 rad and down into the food by 30 mm (a forceful push-back), as the partner model does.
        let rep = r.step(r.fork_at(bump, 0.003 + 0.030 * bump / 0.12));
        peak = peak.max(rep.contacts.food_total_n);
    }
    (peak, r.world.crushed_at_s.is_some())
}

#[test]
fn fighting_a_push_back_crushes_a_fragile_food_and_yielding_keeps_it() {
    let (stiff_peak, stiff_crushed) = push_back(Mode::Hold);
    let (soft_peak, soft_crushed) = push_back(yielding());
    eprintln!("push-back: stiff {stiff_peak:.2} N, yielding {soft_peak:.2} N");
    assert!(stiff_crushed, "a stiff slave squeezes the cake past 2.5 N (peak {stiff_peak} N)");
    assert!(!soft_crushed, "a yielding slave keeps it whole (peak {soft_peak} N)");
    assert!(soft_peak < stiff_peak);
}
