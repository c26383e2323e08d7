//! Scenario files (TOML): the food, the world's geometry and perturbations, the partner's
//! and operator's variation, plant non-idealities, and the trial length. Unknown keys are
//! rejected; every error names the file and the key.

use std::path::Path;

use dynamics::PlantOptions;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::food::FoodParams;
use crate::ranges::check_serialized;
pub use crate::scenario_ranges::SCENARIO_RANGES;
use regular_file::{OpenRegularError, open_regular};

/// One trial's world and humans.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Scenario name (reports, file metadata).
    pub name: String,
    /// Trial length [s] (the paper: 7 s).
    #[serde(default = "default_duration_s")]
    pub duration_s: f64,
    /// The food: a catalogue name plus optional overrides.
    pub food: FoodSpec,
    /// Plates, spoon, table.
    #[serde(default)]
    pub world: WorldSpec,
    /// The human partner with the fork.
    #[serde(default)]
    pub partner: PartnerSpec,
    /// The human operator on the master (demonstrations only).
    #[serde(default)]
    pub operator: OperatorSpec,
    /// Plant non-idealities (default: the realistic set — Coulomb friction, parameter
    /// error, encoder quantisation, saturation, end stops).
    #[serde(default = "PlantOptions::realistic")]
    pub plant: PlantOptions,
}

fn default_duration_s() -> f64 {
    7.0
}

/// A food by catalogue name; any other field overrides the catalogue value (a new food may
/// be defined by giving a new name and every field).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoodSpec {
    /// Catalogue name, or a new name when every field below is given.
    pub name: String,
    /// Mass [kg].
    pub mass_kg: Option<f64>,
    /// Radius [m].
    pub radius_m: Option<f64>,
    /// Contact stiffness [N/m].
    pub stiffness_n_m: Option<f64>,
    /// Restitution [-].
    pub restitution: Option<f64>,
    /// Surface friction [-].
    pub friction: Option<f64>,
    /// Fork friction [-].
    pub fork_friction: Option<f64>,
    /// Lateral hold of the fork tines [N].
    pub pierce_hold_n: Option<f64>,
    /// Crush force [N].
    pub crush_force_n: Option<f64>,
    /// Rolls (ball).
    pub rolls: Option<bool>,
}

/// Geometry of the table, plates and spoon, and the paper's perturbations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSpec {
    /// Table top height in the slave base frame (y up) [m].
    pub table_y_m: f64,
    /// Height of a plate's top surface above the table [m].
    pub plate_height_m: f64,
    /// Extra height of both plates (paper condition: +0.02) [m].
    pub plate_raise_m: f64,
    /// Flat radius of a plate [m].
    pub plate_radius_m: f64,
    /// Rim height above the plate surface [m].
    pub plate_rim_height_m: f64,
    /// Rim width (the sloped ring) [m].
    pub plate_rim_width_m: f64,
    /// Horizontal distance of the plate centres from the slave's θ1 axis [m].
    pub plate_distance_m: f64,
    /// Angle of plate A (pick-up) about the θ1 axis [rad] (positive side).
    pub plate_a_theta1_rad: f64,
    /// Angle of plate B (destination) about the θ1 axis [rad] (negative = transport).
    pub plate_b_theta1_rad: f64,
    /// Spoon handle length beyond the lower arm [m].
    pub spoon_length_m: f64,
    /// Extra spoon length (paper condition: +0.02); the base is moved back so the tip
    /// meets the plates as before [m].
    pub spoon_extension_m: f64,
    /// Radius of the spoon bowl's bottom, inside its sloping lip [m] (the key's name is from
    /// when the bottom was flat).
    pub spoon_flat_radius_m: f64,
    /// Radius of curvature of the bowl's bottom, a spherical dish lowest at the centre [m];
    /// 0 makes it flat. A real spoon's bowl is concave throughout (docs/sim.md).
    pub spoon_bottom_curvature_m: f64,
    /// Lip (outer) radius of the spoon bowl [m].
    pub spoon_lip_radius_m: f64,
    /// Lip slope [rad].
    pub spoon_lip_slope_rad: f64,
    /// Offset of the food's near edge (the robot's side) from plate A's centre, outwards
    /// (away from the robot) [m]: a person sets food out at the same gap in front of the
    /// spoon whatever its size (docs/sim.md, "Frame and geometry").
    pub food_edge_offset_m: f64,
    /// Seeded jitter of the food start position, each horizontal axis [m].
    pub food_jitter_m: f64,
}

