//! The documented range of every number in a scenario file (`docs/ranges.md` is rendered
//! from this table). [`Scenario::validate`](crate::Scenario::validate) checks every number of
//! the parsed scenario against it; a number without a row is refused.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::ranges::{Range, Row};

const fn r(key: &'static str, range: Range, note: &'static str) -> Row {
    Row { key, range, note }
}

/// Every numeric key of a scenario file and its range.
pub const SCENARIO_RANGES: &[Row] = &[
    r("duration_s", Range::above(0.0, 600.0), "trial length"),
    r("food.mass_kg", Range::above(0.0, 10.0), ""),
    r("food.radius_m", Range::above(0.0, 0.2), ""),
    r("food.stiffness_n_m", Range::above(0.0, 1e6), ""),
    r("food.restitution", Range::closed(0.0, 1.0), ""),
    r("food.friction", Range::closed(0.0, 10.0), ""),
    r("food.fork_friction", Range::closed(0.0, 10.0), ""),
    r("food.pierce_hold_n", Range::closed(0.0, 100.0), "0: the tines do not hold it"),
    r("food.crush_force_n", Range::above(0.0, 1e4).or_inf(), "inf: not fragile"),
    r("world.table_y_m", Range::closed(-1.0, 1.0), ""),
    r("world.plate_height_m", Range::above(0.0, 0.2), ""),
    r("world.plate_raise_m", Range::closed(0.0, 0.2), ""),
    r("world.plate_radius_m", Range::above(0.0, 0.5), ""),
    r("world.plate_rim_height_m", Range::above(0.0, 0.1), ""),
    r("world.plate_rim_width_m", Range::above(0.0, 0.1), ""),
    r("world.plate_distance_m", Range::above(0.0, 1.0), ""),
    r("world.plate_a_theta1_rad", Range::closed(-PI, PI), ""),
    r("world.plate_b_theta1_rad", Range::closed(-PI, PI), ""),
    r("world.spoon_length_m", Range::above(0.0, 0.5), ""),
    r("world.spoon_extension_m", Range::closed(0.0, 0.2), ""),
    r("world.spoon_flat_radius_m", Range::above(0.0, 0.1), "below `spoon_lip_radius_m`"),
    r("world.spoon_lip_radius_m", Range::above(0.0, 0.1), ""),
    r(
        "world.spoon_bottom_curvature_m",
        Range::closed(0.0, 10.0),
        "0 (flat) or at least `spoon_flat_radius_m`",
    ),
    r("world.spoon_lip_slope_rad", Range::above(0.0, FRAC_PI_2), ""),
    r("world.food_edge_offset_m", Range::closed(-0.5, 0.5), ""),
    r("world.food_jitter_m", Range::closed(0.0, 0.1), ""),
    r("partner.stiffness_n_m", Range::above(0.0, 1e5), ""),
    r("partner.damping_n_s_m", Range::above(0.0, 1e4), ""),
    r("partner.mass_kg", Range::above(0.0, 10.0), ""),
    r("partner.delay_s", Range::closed(0.0, 1.0), "sizes a 1 ms history buffer"),
    r("partner.press_force_n", Range::above(0.0, 100.0), ""),
    r("partner.transport_s", Range::above(0.0, 60.0), ""),
    r("partner.speed_scale", Range::above(0.0, 100.0), ""),
    r("partner.speed_jitter", Range::below(0.0, 0.9), "relative, uniform ±"),
    r("partner.hesitation_s", Range::closed(0.0, 60.0), ""),
    r("partner.pushbacks", Range::closed(0.0, 16.0), "count; sizes the push-back list"),
    r("partner.pushback_rad", Range::closed(0.0, PI), ""),
    r("partner.pushback_s", Range::above(0.0, 10.0), ""),
    r("partner.pushback_press_m", Range::closed(0.0, 0.2), ""),
    r("operator.visual_delay_s", Range::closed(0.0, 1.0), "sizes a 1 ms history buffer"),
    r("operator.haptic_delay_s", Range::closed(0.0, 1.0), "sizes a 1 ms history buffer"),
    r("operator.stiffness_n_m_rad", Range::closed(0.0, 1000.0), "each joint"),
    r("operator.damping_n_m_s_rad", Range::closed(0.0, 100.0), "each joint"),
    r("operator.yield_rad_s_per_n_m", Range::closed(0.0, 1e4), ""),
    r("operator.timing_jitter_s", Range::closed(0.0, 60.0), ""),
    r("plant.coulomb_n_m", Range::closed(0.0, 10.0), "each joint"),
    r("plant.inertia_scale", Range::above(0.0, 100.0), ""),
    r("plant.gravity_scale", Range::closed(0.0, 100.0), ""),
    r("plant.viscous_scale", Range::closed(0.0, 100.0), ""),
    r("plant.encoder_counts_per_rev", Range::closed(0.0, 16_777_216.0), "0: ideal encoder"),
    r("plant.tau_max_n_m", Range::above(0.0, 1000.0).or_inf(), "inf: no saturation"),
    r("plant.end_stop_stiffness_n_m_rad", Range::closed(0.0, 1e5), ""),
    r("plant.end_stop_damping_n_m_s", Range::closed(0.0, 1e3), ""),
    r("plant.substeps", Range::closed(1.0, 100.0), "count; integration sub-steps"),
];
