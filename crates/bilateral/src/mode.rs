//! Control modes and the three learning methods of the paper (Table II).

use serde::{Deserialize, Serialize};

/// Which imitation-learning method drives the autonomous slave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Slave→master model on 4ch data: the command is the predicted master (θ, θ̇, τ).
    Sm4ch,
    /// Slave→slave model on 4ch data: the command is the predicted slave; τcmd = −τ̂s.
    Ss4ch,
    /// Slave→master model on position-symmetric data: (θ, θ̇) only, no force term.
    SmWoForce,
}

impl Method {
    /// Command dimensions: 9 (θ, θ̇, τ) or 6 (θ, θ̇).
    pub fn dims(self) -> u32 {
        match self {
            Self::Sm4ch | Self::Ss4ch => 9,
            Self::SmWoForce => 6,
        }
    }

    /// The name used on command lines and in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sm4ch => "sm-4ch",
            Self::Ss4ch => "ss-4ch",
            Self::SmWoForce => "sm-wo-force",
        }
    }
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Both devices hold the position they had when the mode was entered.
    Hold,
    /// 4ch bilateral teleoperation (DOB-compensated).
    Teleop4ch,
    /// Position-symmetric teleoperation (gravity/friction-model-compensated).
    TeleopPossym,
    /// The slave follows commands from a policy; the master holds.
    Autonomous(Method),
    /// Damping only (with modelled gravity compensation): the arms come to rest.
    SafeStop,
}

impl Mode {
    /// The code carried in `StateFrame::mode`.
    pub fn code(self) -> u32 {
        match self {
            Self::Hold => 0,
            Self::Teleop4ch => 1,
            Self::TeleopPossym => 2,
            Self::Autonomous(_) => 3,
            Self::SafeStop => 4,
        }
    }
}
