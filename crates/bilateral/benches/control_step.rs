//! One full 1 ms control step of both devices: observers + 4ch law + two plants with
//! 10 sub-steps each, on the ideal plant and on the realistic one (Coulomb friction,
//! parameter error, encoder quantisation, saturation, end stops). Target < 1 µs.

use bilateral::{BilateralController, ControllerConfig, Mode, StepInput};
use criterion::{Criterion, criterion_group, criterion_main};
use dynamics::{DeviceParams, JointLimits, Plant, PlantOptions, PlantState, Vector3};
use std::hint::black_box;

fn bench_step(c: &mut Criterion, name: &str, opts: PlantOptions) {
    let theta0 = Vector3::new(0.1, 0.6, 0.3);
    let mut ctl =
        BilateralController::new(ControllerConfig::default(), Mode::Teleop4ch, theta0, theta0)
            .unwrap();
    ctl.warm_start_gravity();
    let pm = Plant::new(DeviceParams::MASTER, opts, JointLimits::TOUCH);
    let ps = Plant::new(DeviceParams::SLAVE, opts, JointLimits::TOUCH);
    let mut m = PlantState::at_rest(theta0);
    let mut s = PlantState::at_rest(theta0);
    let mut k = 0u64;
    c.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            // The operator's hand follows a slow sine: a realistic, moving operating point.
            let target = theta0 + Vector3::repeat(0.2 * dynamics::math::sin(k as f64 * 1e-3));
            let out = ctl.step(StepInput {
                theta_m: pm.measure(&m),
                theta_s: ps.measure(&s),
                command: None,
            });
            pm.step(&mut m, &out.tau_ref_m, 1e-3, |st| -(0.5 * (target - st.theta)));
            ps.step(&mut s, &out.tau_ref_s, 1e-3, |_| Vector3::zeros());
            black_box(&out);
        })
    });
}

fn control_step(c: &mut Criterion) {
    bench_step(c, "control_step_1ms/ideal_plant", PlantOptions::default());
    bench_step(c, "control_step_1ms/realistic_plant", PlantOptions::realistic());
}

criterion_group!(benches, control_step);
criterion_main!(benches);
