//! The same inputs give bit-identical outputs.

use std::f64::consts::TAU;

use bilateral::Mode;
use dynamics::{PlantOptions, Vector3};

mod common;
use common::{Rig, free, pose};

fn trajectory(amplitude: f64) -> Vec<[u64; 12]> {
    let mut rig = Rig::with_options(Mode::Teleop4ch, pose(), pose(), PlantOptions::realistic());
    let mut out = Vec::new();
    for _ in 0..2000 {
        let o = rig.step(
            None,
            |t, st| {
                -(0.5
                    * (pose() + Vector3::repeat(amplitude * dynamics::math::sin(TAU * t))
                        - st.theta))
            },
            free,
        );
        let mut row = [0u64; 12];
        for i in 0..3 {
            row[i] = o.tau_ref_m[i].to_bits();
            row[3 + i] = o.tau_ref_s[i].to_bits();
            row[6 + i] = rig.s.theta[i].to_bits();
            row[9 + i] = o.est_s.tau_res[i].to_bits();
        }
        out.push(row);
    }
    out
}

#[test]
fn same_inputs_same_bits() {
    assert_eq!(trajectory(0.2), trajectory(0.2));
    assert_ne!(trajectory(0.2), trajectory(0.21));
}
