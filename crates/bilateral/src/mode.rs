//! Control modes and the three learning methods of the paper (Table II).
//!
//! [`Method`] is the workspace's one table of method names and codes: the daemon's config and
//! control requests, `bilated sim --law`, `bilate_sim`'s `law=`, the policy model header
//! (`model.json`'s `method`) all parse and print through it (`FromStr`, `Display`, serde).

use std::{fmt, str::FromStr};

use serde::{Deserialize, Deserializer, Serialize, Serializer, de::Error as _};
use thiserror::Error;

/// Which imitation-learning method drives the autonomous slave — what a trained model maps and
/// how its command enters the slave law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Slave→master model on 4ch data: the command is the predicted master (θ, θ̇, τ).
    Sm4ch,
    /// Slave→slave model on 4ch data: the command is the predicted slave; τcmd = −τ̂s.
    Ss4ch,
    /// Slave→master model on position-symmetric data: (θ, θ̇) only, no force term.
    SmWoForce,
}

/// A method name that is not one of [`Method::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown method `{0}`, expected one of {listed}", listed = Method::listed())]
pub struct UnknownMethod(pub String);

impl Method {
    /// Every method, in code order (the code is the index).
    pub const ALL: [Method; 3] = [Self::Sm4ch, Self::Ss4ch, Self::SmWoForce];

    /// The names, in code order: `NAMES[m.code()] == m.name()`.
    pub const NAMES: [&'static str; 3] = ["sm-4ch", "ss-4ch", "sm-wo-force"];

    /// The names as an error lists them: `` `sm-4ch`, `ss-4ch`, `sm-wo-force` ``.
    pub fn listed() -> String {
        Self::NAMES.map(|n| format!("`{n}`")).join(", ")
    }

    /// Command dimensions: 9 (θ, θ̇, τ) or 6 (θ, θ̇).
    pub fn dims(self) -> u32 {
        match self {
            Self::Sm4ch | Self::Ss4ch => 9,
            Self::SmWoForce => 6,
        }
    }

    /// The name used on command lines and in files (`sm-4ch`, `ss-4ch`, `sm-wo-force`).
    pub fn name(self) -> &'static str {
        Self::NAMES[self.code() as usize]
    }

    /// The code in control requests and `LoopStatus::method` (0 sm-4ch, 1 ss-4ch,
    /// 2 sm-wo-force; `docs/ipc-contract.md`).
    pub fn code(self) -> u32 {
        self as u32
    }

    /// Inverse of [`code`](Self::code).
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }
}

impl FromStr for Method {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, UnknownMethod> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| UnknownMethod(s.to_owned()))
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Method {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Method {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(D::Error::custom)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Names, codes, `FromStr`, `Display` and serde all come from the one table; an unknown
    /// name is refused naming itself and the accepted ones.
    #[test]
    fn one_table_of_names_and_codes() {
        for (i, m) in Method::ALL.into_iter().enumerate() {
            assert_eq!((m.code() as usize, m.name()), (i, Method::NAMES[i]));
            assert_eq!((Method::from_code(m.code()), m.name().parse()), (Some(m), Ok(m)));
            assert_eq!(m.to_string(), m.name());
            let json = format!("\"{}\"", m.name());
            assert_eq!(serde_json::to_string(&m).unwrap(), json);
            assert_eq!(serde_json::from_str::<Method>(&json).unwrap(), m);
        }
        assert_eq!(Method::from_code(3), None);
        let e = "sm4ch".parse::<Method>().unwrap_err().to_string();
        assert_eq!(e, "unknown method `sm4ch`, expected one of `sm-4ch`, `ss-4ch`, `sm-wo-force`");
        let e = serde_json::from_str::<Method>("\"x\"").unwrap_err().to_string();
        assert!(e.starts_with("unknown method `x`, expected one of `sm-4ch`"), "{e}");
    }
}