impl Default for WorldSpec {
    fn default() -> Self {
        Self {
            table_y_m: -0.175,
            plate_height_m: 0.012,
            plate_raise_m: 0.0,
            plate_radius_m: 0.07,
            plate_rim_height_m: 0.010,
            plate_rim_width_m: 0.012,
            plate_distance_m: 0.215,
            plate_a_theta1_rad: 0.35,
            plate_b_theta1_rad: -0.35,
            spoon_length_m: 0.05,
            spoon_extension_m: 0.0,
            spoon_flat_radius_m: 0.016,
            spoon_lip_radius_m: 0.030,
            spoon_bottom_curvature_m: 0.0,
            spoon_lip_slope_rad: 0.35,
            food_edge_offset_m: 0.006,
            food_jitter_m: 0.004,
        }
    }
}

/// The partner: a hand impedance on the fork following its own plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PartnerSpec {
    /// Hand stiffness [N/m] (DESIGN: 200–800).
    pub stiffness_n_m: f64,
    /// Hand damping [N s/m] (DESIGN: 5–20).
    pub damping_n_s_m: f64,
    /// Effective mass of hand + fork [kg].
    pub mass_kg: f64,
    /// Visual reaction delay [s].
    pub delay_s: f64,
    /// Downward force the partner keeps on the food while holding it [N].
    pub press_force_n: f64,
    /// Nominal transport duration [s]; scaled by 1/`speed_scale`.
    pub transport_s: f64,
    /// Transport speed factor (>1 faster than in training).
    pub speed_scale: f64,
    /// Seeded relative variation of the transport duration (uniform ±).
    pub speed_jitter: f64,
    /// Seeded variation of phase timing (hesitation) [s], uniform 0..this.
    pub hesitation_s: f64,
    /// Number of push-backs against the transport direction during transport.
    pub pushbacks: u32,
    /// Size of a push-back [rad about the θ1 axis].
    pub pushback_rad: f64,
    /// Duration of a push-back [s].
    pub pushback_s: f64,
    /// How far the hand also presses down into the food during a push-back [m].
    pub pushback_press_m: f64,
}

impl Default for PartnerSpec {
    fn default() -> Self {
        Self {
            stiffness_n_m: 400.0,
            damping_n_s_m: 12.0,
            mass_kg: 0.12,
            delay_s: 0.15,
            press_force_n: 0.3,
            transport_s: 1.6,
            speed_scale: 1.0,
            speed_jitter: 0.15,
            hesitation_s: 0.2,
            pushbacks: 0,
            pushback_rad: 0.12,
            pushback_s: 0.35,
            pushback_press_m: 0.03,
        }
    }
}

/// The operator: a hand impedance on the master handle following a task plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorSpec {
    /// Visual reaction delay [s].
    pub visual_delay_s: f64,
    /// Haptic reaction delay (phase switches on felt contact) [s].
    pub haptic_delay_s: f64,
    /// Hand joint stiffness on the master [N m/rad] per joint.
    pub stiffness_n_m_rad: [f64; 3],
    /// Hand joint damping [N m s/rad] per joint.
    pub damping_n_m_s_rad: [f64; 3],
    /// Admittance: how fast the operator moves along a felt lateral torque [rad/s per N m].
    pub yield_rad_s_per_n_m: f64,
    /// Seeded variation of the operator's timing [s].
    pub timing_jitter_s: f64,
}

impl Default for OperatorSpec {
    fn default() -> Self {
        Self {
            visual_delay_s: 0.12,
            haptic_delay_s: 0.08,
            stiffness_n_m_rad: [1.0, 1.5, 1.5],
            damping_n_m_s_rad: [0.08, 0.1, 0.1],
            yield_rad_s_per_n_m: 8.0,
            timing_jitter_s: 0.1,
        }
    }
}

