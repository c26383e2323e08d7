//! The documented range of every number in a `bilated` config (`docs/ranges.md` is
//! rendered from this table). [`DaemonConfig::validate`](crate::config::DaemonConfig::validate)
//! checks every number of the parsed config against it (`sim_touch::ranges`); a number
//! without a row is refused. Rules between keys stay in `validate`.

use std::f64::consts::PI;

use sim_touch::ranges::{Range, Row};

const fn r(key: &'static str, range: Range, note: &'static str) -> Row {
    Row { key, range, note }
}

/// Longest `bilated run --duration` [s] (about 115 days; without the flag it runs until
/// stopped).
pub const MAX_RUN_DURATION_S: f64 = 1e7;

/// Every numeric key of a daemon config and its range.
pub const CONFIG_RANGES: &[Row] = &[
    r("loop.period_s", Range::above(0.0, 0.1), "= `controller.observer.period_s`"),
    r("loop.stats_window_s", Range::above(0.0, 3600.0), "at least `loop.period_s`"),
    r("ipc.policy_period_s", Range::above(0.0, 1.0), "an integer multiple of `loop.period_s`"),
    r("ipc.command_buffer", Range::closed(1.0, 64.0), "count; sizes a buffer"),
    r("ipc.max_clients", Range::closed(1.0, 64.0), "count; sizes the services"),
    r("ipc.io_poll_us", Range::closed(10.0, 10_000.0), ""),
    r("watchdog.hold_after_s", Range::above(0.0, 60.0), "default: 3 policy periods"),
    r("watchdog.safe_stop_after_s", Range::above(0.0, 3600.0), "at least `hold_after_s`"),
    r("watchdog.seq_window", Range::closed(1.0, 64.0), "count; sizes a buffer"),
    r("rt.priority", Range::closed(1.0, 99.0), "SCHED_FIFO priority"),
    r("rt.cpu_affinity", Range::closed(0.0, 1023.0), "each CPU, below CPU_SETSIZE"),
    r("recording.world_every_n", Range::closed(0.0, 1e6), "0: never"),
    r("recording.recorder.chunk_size_bytes", Range::closed(1.0, 67_108_864.0), "held in memory"),
    r("recording.recorder.zstd_level", Range::closed(0.0, 22.0), "0: zstd's default"),
    r("recording.recorder.rotate_max_bytes", Range::closed(1.0, 1_125_899_906_842_624.0), ""),
    r("recording.recorder.rotate_max_duration_s", Range::above(0.0, 1e7), ""),
    r("recording.recorder.queue_capacity", Range::closed(2.0, 1_048_576.0), "records; allocated"),
    r("recording.recorder.idle_sleep_us", Range::closed(0.0, 1e6), ""),
    r(
        "recording.recorder.spare_world_buffers",
        Range::closed(0.0, 1_048_576.0),
        "at most `queue_capacity`",
    ),
    r("controller.safe_stop_damping_n_m_s", Range::closed(0.0, 10.0), ""),
    r("controller.gains.kp_1_s2", Range::closed(0.0, 1e6), ""),
    r("controller.gains.kd_1_s", Range::closed(0.0, 1e4), ""),
    r("controller.gains.kf", Range::closed(0.0, 100.0), ""),
    r("controller.observer.period_s", Range::above(0.0, 0.1), "= `loop.period_s`"),
    r("controller.observer.g_vel_rad_s", Range::above(0.0, 1e5), "below the observer's limit"),
    r("controller.observer.g_dob_rad_s", Range::above(0.0, 1e5), "below the observer's limit"),
    r("controller.observer.g_rfob_rad_s", Range::above(0.0, 1e5), "below the observer's limit"),
    r("controller.safety.tau_max_n_m", Range::above(0.0, 100.0), ""),
    r("controller.safety.command_theta_margin_rad", Range::above(0.0, PI), ""),
    r("controller.safety.command_max_velocity_rad_s", Range::above(0.0, 1000.0), ""),
    r("controller.safety.command_max_torque_n_m", Range::above(0.0, 100.0), ""),
    r("controller.safety.joint_limits.theta1_rad", Range::closed(-PI, PI), "[low, high]"),
    r("controller.safety.joint_limits.theta2_rad", Range::closed(-PI, PI), "[low, high]"),
    r("controller.safety.joint_limits.theta32_rad", Range::closed(-PI, PI), "[low, high]"),
    r("controller.master.inertia_kg_m2", Range::above(0.0, 1.0), "each joint"),
    r("controller.master.gravity_n_m", Range::closed(-10.0, 10.0), "each coefficient"),
    r("controller.master.viscous_n_m_s", Range::closed(0.0, 10.0), ""),
    r("controller.slave.inertia_kg_m2", Range::above(0.0, 1.0), "each joint"),
    r("controller.slave.gravity_n_m", Range::closed(-10.0, 10.0), "each coefficient"),
    r("controller.slave.viscous_n_m_s", Range::closed(0.0, 10.0), ""),
    r("backend.sim.master_theta0_rad", Range::closed(-PI, PI), "inside the joint limits"),
    r("backend.sim.slave_theta0_rad", Range::closed(-PI, PI), "inside the joint limits"),
    r("backend.sim.plant.coulomb_n_m", Range::closed(0.0, 10.0), "each joint"),
    r("backend.sim.plant.inertia_scale", Range::above(0.0, 100.0), ""),
    r("backend.sim.plant.gravity_scale", Range::closed(0.0, 100.0), ""),
    r("backend.sim.plant.viscous_scale", Range::closed(0.0, 100.0), ""),
    r("backend.sim.plant.encoder_counts_per_rev", Range::closed(0.0, 16_777_216.0), "0: ideal"),
    r("backend.sim.plant.tau_max_n_m", Range::above(0.0, 1000.0).or_inf(), "inf: none"),
    r("backend.sim.plant.end_stop_stiffness_n_m_rad", Range::closed(0.0, 1e5), ""),
    r("backend.sim.plant.end_stop_damping_n_m_s", Range::closed(0.0, 1e3), ""),
    r("backend.sim.plant.substeps", Range::closed(1.0, 1000.0), "count; integration sub-steps"),
    r("backend.sim.operator.stiffness_n_m_rad", Range::closed(0.0, 1000.0), "each joint"),
    r("backend.sim.operator.damping_n_m_s", Range::closed(0.0, 100.0), "each joint"),
    r("backend.sim.operator.amplitude_rad", Range::closed(0.0, PI), "each joint"),
    r("backend.sim.operator.path_period_s", Range::above(0.0, 3600.0), ""),
    r("backend.sim_touch.seed", Range::closed(0.0, i64::MAX as f64), "any TOML integer ≥ 0"),
];