/// Why a scenario was refused. Every message names the file and the key.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: cannot read scenario: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_SCENARIO_BYTES`] (or endless, like `/dev/zero`).
    #[error("{path}: not a scenario file: larger than {max_bytes} bytes")]
    TooLarge {
        /// File.
        path: String,
        /// The limit [bytes].
        max_bytes: u64,
    },
    /// The path is a FIFO, socket, device or directory (refused before opening it).
    #[error("{path}: not a scenario file: {what}")]
    NotRegular {
        /// File.
        path: String,
        /// What it is instead ("a FIFO", …).
        what: &'static str,
    },
    /// Not valid TOML, an unknown key, or a wrong type.
    #[error("{path}: {message}")]
    Parse {
        /// File.
        path: String,
        /// One-line parser message (names the key and line).
        message: String,
    },
    /// A value is out of its range.
    #[error("{path}: {key} {reason}")]
    Invalid {
        /// File.
        path: String,
        /// Dotted key.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// Largest scenario file read [bytes]: scenarios are a few kB; a larger file, or an endless
/// one such as `/dev/zero`, is refused instead of read into memory without end.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

impl Scenario {
    /// Reads and validates a scenario file (a regular file of at most
    /// [`MAX_SCENARIO_BYTES`]; a FIFO, socket, device or directory is refused without
    /// blocking).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        use std::io::Read;
        let shown = path.display().to_string();
        let io = |source| ScenarioError::Io { path: shown.clone(), source };
        let file = open_regular(path).map_err(|e| match e {
            OpenRegularError::Io(source) => io(source),
            OpenRegularError::NotRegular(what) => {
                ScenarioError::NotRegular { path: shown.clone(), what }
            }
        })?;
        let mut text = String::new();
        file.take(MAX_SCENARIO_BYTES + 1).read_to_string(&mut text).map_err(io)?;
        if text.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(ScenarioError::TooLarge { path: shown, max_bytes: MAX_SCENARIO_BYTES });
        }
        Self::from_toml(&text, &shown)
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let scenario: Self = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: origin.to_owned(),
            message: one_line_toml_error(&e, text),
        })?;
        scenario.validate(origin)?;
        Ok(scenario)
    }

    /// The resolved scenario as TOML (written into recordings).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Checks every value; `origin` names the scenario in errors.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, reason: &str| ScenarioError::Invalid {
            path: origin.to_owned(),
            key: key.to_owned(),
            reason: reason.to_owned(),
        };
        // Every number within its documented range (SCENARIO_RANGES, docs/ranges.md).
        check_serialized(self, SCENARIO_RANGES).map_err(|e| bad(&e.key, &e.reason))?;
        let food = self.food.resolve().map_err(|(k, r)| bad(&format!("food.{k}"), &r))?;
        if let Some((k, r)) = food.invalid_field() {
            return Err(bad(&format!("food.{k}"), r));
        }
        let w = &self.world;
        if w.spoon_flat_radius_m >= w.spoon_lip_radius_m {
            return Err(bad("world.spoon_flat_radius_m", "must be below spoon_lip_radius_m"));
        }
        let curvature = w.spoon_bottom_curvature_m;
        if curvature > 0.0 && curvature < w.spoon_flat_radius_m {
            return Err(bad(
                "world.spoon_bottom_curvature_m",
                "must be 0 (flat) or at least spoon_flat_radius_m",
            ));
        }
        Ok(())
    }

    /// The food's resolved parameters (valid after `validate`).
    pub fn food_params(&self) -> FoodParams {
        self.food.resolve().expect("validated scenario")
    }
}

impl FoodSpec {
    /// Catalogue entry with overrides; a new name must give every field.
    pub fn resolve(&self) -> Result<FoodParams, (&'static str, String)> {
        let base = match FoodParams::named(&self.name) {
            Some(f) => f,
            None => {
                let complete = self.mass_kg.is_some()
                    && self.radius_m.is_some()
                    && self.stiffness_n_m.is_some()
                    && self.restitution.is_some()
                    && self.friction.is_some()
                    && self.fork_friction.is_some();
                if !complete {
                    return Err((
                        "name",
                        format!(
                            "'{}' is not in the catalogue ({}); a new food must give mass_kg, \
                             radius_m, stiffness_n_m, restitution, friction and fork_friction",
                            self.name,
                            FoodParams::names().join(", ")
                        ),
                    ));
                }
                FoodParams {
                    name: self.name.clone(),
                    mass_kg: 0.0,
                    radius_m: 0.0,
                    stiffness_n_m: 0.0,
                    restitution: 0.0,
                    friction: 0.0,
                    fork_friction: 0.0,
                    pierce_hold_n: 0.0,
                    crush_force_n: f64::INFINITY,
                    rolls: false,
                    trained: false,
                }
            }
        };
        Ok(FoodParams {
            name: base.name,
            mass_kg: self.mass_kg.unwrap_or(base.mass_kg),
            radius_m: self.radius_m.unwrap_or(base.radius_m),
            stiffness_n_m: self.stiffness_n_m.unwrap_or(base.stiffness_n_m),
            restitution: self.restitution.unwrap_or(base.restitution),
            friction: self.friction.unwrap_or(base.friction),
            fork_friction: self.fork_friction.unwrap_or(base.fork_friction),
            pierce_hold_n: self.pierce_hold_n.unwrap_or(base.pierce_hold_n),
            crush_force_n: self.crush_force_n.unwrap_or(base.crush_force_n),
            rolls: self.rolls.unwrap_or(base.rolls),
            trained: base.trained,
        })
    }
}

/// toml's multi-line error as one line naming the key: "`partner.pushbacks`: message
/// (line N)".
fn one_line_toml_error(e: &toml::de::Error, text: &str) -> String {
    let message = crate::ranges::describe_toml_error(text, e);
    match e.span() {
        Some(span) if !message.contains("(line ") => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("{message} (line {line})")
        }
        _ => message,
    }
}

#[cfg(test)]
mod tests;
